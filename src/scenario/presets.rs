//! The catenary and pantograph presets a scenario names, by name (the parameter sets and their
//! provenance live in `dpcs-core`).

use dpcs_core::catenary::CatenaryParams;
use dpcs_core::pantograph::PantographParams;
use dpcs_core::ConfigError;

/// Catenary preset names, in the order `dpcs presets` lists them.
pub const CATENARY_PRESETS: [&str; 3] = ["wuhan_guangzhou", "en50318_2002", "benchmark_55m"];
/// Pantograph preset names, in the order `dpcs presets` lists them.
pub const PANTOGRAPH_PRESETS: [&str; 3] = ["sss400plus", "dsa380", "en50318"];

/// The catenary preset called `name`.
pub fn catenary_preset(name: &str) -> Result<CatenaryParams, ConfigError> {
    match name {
        "wuhan_guangzhou" => Ok(CatenaryParams::wuhan_guangzhou()),
        "en50318_2002" => Ok(CatenaryParams::en50318_2002()),
        "benchmark_55m" => Ok(CatenaryParams::benchmark_55m()),
        _ => Err(ConfigError::invalid(
            "catenary.preset",
            format!(
                "unknown preset `{name}` (expected one of {})",
                CATENARY_PRESETS.join(", ")
            ),
        )),
    }
}

/// The pantograph preset called `name`.
pub fn pantograph_preset(name: &str) -> Result<PantographParams, ConfigError> {
    match name {
        "sss400plus" => Ok(PantographParams::sss400plus()),
        "dsa380" => Ok(PantographParams::dsa380()),
        "en50318" => Ok(PantographParams::en50318()),
        _ => Err(ConfigError::invalid(
            "pantographs[].preset",
            format!(
                "unknown preset `{name}` (expected one of {})",
                PANTOGRAPH_PRESETS.join(", ")
            ),
        )),
    }
}
