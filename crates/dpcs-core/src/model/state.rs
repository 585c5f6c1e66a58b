//! The mutable simulation state and the preallocated step workspace.
//!
//! `State` is laid out in pipeline order: time, then the main unknowns (`q`, `q̇`, `q̈`, each of
//! length `model.n_dof()`), then the quantities derived from them at the same time (contact
//! points, dropper tensions), then diagnostics. `Workspace` holds every buffer `step` needs, so
//! the step loop allocates nothing.

use crate::error::ConfigError;
use crate::linalg::fork_join::Helper;
use crate::linalg::influence::Influence;
use crate::linalg::sparse_cholesky::Cholesky;
use crate::linalg::split_band::{Lanes, Pair, LANES};
use crate::model::collector::CollectorParams;
use crate::model::config::ActiveSetSolver;
use crate::model::contact::{contact_force, ContactVector};
use crate::model::Model;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::Mat;
use serde::{Deserialize, Serialize};

/// The contact point of one pantograph at the state's time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactPoint {
    /// Position along the track \[m\].
    pub x: f64,
    /// Contact-wire element index and local coordinate in it \[m\].
    pub element: usize,
    /// Local coordinate in the element \[m\].
    pub s: f64,
    /// Penetration head − wire \[m\] (> 0 in contact).
    pub penetration: f64,
    /// Contact force \[N\] (≥ 0).
    pub force: f64,
}

/// Mutable state of a run (serialisable: a checkpoint of the plant; the model is rebuilt from
/// its configuration, the [`Workspace`] holds no information carried between steps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Time \[s\].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Displacements from the catenary's equilibrium (catenary DOFs, then pantograph stages)
    /// [m, rad]; length `n_dof`.
    pub q: Vec<f64>,
    /// Velocities; length `n_dof`.
    pub qd: Vec<f64>,
    /// Accelerations; length `n_dof`.
    pub qdd: Vec<f64>,
    /// Actuator force applied in the last step, per pantograph \[N\] (upwards on the last stage);
    /// length `n_pantographs`.
    pub actuator: Vec<f64>,
    /// Contact point per pantograph; length `n_pantographs`.
    pub contacts: Vec<ContactPoint>,
    /// Dropper tension \[N\] (0 when slack); length `n_droppers`.
    pub dropper_tension: Vec<f64>,
    /// Whether each dropper is slack; length `n_droppers`.
    pub dropper_slack: Vec<bool>,
    /// Collector parameters (m1, c1, k1) in force at `time`, per pantograph (the configured ones
    /// unless [`crate::SimConfig::collector_variation`] varies them); length `n_pantographs`.
    pub collector: Vec<CollectorParams>,
    /// Active-set iterations of the last step.
    pub active_set_iterations: usize,
    /// Steps whose active set did not settle within the iteration limit (accepted as is).
    pub unsettled_steps: u64,
}

impl State {
    /// The configured initial condition (static equilibrium or undeformed), at rest.
    pub fn new(model: &Model) -> State {
        let n = model.n_dof;
        let q = model.initial_q.clone();
        let mut qdd = vec![0.0; n];
        let mut s = Self::empty(model, q);
        // Unbalanced pantograph forces (only for an undeformed start): M is block diagonal
        // and the catenary is in equilibrium, so only the stages accelerate.
        if model.config.initial == crate::model::config::InitialCondition::Undeformed {
            for (p, f) in model.panto_force.iter().enumerate() {
                for (k, fk) in f.iter().enumerate() {
                    let stage = &model.config.pantographs[p].params.stages[k];
                    let mass = if k == 0 {
                        s.collector[p].mass
                    } else {
                        stage.mass
                    };
                    qdd[model.panto_first[p] + k] = fk / mass;
                }
            }
        }
        s.qdd = qdd;
        s
    }

