//! Running: [`Run`], the one run engine — a model, its state, the closed loop if any, and the
//! sinks (the in-memory record and optionally the MCAP run log) — advanced in chunks with a
//! fallible step; and [`ScenarioRun`], a [`Scenario`] compiled onto a `Run`, with its report.
//!
//! Every entry point drives the same engine: `dpcs run` ([`ScenarioRun::run_to_end`]), the
//! Python `Simulation` (chunks with the GIL released), the seed's cases
//! ([`crate::run::cases::run_passage`]) and the examples. A failure — divergence, an estimator fault —
//! stops the run at its step: the record up to there stays in the `Run`, the MCAP log is closed
//! as `*.partial.mcap` with the reason, and the error says when and where. A [`Checkpoint`]
//! (serde) taken between chunks resumes bit-identically.
//!
//! ```no_run
//! # fn demo() -> Result<(), dpcs::run::RunError> {
//! use dpcs::run::ScenarioRun;
//! let mut run = ScenarioRun::new(dpcs::scenario::Scenario::default(), None)?;
//! while !run.run().progress().is_done() {
//!     run.advance(10_000, &mut dpcs::core::NoObserver)?; // a chunk; look at run.run().state() here
//! }
//! let report = run.finish()?;
//! println!("σ LP {:.1} N", report.pantographs[0].metrics.std);
//! # Ok(()) }
//! ```

pub mod cases;
pub mod control_setup;
pub mod error;
pub mod log;
pub mod series_export;

use std::path::{Path, PathBuf};

use dpcs_core::analysis::design_report::mean_dropper_spacing;
use dpcs_core::analysis::passage::passage_metrics_filtered;
use dpcs_core::analysis::postprocess::{passage_postprocess, PantographPostprocess, SpanLayout};
use dpcs_core::metrics::{dropper_force_stats, DropperForceStats, En50318Metrics};
use dpcs_core::record::{PantographMetrics, RecordError, RunMetrics};
use dpcs_core::{
    advance, AdvanceError, BuildError, ConfigError, Driver, Model, NoObserver, Observer, SimResult,
    State, Workspace,
};
use serde::{Deserialize, Serialize};

use crate::design::Design;
use crate::run::control_setup::{closed_loop_for_built, PantographDesign, ScenarioLoop};
pub use crate::run::error::RunError;
use crate::run::log::{pantograph_prefix, RunLog};
use crate::scenario::{BuiltScenario, Scenario};
use dpcs_core::control::closed_loop::{ClosedLoop, LoopError, LoopMemory, LoopSettings};

/// Where a run stands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Progress {
    /// Steps taken.
    pub step: u64,
    /// Steps of the whole run.
    pub n_steps: u64,
    /// Simulated time \[s\].
    pub time_s: f64,
}

impl Progress {
    /// Whether the run has reached its configured duration.
    pub fn is_done(&self) -> bool {
        self.step >= self.n_steps
    }
}

/// A run's plant state, record and closed-loop memory between chunks, serialisable (JSON via
/// serde): resuming from it on the same model (and a closed loop built from the same scenario)
/// continues bit-identically.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The plant state.
    pub state: State,
    /// The record up to `state`.
    pub result: SimResult,
    /// The closed loop's estimators, sensors, actuators and learners (none: a passive run).
    #[serde(default)]
    pub control: Option<LoopMemory>,
}

/// The one run engine (MuJoCo's model/data split carried to a run): the immutable [`Model`],
/// the mutable [`State`] and step [`Workspace`], the closed loop (none: passive pantographs)
/// and the sinks. [`advance`](Self::advance) takes steps in chunks; between chunks the caller
/// reads the state, reports progress, checks for Ctrl-C or takes a [`Checkpoint`].
pub struct Run {
    model: Model,
    state: State,
    ws: Workspace,
    forces: Vec<f64>,
    result: SimResult,
    control: Option<ClosedLoop>,
    log: Option<RunLog>,
}

impl std::fmt::Debug for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Run")
            .field("step", &self.state.step)
            .field("n_steps", &self.model.n_steps())
            .field("controlled", &self.control.is_some())
            .field("logging", &self.log.is_some())
            .finish()
    }
}

/// The closed loop and the sinks around each plant step.
struct Sinks<'a> {
    control: Option<&'a mut ClosedLoop>,
    log: Option<&'a mut RunLog>,
    progress: &'a mut dyn Observer,
}

