//! Bindings of the root package's scenario ([`dpcs::scenario::Scenario`], the schema of
//! `dpcs run` files): the Python `Scenario` and its section classes hold the JSON of that struct
//! or of one of its sections, so Rust is the one schema, fills the defaults and rejects unknown
//! keys and wrong types.
use dpcs::scenario::{catenary_preset as catenary_named, pantograph_preset as pantograph_named};
use dpcs::scenario::{Scenario, ScenarioError, CATENARY_PRESETS, PANTOGRAPH_PRESETS};
use pyo3::prelude::*;
use serde_json::Value;

use crate::errors::{config_err, scenario_err, to_json};

/// Parses scenario JSON (schema only: values are checked when it is built).
pub(crate) fn parse(json: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_json_str(json)
}

/// The scenario key a section class stands for, and whether it is one element of a list.
fn section_key(kind: &str) -> Option<(&'static str, bool)> {
    Some(match kind {
        "catenary" => ("catenary", false),
        "pantograph" => ("pantographs", true),
        "passage" => ("passage", false),
        "integrator" => ("integrator", false),
        "output" => ("output", false),
        "recording" => ("recording", false),
        "control" => ("control", false),
        _ => return None,
    })
}

/// A scenario holding only the section `kind` given as JSON (defaults elsewhere).
fn scenario_with_section(
    py: Python<'_>,
    kind: &str,
    json: &str,
) -> PyResult<(Scenario, &'static str, bool)> {
    let (key, listed) = section_key(kind).ok_or_else(|| {
        config_err(
            py,
            dpcs::core::ConfigError::invalid("kind", format!("unknown scenario section {kind:?}")),
        )
    })?;
    let inner = if listed {
        format!("[{json}]")
    } else {
        json.to_string()
    };
    let doc = format!("{{\"{key}\":\n{inner}}}");
    let s = parse(&doc).map_err(|e| scenario_err(py, e))?;
    Ok((s, key, listed))
}

/// Parses the JSON of a scenario (`kind = "scenario"`) or of one section (`catenary`,
/// `pantograph` (one element of `pantographs`), `passage`, `integrator`, `output`, `recording`,
/// `control`) through the root type and re-serialises it with every default filled in.
#[pyfunction]
pub(crate) fn normalise(py: Python<'_>, kind: &str, json: &str) -> PyResult<String> {
    if kind == "scenario" {
        return Ok(parse(json).map_err(|e| scenario_err(py, e))?.to_json());
    }
    let (s, key, listed) = scenario_with_section(py, kind, json)?;
    let mut all: Value = serde_json::from_str(&s.to_json())
        .map_err(|e| crate::errors::raise(py, "DpcsError", e.to_string(), &[]))?;
    let mut part = all[key].take();
    if listed {
        part = part[0].take();
    }
    Ok(part.to_string())
}

/// Checks every value of the scenario JSON by compiling it (builds the catenary and plans the
/// passage; no model): errors name the scenario field.
#[pyfunction]
pub(crate) fn validate(py: Python<'_>, json: &str) -> PyResult<()> {
    let s = parse(json).map_err(|e| scenario_err(py, e))?;
    py.detach(|| s.build().map(|_| ()))
        .map_err(|e| config_err(py, e))
}

/// The full catenary parameters of a `catenary` section (preset with the overrides) as JSON.
#[pyfunction]
pub(crate) fn catenary_params(py: Python<'_>, section_json: &str) -> PyResult<String> {
    let (s, _, _) = scenario_with_section(py, "catenary", section_json)?;
    let p = s.catenary_params().map_err(|e| config_err(py, e))?;
    to_json(py, &p)
}

/// The full, validated parameters of one `pantographs` entry (preset or explicit, with the lift
/// override) as JSON.
#[pyfunction]
pub(crate) fn pantograph_params(py: Python<'_>, section_json: &str) -> PyResult<String> {
    let (s, _, _) = scenario_with_section(py, "pantograph", section_json)?;
    let p = s.pantograph_params(0).map_err(|e| config_err(py, e))?;
    to_json(py, &p)
}

/// Reads a scenario file (`.toml` or `.json`) and returns it as JSON.
#[pyfunction]
pub(crate) fn read_scenario_file(py: Python<'_>, path: std::path::PathBuf) -> PyResult<String> {
    Ok(Scenario::from_file(&path)
        .map_err(|e| scenario_err(py, e))?
        .to_json())
}

/// Catenary preset `name` (`dpcs::scenario::CATENARY_PRESETS`) as parameter JSON.
#[pyfunction]
pub(crate) fn catenary_preset(py: Python<'_>, name: &str) -> PyResult<String> {
    to_json(py, &catenary_named(name).map_err(|e| config_err(py, e))?)
}

/// Pantograph preset `name` (`dpcs::scenario::PANTOGRAPH_PRESETS`) as parameter JSON.
#[pyfunction]
pub(crate) fn pantograph_preset(py: Python<'_>, name: &str) -> PyResult<String> {
    to_json(py, &pantograph_named(name).map_err(|e| config_err(py, e))?)
}

/// Preset names: `(catenaries, pantographs)`.
#[pyfunction]
pub(crate) fn preset_names() -> (Vec<&'static str>, Vec<&'static str>) {
    (CATENARY_PRESETS.to_vec(), PANTOGRAPH_PRESETS.to_vec())
}

/// The default scenario (two SSS400+ 150 m apart on the Wuhan–Guangzhou catenary at 360 km/h)
/// as JSON.
#[pyfunction]
pub(crate) fn default_scenario() -> String {
    Scenario::default().to_json()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_is_the_root_schema() {
        let s = parse(r#"{"speed_kmh": 300, "catenary": {"n_spans": 12}}"#).unwrap();
        assert_eq!(s.speed_kmh, 300.0);
        assert_eq!(s.catenary.n_spans, Some(12));
        assert_eq!(parse(&s.to_json()).unwrap(), s);
        let e = parse(r#"{"speed_kmh": 300, "sped": 1}"#).unwrap_err();
        assert!(
            matches!(&e, ScenarioError::Parse { key: Some(k), .. } if k == "sped"),
            "{e}"
        );
    }
}
