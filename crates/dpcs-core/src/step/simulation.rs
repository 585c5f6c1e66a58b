//! The runner: steps a model through its configured duration, asks an [`Actuation`] for the
//! actuator forces before each step, and records decimated outputs.
//!
//! ```
//! use dpcs_core::catenary::single_wire::SingleWire;
//! use dpcs_core::pantograph::PantographParams;
//! use dpcs_core::{simulate_with, Model, PantographSetup, SimConfig, State};
//! let mesh = SingleWire { length: 60.0, n_elements: 120, ei: 195.0, tension: 20e3, density: 1.35 }
//!     .build().unwrap();
//! let p = PantographSetup { params: PantographParams::sss400plus(), x0: 10.0 };
//! let model = Model::build(&SimConfig::new(mesh, vec![p], 150.0, 0.2)).unwrap();
//! // A constant 10 N extra push from the actuator, through a closure.
//! let mut push = |_: &Model, _: &State, u: &mut [f64]| u[0] = 10.0;
//! let res = simulate_with(&model, &mut push).unwrap();
//! assert_eq!(res.pantographs[0].contact_force.len(), res.time.len());
//! ```

use crate::model::state::{State, Workspace};
use crate::model::Model;
use crate::step::error::StepError;
use crate::step::step;

/// Source of the actuator forces (a controller plugs in here).
pub trait Actuation {
    /// Writes into `forces[p]` the actuator force \[N\] (upwards on the last stage) of pantograph
    /// `p` for the step from `state.time` to `state.time + model.dt()`. Called before every
    /// step; a controller with a slower rate holds its output between updates.
    fn actuate(&mut self, model: &Model, state: &State, forces: &mut [f64]);
}

/// No actuation: the passive pantographs.
#[derive(Debug, Clone, Copy, Default)]
pub struct Passive;

impl Actuation for Passive {
    fn actuate(&mut self, _: &Model, _: &State, forces: &mut [f64]) {
        forces.fill(0.0);
    }
}

impl<F: FnMut(&Model, &State, &mut [f64])> Actuation for F {
    fn actuate(&mut self, model: &Model, state: &State, forces: &mut [f64]) {
        self(model, state, forces)
    }
}

/// Sees the state after every step (and the initial state): run logs and progress reports plug
/// in here. It cannot change the run; an observer that fails (e.g. a full disk) keeps its error
/// and reports it after the run.
pub trait Observer {
    /// Called with the initial state and then after every accepted step, with the actuator
    /// forces that were applied during it (zeros for the initial state).
    fn observe(&mut self, model: &Model, state: &State);
}

/// Observes nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _: &Model, _: &State) {}
}

/// Recorded signals of one pantograph (sampled every `output.decimation` steps).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PantographTrace {
    /// Position along the track \[m\].
    pub x: Vec<f64>,
    /// Contact force \[N\].
    pub contact_force: Vec<f64>,
    /// Actuator force applied \[N\].
    pub actuator: Vec<f64>,
    /// Stage displacements \[m\]: `displacement[stage][sample]`.
    pub displacement: Vec<Vec<f64>>,
    /// Stage velocities [m/s]: `velocity[stage][sample]`.
    pub velocity: Vec<Vec<f64>>,
}

/// The outputs of a run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimResult {
    /// Sample times of the pantograph signals \[s\].
    pub time: Vec<f64>,
    /// One trace per pantograph.
    pub pantographs: Vec<PantographTrace>,
    /// Sample times of the field signals (supports, droppers) \[s\].
    pub field_time: Vec<f64>,
    /// Support positions \[m\].
    pub support_x: Vec<f64>,
    /// Contact-wire uplift at each support \[m\]: `support_uplift[support][sample]` (empty if not
    /// recorded).
    pub support_uplift: Vec<Vec<f64>>,
    /// Dropper forces \[N\]: `dropper_force[dropper][sample]` (empty if not recorded).
    pub dropper_force: Vec<Vec<f64>>,
    /// Steps taken.
    pub steps: u64,
    /// Steps whose active set did not settle (accepted as is).
    pub unsettled_steps: u64,
    /// Wall-clock time of the stepping loop \[s\].
    pub wall_s: f64,
}