impl Driver for Sinks<'_> {
    type Error = LoopError;
    fn actuate(
        &mut self,
        model: &Model,
        state: &State,
        forces: &mut [f64],
    ) -> Result<(), LoopError> {
        match self.control.as_deref_mut() {
            None => forces.fill(0.0),
            Some(cl) => {
                cl.try_actuate(model, state, forces)?;
                if let Some(l) = self.log.as_deref_mut() {
                    l.observe_loop(state, cl);
                }
            }
        }
        Ok(())
    }
    fn observe(&mut self, model: &Model, state: &State) {
        if let Some(l) = self.log.as_deref_mut() {
            l.observe(model, state);
        }
        self.progress.observe(model, state);
    }
}

/// Forces given by the caller, held over the steps (the closed loop does not see them).
struct HeldForces<'a> {
    forces: &'a [f64],
    log: Option<&'a mut RunLog>,
}

impl Driver for HeldForces<'_> {
    // Never produced; the closed loop's error type keeps one failure path for both drivers.
    type Error = LoopError;
    fn actuate(&mut self, _: &Model, _: &State, forces: &mut [f64]) -> Result<(), Self::Error> {
        forces.copy_from_slice(self.forces);
        Ok(())
    }
    fn observe(&mut self, model: &Model, state: &State) {
        if let Some(l) = self.log.as_deref_mut() {
            l.observe(model, state);
        }
    }
}

impl Run {
    /// A run of `model` from its configured initial condition, actuated by `control` (none:
    /// passive) and logging to `log` (none: in memory only); records the initial sample.
    pub fn new(model: Model, control: Option<ClosedLoop>, log: Option<RunLog>) -> Self {
        let state = State::new(&model);
        let mut result = SimResult::new(&model);
        result.record(&model, &state);
        Self::from_state(model, state, result, control, log)
    }

    /// A run continuing from `checkpoint` (taken on a run of the same model), with `control`
    /// built as the original's was (from the same scenario; none for a passive run) and set to
    /// the checkpoint's loop memory, logging to `log` from there on.
    ///
    /// Errors: a checkpoint whose sizes do not match `model` (`checkpoint.state.*`), a loop
    /// memory without a loop or the reverse, or one that does not fit `control`
    /// (`checkpoint.control.*`).
    pub fn resume(
        model: Model,
        mut control: Option<ClosedLoop>,
        checkpoint: Checkpoint,
        log: Option<RunLog>,
    ) -> Result<Self, RunError> {
        let s = &checkpoint.state;
        let n = model.n_dof();
        let p = model.n_pantographs();
        for (field, len, want) in [
            ("checkpoint.state.q", s.q.len(), n),
            ("checkpoint.state.qd", s.qd.len(), n),
            ("checkpoint.state.qdd", s.qdd.len(), n),
            ("checkpoint.state.contacts", s.contacts.len(), p),
            ("checkpoint.state.actuator", s.actuator.len(), p),
            (
                "checkpoint.result.pantographs",
                checkpoint.result.pantographs.len(),
                p,
            ),
        ] {
            if len != want {
                return Err(ConfigError::invalid(
                    field,
                    format!("has {len} entries, the model needs {want}"),
                )
                .into());
            }
        }
        if s.step > model.n_steps() {
            return Err(ConfigError::out_of_range(
                "checkpoint.state.step",
                s.step as f64,
                format!("≤ {} (the model's steps)", model.n_steps()),
            )
            .into());
        }
        match (&mut control, &checkpoint.control) {
            (None, None) => {}
            (Some(c), Some(m)) => c.restore("checkpoint.control", m)?,
            (Some(_), None) => return Err(ConfigError::invalid(
                "checkpoint.control",
                "is missing: the checkpoint is of a passive run and cannot resume a closed loop",
            )
            .into()),
            (None, Some(_)) => {
                return Err(ConfigError::invalid(
                    "checkpoint.control",
                    "holds a closed loop's memory: resume it with the loop built from its scenario",
                )
                .into())
            }
        }
        Ok(Self::from_state(
            model,
            checkpoint.state,
            checkpoint.result,
            control,
            log,
        ))
    }