    /// A state with the given displacement and velocity at t = 0 and the consistent
    /// acceleration `M⁻¹ (F − C q̇ − K q − f_nl(q))` (factorises `M`: set-up cost, not per step).
    pub fn with_displacement(model: &Model, q: &[f64], qd: &[f64]) -> Result<State, ConfigError> {
        let n = model.n_dof;
        if q.len() != n || qd.len() != n {
            return Err(ConfigError::invalid(
                "q",
                format!(
                    "q and qd need {n} entries, got {} and {}",
                    q.len(),
                    qd.len()
                ),
            ));
        }
        let mut s = Self::empty(model, q.to_vec());
        s.qd.copy_from_slice(qd);
        let mut f = vec![0.0; n];
        let mut tmp = vec![0.0; n];
        let zero = vec![0.0; n];
        model.pattern.sym_matvec3(
            [
                (&model.damping, qd),
                (&model.stiffness, q),
                (&model.mass, &zero),
            ],
            &mut tmp,
        );
        for (fi, t) in f.iter_mut().zip(&tmp) {
            *fi = -t;
        }
        // The step-0 collectors, where they differ from the configured ones.
        let mut mass = model.mass.clone();
        for (p, c) in s.collector.iter().enumerate() {
            let nom = model.collector_nominal[p];
            let dofs = model.collector_dofs[p];
            let (e, m) = crate::model::spring_entries(dofs);
            let e = &e[..m];
            let dot = |x: &[f64]| e.iter().map(|&(i, a)| a * x[i]).sum::<f64>();
            let force =
                (c.damping - nom.damping) * dot(qd) + (c.stiffness - nom.stiffness) * dot(q);
            for &(i, a) in e {
                f[i] -= a * force;
            }
            model
                .pattern
                .add_rank_one(c.mass - nom.mass, &[(dofs.0, 1.0)], &mut mass);
        }
        for (p, fp) in model.panto_force.iter().enumerate() {
            for (k, fk) in fp.iter().enumerate() {
                f[model.panto_first[p] + k] += fk;
            }
        }
        for p in 0..model.n_pantographs() {
            if let Some((v, _, _)) = model.contact_vector(p, s.contacts[p].x) {
                v.axpy(-s.contacts[p].force, &mut f);
            }
        }
        for (d, slack) in model.droppers.iter().zip(&s.dropper_slack) {
            if *slack {
                d.axpy(d.pretension + d.stiffness * d.dot(q), &mut f);
            }
        }
        let mf = Cholesky::new(&model.pattern, &mass).map_err(|_| {
            ConfigError::invalid("mesh.mass", "mass matrix is not positive definite")
        })?;
        let mut rhs = Mat::<f64>::zeros(n, 1);
        rhs.col_as_slice_mut(0).copy_from_slice(&f);
        let mut buf = MemBuffer::new(mf.solve_scratch(1));
        mf.solve_in_place(rhs.as_mut(), MemStack::new(&mut buf));
        s.qdd.copy_from_slice(rhs.col_as_slice(0));
        Ok(s)
    }

    fn empty(model: &Model, q: Vec<f64>) -> State {
        let n = model.n_dof;
        let np = model.n_pantographs();
        let kc = model.config.contact_stiffness;
        let contacts = (0..np)
            .map(|p| {
                let x = model.pantograph_x(p, 0.0);
                match model.contact_vector(p, x) {
                    Some((v, element, s)) => {
                        let pen = v.penetration(&q);
                        ContactPoint {
                            x,
                            element,
                            s,
                            penetration: pen,
                            force: contact_force(kc, pen),
                        }
                    }
                    None => ContactPoint {
                        x,
                        element: 0,
                        s: 0.0,
                        penetration: f64::NEG_INFINITY,
                        force: 0.0,
                    },
                }
            })
            .collect();
        let dropper_tension: Vec<f64> = model
            .droppers
            .iter()
            .map(|d| d.tension(d.dot(&q)))
            .collect();
        let dropper_slack = model
            .droppers
            .iter()
            .map(|d| d.pretension + d.stiffness * d.dot(&q) <= 0.0)
            .collect();
        State {
            time: 0.0,
            step: 0,
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            q,
            actuator: vec![0.0; np],
            contacts,
            dropper_tension,
            dropper_slack,
            collector: (0..np)
                .map(|p| {
                    model
                        .collector_at(p, 0)
                        .unwrap_or(model.collector_nominal[p])
                })
                .collect(),
            active_set_iterations: 0,
            unsettled_steps: 0,
        }
    }

    /// Displacement of stage `stage` of pantograph `p` \[m\].
    pub fn stage_displacement(&self, model: &Model, p: usize, stage: usize) -> f64 {
        self.q[model.pantograph_dof(p, stage)]
    }

    /// Velocity of stage `stage` of pantograph `p` [m/s].
    pub fn stage_velocity(&self, model: &Model, p: usize, stage: usize) -> f64 {
        self.qd[model.pantograph_dof(p, stage)]
    }
}

