//! Rust errors → the `dpcs.errors` exception classes (same message, the variant's fields as
//! attributes). Input faults map to classes that also subclass `ValueError`.
use dpcs::core::error::ConfigError;
use dpcs::core::estimation::EstimationError;
use dpcs::core::metrics::MetricsError;
use dpcs::core::StepError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::BoundObject;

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
    /// A run that stopped.
    Step(StepError),
    /// Metrics on the recorded signals.
    Metrics(MetricsError),
    /// Cancelled by Ctrl-C (the caller raises the pending `KeyboardInterrupt`).
    Interrupted,
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure::Config(e)
    }
}

impl From<StepError> for Failure {
    fn from(e: StepError) -> Self {
        Failure::Step(e)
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
            Failure::Step(e) => step_err(py, e),
            Failure::Metrics(e) => metrics_err(py, e),
            Failure::Interrupted => py
                .check_signals()
                .err()
                .unwrap_or_else(|| pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted")),
        }
    }
}