    /// A run at `state` with `result` recorded up to it; an open `log` gets `state` as its first
    /// sample.
    fn from_state(
        model: Model,
        state: State,
        result: SimResult,
        control: Option<ClosedLoop>,
        mut log: Option<RunLog>,
    ) -> Self {
        let ws = Workspace::new(&model);
        if let Some(l) = log.as_mut() {
            l.observe(&model, &state);
        }
        Self {
            forces: vec![0.0; model.n_pantographs()],
            model,
            state,
            ws,
            result,
            control,
            log,
        }
    }

    /// Takes up to `n` steps (never past the configured duration), calling `progress` after
    /// each. A failure stops the run at its step: the record and the state stay as they were
    /// before it, the run log (if any) is closed as `*.partial.mcap` with the reason, and the
    /// error names when and where (and the partial file).
    pub fn advance(&mut self, n: u64, progress: &mut dyn Observer) -> Result<Progress, RunError> {
        let mut sinks = Sinks {
            control: self.control.as_mut(),
            log: self.log.as_mut(),
            progress,
        };
        let outcome = advance(
            &self.model,
            &mut self.state,
            &mut self.ws,
            &mut self.forces,
            &mut self.result,
            n,
            &mut sinks,
        );
        self.settle(outcome)
    }

    /// The progress after a chunk, or its failure with the run log closed as partial.
    fn settle(
        &mut self,
        outcome: Result<u64, AdvanceError<LoopError>>,
    ) -> Result<Progress, RunError> {
        match outcome {
            Ok(_) => Ok(self.progress()),
            Err(AdvanceError::Step(source)) => {
                let log = self.abort(&source.to_string())?;
                Err(RunError::Step { source, log })
            }
            Err(AdvanceError::Driver(source)) => {
                let log = self.abort(&format!("closed loop: {source}"))?;
                Err(RunError::Loop { source, log })
            }
        }
    }

    /// Takes up to `n` steps with the actuator forces `forces` \[N\] (one per pantograph) held on
    /// each, instead of the closed loop's (which does not see these steps) — a caller's own
    /// controller. Failures as for [`advance`](Self::advance).
    pub fn advance_with_forces(&mut self, n: u64, forces: &[f64]) -> Result<Progress, RunError> {
        if forces.len() != self.forces.len() {
            return Err(ConfigError::invalid(
                "actuator_forces",
                format!(
                    "has {} entries, the model has {} pantographs",
                    forces.len(),
                    self.forces.len()
                ),
            )
            .into());
        }
        let mut held = HeldForces {
            forces,
            log: self.log.as_mut(),
        };
        let outcome = advance(
            &self.model,
            &mut self.state,
            &mut self.ws,
            &mut self.forces,
            &mut self.result,
            n,
            &mut held,
        );
        self.settle(outcome)
    }

