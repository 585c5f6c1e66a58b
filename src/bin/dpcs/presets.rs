//! `dpcs presets`: the catenary and pantograph presets with their provenance.

use dpcs::scenario::{catenary_preset, pantograph_preset, CATENARY_PRESETS, PANTOGRAPH_PRESETS};

use crate::{Failure, RUN_FAILED};

pub(crate) fn presets() -> Result<(), Failure> {
    println!("Catenary presets (tags: [C] confirmed, [R] reproduced, [M] typical value recalled, [D] derived, [X] reconstructed):");
    for name in CATENARY_PRESETS {
        let p = catenary_preset(name).map_err(|e| (RUN_FAILED, e.to_string()))?;
        println!(
            "  {name:<16} {} spans × {} m, contact wire {} N, messenger {} N — {}",
            p.n_spans,
            p.span_length,
            p.contact_wire.tension,
            p.messenger_wire.tension,
            catenary_provenance(name)
        );
    }
    println!("Pantograph presets:");
    for name in PANTOGRAPH_PRESETS {
        let p = pantograph_preset(name).map_err(|e| (RUN_FAILED, e.to_string()))?;
        let masses: Vec<String> = p.stages.iter().map(|s| format!("{}", s.mass)).collect();
        println!(
            "  {name:<16} {} stages, masses {} kg, static lift {} N — {}",
            p.stages.len(),
            masses.join(" / "),
            p.static_lift,
            pantograph_provenance(name)
        );
    }
    Ok(())
}

/// One-line provenance of a catenary preset (the full account is in the preset's doc comment).
fn catenary_provenance(name: &str) -> &'static str {
    match name {
        "wuhan_guangzhou" => "mostly typical values [M]; 20 spans and 150 m pantograph interval from the seed paper [C]; dropper layout reconstructed [X]",
        "en50318_2002" => "EN 50318:2002 reference catenary, inputs recalled [M]; acceptance ranges [C]",
        "benchmark_55m" => "after the 2015 pantograph–catenary benchmark [R]; spans, wire EA, damping [M]",
        _ => "",
    }
}

/// One-line provenance of a pantograph preset.
fn pantograph_provenance(name: &str) -> &'static str {
    match name {
        "sss400plus" => "reconstructed [X]: head centred on the seed paper's robustness examples, frame from the DSA380 [C]",
        "dsa380" => "confirmed [C]: SWJTU EMTP pantograph-arcing paper, Table II",
        "en50318" => "EN 50318:2002 two-mass reference pantograph [R]; static force [M]",
        _ => "",
    }
}
