//! Presets and validation of the JSON-backed config classes of the Python side.
use dpcs::core::catenary::CatenaryParams;
use dpcs::core::error::ConfigError;
use dpcs::core::pantograph::PantographParams;
use pyo3::prelude::*;

use crate::errors::{config_err, to_json};
use crate::scenario::Scenario;

/// Catenary preset `name` (`wuhan_guangzhou`, `en50318_2002`, `benchmark_55m`) as JSON.
#[pyfunction]
pub(crate) fn catenary_preset(py: Python<'_>, name: &str) -> PyResult<String> {
    let p = match name {
        "wuhan_guangzhou" => CatenaryParams::wuhan_guangzhou(),
        "en50318_2002" => CatenaryParams::en50318_2002(),
        "benchmark_55m" => CatenaryParams::benchmark_55m(),
        other => {
            return Err(config_err(
                py,
                ConfigError::invalid(
                    "catenary",
                    format!("unknown preset {other:?}; expected wuhan_guangzhou, en50318_2002 or benchmark_55m"),
                ),
            ))
        }
    };
    to_json(py, &p)
}

/// Pantograph preset `name` (`sss400plus`, `dsa380`, `en50318`) as JSON.
#[pyfunction]
pub(crate) fn pantograph_preset(py: Python<'_>, name: &str) -> PyResult<String> {
    let p = match name {
        "sss400plus" => PantographParams::sss400plus(),
        "dsa380" => PantographParams::dsa380(),
        "en50318" => PantographParams::en50318(),
        other => {
            return Err(config_err(
                py,
                ConfigError::invalid(
                    "pantograph",
                    format!("unknown preset {other:?}; expected sss400plus, dsa380 or en50318"),
                ),
            ))
        }
    };
    to_json(py, &p)
}

/// The default scenario (the `double_pantograph` example's set-up at 360 km/h) as JSON.
#[pyfunction]
pub(crate) fn default_scenario(py: Python<'_>) -> PyResult<String> {
    to_json(py, &Scenario::default())
}

/// Parses, validates and re-serialises the JSON of `kind` (`scenario`, `catenary`,
/// `pantograph`): defaults filled in, unknown fields and bad values rejected.
#[pyfunction]
pub(crate) fn normalise(py: Python<'_>, kind: &str, json: &str) -> PyResult<String> {
    let bad = |e: serde_json::Error| config_err(py, ConfigError::invalid(kind, e.to_string()));
    match kind {
        "scenario" => {
            let s = Scenario::from_json(json).map_err(|e| config_err(py, e))?;
            to_json(py, &s)
        }
        "catenary" => {
            let c: CatenaryParams = serde_json::from_str(json).map_err(bad)?;
            c.validate().map_err(|e| config_err(py, e))?;
            to_json(py, &c)
        }
        "pantograph" => {
            let p: PantographParams = serde_json::from_str(json).map_err(bad)?;
            p.validate("pantograph").map_err(|e| config_err(py, e))?;
            to_json(py, &p)
        }
        other => Err(config_err(
            py,
            ConfigError::invalid("kind", format!("unknown config kind {other:?}")),
        )),
    }
}
