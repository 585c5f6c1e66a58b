//! `dpcs assess FILE`: an assessment file's runs checked against its criteria, with CSV and SVG
//! plots on request.

use std::path::PathBuf;

use dpcs::run::series_export::write_finished;
use indicatif::{ProgressBar, ProgressDrawTarget};

use crate::{bad_input, Failure, RUN_FAILED};

pub(crate) fn assess(
    file: PathBuf,
    csv: Option<PathBuf>,
    plots: Option<PathBuf>,
    json: bool,
) -> Result<(), Failure> {
    use dpcs::study::assess::{assess, AssessFile};
    use dpcs::study::assess_plot::{force_vs_speed_svg, uplift_envelope_svg};
    let named = |e: &dyn std::fmt::Display| bad_input(format!("{}: {e}", file.display()));
    let spec = AssessFile::from_file(&file).map_err(bad_input)?;
    let dir = file.parent().unwrap_or(std::path::Path::new("."));
    let base = spec.base_scenario(dir).map_err(|e| named(&e))?;
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    let a = assess(&spec, &base, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    let write = |path: &std::path::Path, bytes: &[u8]| {
        write_finished(path, bytes).map_err(|e| (RUN_FAILED, format!("{}: {e}", path.display())))
    };
    if let Some(path) = &csv {
        write(path, a.to_csv().as_bytes())?;
    }
    if let Some(d) = &plots {
        std::fs::create_dir_all(d).map_err(|e| (RUN_FAILED, format!("{}: {e}", d.display())))?;
        let plot_failed = |e: dpcs::study::assess_plot::PlotError| (RUN_FAILED, e.to_string());
        if let Some(svg) = force_vs_speed_svg(&a).map_err(plot_failed)? {
            write(&d.join("force_vs_speed.svg"), svg.as_bytes())?;
        }
        if let Some(svg) = uplift_envelope_svg(&a).map_err(plot_failed)? {
            write(&d.join("uplift_envelope.svg"), svg.as_bytes())?;
        }
    }
    if json {
        let doc = serde_json::to_value(&a).map_err(|e| (RUN_FAILED, e.to_string()))?;
        println!("{doc:#}");
    } else {
        for p in a.points.iter().filter(|p| !p.ok) {
            println!(
                "{} km/h{}: run failed: {}",
                p.speed_kmh,
                p.spacing_m
                    .map_or(String::new(), |s| format!(", spacing {s} m")),
                p.error.as_deref().unwrap_or("?")
            );
        }
        println!(
            "{:>9} {:>9} {:>4} {:<17} {:>10} {:>10} {:>10} {:>4}  verdict",
            "speed", "spacing", "pan", "criterion", "value", "limit", "margin", "unit"
        );
        for c in &a.checks {
            println!(
                "{:>9} {:>9} {:>4} {:<17} {:>10.4} {:>10.4} {:>10.4} {:>4}  {}",
                c.speed_kmh,
                c.spacing_m.map_or("-".to_string(), |s| s.to_string()),
                c.pantograph,
                c.criterion.name(),
                c.value,
                c.limit,
                c.margin,
                c.criterion.unit(),
                if c.pass { "pass" } else { "FAIL" }
            );
        }
        println!("assessment: {}", if a.pass { "pass" } else { "FAIL" });
    }
    if !a.pass {
        let failed_runs = a.points.iter().filter(|p| !p.ok).count();
        let failed_checks = a.checks.iter().filter(|c| !c.pass).count();
        return Err((
            RUN_FAILED,
            format!(
                "{failed_checks} of {} checks failed, {failed_runs} of {} runs stopped",
                a.checks.len(),
                a.points.len()
            ),
        ));
    }
    Ok(())
}
