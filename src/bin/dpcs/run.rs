//! `dpcs run FILE`: a scenario run to its end in chunks, stopped between chunks by SIGINT or
//! SIGTERM, its report printed as a table or JSON and its series optionally written as CSV.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use dpcs::core::analysis::postprocess::PantographPostprocess;
use dpcs::core::metrics::DropperForceStats;
use dpcs::run::{RunError, RunReport, ScenarioRun};
use dpcs::scenario::Scenario;
use indicatif::ProgressDrawTarget;

use crate::progress::{Progress, ProgressMode};
use crate::{bad_input, Failure, RUN_FAILED};

/// Steps between two looks at the signal flag (a few milliseconds of stepping).
const CHUNK: u64 = 256;

/// A flag set to the number of the first SIGINT or SIGTERM received (0: none), so a run can stop
/// between chunks and close its log instead of being killed mid-write.
fn stop_flag() -> Result<Arc<AtomicUsize>, Failure> {
    let flag = Arc::new(AtomicUsize::new(0));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(sig, Arc::clone(&flag), sig as usize)
            .map_err(|e| (RUN_FAILED, format!("cannot handle signal {sig}: {e}")))?;
    }
    Ok(flag)
}

pub(crate) fn run(
    file: PathBuf,
    mcap: Option<PathBuf>,
    json: bool,
    series: Option<PathBuf>,
    mode: ProgressMode,
) -> Result<(), Failure> {
    let scenario = Scenario::from_file(&file).map_err(bad_input)?;
    let stop = stop_flag()?;
    let failed = |e: RunError| match &e {
        RunError::Interrupted { .. } => {
            let sig = stop.load(Ordering::Relaxed);
            (u8::try_from(128 + sig).unwrap_or(RUN_FAILED), e.to_string())
        }
        _ if e.is_bad_input() => bad_input(format!("{}: {e}", file.display())),
        _ => (RUN_FAILED, e.to_string()),
    };
    let mut run = ScenarioRun::new(scenario, mcap.as_deref()).map_err(&failed)?;
    let target = match mode {
        ProgressMode::Auto => ProgressDrawTarget::stderr(),
        ProgressMode::Lines | ProgressMode::None => ProgressDrawTarget::hidden(),
    };
    let steps = run.run().model().n_steps();
    let mut progress = Progress::drawn_to(steps, &format!("{}", file.display()), target);
    let outcome = run
        .run_to_end(CHUNK, &mut progress, |p| {
            if mode == ProgressMode::Lines {
                eprintln!("step {}/{} t = {:.3} s", p.step, p.n_steps, p.time_s);
            }
            stop.load(Ordering::Relaxed) == 0
        })
        .and_then(|()| run.finish());
    drop(progress);
    let report = outcome.map_err(&failed)?;
    if let Some(dir) = &series {
        let dropper_x: Vec<f64> = report
            .droppers
            .as_ref()
            .map_or_else(Vec::new, |d| d.iter().map(|s| s.x_m).collect());
        dpcs::run::series_export::write_series(dir, &report.result, &dropper_x)
            .map_err(|e| (RUN_FAILED, format!("{}: {e}", dir.display())))?;
    }
    if json {
        let text =
            serde_json::to_string_pretty(&report).map_err(|e| (RUN_FAILED, e.to_string()))?;
        println!("{text}");
    } else {
        print_report(&report);
    }
    Ok(())
}

