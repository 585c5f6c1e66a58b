//! Rust errors → the `dpcs.errors` exception classes (same message, the variant's fields as
//! attributes). Input faults map to classes that also subclass `ValueError`.
use dpcs::core::control::closed_loop::LoopError;
use dpcs::core::control::estimation::EstimationError;
use dpcs::core::error::ConfigError;
use dpcs::core::metrics::MetricsError;
use dpcs::core::record::RecordError;
use dpcs::core::{BuildError, StepError};
use dpcs::design::DesignError;
use dpcs::run::RunError;
use dpcs::scenario::ScenarioError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::BoundObject;
use std::path::PathBuf;

/// Raises the `dpcs.errors` class `class` with `message` and `attrs` set on the instance.
pub(crate) fn raise(
    py: Python<'_>,
    class: &str,
    message: String,
    attrs: &[(&str, Py<PyAny>)],
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let cls = py.import("dpcs.errors")?.getattr(class)?;
        let exc = cls.call1((message.clone(),))?;
        for (name, value) in attrs {
            exc.setattr(*name, value.bind(py))?;
        }
        Ok(PyErr::from_value(exc))
    };
    // If the package's error module cannot be imported the extension is used outside `dpcs`:
    // still report the message.
    build().unwrap_or_else(|_| PyRuntimeError::new_err(message))
}

/// One exception attribute, converted to a Python object (dropped if conversion fails).
pub(crate) fn attr<'py, T: IntoPyObject<'py>>(
    py: Python<'py>,
    name: &'static str,
    value: T,
) -> Option<(&'static str, Py<PyAny>)> {
    value
        .into_pyobject(py)
        .ok()
        .map(|v| (name, v.into_any().unbind()))
}

/// Maps a [`MetricsError`] to its Python exception.
pub(crate) fn metrics_err(py: Python<'_>, e: MetricsError) -> PyErr {
    let msg = e.to_string();
    let (class, attrs) = match e {
        MetricsError::TooShort { field, len, min } => (
            "TooShortError",
            vec![
                attr(py, "field", field),
                attr(py, "len", len),
                attr(py, "min", min),
            ],
        ),
        MetricsError::NonFinite {
            field,
            index,
            value,
        } => (
            "NonFiniteError",
            vec![
                attr(py, "field", field),
                attr(py, "index", index),
                attr(py, "value", value),
            ],
        ),
        MetricsError::Config(c) => return config_err(py, c),
    };
    raise(
        py,
        class,
        msg,
        &attrs.into_iter().flatten().collect::<Vec<_>>(),
    )
}

/// Maps a [`ConfigError`] to its Python exception.
pub(crate) fn config_err(py: Python<'_>, e: ConfigError) -> PyErr {
    let msg = e.to_string();
    let (class, attrs) = match e {
        ConfigError::OutOfRange {
            field,
            value,
            expected,
        } => (
            "OutOfRangeError",
            vec![
                attr(py, "field", field),
                attr(py, "value", value),
                attr(py, "expected", expected),
            ],
        ),
        ConfigError::Invalid { field, reason } => (
            "InvalidError",
            vec![attr(py, "field", field), attr(py, "reason", reason)],
        ),
    };
    raise(
        py,
        class,
        msg,
        &attrs.into_iter().flatten().collect::<Vec<_>>(),
    )
}

/// Maps a [`ScenarioError`] to its Python exception: a document that is not a scenario is an
/// `InvalidError` whose `field` is the offending key (or `scenario`), with `line` and `column`.
pub(crate) fn scenario_err(py: Python<'_>, e: ScenarioError) -> PyErr {
    let msg = e.to_string();
    match e {
        ScenarioError::Config(c) => config_err(py, c),
        ScenarioError::Parse {
            line,
            column,
            key,
            message,
            ..
        } => {
            let attrs = [
                attr(py, "field", key.unwrap_or_else(|| "scenario".into())),
                attr(py, "reason", message),
                attr(py, "line", line),
                attr(py, "column", column),
            ];
            raise(
                py,
                "InvalidError",
                msg,
                &attrs.into_iter().flatten().collect::<Vec<_>>(),
            )
        }
        ScenarioError::Format(_) => {
            let attrs = [attr(py, "field", "path"), attr(py, "reason", msg.clone())];
            raise(
                py,
                "InvalidError",
                msg,
                &attrs.into_iter().flatten().collect::<Vec<_>>(),
            )
        }
        ScenarioError::Io { path, .. } => {
            let attrs = [attr(py, "path", path)];
            raise(
                py,
                "RecordError",
                msg,
                &attrs.into_iter().flatten().collect::<Vec<_>>(),
            )
        }
    }
}

