//! Python extension module `dpcs._dpcs`: thin numpy bindings; the pure-Python package `dpcs`
//! wraps them (argument conversion, dataclasses, docs).
//!
//! Conventions of this layer:
//! - arrays come in as contiguous 1-D (or 2-D) `float64` numpy arrays (the Python wrappers
//!   convert); long computations run with the GIL released (`py.detach`);
//! - structured results cross as JSON strings of the Rust structs' serde form, so the Python
//!   names are exactly the Rust/JSON names the examples print (one source of truth);
//! - every Rust error becomes the exception class of the same name in `dpcs.errors` (all under
//!   `DpcsError`; input faults also subclass `ValueError`), with the Rust message and the
//!   variant's fields as attributes.
use dpcs::core::error::ConfigError;
use dpcs::core::metrics::{self, MetricsError};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3::BoundObject;

/// Raises the `dpcs.errors` class `class` with `message` and `attrs` set on the instance.
fn raise(py: Python<'_>, class: &str, message: String, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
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
fn attr<'py, T: IntoPyObject<'py>>(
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
fn metrics_err(py: Python<'_>, e: MetricsError) -> PyErr {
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
fn config_err(py: Python<'_>, e: ConfigError) -> PyErr {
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
fn to_json(py: Python<'_>, value: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| raise(py, "DpcsError", e.to_string(), &[]))
}

/// A contiguous view of a 1-D array (the Python wrappers pass contiguous arrays).
fn slice<'a>(py: Python<'_>, a: &'a PyReadonlyArray1<'_, f64>, field: &str) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|_| {
        config_err(
            py,
            ConfigError::invalid(field, "must be a C-contiguous float64 array"),
        )
    })
}

/// Zero-phase Butterworth low-pass of `x` (forward-backward, gain 0.5 at `cutoff_hz`).
#[pyfunction]
#[pyo3(signature = (x, sample_rate_hz, cutoff_hz, order))]
fn low_pass<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    sample_rate_hz: f64,
    cutoff_hz: f64,
    order: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let xs = slice(py, &x, "x")?;
    let out =
        py.detach(|| metrics::LowPass::butterworth(order, cutoff_hz, sample_rate_hz)?.filtfilt(xs));
    Ok(out.map_err(|e| metrics_err(py, e))?.into_pyarray(py))
}

/// Single-pass and zero-phase gains of the designed filter at `freq_hz`: `(|H|, |H|²)`.
#[pyfunction]
#[pyo3(signature = (freq_hz, sample_rate_hz, cutoff_hz, order))]
fn low_pass_gain(
    py: Python<'_>,
    freq_hz: f64,
    sample_rate_hz: f64,
    cutoff_hz: f64,
    order: usize,
) -> PyResult<(f64, f64)> {
    let f = metrics::LowPass::butterworth(order, cutoff_hz, sample_rate_hz)
        .map_err(|e| metrics_err(py, e))?;
    Ok((f.single_pass_gain(freq_hz), f.zero_phase_gain(freq_hz)))
}

/// Statistics of `force` as given (no filter); loss of contact from `loss_source` if given.
#[pyfunction]
#[pyo3(signature = (force, loss_source=None))]
fn contact_force_stats(
    py: Python<'_>,
    force: PyReadonlyArray1<'_, f64>,
    loss_source: Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<String> {
    let f = slice(py, &force, "force")?;
    let l = match &loss_source {
        Some(a) => slice(py, a, "loss_source")?,
        None => f,
    };
    let stats = py
        .detach(|| metrics::ContactForceStats::compute_with_loss_from(f, l))
        .map_err(|e| metrics_err(py, e))?;
    to_json(py, &stats)
}

/// EN 50318 statistics: 20 Hz zero-phase low-pass of the whole record, then the window
/// `start..stop` (sample indices); loss of contact on the raw window.
#[pyfunction]
#[pyo3(signature = (force, sample_rate_hz, start, stop))]
fn en50318_stats(
    py: Python<'_>,
    force: PyReadonlyArray1<'_, f64>,
    sample_rate_hz: f64,
    start: usize,
    stop: usize,
) -> PyResult<String> {
    let f = slice(py, &force, "force")?;
    let stats = py
        .detach(|| metrics::en50318_contact_stats(f, sample_rate_hz, start..stop))
        .map_err(|e| metrics_err(py, e))?;
    to_json(py, &stats)
}

/// Maximum uplift over supports: `supports[i, k]` is the uplift of support i at sample k [m].
#[pyfunction]
fn max_uplift(py: Python<'_>, supports: PyReadonlyArray2<'_, f64>) -> PyResult<String> {
    let a = supports.as_array();
    let rows: Vec<Vec<f64>> = a.rows().into_iter().map(|r| r.to_vec()).collect();
    let refs: Vec<&[f64]> = rows.iter().map(|r| r.as_slice()).collect();
    let u = metrics::MaxUplift::from_supports(&refs).map_err(|e| metrics_err(py, e))?;
    to_json(py, &u)
}

/// Type-5 quantiles of `data` at each of `ps`.
#[pyfunction]
fn quantiles_type5<'py>(
    py: Python<'py>,
    data: PyReadonlyArray1<'py, f64>,
    ps: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let d = slice(py, &data, "data")?;
    let p = slice(py, &ps, "ps")?;
    let q = py
        .detach(|| metrics::quantiles_type5(d, p))
        .map_err(|e| metrics_err(py, e))?;
    Ok(q.into_pyarray(py))
}