impl SimResult {
    /// An empty result sized for `model`'s run (what the runners fill).
    pub fn new(model: &Model) -> Self {
        let plan = model.config.output;
        let n = model.n_steps as usize;
        let ns = n / plan.decimation + 2;
        let nf = n / plan.field_decimation + 2;
        let mesh = model.mesh();
        SimResult {
            time: Vec::with_capacity(ns),
            pantographs: model
                .config
                .pantographs
                .iter()
                .map(|p| {
                    let k = p.params.n_stages();
                    PantographTrace {
                        x: Vec::with_capacity(ns),
                        contact_force: Vec::with_capacity(ns),
                        actuator: Vec::with_capacity(ns),
                        displacement: vec![Vec::with_capacity(ns); k],
                        velocity: vec![Vec::with_capacity(ns); k],
                    }
                })
                .collect(),
            field_time: Vec::with_capacity(nf),
            support_x: mesh.supports.iter().map(|s| s.x).collect(),
            support_uplift: if plan.supports {
                vec![Vec::with_capacity(nf); mesh.supports.len()]
            } else {
                Vec::new()
            },
            dropper_force: if plan.droppers {
                vec![Vec::with_capacity(nf); mesh.droppers.len()]
            } else {
                Vec::new()
            },
            ..Default::default()
        }
    }

    /// Appends the decimated samples of `state` (used by every runner, so all record alike).
    pub fn record(&mut self, model: &Model, state: &State) {
        let plan = model.config.output;
        if state.step.is_multiple_of(plan.decimation as u64) {
            self.time.push(state.time);
            for (p, tr) in self.pantographs.iter_mut().enumerate() {
                tr.x.push(state.contacts[p].x);
                tr.contact_force.push(state.contacts[p].force);
                tr.actuator.push(state.actuator[p]);
                for (k, (d, v)) in tr.displacement.iter_mut().zip(&mut tr.velocity).enumerate() {
                    let dof = model.pantograph_dof(p, k);
                    d.push(state.q[dof]);
                    v.push(state.qd[dof]);
                }
            }
        }
        if state.step.is_multiple_of(plan.field_decimation as u64) {
            self.field_time.push(state.time);
            for (s, u) in model.mesh().supports.iter().zip(&mut self.support_uplift) {
                u.push(s.dof_contact.map_or(0.0, |d| state.q[d]));
            }
            for (f, t) in self.dropper_force.iter_mut().zip(&state.dropper_tension) {
                f.push(*t);
            }
        }
    }
}

/// Runs the passive pantographs from the configured initial condition for the configured
/// duration.
pub fn simulate(model: &Model) -> Result<SimResult, StepError> {
    simulate_with(model, &mut Passive)
}

/// Runs from the configured initial condition for the configured duration, with actuator
/// forces from `actuation`.
pub fn simulate_with(model: &Model, actuation: &mut dyn Actuation) -> Result<SimResult, StepError> {
    let mut state = State::new(model);
    let mut ws = Workspace::new(model);
    simulate_from(model, &mut state, &mut ws, actuation)
}

/// [`simulate_with`] with an `observer` called on the initial state and after every step.
pub fn simulate_observed(
    model: &Model,
    actuation: &mut dyn Actuation,
    observer: &mut dyn Observer,
) -> Result<SimResult, StepError> {
    let mut state = State::new(model);
    let mut ws = Workspace::new(model);
    simulate_from_observed(model, &mut state, &mut ws, actuation, observer)
}

/// Runs `model.n_steps() − state.step` steps from `state`, recording as it goes.
pub fn simulate_from(
    model: &Model,
    state: &mut State,
    ws: &mut Workspace,
    actuation: &mut dyn Actuation,
) -> Result<SimResult, StepError> {
    simulate_from_observed(model, state, ws, actuation, &mut NoObserver)
}

