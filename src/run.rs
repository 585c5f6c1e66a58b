//! Running a [`Scenario`]: build, simulate — passive, or in closed loop when the scenario has a
//! `[control]` section ([`closed_loop_for`]) — optionally logging to MCAP and reporting
//! progress, and compute each pantograph's EN 50318 statistics over its own passage.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use dpcs_core::metrics::{En50318Metrics, MetricsError};
use dpcs_core::passage::passage_metrics;
use dpcs_core::record::{PantographMetrics, RecordError, RunMetrics};
use dpcs_core::{
    simulate_observed, Actuation, ConfigError, Model, NoObserver, Observer, Passive, SimResult,
    State, StepError,
};
use serde::Serialize;

use crate::closed_loop::{ClosedLoop, LoopError};
use crate::design::{Design, DesignError};
use crate::run_log::{pantograph_prefix, RunLog};
use crate::scenario::{BuiltScenario, Scenario};
use crate::scenario_control::{closed_loop_for, ScenarioLoop};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario is out of range (bad input).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The simulation stopped (divergence, non-finite state). `log` is the partial run log, if
    /// one was being written.
    #[error("{source}{}", log.as_ref().map(|p| format!(" (partial run log: {})", p.display())).unwrap_or_default())]
    Step {
        /// What stopped it, when and where.
        source: StepError,
        /// The readable partial MCAP file.
        log: Option<PathBuf>,
    },
    /// The run log could not be written.
    #[error("run log: {0}")]
    Record(#[from] RecordError),
    /// The statistics could not be computed (e.g. a run too short for its analysed window).
    #[error("metrics: {0}")]
    Metrics(#[from] MetricsError),
    /// The controller design of the `[control]` section failed.
    #[error("control design: {0}")]
    Design(#[from] DesignError),
    /// The closed loop could not be built (delay outside the design range with
    /// `delay_policy = "reject"`) or failed during the run (estimator). `log` is the partial
    /// run log, if one was being written.
    #[error("closed loop: {source}{}", log.as_ref().map(|p| format!(" (partial run log: {})", p.display())).unwrap_or_default())]
    Loop {
        /// What failed, when and where.
        source: LoopError,
        /// The readable partial MCAP file.
        log: Option<PathBuf>,
    },
}

impl From<LoopError> for RunError {
    fn from(source: LoopError) -> Self {
        RunError::Loop { source, log: None }
    }
}

impl RunError {
    /// True if the failure is the input's fault (exit code 2), false if the run failed (1).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            RunError::Config(_)
                | RunError::Design(DesignError::Config(_))
                | RunError::Loop {
                    source: LoopError::Config(_) | LoopError::DelayOutsideDesign { .. },
                    ..
                }
        )
    }
}

/// One pantograph's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct PantographReport {
    /// Topic prefix / label (`/lp`, `/tp`, …).
    pub label: String,
    /// Pantograph name (preset).
    pub name: String,
    /// EN 50318 statistics over its passage of the analysed section.
    pub metrics: En50318Metrics,
}

/// One pantograph's closed loop in a report.
#[derive(Debug, Clone, Serialize)]
pub struct PantographControlReport {
    /// Topic prefix / label (`/lp`, `/tp`, …).
    pub label: String,
    /// The gain and what it was designed for (γ null for an explicit gain).
    pub design: Design,
    /// Reference contact force `F_r = F_l + F_aero(v)` the loop regulates to [N].
    pub reference_force_n: f64,
    /// Largest |command| after saturation [N].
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
    pub feedforward: Option<crate::feedforward::FeedforwardReport>,
}

/// The closed loop of a controlled run.
#[derive(Debug, Clone, Serialize)]
pub struct ControlReport {
    /// Per pantograph, leading first.
    pub pantographs: Vec<PantographControlReport>,
    /// Wall time inside the loop (sensing, estimation, control) [s].
    pub loop_wall_s: f64,
    /// Warnings (actuator delay outside a design range).
    pub warnings: Vec<String>,
}

impl ControlReport {
    /// The report of a closed loop (after or during its run).
    pub fn of(scenario_loop: &ScenarioLoop) -> Self {
        let cl = &scenario_loop.closed_loop;
        let u = cl.u_max_abs();
        let sat = cl.saturation_counts();
        let est = cl.estimation_errors();
        let ff = cl.feedforward_reports();
        ControlReport {
            pantographs: scenario_loop
                .designs
                .iter()
                .enumerate()
                .map(|(p, d)| PantographControlReport {
                    label: d.label.clone(),
                    design: d.design.clone(),
                    reference_force_n: scenario_loop.reference_force[p],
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
    /// Simulated time [s].
    pub sim_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Steps whose active set did not settle.
    pub unsettled_steps: u64,
    /// Model DOFs.
    pub dofs: usize,
    /// Wall-clock time of the stepping loop [s] (recording included).
    pub wall_s: f64,
    /// Per pantograph, leading first.
    pub pantographs: Vec<PantographReport>,
    /// The closed loop, for a scenario with `[control]` (else none).
    pub control: Option<ControlReport>,
    /// The finished run log, if one was written.
    pub mcap: Option<PathBuf>,
    /// The in-memory signals (not serialised).
    #[serde(skip)]
    pub result: SimResult,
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
        "rayleigh" => format!("catenary.rayleigh_{}", rest.trim_start_matches('.')),
        _ => config_field.to_string(),
    }
}

fn rename_field(e: ConfigError) -> ConfigError {
    match e {
        ConfigError::OutOfRange {
            field,
            value,
            expected,
        } => ConfigError::OutOfRange {
            field: scenario_field(&field),
            value,
            expected,
        },
        ConfigError::Invalid { field, reason } => ConfigError::Invalid {
            field: scenario_field(&field),
            reason,
        },
    }
}

/// Builds the simulator model of a compiled scenario; errors name scenario keys.
pub fn build_model(built: &BuiltScenario) -> Result<Model, ConfigError> {
    Model::build(&built.config).map_err(rename_field)
}

/// The run log (if any) and the progress report, in turn.
struct LogAndProgress<'a> {
    log: Option<&'a RefCell<RunLog>>,
    progress: &'a mut dyn Observer,
}

impl Observer for LogAndProgress<'_> {
    fn observe(&mut self, model: &Model, state: &State) {
        if let Some(l) = self.log {
            l.borrow_mut().observe(model, state);
        }
        self.progress.observe(model, state);
    }
}

/// The closed loop, with its topics logged right after it acts on each state.
struct LoggedLoop<'a> {
    closed_loop: &'a mut ClosedLoop,
    log: Option<&'a RefCell<RunLog>>,
}