    /// Where the run stands.
    pub fn progress(&self) -> Progress {
        Progress {
            step: self.state.step,
            n_steps: self.model.n_steps(),
            time_s: self.state.time,
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The state, to edit between chunks (a kick to a stage velocity, an injected fault): the
    /// next step starts from it as it is left. The record keeps what was recorded before.
    pub fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }

    /// The record so far (decimated signals; `wall_s` is the time spent stepping).
    pub fn result(&self) -> &SimResult {
        &self.result
    }

    /// The closed loop, for a controlled run.
    pub fn closed_loop(&self) -> Option<&ClosedLoop> {
        self.control.as_ref()
    }

    /// Whether a run log is open.
    pub fn is_logging(&self) -> bool {
        self.log.is_some()
    }

    /// Opens `log` as the run's log from the current state on (its first sample); replaces no
    /// open log.
    ///
    /// Errors: a log is already open (`mcap`).
    pub fn attach_log(&mut self, mut log: RunLog) -> Result<(), RunError> {
        if self.log.is_some() {
            return Err(ConfigError::invalid("mcap", "a run log is already open").into());
        }
        log.observe(&self.model, &self.state);
        self.log = Some(log);
        Ok(())
    }

    /// A checkpoint of the plant and the closed loop between chunks.
    ///
    /// Errors: the closed loop has failed (its error; such a run does not continue).
    pub fn checkpoint(&self) -> Result<Checkpoint, RunError> {
        let control = match &self.control {
            None => None,
            Some(c) => Some(
                c.memory()
                    .map_err(|source| RunError::Loop { source, log: None })?,
            ),
        };
        Ok(Checkpoint {
            state: self.state.clone(),
            result: self.result.clone(),
            control,
        })
    }

    /// Closes the run log, if any, as aborted with `reason`; returns its `*.partial.mcap`.
    pub fn abort(&mut self, reason: &str) -> Result<Option<PathBuf>, RecordError> {
        match self.log.take() {
            Some(l) => l.abort(reason).map(Some),
            None => Ok(None),
        }
    }

    /// Completes the run log, if any, with `/run/metrics` under its requested name, which is
    /// returned.
    pub fn finish_log(&mut self, metrics: &RunMetrics) -> Result<Option<PathBuf>, RecordError> {
        match self.log.take() {
            Some(l) => l
                .finish(self.state.step as f64 * self.model.dt(), metrics)
                .map(Some),
            None => Ok(None),
        }
    }

    /// The record, taking it out of the run.
    pub fn into_result(self) -> SimResult {
        self.result
    }
}

/// What a controlled scenario's loop was built from (the design side of [`ScenarioLoop`]).
#[derive(Debug, Clone)]
pub struct LoopDesign {
    /// Per pantograph: the gain and γ.
    pub designs: Vec<PantographDesign>,
    /// The loop settings (SI).
    pub settings: LoopSettings,
    /// Reference contact force per pantograph, `F_l + F_aero(v)` \[N\].
    pub reference_force: Vec<f64>,
}

/// One pantograph's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct PantographReport {
    /// Topic prefix / label (`/lp`, `/tp`, …).
    pub label: String,
    /// Pantograph name (preset).
    pub name: String,
    /// EN 50318 statistics over its passage of the analysed section (low-passed at
    /// `postprocess.filter_cutoff_hz` when the scenario sets it).
    pub metrics: En50318Metrics,
    /// Contact-loss events, band σ, PSD and per-span statistics over the same passage; only
    /// with a `[postprocess]` section (absent from the JSON otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub postprocess: Option<PantographPostprocess>,
}

/// One pantograph's closed loop in a report.
#[derive(Debug, Clone, Serialize)]
pub struct PantographControlReport {
    /// Topic prefix / label (`/lp`, `/tp`, …).
    pub label: String,
    /// The gain and what it was designed for (γ null for an explicit gain).
    pub design: Design,
    /// Reference contact force `F_r = F_l + F_aero(v)` the loop regulates to \[N\].
    pub reference_force_n: f64,
    /// Largest |command| after saturation \[N\].
    pub u_max_abs_n: f64,
    /// Commands that hit the force bound.
    pub saturated_commands: u64,
    /// Commands issued.
    pub commands: u64,
    /// Estimation RMSE over the pantograph's analysed window, `[y1, y1', y2, y2', y3, y3']`
    /// [m, m/s].
    pub estimation_rmse: [f64; 6],
    /// The learning feedforward at the end of the run (per harmonic: loop-path model, phase
    /// margin, coefficient, status); `None` without `[control.feedforward]`.
    pub feedforward: Option<dpcs_core::control::feedforward::FeedforwardReport>,
}

/// The closed loop of a controlled run.
#[derive(Debug, Clone, Serialize)]
pub struct ControlReport {
    /// Per pantograph, leading first.
    pub pantographs: Vec<PantographControlReport>,
    /// Wall time inside the loop (sensing, estimation, control) \[s\].
    pub loop_wall_s: f64,
    /// Warnings (actuator delay outside a design range).
    pub warnings: Vec<String>,
}

impl ControlReport {
    /// The report of `closed_loop` (after or during its run), built from `design`.
    pub fn of(design: &LoopDesign, cl: &ClosedLoop) -> Self {
        let u = cl.u_max_abs();
        let sat = cl.saturation_counts();
        let est = cl.estimation_errors();
        let ff = cl.feedforward_reports();
        ControlReport {
            pantographs: design
                .designs
                .iter()
                .enumerate()
                .map(|(p, d)| PantographControlReport {
                    label: d.label.clone(),
                    design: d.design.clone(),
                    reference_force_n: design.reference_force[p],
                    u_max_abs_n: u[p],
                    saturated_commands: sat[p].0,
                    commands: sat[p].1,
                    estimation_rmse: est[p].rmse(),
                    feedforward: ff.get(p).cloned().flatten(),
                })
                .collect(),
            loop_wall_s: cl.busy_s(),
            warnings: cl.warnings().to_vec(),
        }
    }
}

