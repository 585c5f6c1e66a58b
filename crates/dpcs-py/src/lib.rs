//! Python extension module `dpcs._dpcs`: registration only; the Python package `dpcs` wraps it.
use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _dpcs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
