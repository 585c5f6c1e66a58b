//! `dpcs compare FILE TRACE`: a scenario run against a measured contact-force trace.

use std::path::PathBuf;

use dpcs::scenario::Scenario;
use dpcs::study::measured_trace::MeasuredTrace;

use crate::{bad_input, Failure, RUN_FAILED};

pub(crate) fn compare(
    file: PathBuf,
    trace: PathBuf,
    pantograph: usize,
    json: bool,
) -> Result<(), Failure> {
    let scenario = Scenario::from_file(&file).map_err(bad_input)?;
    let measured = MeasuredTrace::read(&trace).map_err(bad_input)?;
    let report = dpcs::run::run_quiet(&scenario, None).map_err(|e| {
        if e.is_bad_input() {
            bad_input(format!("{}: {e}", file.display()))
        } else {
            (RUN_FAILED, e.to_string())
        }
    })?;
    let c = dpcs::study::measured_trace::compare_run(&scenario, &report, pantograph, &measured)
        .map_err(bad_input)?;
    if json {
        let text = serde_json::to_string_pretty(&c).map_err(|e| (RUN_FAILED, e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "{} at {} km/h, pantograph {pantograph}, against {} over [{:.1}, {:.1}] m",
        report.catenary,
        report.speed_kmh,
        trace.display(),
        report.section_m.0,
        report.section_m.1
    );
    println!(
        "  {:<10} {:>12} {:>12} {:>12}",
        "statistic", "simulated", "measured", "difference"
    );
    for s in &c.statistics {
        println!(
            "  {:<10} {:>12.3} {:>12.3} {:>12.3}",
            s.statistic, s.simulated, s.measured, s.difference
        );
    }
    Ok(())
}
