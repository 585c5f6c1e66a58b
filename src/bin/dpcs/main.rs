//! The `dpcs` command line: run scenario files, validate against EN 50318, list presets.
//!
//! Exit codes: 0 ok, 1 the run failed (divergence, a validation statistic out of range, a write
//! error), 2 bad input (unreadable or invalid scenario, unknown key, value out of range),
//! 128 + the signal's number when SIGINT (130) or SIGTERM (143) stopped `dpcs run` — its run
//! log then stays readable as `*.partial.mcap`.
//!
//! One module per subcommand: `run` (with its table printing), `validate`, `design`, `report`,
//! `sweep`, `assess`, `compare` and `presets`; `progress` holds the progress bar they share.

mod assess;
mod compare;
mod design;
mod presets;
mod progress;
mod report;
mod run;
mod sweep;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use progress::ProgressMode;
use validate::ValidationCase;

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
        /// and `positions.csv`; columns in `src/run/series_export.rs`.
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
    /// `dpcs.study`; the file's keys are documented in `src/study/sweep.rs`. Exit code 1 if any point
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
    /// `src/study/assess.rs` and `docs/assess.md`. Exit code 1 if a check failed or a run stopped, 2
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
    /// (`src/study/measured_trace.rs`, `docs/measured-trace.md`). Exit code 2 for a bad scenario or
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

/// Exit code of bad input.
pub(crate) const BAD_INPUT: u8 = 2;
/// Exit code of a failed run.
pub(crate) const RUN_FAILED: u8 = 1;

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
        } => run::run(file, mcap, json, series, progress),
        Command::Validate { case, json } => validate::validate(case, json),
        Command::Design { file, json } => design::design(file, json),
        Command::Report { file, json } => report::report(file, json),
        Command::Sweep { file, csv, json } => sweep::sweep(file, csv, json),
        Command::Assess {
            file,
            csv,
            plots,
            json,
        } => assess::assess(file, csv, plots, json),
        Command::Compare {
            file,
            trace,
            pantograph,
            json,
        } => compare::compare(file, trace, pantograph, json),
        Command::Presets => presets::presets(),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("dpcs: {message}");
            ExitCode::from(code)
        }
    }
}

pub(crate) type Failure = (u8, String);

pub(crate) fn bad_input(e: impl std::fmt::Display) -> Failure {
    (BAD_INPUT, e.to_string())
}
