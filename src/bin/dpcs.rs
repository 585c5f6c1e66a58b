//! The `dpcs` command line: run scenario files, validate against EN 50318, list presets.
//!
//! Exit codes: 0 ok, 1 the run failed (divergence, a validation statistic out of range, a write
//! error), 2 bad input (unreadable or invalid scenario, unknown key, value out of range),
//! 128 + the signal's number when SIGINT (130) or SIGTERM (143) stopped `dpcs run` — its run
//! log then stays readable as `*.partial.mcap`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use clap::{Parser, Subcommand, ValueEnum};
use dpcs::control_setup::design_scenario;
use dpcs::core::design_report::DesignReport;
use dpcs::core::metrics::DropperForceStats;
use dpcs::core::postprocess::PantographPostprocess;
use dpcs::core::{Model, Observer, State};
use dpcs::design::DesignError;
use dpcs::measured_trace::MeasuredTrace;
use dpcs::run::{RunError, RunReport, ScenarioRun};
use dpcs::scenario::{
    catenary_preset, pantograph_preset, Scenario, CATENARY_PRESETS, PANTOGRAPH_PRESETS,
};
use dpcs::series_export::write_finished;
use dpcs::validation::{en50318_case, en50318_catenary, en50318_table, EN50318_SPEEDS_KMH};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Double-pantograph–catenary simulation.
#[derive(Parser)]
#[command(name = "dpcs", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario file (.toml or .json) and print each pantograph's EN 50318 statistics.
    ///
    /// Every key has a default, so an empty file is a valid scenario: the default run (the
    /// Wuhan–Guangzhou catenary, two SSS400+ pantographs 150 m apart at 360 km/h). Values that
    /// cannot run (a step too long for the mesh, pantographs closer than an element, an output
    /// rate below 40 Hz, …) are refused before the run with exit code 2.
    Run {
        /// Scenario file.
        file: PathBuf,
        /// Write an MCAP run log here (overrides the scenario's `recording.mcap`). It must be a
        /// regular file or absent (a symbolic link is written through); the file appears when
        /// the run finishes (`NAME.partial.mcap` if it stops early).
        #[arg(long)]
        mcap: Option<PathBuf>,
        /// Print the report as JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Write the recorded series as CSV into this directory (created if absent):
        /// `pantographs.csv`, `supports.csv`, `droppers.csv` (with `[output] droppers = true`)
        /// and `positions.csv`; columns in `src/series_export.rs`.
        #[arg(long)]
        series: Option<PathBuf>,
        /// Progress on stderr: `auto` a bar when stderr is a terminal and nothing otherwise,
        /// `lines` one line per chunk of 256 steps (`step K/N t = T s`, for logs of batch jobs),
        /// `none` nothing.
        #[arg(long, value_enum, default_value_t = ProgressMode::Auto)]
        progress: ProgressMode,
    },
    /// Run a validation case and print pass/fail per statistic.
    Validate {
        /// Which case.
        case: ValidationCase,
        /// Print the results as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Design the scenario's controller ([control] section): print K and γ per pantograph.
    Design {
        /// Scenario file.
        file: PathBuf,
        /// Print the designs as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print the scenario catenary's static design report at the scenario speed: wave speeds,
    /// v/c (warning above 0.7), Doppler factor, reflection and amplification coefficients,
    /// passing frequencies, elasticity of the central span and its non-uniformity.
    Report {
        /// Scenario file.
        file: PathBuf,
        /// Print the report as JSON (elasticity profile included).
        #[arg(long)]
        json: bool,
    },
    /// Run a sweep file: a base scenario changed along axes of dotted scenario keys, every
    /// point on local threads, one row per point (the point, ok/error, wall time, each
    /// pantograph's EN 50318 statistics, and for controlled points |u|max, saturations and the
    /// SD reduction against the passive run). Keys and columns are those of Python's
    /// `dpcs.study`; the file's keys are documented in `src/sweep.rs`. Exit code 1 if any point
    /// failed (its row says why), 2 for a bad sweep file.
    Sweep {
        /// Sweep file (.toml).
        file: PathBuf,
        /// Write the table as CSV here (finished or absent).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print the table as JSON (one object per row) instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Run an assessment file: the base scenario at each listed speed (and second-pantograph
    /// spacing), every pantograph checked against the file's criteria (mean-force band,
    /// σ ≤ k·F_m, F_m − 3σ > limit, maximum force, uplift at the supports, contact loss), each
    /// with value, limit, margin and pass/fail. The file's keys are documented in
    /// `src/assess.rs` and `docs/assess.md`. Exit code 1 if a check failed or a run stopped, 2
    /// for a bad file.
    Assess {
        /// Assessment file (.toml).
        file: PathBuf,
        /// Write the checks as CSV here (finished or absent).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write `force_vs_speed.svg` and `uplift_envelope.svg` into this directory (created if
        /// absent).
        #[arg(long)]
        plots: Option<PathBuf>,
        /// Print the assessment as JSON (criteria, runs with statistics and uplift envelopes,
        /// checks, pass) instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Run a scenario and compare one pantograph's contact force with a measured trace (CSV,
    /// columns `position_m`, `force_n`): the trace resampled onto the pantograph's positions,
    /// low-passed as the statistics are, statistic by statistic over the same section passage
    /// (`src/measured_trace.rs`, `docs/measured-trace.md`). Exit code 2 for a bad scenario or
    /// trace file (naming the row and column).
    Compare {
        /// Scenario file.
        file: PathBuf,
        /// Measured trace (.csv).
        trace: PathBuf,
        /// Which pantograph (0 leads).
        #[arg(long, default_value_t = 0)]
        pantograph: usize,
        /// Print the comparison as JSON (statistics and both filtered forces over the section).
        #[arg(long)]
        json: bool,
    },
    /// List the catenary and pantograph presets with their provenance.
    Presets,
}

#[derive(Clone, Copy, ValueEnum)]
enum ValidationCase {
    /// EN 50318:2002 reference case at 250 and 300 km/h.
    En50318,
}

/// Exit code of bad input.
const BAD_INPUT: u8 = 2;
/// Exit code of a failed run.
const RUN_FAILED: u8 = 1;

/// How `dpcs run` shows its progress.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ProgressMode {
    /// A bar when stderr is a terminal, nothing otherwise.
    Auto,
    /// One line per chunk on stderr.
    Lines,
    /// Nothing.
    None,
}

/// A progress bar over the steps, drawn only when stderr is a terminal.
struct Progress(ProgressBar);

impl Progress {
    fn new(steps: u64, label: &str) -> Self {
        Self::drawn_to(steps, label, ProgressDrawTarget::stderr())
    }

    fn drawn_to(steps: u64, label: &str, target: ProgressDrawTarget) -> Self {
        let bar = ProgressBar::with_draw_target(Some(steps), target);
        if let Ok(style) =
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} steps, eta {eta}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(label.to_string());
        Self(bar)
    }
}

impl Observer for Progress {
    fn observe(&mut self, _: &Model, state: &State) {
        // Updating every step is cheap (indicatif rate-limits drawing), but not free.
        if state.step.is_multiple_of(64) {
            self.0.set_position(state.step);
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

fn main() -> ExitCode {
    // A closed pipe ends the program quietly, as other command-line tools (`dpcs presets |
    // head`): Rust ignores SIGPIPE and its print macros would panic on the write error instead.
    // SAFETY: restores the default disposition before any thread or handler exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Run {
            file,
            mcap,
            json,
            series,
            progress,
        } => run(file, mcap, json, series, progress),
        Command::Validate { case, json } => validate(case, json),
        Command::Design { file, json } => design(file, json),
        Command::Report { file, json } => report(file, json),
        Command::Sweep { file, csv, json } => sweep(file, csv, json),
        Command::Assess {
            file,
            csv,
            plots,
            json,
        } => assess(file, csv, plots, json),
        Command::Compare {
            file,
            trace,
            pantograph,
            json,
        } => compare(file, trace, pantograph, json),
        Command::Presets => presets(),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("dpcs: {message}");
            ExitCode::from(code)
        }
    }
}

type Failure = (u8, String);

fn bad_input(e: impl std::fmt::Display) -> Failure {
    (BAD_INPUT, e.to_string())
}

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

fn run(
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
        dpcs::series_export::write_series(dir, &report.result, &dropper_x)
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

fn compare(file: PathBuf, trace: PathBuf, pantograph: usize, json: bool) -> Result<(), Failure> {
    let scenario = Scenario::from_file(&file).map_err(bad_input)?;
    let measured = MeasuredTrace::read(&trace).map_err(bad_input)?;
    let report = dpcs::run::run_quiet(&scenario, None).map_err(|e| {
        if e.is_bad_input() {
            bad_input(format!("{}: {e}", file.display()))
        } else {
            (RUN_FAILED, e.to_string())
        }
    })?;
    let c = dpcs::measured_trace::compare_run(&scenario, &report, pantograph, &measured)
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

fn validate(case: ValidationCase, json: bool) -> Result<(), Failure> {
    match case {
        ValidationCase::En50318 => {
            let catenary = en50318_catenary().map_err(|e| (RUN_FAILED, e.to_string()))?;
            let mut cases = Vec::new();
            for speed in EN50318_SPEEDS_KMH {
                let mut progress = Progress::new(0, &format!("EN 50318 at {speed} km/h"));
                let mut sized = SizedProgress(&mut progress, false);
                let c = en50318_case(&catenary, speed, &mut sized)
                    .map_err(|e| (RUN_FAILED, e.to_string()))?;
                drop(progress);
                if !json {
                    print!("{}", en50318_table(&c));
                }
                cases.push(c);
            }
            let all = cases.iter().all(|c| c.pass.all());
            if json {
                let text = serde_json::to_string_pretty(&cases)
                    .map_err(|e| (RUN_FAILED, e.to_string()))?;
                println!("{text}");
            }
            if all {
                Ok(())
            } else {
                Err((
                    RUN_FAILED,
                    "EN 50318: some statistics are outside the acceptance ranges".into(),
                ))
            }
        }
    }
}

/// Sets the bar's length from the model on the first call (the case builds its own model).
struct SizedProgress<'a>(&'a mut Progress, bool);

impl Observer for SizedProgress<'_> {
    fn observe(&mut self, model: &Model, state: &State) {
        if !self.1 {
            self.0 .0.set_length(model.n_steps());
            self.1 = true;
        }
        self.0.observe(model, state);
    }
}

fn design(file: PathBuf, json: bool) -> Result<(), Failure> {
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

fn sweep(file: PathBuf, csv: Option<PathBuf>, json: bool) -> Result<(), Failure> {
    use dpcs::sweep::{run_sweep, to_csv, to_json, SweepFile};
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

fn assess(
    file: PathBuf,
    csv: Option<PathBuf>,
    plots: Option<PathBuf>,
    json: bool,
) -> Result<(), Failure> {
    use dpcs::assess::{assess, AssessFile};
    use dpcs::assess_plot::{force_vs_speed_svg, uplift_envelope_svg};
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
        let plot_failed = |e: dpcs::assess_plot::PlotError| (RUN_FAILED, e.to_string());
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

fn report(file: PathBuf, json: bool) -> Result<(), Failure> {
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

fn presets() -> Result<(), Failure> {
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