impl Actuation for LoggedLoop<'_> {
    fn actuate(&mut self, model: &Model, state: &State, forces: &mut [f64]) {
        self.closed_loop.actuate(model, state, forces);
        if let Some(l) = self.log {
            l.borrow_mut().observe_loop(state, self.closed_loop);
        }
    }
}

/// Runs `scenario` (passive, or in closed loop with a `[control]` section), logging to `mcap` if given (else to the scenario's
/// `recording.mcap`, if set) and calling `progress` after every step.
pub fn run_scenario(
    scenario: &Scenario,
    mcap: Option<&Path>,
    progress: &mut dyn Observer,
) -> Result<RunReport, RunError> {
    let built = scenario.build()?;
    let model = build_model(&built)?;
    run_model(scenario, &built, &model, mcap, progress)
}

/// [`run_scenario`] on an already built model (lets a caller report the model size first).
pub fn run_model(
    scenario: &Scenario,
    built: &BuiltScenario,
    model: &Model,
    mcap: Option<&Path>,
    progress: &mut dyn Observer,
) -> Result<RunReport, RunError> {
    let mut control = closed_loop_for(scenario, model)?;
    if let Some(c) = control.as_mut() {
        for (p, w) in built.plan.windows.iter().enumerate() {
            c.closed_loop.set_error_window(p, *w);
        }
    }
    let mcap = mcap.or(scenario.recording.mcap.as_deref());
    let log = match mcap {
        Some(path) => {
            let mut l = RunLog::create(
                path,
                &scenario.to_json(),
                model,
                scenario.recording.decimation,
            )?;
            if let Some(c) = &control {
                l.add_loop_channels(&c.reference_force)?;
            }
            Some(RefCell::new(l))
        }
        None => None,
    };
    let outcome = {
        let mut observer = LogAndProgress {
            log: log.as_ref(),
            progress,
        };
        match control.as_mut() {
            None => simulate_observed(model, &mut Passive, &mut observer),
            Some(c) => simulate_observed(
                model,
                &mut LoggedLoop {
                    closed_loop: &mut c.closed_loop,
                    log: log.as_ref(),
                },
                &mut observer,
            ),
        }
    };
    let log = log.map(RefCell::into_inner);
    let result = match outcome {
        Ok(r) => r,
        Err(source) => {
            let log = match log {
                Some(l) => Some(l.abort(&source.to_string())?),
                None => None,
            };
            return Err(RunError::Step { source, log });
        }
    };
    if let Some(Err(source)) = control.as_ref().map(|c| c.closed_loop.check()) {
        let log = match log {
            Some(l) => Some(l.abort(&format!("closed loop: {source}"))?),
            None => None,
        };
        return Err(RunError::Loop { source, log });
    }
    let metrics = match passage_metrics(model, &built.plan, &result) {
        Ok(m) => m,
        Err(e) => {
            if let Some(l) = log {
                l.abort(&format!("metrics: {e}"))?;
            }
            return Err(e.into());
        }
    };
    let pantographs: Vec<PantographReport> = metrics
        .iter()
        .enumerate()
        .map(|(i, m)| PantographReport {
            label: pantograph_prefix(i),
            name: built.pantograph_names[i].clone(),
            metrics: *m,
        })
        .collect();
    let control = control.as_ref().map(ControlReport::of);
    let sim_s = result.steps as f64 * model.dt();
    let path = match log {
        Some(l) => {
            let run_metrics = RunMetrics {
                sim_s,
                wall_s: result.wall_s,
                steps: result.steps,
                pantographs: pantographs
                    .iter()
                    .map(|p| PantographMetrics {
                        pantograph: p.label.clone(),
                        metrics: p.metrics,
                    })
                    .collect(),
            };
            Some(l.finish(sim_s, &run_metrics)?)
        }
        None => None,
    };
    Ok(RunReport {
        catenary: built.catenary_name.clone(),
        speed_kmh: scenario.speed_kmh,
        sim_s,
        steps: result.steps,
        unsettled_steps: result.unsettled_steps,
        dofs: model.n_dof(),
        wall_s: result.wall_s,
        pantographs,
        control,
        mcap: path,
        result,
    })
}

/// [`run_scenario`] without progress reporting.
pub fn run_quiet(scenario: &Scenario, mcap: Option<&Path>) -> Result<RunReport, RunError> {
    run_scenario(scenario, mcap, &mut NoObserver)
}