fn print_report(r: &RunReport) {
    println!(
        "{} at {} km/h: {} steps ({:.3} s simulated), {} DOFs, {:.2} s wall, {} unsettled steps",
        r.catenary, r.speed_kmh, r.steps, r.sim_s, r.dofs, r.wall_s, r.unsettled_steps
    );
    println!(
        "  {:<6} {:<12} {:>8} {:>7} {:>9} {:>9} {:>8} {:>8} {:>11} {:>8}",
        "panto",
        "name",
        "mean N",
        "σ N",
        "mean+3σ",
        "mean−3σ",
        "max N",
        "min N",
        "uplift mm",
        "loss %"
    );
    for p in &r.pantographs {
        let m = &p.metrics;
        println!(
            "  {:<6} {:<12} {:>8.2} {:>7.2} {:>9.2} {:>9.2} {:>8.2} {:>8.2} {:>11} {:>8.2}",
            p.label,
            p.name,
            m.mean,
            m.std,
            m.stat_max,
            m.stat_min,
            m.max,
            m.min,
            m.uplift_max_mm
                .map_or("-".to_string(), |u| format!("{u:.1}")),
            m.loss_pct
        );
    }
    for p in &r.pantographs {
        if let Some(pp) = &p.postprocess {
            print_postprocess(&p.label, pp);
        }
    }
    if let Some(d) = &r.droppers {
        print_droppers(d);
    }
    if let Some(c) = &r.control {
        for p in &c.pantographs {
            let rmse = p.estimation_rmse;
            println!(
                "  {:<6} controller {}, γ = {}, |u|max {:.1} N, {} of {} commands saturated, estimation RMSE y1 {:.2e} m, y1' {:.2e} m/s",
                p.label,
                p.design.controller.label(),
                if p.design.gamma.is_finite() { format!("{:.4}", p.design.gamma) } else { "- (explicit gain)".into() },
                p.u_max_abs_n,
                p.saturated_commands,
                p.commands,
                rmse[0],
                rmse[1]
            );
        }
        for w in &c.warnings {
            println!("  warning: {w}");
        }
    }
    if let Some(path) = &r.mcap {
        println!("  run log: {}", path.display());
    }
}

/// The dropper-force figures, summarised (each dropper's are in `--json`).
fn print_droppers(d: &[DropperForceStats]) {
    let slack: Vec<&DropperForceStats> = d.iter().filter(|s| s.slack_samples > 0).collect();
    let min = d.iter().min_by(|a, b| a.min_n.total_cmp(&b.min_n));
    let max = d.iter().max_by(|a, b| a.max_n.total_cmp(&b.max_n));
    if let (Some(lo), Some(hi)) = (min, max) {
        println!(
            "  droppers: force {:.1} N (x = {:.2} m) to {:.1} N (x = {:.2} m); {} of {} went slack, {} slack events in all",
            lo.min_n,
            lo.x_m,
            hi.max_n,
            hi.x_m,
            slack.len(),
            d.len(),
            slack.iter().map(|s| s.slack_events).sum::<usize>()
        );
    }
    if let Some(r) = d
        .iter()
        .max_by(|a, b| a.max_range_n.total_cmp(&b.max_range_n))
    {
        println!(
            "  droppers: {:.1} rainflow cycles in all; largest range {:.1} N (x = {:.2} m, {:.1} cycles there)",
            d.iter().map(|s| s.rainflow_cycles).sum::<f64>(),
            r.max_range_n,
            r.x_m,
            r.rainflow_cycles
        );
    }
}

/// The `[postprocess]` figures of one pantograph, summarised (the arrays are in `--json`).
fn print_postprocess(label: &str, pp: &PantographPostprocess) {
    let l = &pp.contact_loss;
    println!(
        "  {label:<6} filter {} Hz order {}; contact loss: {} events, {:.4} s total, longest {:.4} s, {:.3} % of time, {:.3} % of distance",
        pp.filter_cutoff_hz,
        pp.filter_order,
        l.count,
        l.total_duration_s,
        l.longest_duration_s,
        l.time_share_pct,
        l.distance_share_pct
    );
    for b in &pp.bands {
        println!(
            "  {label:<6} σ {:>6.2}–{:<6.2} Hz: {:.2} N",
            b.band.low_hz, b.band.high_hz, b.std
        );
    }
    if let Some(psd) = &pp.psd {
        println!(
            "  {label:<6} PSD: {} segments of {} samples, peak at {} Hz; span passing {:.3} Hz, dropper passing {:.3} Hz",
            psd.frequency.segments,
            psd.frequency.segment_len,
            psd.frequency
                .peak_hz()
                .map_or("-".to_string(), |f| format!("{f:.3}")),
            psd.span_passing_hz,
            psd.dropper_passing_hz
        );
    }
    for s in &pp.spans {
        println!(
            "  {label:<6} span {:>2} [{:.0}, {:.0}] m: mean {:.2} N, σ {:.2} N, max {:.2} N, min {:.2} N",
            s.span, s.x_start_m, s.x_end_m, s.mean, s.std, s.max, s.min
        );
    }
}