/// Maps a [`RecordError`] (the MCAP run log could not be written) to `dpcs.RecordError`.
pub(crate) fn record_err(py: Python<'_>, e: RecordError) -> PyErr {
    raise(py, "RecordError", e.to_string(), &[])
}

/// `err` naming the partial run log as `dpcs run` does (message suffix; `mcap` attribute).
fn with_partial_log(py: Python<'_>, err: PyErr, log: Option<PathBuf>) -> PyErr {
    if let Some(path) = log {
        let v = err.value(py);
        let text = format!("{} (partial run log: {})", v, path.display());
        if let Ok(args) = (text,).into_pyobject(py) {
            let _ = v.setattr("args", args);
        }
        let _ = v.setattr("mcap", path);
    }
    err
}

/// Serialises a result struct for the Python side (see the module doc).
pub(crate) fn to_json(py: Python<'_>, value: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| raise(py, "DpcsError", e.to_string(), &[]))
}

/// Maps a [`StepError`] to its Python exception.
pub(crate) fn step_err(py: Python<'_>, e: StepError) -> PyErr {
    let msg = e.to_string();
    let (class, attrs) = match e {
        StepError::Diverged {
            step,
            time,
            place,
            value,
            limit,
        } => (
            "DivergedError",
            vec![
                attr(py, "step", step),
                attr(py, "time", time),
                attr(py, "place", place.to_string()),
                attr(py, "value", value),
                attr(py, "limit", limit),
            ],
        ),
        StepError::ActuatorCount { expected, got } => (
            "InvalidError",
            vec![
                attr(py, "field", "actuator_forces"),
                attr(py, "reason", msg.clone()),
                attr(py, "expected", expected),
                attr(py, "got", got),
            ],
        ),
        StepError::ActuatorNotFinite { pantograph, value } => (
            "NonFiniteError",
            vec![
                attr(py, "field", "actuator_forces"),
                attr(py, "index", pantograph),
                attr(py, "value", value),
            ],
        ),
        StepError::OffTheWire {
            pantograph,
            x,
            time,
        } => (
            "OffTheWireError",
            vec![
                attr(py, "pantograph", pantograph),
                attr(py, "x", x),
                attr(py, "time", time),
            ],
        ),
        StepError::CollectorScheduleEnded { pantograph, step } => (
            "InvalidError",
            vec![
                attr(py, "field", format!("collector_variation[{pantograph}]")),
                attr(py, "reason", msg.clone()),
                attr(py, "step", step),
            ],
        ),
        StepError::NotPositiveDefinite { step, time } => (
            "NotPositiveDefiniteError",
            vec![attr(py, "step", step), attr(py, "time", time)],
        ),
    };
    raise(
        py,
        class,
        msg,
        &attrs.into_iter().flatten().collect::<Vec<_>>(),
    )
}

/// Maps an [`EstimationError`] to its Python exception.
pub(crate) fn estimation_err(py: Python<'_>, e: EstimationError) -> PyErr {
    match e {
        EstimationError::Config(c) => config_err(py, c),
        EstimationError::NonFiniteMeasurement {
            step,
            channel,
            value,
        } => {
            let msg = e.to_string();
            let attrs = [
                attr(py, "field", "y"),
                attr(py, "index", channel),
                attr(py, "value", value),
                attr(py, "step", step),
            ];
            raise(
                py,
                "NonFiniteError",
                msg,
                &attrs.into_iter().flatten().collect::<Vec<_>>(),
            )
        }
        EstimationError::NotPositiveDefinite { step, what } => {
            let msg = e.to_string();
            let attrs = [attr(py, "step", step), attr(py, "what", what)];
            raise(
                py,
                "NotPositiveDefiniteError",
                msg,
                &attrs.into_iter().flatten().collect::<Vec<_>>(),
            )
        }
    }
}