/// The outcome of a run.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Catenary name.
    pub catenary: String,
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Simulated time \[s\].
    pub sim_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Steps whose active set did not settle.
    pub unsettled_steps: u64,
    /// Model DOFs.
    pub dofs: usize,
    /// Wall-clock time of the stepping loop \[s\] (recording included).
    pub wall_s: f64,
    /// Per pantograph, leading first.
    pub pantographs: Vec<PantographReport>,
    /// The closed loop, for a scenario with `[control]` (else none).
    pub control: Option<ControlReport>,
    /// The finished run log, if one was written.
    pub mcap: Option<PathBuf>,
    /// Each dropper's force extremes and slack counts over the whole run, with
    /// `output.droppers = true` (absent from the JSON otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub droppers: Option<Vec<DropperForceStats>>,
    /// The in-memory signals (not serialised).
    #[serde(skip)]
    pub result: SimResult,
    /// The analysed section `[x_a, x_b]` \[m\] (not serialised).
    #[serde(skip)]
    pub section_m: (f64, f64),
    /// Per pantograph, the time window `[t_a, t_b]` \[s\] it spends over the section (not
    /// serialised).
    #[serde(skip)]
    pub windows_s: Vec<(f64, f64)>,
}

/// Maps a [`dpcs_core::SimConfig`] field named by `Model::build` to the scenario key it comes from.
fn scenario_field(config_field: &str) -> String {
    let cut = config_field.find(['.', '[']).unwrap_or(config_field.len());
    let (head, rest) = config_field.split_at(cut);
    match head {
        "dt" => "integrator.dt_s".into(),
        "duration" => "passage.duration_s".into(),
        "integrator" => "integrator.hht_alpha".into(),
        "contact_stiffness" => "integrator.contact_stiffness_n_m".into(),
        "divergence_limit" => "integrator.divergence_limit_m".into(),
        "max_active_set_iterations" => "integrator.max_active_set_iterations".into(),
        "step_threads" => "integrator.step_threads".into(),
        "rayleigh" => format!("catenary.rayleigh_{}", rest.trim_start_matches('.')),
        _ => config_field.to_string(),
    }
}

/// Builds the simulator model of a compiled scenario; input errors name scenario keys.
pub fn build_model(built: &BuiltScenario) -> Result<Model, BuildError> {
    Model::build(&built.config).map_err(|e| match e {
        BuildError::Config(c) => BuildError::Config(c.map_field(scenario_field)),
        other => other,
    })
}

/// A [`Scenario`] compiled onto a [`Run`]: the catenary built once, the model, the closed loop
/// of a `[control]` section (designed on that catenary), the run log of `recording.mcap` or the
/// given path, and what the report needs.
#[derive(Debug)]
pub struct ScenarioRun {
    scenario: Scenario,
    built: BuiltScenario,
    design: Option<LoopDesign>,
    run: Run,
    build_s: f64,
}

impl ScenarioRun {
    /// Compiles and builds `scenario` (shape-finding, the model, and for a controlled scenario
    /// the controller design: seconds to a minute), logging to `mcap` if given, else to the
    /// scenario's `recording.mcap` if set. Errors name scenario keys.
    pub fn new(scenario: Scenario, mcap: Option<&Path>) -> Result<Self, RunError> {
        let mut out = Self::without_log(scenario)?;
        if let Some(path) = out.log_path(mcap.map(Path::to_path_buf)) {
            out.start_log(&path)?;
        }
        Ok(out)
    }

    /// [`new`](Self::new) without opening a run log ([`start_log`](Self::start_log) opens one
    /// later, from the state it is called at).
    pub fn without_log(scenario: Scenario) -> Result<Self, RunError> {
        let t0 = std::time::Instant::now();
        let built = scenario.build()?;
        let model = build_model(&built)?;
        let (control, design) = match closed_loop_for_built(&scenario, &built, &model)? {
            None => (None, None),
            Some(ScenarioLoop {
                closed_loop,
                designs,
                settings,
                reference_force,
            }) => (
                Some(closed_loop),
                Some(LoopDesign {
                    designs,
                    settings,
                    reference_force,
                }),
            ),
        };
        let build_s = t0.elapsed().as_secs_f64();
        Ok(Self {
            run: Run::new(model, control, None),
            scenario,
            built,
            design,
            build_s,
        })
    }

