//! `dpcs report FILE`: the static design report of the scenario's catenary at its speed.

use std::path::PathBuf;

use dpcs::core::analysis::design_report::DesignReport;
use dpcs::scenario::Scenario;

use crate::{bad_input, Failure, RUN_FAILED};

pub(crate) fn report(file: PathBuf, json: bool) -> Result<(), Failure> {
    let scenario = Scenario::from_file(&file).map_err(bad_input)?;
    let in_file = |e: &dyn std::fmt::Display| bad_input(format!("{}: {e}", file.display()));
    scenario.check().map_err(|e| in_file(&e))?;
    let params = scenario.catenary_params().map_err(|e| in_file(&e))?;
    let catenary = params
        .build()
        .map_err(|e| in_file(&scenario.catenary.scenario_field(e)))?;
    let r = DesignReport::compute(&catenary, scenario.speed_kmh / 3.6)
        .map_err(|e| (RUN_FAILED, e.to_string()))?;
    if json {
        let text = serde_json::to_string_pretty(&r).map_err(|e| (RUN_FAILED, e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    let w = &r.waves;
    println!("{} at {} km/h", r.catenary, scenario.speed_kmh);
    for (name, wire) in [
        ("contact wire", &w.contact_wire),
        ("messenger", &w.messenger_wire),
    ] {
        println!(
            "  {name:<13} T {:>8.0} N, ρ {:.3} kg/m: c = {:.2} m/s ({:.1} km/h), Z = {:.1} N·s/m",
            wire.tension_n,
            wire.density_kg_m,
            wire.wave_speed_m_s,
            3.6 * wire.wave_speed_m_s,
            wire.impedance_n_s_m
        );
    }
    println!(
        "  v/c = {:.3}, Doppler α = {:.4}, reflection r = {:.4}, amplification γ = {:.4}",
        w.speed_ratio, w.doppler_factor, w.reflection_coefficient, w.amplification_coefficient
    );
    println!(
        "  span passing {:.3} Hz (L = {} m), dropper passing {:.3} Hz (spacing {:.3} m)",
        w.span_passing_hz, w.span_length_m, w.dropper_passing_hz, w.dropper_spacing_m
    );
    let e = &r.elasticity;
    println!(
        "  elasticity of the central span: {:.4} to {:.4} mm/N (mean {:.4}), non-uniformity {:.4}",
        1e3 * e.min_m_per_n,
        1e3 * e.max_m_per_n,
        1e3 * e.mean_m_per_n,
        e.non_uniformity
    );
    for warning in &w.warnings {
        println!("  warning: {warning}");
    }
    Ok(())
}
