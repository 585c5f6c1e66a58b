//! `dpcs sweep FILE`: a sweep file's points run on local threads, one row per point.

use std::path::PathBuf;

use dpcs::run::series_export::write_finished;
use indicatif::{ProgressBar, ProgressDrawTarget};

use crate::{bad_input, Failure, RUN_FAILED};

pub(crate) fn sweep(file: PathBuf, csv: Option<PathBuf>, json: bool) -> Result<(), Failure> {
    use dpcs::study::sweep::{run_sweep, to_csv, to_json, SweepFile};
    let sweep = SweepFile::from_file(&file).map_err(bad_input)?;
    let dir = file.parent().unwrap_or(std::path::Path::new("."));
    let base = sweep.base_scenario(dir).map_err(bad_input)?;
    let points = sweep
        .points()
        .map_err(|e| bad_input(format!("{}: {e}", file.display())))?;
    let threads = sweep
        .threads()
        .map_err(|e| bad_input(format!("{}: {e}", file.display())))?;
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    let rows = run_sweep(&base, &points, threads, sweep.baseline, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    if let Some(path) = &csv {
        write_finished(path, to_csv(&rows).as_bytes())
            .map_err(|e| (RUN_FAILED, format!("{}: {e}", path.display())))?;
    }
    if json {
        println!("{:#}", to_json(&rows));
    } else {
        for row in &rows {
            let cells: Vec<String> = row
                .iter()
                .filter(|(k, _)| {
                    !k.contains('_')
                        || k.ends_with("std_n")
                        || k.ends_with("sd_reduction_pct")
                        || points
                            .first()
                            .is_some_and(|p| p.iter().any(|(pk, _)| pk == k))
                        || k == "error"
                })
                .filter(|(_, v)| !v.is_null())
                .map(|(k, v)| match v.as_f64() {
                    Some(x) if k.ends_with("_n") || k.ends_with("_pct") => format!("{k}={x:.3}"),
                    _ => format!("{k}={v}"),
                })
                .collect();
            println!("{}", cells.join("  "));
        }
    }
    let failed = rows
        .iter()
        .filter(|r| {
            r.iter()
                .any(|(k, v)| k == "ok" && v == &serde_json::Value::Bool(false))
        })
        .count();
    if failed > 0 {
        return Err((
            RUN_FAILED,
            format!(
                "{failed} of {} points failed (their rows say why)",
                rows.len()
            ),
        ));
    }
    Ok(())
}
