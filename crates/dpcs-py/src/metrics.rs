//! Metrics on numpy arrays: the dpcs-core metrics with the GIL released.
use dpcs::core::error::ConfigError;
use dpcs::core::metrics;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::errors::{config_err, metrics_err, to_json};

/// A contiguous view of a 1-D array (the Python wrappers pass contiguous arrays).
pub(crate) fn slice<'a>(
    py: Python<'_>,
    a: &'a PyReadonlyArray1<'_, f64>,
    field: &str,
) -> PyResult<&'a [f64]> {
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
pub(crate) fn low_pass<'py>(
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
pub(crate) fn low_pass_gain(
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
pub(crate) fn contact_force_stats(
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
pub(crate) fn en50318_stats(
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
pub(crate) fn max_uplift(py: Python<'_>, supports: PyReadonlyArray2<'_, f64>) -> PyResult<String> {
    let a = supports.as_array();
    let rows: Vec<Vec<f64>> = a.rows().into_iter().map(|r| r.to_vec()).collect();
    let refs: Vec<&[f64]> = rows.iter().map(|r| r.as_slice()).collect();
    let u = metrics::MaxUplift::from_supports(&refs).map_err(|e| metrics_err(py, e))?;
    to_json(py, &u)
}

/// Type-5 quantiles of `data` at each of `ps`.
#[pyfunction]
pub(crate) fn quantiles_type5<'py>(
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
pub(crate) fn boxplot_stats(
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
pub(crate) fn sd_reduction_pct(
    py: Python<'_>,
    sigma_passive: f64,
    sigma_active: f64,
) -> PyResult<f64> {
    metrics::sd_reduction_pct(sigma_passive, sigma_active).map_err(|e| metrics_err(py, e))
}

/// SD reduction of two force series (σ with N − 1 each).
#[pyfunction]
pub(crate) fn sd_reduction_pct_of_series(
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
pub(crate) fn en50318_acceptance_ranges(py: Python<'_>, speed_kmh: f64) -> PyResult<String> {
    let r = metrics::AcceptanceRanges::en50318_2002(speed_kmh).map_err(|e| metrics_err(py, e))?;
    to_json(py, &r)
}

/// Pass/fail of an `En50318Metrics` JSON object against the ranges at `speed_kmh`.
#[pyfunction]
pub(crate) fn en50318_check(
    py: Python<'_>,
    metrics_json: &str,
    speed_kmh: f64,
) -> PyResult<String> {
    let m: metrics::En50318Metrics = serde_json::from_str(metrics_json)
        .map_err(|e| config_err(py, ConfigError::invalid("metrics", e.to_string())))?;
    let r = metrics::AcceptanceRanges::en50318_2002(speed_kmh).map_err(|e| metrics_err(py, e))?;
    to_json(py, &r.check(&m))
}

/// A measured trace (CSV `position_m`, `force_n` at `path`) against a simulated pantograph:
/// `x` its positions, `force` its unfiltered contact force, `start..stop` its section passage
/// (sample indices), the low-pass `cutoff_hz` / `order` at `sample_rate_hz`. Returns the
/// comparison as JSON (`dpcs::study::measured_trace::TraceComparison`).
#[pyfunction]
#[pyo3(signature = (x, force, start, stop, sample_rate_hz, cutoff_hz, order, path))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn compare_measured_trace(
    py: Python<'_>,
    x: PyReadonlyArray1<'_, f64>,
    force: PyReadonlyArray1<'_, f64>,
    start: usize,
    stop: usize,
    sample_rate_hz: f64,
    cutoff_hz: f64,
    order: usize,
    path: std::path::PathBuf,
) -> PyResult<String> {
    use dpcs::study::measured_trace::{compare, MeasuredTrace};
    let xs = slice(py, &x, "x")?;
    let fs = slice(py, &force, "force")?;
    let filter = metrics::LowPass::butterworth(order, cutoff_hz, sample_rate_hz)
        .map_err(|e| metrics_err(py, e))?;
    let out = py.detach(|| {
        let trace = MeasuredTrace::read(&path)?;
        compare(xs, fs, start..stop, &filter, &trace)
    });
    to_json(py, &out.map_err(|e| config_err(py, e))?)
}
