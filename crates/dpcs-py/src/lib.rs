//! Python extension module `dpcs._dpcs`: thin numpy bindings; the pure-Python package `dpcs`
//! wraps them (argument conversion, classes, docs).
//!
//! Conventions of this layer:
//! - arrays come in as contiguous 1-D (or 2-D) `float64` numpy arrays (the Python wrappers
//!   convert); long computations run with the GIL released (`py.detach`), simulations in chunks
//!   with a Ctrl-C check in between;
//! - structured inputs and results cross as JSON strings of the Rust structs' serde form, so the
//!   Python names are exactly the Rust/JSON names (one source of truth);
//! - every Rust error becomes the exception class of the same name in `dpcs.errors` (all under
//!   `DpcsError`; input faults also subclass `ValueError`), with the Rust message and the
//!   variant's fields as attributes.
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod design;
mod errors;
mod estimators;
mod metrics;
mod scenario;
mod simulation;

use metrics::*;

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
    m.add_function(wrap_pyfunction!(compare_measured_trace, m)?)?;
    m.add_function(wrap_pyfunction!(quantiles_type5, m)?)?;
    m.add_function(wrap_pyfunction!(boxplot_stats, m)?)?;
    m.add_function(wrap_pyfunction!(sd_reduction_pct, m)?)?;
    m.add_function(wrap_pyfunction!(sd_reduction_pct_of_series, m)?)?;
    m.add_function(wrap_pyfunction!(en50318_acceptance_ranges, m)?)?;
    m.add_function(wrap_pyfunction!(en50318_check, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::catenary_preset, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::pantograph_preset, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::catenary_params, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::pantograph_params, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::default_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::normalise, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::validate, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::read_scenario_file, m)?)?;
    m.add_function(wrap_pyfunction!(simulation::run_many, m)?)?;
    m.add_function(wrap_pyfunction!(design::design_controller, m)?)?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<estimators::Estimator>()?;
    Ok(())
}
