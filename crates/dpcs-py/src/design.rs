//! Robust H∞ state-feedback design (dpcs-lmi) from numpy plant matrices, with the GIL released:
//! the synthesis record and, for a certified gain, its verification.
use dpcs::lmi::synth::{
    synthesise, verify, Controller, ForceLimit, PolytopicPlant, SynthesisSettings, VerifySettings,
};
use dpcs::lmi::LmiError;
use nalgebra::DMatrix;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use crate::errors::{attr, raise, to_json};

fn dmatrix(a: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let v = a.as_array();
    DMatrix::from_row_iterator(v.nrows(), v.ncols(), v.iter().copied())
}

/// Maps an [`LmiError`] to its Python exception (all input faults except a solver refusal).
pub(crate) fn lmi_err(py: Python<'_>, e: LmiError) -> PyErr {
    let msg = e.to_string();
    let (class, attrs) = match e {
        LmiError::OutOfRange {
            argument,
            value,
            expected,
        } => (
            "OutOfRangeError",
            vec![
                attr(py, "field", argument),
                attr(py, "value", value),
                attr(py, "expected", expected),
            ],
        ),
        LmiError::NonFinite {
            argument, value, ..
        } => (
            "NonFiniteError",
            vec![attr(py, "field", argument), attr(py, "value", value)],
        ),
        LmiError::Shape { context, detail } => (
            "InvalidError",
            vec![attr(py, "field", context), attr(py, "reason", detail)],
        ),
        LmiError::NotSymmetric { constraint, .. } => (
            "InvalidError",
            vec![
                attr(py, "field", constraint),
                attr(py, "reason", msg.clone()),
            ],
        ),
        LmiError::ForeignVariable { .. } | LmiError::Solver(_) | LmiError::UpdateRefused(_) => {
            ("SolverError", vec![])
        }
    };
    raise(
        py,
        class,
        msg,
        &attrs.into_iter().flatten().collect::<Vec<_>>(),
    )
}

/// Designs `u = K x` for the polytopic plant (`a`, `b1`, `c1` lists of vertex matrices or one
/// shared matrix; `b2`, `d11`, `d12`); `controller_json` is the serde form of `Controller`,
/// `settings_json` of `SynthesisSettings` (missing fields default), `u_max`/`rho` the optional
/// force bound. Returns `(synthesis_json, verification_json or None)`.
#[pyfunction]
#[pyo3(signature = (a, b1, c1, b2, d11, d12, controller_json, settings_json, u_max=None, rho=None, verify_settings_json=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn design_controller(
    py: Python<'_>,
    a: Vec<PyReadonlyArray2<'_, f64>>,
    b1: Vec<PyReadonlyArray2<'_, f64>>,
    c1: Vec<PyReadonlyArray2<'_, f64>>,
    b2: PyReadonlyArray2<'_, f64>,
    d11: PyReadonlyArray2<'_, f64>,
    d12: PyReadonlyArray2<'_, f64>,
    controller_json: &str,
    settings_json: &str,
    u_max: Option<Vec<f64>>,
    rho: Option<f64>,
    verify_settings_json: Option<&str>,
) -> PyResult<(String, Option<String>)> {
    let bad = |field: &str, e: serde_json::Error| {
        raise(
            py,
            "InvalidError",
            format!("{field} is invalid: {e}"),
            &[
                attr(py, "field", field.to_string()),
                attr(py, "reason", e.to_string()),
            ]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>(),
        )
    };
    let controller: Controller =
        serde_json::from_str(controller_json).map_err(|e| bad("controller", e))?;
    let settings: SynthesisSettings =
        serde_json::from_str(settings_json).map_err(|e| bad("settings", e))?;
    let vsettings: VerifySettings = match verify_settings_json {
        Some(s) => serde_json::from_str(s).map_err(|e| bad("verify_settings", e))?,
        None => VerifySettings::default(),
    };
    let plant = PolytopicPlant::new(
        a.iter().map(dmatrix).collect(),
        b1.iter().map(dmatrix).collect(),
        c1.iter().map(dmatrix).collect(),
        dmatrix(&b2),
        dmatrix(&d11),
        dmatrix(&d12),
    )
    .map_err(|e| lmi_err(py, e))?;
    let force = u_max.map(|u_max| ForceLimit {
        u_max,
        rho: rho.unwrap_or(1.0),
    });
    let (synthesis, verification) = py
        .detach(|| {
            let s = synthesise(&plant, controller, force.as_ref(), &settings)?;
            let v = match (&s.gain, s.gamma) {
                (Some(k), Some(gamma)) => Some(verify(
                    &plant,
                    k,
                    gamma,
                    controller.delay_range(),
                    s.energy_bound,
                    force.as_ref().map(|f| f.u_max.as_slice()),
                    &vsettings,
                )),
                _ => None,
            };
            Ok::<_, LmiError>((s, v))
        })
        .map_err(|e| lmi_err(py, e))?;
    let v = match &verification {
        Some(v) => Some(to_json(py, v)?),
        None => None,
    };
    Ok((to_json(py, &synthesis)?, v))
}