/// [`simulate_from`] with an `observer` called on `state` and after every step.
pub fn simulate_from_observed(
    model: &Model,
    state: &mut State,
    ws: &mut Workspace,
    actuation: &mut dyn Actuation,
    observer: &mut dyn Observer,
) -> Result<SimResult, StepError> {
    let mut res = SimResult::new(model);
    let mut forces = vec![0.0; model.n_pantographs()];
    res.record(model, state);
    observer.observe(model, state);
    let mut driver = ActuatedObserved {
        actuation,
        observer,
    };
    match advance(
        model,
        state,
        ws,
        &mut forces,
        &mut res,
        u64::MAX,
        &mut driver,
    ) {
        Ok(_) => Ok(res),
        Err(AdvanceError::Step(e)) => Err(e),
        Err(AdvanceError::Driver(never)) => match never {},
    }
}

/// What runs around each step of [`advance`]: the actuator forces before it (fallible, so a
/// closed loop whose estimator fails stops the run at that step) and the observers after it.
pub trait Driver {
    /// Why [`actuate`](Self::actuate) can fail.
    type Error;
    /// Writes into `forces[p]` the actuator force \[N\] of pantograph `p` for the step from
    /// `state.time` to `state.time + model.dt()`; an error stops the run before that step.
    fn actuate(
        &mut self,
        model: &Model,
        state: &State,
        forces: &mut [f64],
    ) -> Result<(), Self::Error>;
    /// Sees the state after each accepted step (it is already recorded in the result).
    fn observe(&mut self, model: &Model, state: &State);
}

/// Why [`advance`] stopped before its steps were done.
#[derive(Debug, Clone, PartialEq)]
pub enum AdvanceError<E> {
    /// The step failed (divergence, non-finite state, a failed factorisation); the state is the
    /// one before the failed step.
    Step(StepError),
    /// The driver's actuation failed before the step.
    Driver(E),
}

/// An infallible [`Actuation`] and an [`Observer`] as one [`Driver`].
struct ActuatedObserved<'a> {
    actuation: &'a mut dyn Actuation,
    observer: &'a mut dyn Observer,
}

impl Driver for ActuatedObserved<'_> {
    type Error = std::convert::Infallible;
    fn actuate(
        &mut self,
        model: &Model,
        state: &State,
        forces: &mut [f64],
    ) -> Result<(), Self::Error> {
        self.actuation.actuate(model, state, forces);
        Ok(())
    }
    fn observe(&mut self, model: &Model, state: &State) {
        self.observer.observe(model, state);
    }
}

/// The stepping loop every runner shares: takes up to `n` steps from `state` (never past
/// `model.n_steps()`), each as actuate → step → record in `result` → observe, and keeps
/// `result.steps`, `unsettled_steps` and `wall_s` current. Returns the steps taken. On an error
/// the steps before it are recorded and `state` is the last accepted one, so the run can be
/// inspected (and its log closed) where it stopped.
pub fn advance<D: Driver + ?Sized>(
    model: &Model,
    state: &mut State,
    ws: &mut Workspace,
    forces: &mut [f64],
    result: &mut SimResult,
    n: u64,
    driver: &mut D,
) -> Result<u64, AdvanceError<D::Error>> {
    let start = std::time::Instant::now();
    let first = state.step;
    let last = model.n_steps.min(first.saturating_add(n));
    let mut outcome = Ok(());
    while state.step < last {
        if let Err(e) = driver.actuate(model, state, forces) {
            outcome = Err(AdvanceError::Driver(e));
            break;
        }
        if let Err(e) = step(model, state, ws, forces) {
            outcome = Err(AdvanceError::Step(e));
            break;
        }
        result.record(model, state);
        driver.observe(model, state);
    }
    result.wall_s += start.elapsed().as_secs_f64();
    result.steps = state.step;
    result.unsettled_steps = state.unsettled_steps;
    outcome.map(|()| state.step - first)
}