    /// [`new`](Self::new) continuing from `checkpoint` (taken on a run of the same scenario,
    /// e.g. [`checkpoint`](Self::checkpoint) written as JSON): the scenario is built again (the
    /// model, and for a controlled scenario its loop and design), set to the checkpoint, and the
    /// run log (if any) starts there.
    ///
    /// Errors: those of [`new`](Self::new) and of [`Run::resume`].
    pub fn resume(
        scenario: Scenario,
        checkpoint: Checkpoint,
        mcap: Option<&Path>,
    ) -> Result<Self, RunError> {
        let mut out = Self::without_log(scenario)?;
        let Run { model, control, .. } = out.run;
        out.run = Run::resume(model, control, checkpoint, None)?;
        if let Some(path) = out.log_path(mcap.map(Path::to_path_buf)) {
            out.start_log(&path)?;
        }
        Ok(out)
    }

    /// [`Run::checkpoint`] of this run.
    pub fn checkpoint(&self) -> Result<Checkpoint, RunError> {
        self.run.checkpoint()
    }

    /// The run log path a run uses: `mcap` if given, else the scenario's `recording.mcap`.
    pub fn log_path(&self, mcap: Option<PathBuf>) -> Option<PathBuf> {
        mcap.or_else(|| self.scenario.recording.mcap.clone())
    }

    /// Opens the MCAP run log at `path` (written under a temporary name until finished) from
    /// the current state on.
    ///
    /// Errors: the file cannot be created; a log is already open.
    pub fn start_log(&mut self, path: &Path) -> Result<(), RunError> {
        let mut log = RunLog::create(
            path,
            &self.scenario.to_json(),
            self.run.model(),
            self.scenario.recording.decimation,
        )?;
        if let Some(d) = &self.design {
            log.add_loop_channels(&d.reference_force)?;
        }
        self.run.attach_log(log)
    }

    /// [`Run::advance`].
    pub fn advance(&mut self, n: u64, progress: &mut dyn Observer) -> Result<Progress, RunError> {
        self.run.advance(n, progress)
    }

    /// Runs to the end in chunks of `chunk` steps, calling `progress` after every step and
    /// `between(progress)` after each chunk; `between` returning false stops the run there
    /// (its log closed as partial with "interrupted") with [`RunError::Interrupted`].
    pub fn run_to_end(
        &mut self,
        chunk: u64,
        progress: &mut dyn Observer,
        mut between: impl FnMut(&Progress) -> bool,
    ) -> Result<(), RunError> {
        while !self.run.progress().is_done() {
            let p = self.run.advance(chunk.max(1), progress)?;
            if !between(&p) {
                let log = self.run.abort(&format!(
                    "interrupted at step {} (t = {:.4} s)",
                    p.step, p.time_s
                ))?;
                return Err(RunError::Interrupted {
                    step: p.step,
                    time: p.time_s,
                    log,
                });
            }
        }
        Ok(())
    }

    /// The engine.
    pub fn run(&self) -> &Run {
        &self.run
    }

