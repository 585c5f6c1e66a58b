//! The EN 50318:2002 reference case: the `en50318_2002` catenary (10 spans of 60 m) with the
//! two-mass reference pantograph at 250 and 300 km/h, statistics over spans 5–6 (240–360 m) after
//! the 20 Hz low-pass, checked against the published acceptance ranges (the same code as
//! `dpcs validate en50318`, in `dpcs::study::validation`).
//!
//! The catenary and pantograph inputs are recalled, not confirmed (see their doc comments): a
//! match is plausibility, not proof.
//!
//! ```text
//! cargo run --release --example en50318 -- [--json]
//! ```

use dpcs::core::NoObserver;
use dpcs::study::validation::{en50318_case, en50318_catenary, en50318_table, EN50318_SPEEDS_KMH};
use serde::Serialize;

#[derive(Serialize)]
struct Report {
    cases: Vec<dpcs::study::validation::En50318Case>,
}

fn main() {
    if let Err(e) = run() {
        eprintln!("en50318: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let json_out = match std::env::args().nth(1).as_deref() {
        None => false,
        Some("--json") => true,
        Some(o) => return Err(format!("unknown argument {o}").into()),
    };
    let catenary = en50318_catenary()?;
    let mut cases = Vec::new();
    for speed_kmh in EN50318_SPEEDS_KMH {
        let case = en50318_case(&catenary, speed_kmh, &mut NoObserver)?;
        if !json_out {
            print!("{}", en50318_table(&case));
        }
        cases.push(case);
    }
    if json_out {
        println!("{}", serde_json::to_string(&Report { cases })?);
    }
    Ok(())
}
