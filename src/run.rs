//! Running a [`Scenario`]: build, simulate (optionally logging to MCAP and reporting progress),
//! and compute each pantograph's EN 50318 statistics over its own passage.

use std::path::{Path, PathBuf};

use dpcs_core::metrics::{En50318Metrics, MetricsError};
use dpcs_core::passage::passage_metrics;
use dpcs_core::record::{PantographMetrics, RecordError, RunMetrics};
use dpcs_core::{
    simulate_observed, ConfigError, Model, NoObserver, Observer, Passive, SimResult, State,
    StepError,
};
use serde::Serialize;

use crate::run_log::{pantograph_prefix, RunLog};
use crate::scenario::{BuiltScenario, Scenario};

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
}

impl RunError {
    /// True if the failure is the input's fault (exit code 2), false if the run failed (1).
    pub fn is_bad_input(&self) -> bool {
        matches!(self, RunError::Config(_))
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

/// Two observers in turn.
struct Both<'a>(&'a mut dyn Observer, &'a mut dyn Observer);

impl Observer for Both<'_> {
    fn observe(&mut self, model: &Model, state: &State) {
        self.0.observe(model, state);
        self.1.observe(model, state);
    }
}

/// Runs `scenario` (passive pantographs), logging to `mcap` if given (else to the scenario's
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
    if scenario.control.is_some() {
        return Err(ConfigError::invalid(
            "control",
            "closed-loop runs are not wired into scenario runs yet (`dpcs design` designs the controller); remove [control] to run the passive case",
        )
        .into());
    }
    let mcap = mcap.or(scenario.recording.mcap.as_deref());
    let mut log = match mcap {
        Some(path) => Some(RunLog::create(
            path,
            &scenario.to_json(),
            model,
            scenario.recording.decimation,
        )?),
        None => None,
    };
    let outcome = match log.as_mut() {
        Some(l) => simulate_observed(model, &mut Passive, &mut Both(l, progress)),
        None => simulate_observed(model, &mut Passive, progress),
    };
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
        mcap: path,
        result,
    })
}

/// [`run_scenario`] without progress reporting.
pub fn run_quiet(scenario: &Scenario, mcap: Option<&Path>) -> Result<RunReport, RunError> {
    run_scenario(scenario, mcap, &mut NoObserver)
}