/// Any failure of this layer, before conversion (worker threads hold no GIL, so they keep the
/// Rust error and the caller converts it).
#[derive(Debug)]
pub(crate) enum Failure {
    /// Bad settings.
    Config(ConfigError),
    /// The model could not be built from valid-looking settings.
    Build(BuildError),
    /// A run that stopped; `log` is the partial run log, if one was being written.
    Step {
        /// What stopped it, when and where.
        source: StepError,
        /// The readable `*.partial.mcap`.
        log: Option<PathBuf>,
    },
    /// The MCAP run log could not be written.
    Record(RecordError),
    /// The controller design of the `control` section failed.
    Design(DesignError),
    /// The closed loop could not be built or failed during the run; `log` as for `Step`.
    Loop {
        /// What failed.
        source: LoopError,
        /// The readable `*.partial.mcap`.
        log: Option<PathBuf>,
    },
    /// Metrics on the recorded signals.
    Metrics(MetricsError),
    /// Cancelled by Ctrl-C (the caller raises the pending `KeyboardInterrupt`); `log` as for
    /// `Step`.
    Interrupted {
        /// The readable `*.partial.mcap`.
        log: Option<PathBuf>,
    },
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure::Config(e)
    }
}

impl From<StepError> for Failure {
    fn from(e: StepError) -> Self {
        Failure::Step {
            source: e,
            log: None,
        }
    }
}

impl From<RunError> for Failure {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Config(c) => Failure::Config(c),
            RunError::Build(b) => Failure::Build(b),
            RunError::Step { source, log } => Failure::Step { source, log },
            RunError::Record(r) => Failure::Record(r),
            RunError::Metrics(m) => Failure::Metrics(m),
            RunError::Design(d) => Failure::Design(d),
            RunError::Loop { source, log } => Failure::Loop { source, log },
            RunError::Interrupted { log, .. } => Failure::Interrupted { log },
        }
    }
}

impl From<RecordError> for Failure {
    fn from(e: RecordError) -> Self {
        Failure::Record(e)
    }
}

impl From<MetricsError> for Failure {
    fn from(e: MetricsError) -> Self {
        Failure::Metrics(e)
    }
}

impl Failure {
    /// The Python exception of this failure.
    pub(crate) fn into_py(self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Config(e) => config_err(py, e),
            Failure::Build(BuildError::Config(c)) => config_err(py, c),
            // A matrix the input leads to is not positive definite, or the static start did not
            // settle: the input's fault, named by the part of it that failed.
            Failure::Build(e) => {
                let attrs = [
                    attr(py, "field", e.field().to_string()),
                    attr(py, "reason", e.to_string()),
                ];
                raise(
                    py,
                    "InvalidError",
                    e.to_string(),
                    &attrs.into_iter().flatten().collect::<Vec<_>>(),
                )
            }
            Failure::Step { source, log } => with_partial_log(py, step_err(py, source), log),
            Failure::Record(e) => record_err(py, e),
            Failure::Design(DesignError::Config(c)) => config_err(py, c),
            Failure::Design(e) => raise(py, "ControlError", format!("control design: {e}"), &[]),
            Failure::Loop {
                source: LoopError::Config(c),
                ..
            } => config_err(py, c),
            Failure::Loop { source, log } => {
                let class = match source {
                    // The actuator delay of the scenario lies outside the design: its input.
                    LoopError::DelayOutsideDesign { .. } => "InvalidError",
                    _ => "ControlError",
                };
                let msg = format!("closed loop: {source}");
                let attrs = [
                    attr(py, "field", "control.delay"),
                    attr(py, "reason", msg.clone()),
                ];
                let attrs: Vec<_> = if class == "InvalidError" {
                    attrs.into_iter().flatten().collect()
                } else {
                    Vec::new()
                };
                with_partial_log(py, raise(py, class, msg, &attrs), log)
            }
            Failure::Metrics(e) => metrics_err(py, e),
            Failure::Interrupted { log } => {
                let err = py.check_signals().err().unwrap_or_else(|| {
                    pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted")
                });
                with_partial_log(py, err, log)
            }
        }
    }
}