/// Boxplot statistics with whiskers of `whisker` IQRs.
#[pyfunction]
#[pyo3(signature = (data, whisker))]
fn boxplot_stats(
    py: Python<'_>,
    data: PyReadonlyArray1<'_, f64>,
    whisker: f64,
) -> PyResult<String> {
    let d = slice(py, &data, "data")?;
    let b = py
        .detach(|| metrics::boxplot_stats_with_whisker(d, whisker))
        .map_err(|e| metrics_err(py, e))?;
    to_json(py, &b)
}

/// SD reduction η = (σ_passive − σ_active)/σ_passive × 100 [%].
#[pyfunction]
fn sd_reduction_pct(py: Python<'_>, sigma_passive: f64, sigma_active: f64) -> PyResult<f64> {
    metrics::sd_reduction_pct(sigma_passive, sigma_active).map_err(|e| metrics_err(py, e))
}

/// SD reduction of two force series (σ with N − 1 each).
#[pyfunction]
fn sd_reduction_pct_of_series(
    py: Python<'_>,
    passive: PyReadonlyArray1<'_, f64>,
    active: PyReadonlyArray1<'_, f64>,
) -> PyResult<f64> {
    let p = slice(py, &passive, "passive")?;
    let a = slice(py, &active, "active")?;
    metrics::sd_reduction_pct_of_series(p, a).map_err(|e| metrics_err(py, e))
}

/// EN 50318:2002 acceptance ranges at 250 or 300 km/h (JSON of `AcceptanceRanges`).
#[pyfunction]
fn en50318_acceptance_ranges(py: Python<'_>, speed_kmh: f64) -> PyResult<String> {
    let r = metrics::AcceptanceRanges::en50318_2002(speed_kmh).map_err(|e| metrics_err(py, e))?;
    to_json(py, &r)
}

/// Pass/fail of an `En50318Metrics` JSON object against the ranges at `speed_kmh`.
#[pyfunction]
fn en50318_check(py: Python<'_>, metrics_json: &str, speed_kmh: f64) -> PyResult<String> {
    let m: metrics::En50318Metrics = serde_json::from_str(metrics_json)
        .map_err(|e| config_err(py, ConfigError::invalid("metrics", e.to_string())))?;
    let r = metrics::AcceptanceRanges::en50318_2002(speed_kmh).map_err(|e| metrics_err(py, e))?;
    to_json(py, &r.check(&m))
}

/// Build facts for bug reports and stale-install checks.
#[pyfunction]
fn build_info(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("version", env!("CARGO_PKG_VERSION"))?;
    d.set_item(
        "profile",
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
    )?;
    d.set_item("rustc_target", std::env::consts::ARCH)?;
    Ok(d)
}

/// The extension module.
#[pymodule]
fn _dpcs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(build_info, m)?)?;
    m.add_function(wrap_pyfunction!(low_pass, m)?)?;
    m.add_function(wrap_pyfunction!(low_pass_gain, m)?)?;
    m.add_function(wrap_pyfunction!(contact_force_stats, m)?)?;
    m.add_function(wrap_pyfunction!(en50318_stats, m)?)?;
    m.add_function(wrap_pyfunction!(max_uplift, m)?)?;
    m.add_function(wrap_pyfunction!(quantiles_type5, m)?)?;
    m.add_function(wrap_pyfunction!(boxplot_stats, m)?)?;
    m.add_function(wrap_pyfunction!(sd_reduction_pct, m)?)?;
    m.add_function(wrap_pyfunction!(sd_reduction_pct_of_series, m)?)?;
    m.add_function(wrap_pyfunction!(en50318_acceptance_ranges, m)?)?;
    m.add_function(wrap_pyfunction!(en50318_check, m)?)?;
    Ok(())
}