/// Preallocated buffers of [`crate::step()`]; one per model (and per thread). With
/// [`crate::SimConfig::step_threads`] = 2 it also owns the step's helper thread, which spins
/// between steps and parks after about a millisecond without work; dropping the workspace ends it.
pub struct Workspace {
    /// Right-hand sides: column 0 the step's load, columns 1..=P the contact vectors.
    pub(crate) rhs: Mat<f64>,
    pub(crate) p: Vec<f64>,
    pub(crate) qc: Vec<f64>,
    pub(crate) r: Vec<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) buf: MemBuffer,
    /// Contact vectors at the end of the step.
    pub(crate) cv: Vec<ContactVector>,
    /// Where each contact vector sits: `(x, element, s)`.
    pub(crate) cv_at: Vec<(f64, usize, f64)>,
    /// Candidate low-rank terms: `vᵀz` per candidate (contacts first, then droppers).
    pub(crate) vz: Vec<f64>,
    /// Candidate elongations/penetrations `vᵀq` at the current iterate.
    pub(crate) g: Vec<f64>,
    /// Candidates in the active set, and membership flags.
    pub(crate) set: Vec<usize>,
    pub(crate) in_set: Vec<bool>,
    pub(crate) cap: Vec<f64>,
    pub(crate) phi: Vec<f64>,
    /// Collector parameters for the end of the step, per pantograph.
    pub(crate) collector_next: Vec<CollectorParams>,
    /// Coefficient `β` of each collector correction `β vvᵀ` of the effective matrix (two per
    /// pantograph: mass on `e_h`, damping + stiffness on `d`); empty without variation.
    pub(crate) collector_beta: Vec<f64>,
    /// Refactor path: full-pattern values and their factor.
    pub(crate) full_values: Vec<f64>,
    pub(crate) full_factor: Option<Cholesky>,
    /// Banded path: the load, then `A⁻¹` of it, then the new `q` (swapped into the state).
    pub(crate) z: Vec<f64>,
    /// Banded path: the new velocity and acceleration (swapped into the state).
    pub(crate) v_new: Vec<f64>,
    pub(crate) a_new: Vec<f64>,
    /// Banded path: `A⁻¹ v` of each contact vector, truncated.
    pub(crate) contact_cols: Vec<Influence>,
    /// Banded path: the lane layout of the split solve (empty without a split).
    pub(crate) lanes: Vec<Lanes>,
    /// Two-thread step ([`crate::step::two_thread_step`]): the helper thread (`None` on one thread),
    /// each group's two-lane layout and the interface values `g_I`.
    pub(crate) helper: Option<Helper>,
    pub(crate) pair_lanes: [Vec<Pair>; 2],
    pub(crate) g_i: Vec<f64>,
}

impl Workspace {
    /// Buffers sized for `model`.
    pub fn new(model: &Model) -> Workspace {
        let n = model.n_dof;
        let np = model.n_pantographs();
        let nk = if model.collector_varies { 2 * np } else { 0 };
        let nc = np + model.droppers.len() + nk;
        let (full_factor, full_values) = match model.config.solver {
            ActiveSetSolver::Refactor => (
                Cholesky::new(&model.full_pattern, &model.full_effective).ok(),
                model.full_effective.clone(),
            ),
            ActiveSetSolver::LowRank => (None, Vec::new()),
        };
        let mut req = model.factor.solve_scratch(1 + np);
        if let Some(f) = &full_factor {
            req = StackReq::any_of(&[req, f.solve_scratch(1), f.refactor_scratch()]);
        }
        let banded = model.banded.as_ref();
        let full = |on: bool| if on { vec![0.0; n] } else { Vec::new() };
        let contact_cols = match banded {
            Some(b) => (0..np)
                .map(|_| Influence::with_capacity(b.contact_capacity()))
                .collect(),
            None => Vec::new(),
        };
        let split = banded.and_then(|b| b.split.as_ref());
        let lanes = match split {
            Some(s) => vec![[0.0; LANES]; s.block_rows()],
            None => Vec::new(),
        };
        let two_threads =
            model.config.step_threads == 2 && model.config.solver == ActiveSetSolver::LowRank;
        // A refused thread leaves the step on one (same results); `step_threads()` tells.
        let (helper, pair_lanes, g_i) = match split.filter(|_| two_threads) {
            Some(s) => (
                Helper::new(),
                [0, 1].map(|_| vec![[0.0; 2]; s.block_rows()]),
                {
                    let (a, b) = s.interface_counts();
                    vec![0.0; a + b]
                },
            ),
            None => (None, [Vec::new(), Vec::new()], Vec::new()),
        };
        Workspace {
            helper,
            pair_lanes,
            g_i,
            lanes,
            z: full(banded.is_some()),
            v_new: full(banded.is_some()),
            a_new: full(banded.is_some()),
            contact_cols,
            rhs: Mat::zeros(if banded.is_some() { 0 } else { n }, 1 + np),
            p: vec![0.0; n],
            qc: vec![0.0; n],
            r: vec![0.0; n],
            b: vec![0.0; n],
            buf: MemBuffer::new(req),
            cv: Vec::with_capacity(np),
            cv_at: Vec::with_capacity(np),
            vz: vec![0.0; nc],
            g: vec![0.0; nc - nk],
            set: Vec::with_capacity(nc),
            in_set: vec![false; nc],
            cap: vec![0.0; nc * nc],
            phi: vec![0.0; nc],
            collector_next: model.collector_nominal.clone(),
            collector_beta: vec![0.0; nk],
            full_values,
            full_factor,
        }
    }

    /// Threads a step with this workspace runs on: 2 with a helper thread
    /// ([`crate::SimConfig::step_threads`] = 2 on the banded split step), else 1.
    pub fn step_threads(&self) -> usize {
        1 + usize::from(self.helper.is_some())
    }
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workspace")
            .field("n_dof", &self.b.len())
            .field("candidates", &self.g.len())
            .field("step_threads", &self.step_threads())
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn send_sync<T: Send + Sync>() {}
    fn send<T: Send>() {}

    #[test]
    fn model_state_and_workspace_can_move_between_threads() {
        send_sync::<Model>();
        send_sync::<State>();
        send::<Workspace>();
    }
}
