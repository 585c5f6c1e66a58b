//! Why a run failed: one error type for building, stepping, recording and reporting a run, so
//! every entry point (CLI, Python, cases) reports a failure alike and knows its exit code.

use std::path::PathBuf;

use dpcs_core::metrics::MetricsError;
use dpcs_core::record::RecordError;
use dpcs_core::{BuildError, ConfigError, StepError};

use crate::design::DesignError;
use dpcs_core::control::closed_loop::LoopError;

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario is out of range (bad input).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The model could not be built (a matrix not positive definite, the static start not
    /// settled): names the pivot's place or the iterations.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The simulation stopped (divergence, non-finite state). `log` is the partial run log, if
    /// one was being written.
    #[error("{source}{}", partial(log))]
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
    #[error("closed loop: {source}{}", partial(log))]
    Loop {
        /// What failed, when and where.
        source: LoopError,
        /// The readable partial MCAP file.
        log: Option<PathBuf>,
    },
    /// The caller stopped the run between chunks (Ctrl-C, SIGTERM, a cancelled batch).
    #[error("interrupted at step {step} (t = {time:.4} s){}", partial(log))]
    Interrupted {
        /// Steps taken.
        step: u64,
        /// Simulated time \[s\].
        time: f64,
        /// The readable partial MCAP file.
        log: Option<PathBuf>,
    },
}

/// The path of a partial run log, for messages.
fn partial(log: &Option<PathBuf>) -> String {
    log.as_ref()
        .map(|p| format!(" (partial run log: {})", p.display()))
        .unwrap_or_default()
}

impl From<LoopError> for RunError {
    fn from(source: LoopError) -> Self {
        RunError::Loop { source, log: None }
    }
}

impl RunError {
    /// True if the failure is the input's fault (exit code 2: a value out of range, an output
    /// path that is not a regular file), false if the run failed (1).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            RunError::Config(_)
                | RunError::Build(_)
                | RunError::Record(RecordError::NotAFile { .. })
                | RunError::Design(DesignError::Config(_))
                | RunError::Loop {
                    source: LoopError::Config(_) | LoopError::DelayOutsideDesign { .. },
                    ..
                }
        )
    }
}