    /// The engine, to step it directly ([`Run::advance_with_forces`], [`Run::abort`]).
    pub fn run_mut(&mut self) -> &mut Run {
        &mut self.run
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The compiled scenario (passage plan, names, the built catenary).
    pub fn built(&self) -> &BuiltScenario {
        &self.built
    }

    /// Seconds spent building the catenary, the model and the closed loop.
    pub fn build_s(&self) -> f64 {
        self.build_s
    }

    /// The closed loop's report so far, for a controlled scenario.
    pub fn control_report(&self) -> Option<ControlReport> {
        Some(ControlReport::of(
            self.design.as_ref()?,
            self.run.closed_loop()?,
        ))
    }

    /// EN 50318 statistics of each pantograph over its own passage of the analysed section
    /// (low-passed as `[postprocess]` says, else at 20 Hz); needs the run to have passed the end
    /// of the section.
    pub fn metrics(&self) -> Result<Vec<En50318Metrics>, RunError> {
        let model = self.run.model();
        let fs = model.output_rate_hz();
        let options = self.scenario.postprocess.clone().unwrap_or_default();
        let filter = options
            .filter(fs)
            .map_err(|e| e.map_field(|f| format!("postprocess.{f}")))?;
        Ok(passage_metrics_filtered(
            &self.built.plan,
            self.run.result(),
            &filter,
        )?)
    }

    /// The `[postprocess]` figures of each pantograph over its own passage (`None` without the
    /// section); needs the run to have passed the end of the section.
    pub fn postprocess(&self) -> Result<Option<Vec<PantographPostprocess>>, RunError> {
        let Some(section) = &self.scenario.postprocess else {
            return Ok(None);
        };
        let params = &self.built.catenary.params;
        let layout = SpanLayout {
            span_length_m: params.span_length,
            dropper_spacing_m: mean_dropper_spacing(params),
        };
        Ok(Some(passage_postprocess(
            self.run.model(),
            &self.built.plan,
            self.run.result(),
            layout,
            section,
        )?))
    }

    /// The statistics, or the run log closed as partial with the reason they could not be
    /// computed.
    fn metrics_or_abort(&mut self) -> Result<Vec<PantographReport>, RunError> {
        let both = self.metrics().and_then(|m| Ok((m, self.postprocess()?)));
        match both {
            Ok((m, post)) => Ok(m
                .iter()
                .enumerate()
                .map(|(i, m)| PantographReport {
                    label: pantograph_prefix(i),
                    name: self.built.pantograph_names[i].clone(),
                    metrics: *m,
                    postprocess: post.as_ref().map(|p| p[i].clone()),
                })
                .collect()),
            Err(e) => {
                self.run.abort(&format!("metrics: {e}"))?;
                Err(e)
            }
        }
    }

    fn run_metrics(&self, pantographs: &[PantographReport]) -> RunMetrics {
        let result = self.run.result();
        RunMetrics {
            sim_s: result.steps as f64 * self.run.model().dt(),
            wall_s: result.wall_s,
            steps: result.steps,
            pantographs: pantographs
                .iter()
                .map(|p| PantographMetrics {
                    pantograph: p.label.clone(),
                    metrics: p.metrics,
                })
                .collect(),
        }
    }

    /// Completes the run log, if one is open, with `/run/metrics` (computed here) under its
    /// requested name, which is returned.
    pub fn finish_log(&mut self) -> Result<Option<PathBuf>, RunError> {
        if !self.run.is_logging() {
            return Ok(None);
        }
        let pantographs = self.metrics_or_abort()?;
        let m = self.run_metrics(&pantographs);
        Ok(self.run.finish_log(&m)?)
    }

    /// At the end of the run: the statistics, the closed loop's report and the finished run
    /// log (with `/run/metrics`). A failure to compute the statistics closes the log as partial.
    pub fn finish(&mut self) -> Result<RunReport, RunError> {
        let pantographs = self.metrics_or_abort()?;
        let run_metrics = self.run_metrics(&pantographs);
        let mcap = self.run.finish_log(&run_metrics)?;
        let result = self.run.result().clone();
        let droppers = if self.scenario.output.droppers {
            let x: Vec<f64> = self
                .run
                .model()
                .mesh()
                .droppers
                .iter()
                .map(|d| d.x)
                .collect();
            Some(dropper_force_stats(&result.dropper_force, &x)?)
        } else {
            None
        };
        Ok(RunReport {
            catenary: self.built.catenary_name.clone(),
            speed_kmh: self.scenario.speed_kmh,
            sim_s: run_metrics.sim_s,
            steps: result.steps,
            unsettled_steps: result.unsettled_steps,
            dofs: self.run.model().n_dof(),
            wall_s: result.wall_s,
            pantographs,
            control: self.control_report(),
            mcap,
            droppers,
            result,
            section_m: self.built.plan.section,
            windows_s: self.built.plan.windows.clone(),
        })
    }
}

/// Steps per chunk of [`run_scenario`] (tens of milliseconds of stepping).
const CHUNK: u64 = 1024;

/// Runs `scenario` to the end (passive, or in closed loop with a `[control]` section), logging
/// to `mcap` if given (else to the scenario's `recording.mcap`, if set) and calling `progress`
/// after every step.
pub fn run_scenario(
    scenario: &Scenario,
    mcap: Option<&Path>,
    progress: &mut dyn Observer,
) -> Result<RunReport, RunError> {
    let mut run = ScenarioRun::new(scenario.clone(), mcap)?;
    run.run_to_end(CHUNK, progress, |_| true)?;
    run.finish()
}

/// [`run_scenario`] without progress reporting.
pub fn run_quiet(scenario: &Scenario, mcap: Option<&Path>) -> Result<RunReport, RunError> {
    run_scenario(scenario, mcap, &mut NoObserver)
}
