//! `dpcs design FILE`: the controller design of the scenario's `[control]` section.

use std::path::PathBuf;

use dpcs::design::DesignError;
use dpcs::run::control_setup::design_scenario;
use dpcs::scenario::Scenario;

use crate::{bad_input, Failure, RUN_FAILED};

pub(crate) fn design(file: PathBuf, json: bool) -> Result<(), Failure> {
    let scenario = Scenario::from_file(&file).map_err(bad_input)?;
    let designs = design_scenario(&scenario).map_err(|e| match e {
        DesignError::Config(_) => bad_input(format!("{}: {e}", file.display())),
        other => (RUN_FAILED, other.to_string()),
    })?;
    if json {
        let text =
            serde_json::to_string_pretty(&designs).map_err(|e| (RUN_FAILED, e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    for d in &designs {
        let k: Vec<String> = d.design.gain.iter().map(|g| format!("{g:.4e}")).collect();
        println!(
            "{} ({}): controller {}, γ = {:.4}, solved in {:.2} s",
            d.label,
            d.name,
            d.design.controller.label(),
            d.design.gamma,
            d.design.solve_s
        );
        println!(
            "  K = [{}]  (x = [y1, y1', y2, y2', y3, y3', ξ], SI)",
            k.join(", ")
        );
    }
    Ok(())
}
