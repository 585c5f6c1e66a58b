//! What recording an MCAP run log at 1 kHz costs: the default double-pantograph scenario
//! (dt = 1 ms, every step recorded), passive and in closed loop, each run with and without a log,
//! alternating, `--repeats N` times (default 3); the minimum of each is reported.
//!
//! `wall_s` is the stepping loop (recording included, file creation and the final summary, fsync
//! and rename excluded); `total_s` is the whole `run_quiet` call (model build, loop set-up,
//! stepping, statistics, finishing the file); `cpu_s` is the process CPU time (user + system,
//! from `/proc/self/stat`, Linux only) of that call — the figure to trust on a shared machine,
//! where wall times carry other processes' load. The closed loop uses an explicit gain (Controller I
//! designed once up front) so no LMI solve enters the timings.
//!
//! ```sh
//! cargo run --release --example record_overhead [-- --repeats 5] [-- --json]
//! ```

use std::time::Instant;

use dpcs::run::control_setup::design_scenario;
use dpcs::run::run_quiet;
use dpcs::scenario::control::{ControlSection, ControllerKind};
use dpcs::scenario::Scenario;
use serde::Serialize;

#[derive(Debug, Serialize)]
struct Case {
    case: &'static str,
    steps: u64,
    messages_per_step: usize,
    plain_wall_s: f64,
    logged_wall_s: f64,
    plain_total_s: f64,
    logged_total_s: f64,
    /// Overhead of the stepping loop [%].
    wall_overhead_pct: f64,
    /// Overhead of the whole run [%].
    total_overhead_pct: f64,
    plain_cpu_s: f64,
    logged_cpu_s: f64,
    /// Overhead of the whole run in CPU time [%].
    cpu_overhead_pct: f64,
    file_bytes: u64,
}

/// Process CPU time, user + system [s] (NaN where `/proc/self/stat` is unavailable).
fn cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // USER_HZ is 100 on every Linux configuration in use.
    (ticks(11) + ticks(12)) / 100.0
}

fn measure(
    case: &'static str,
    scenario: &Scenario,
    repeats: usize,
    messages_per_step: usize,
) -> Result<Case, Box<dyn std::error::Error>> {
    let dir = std::env::temp_dir().join(format!("dpcs-overhead-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("run.mcap");
    let (mut plain, mut logged) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::INFINITY, f64::INFINITY),
    );
    let (mut plain_cpu, mut logged_cpu) = (f64::INFINITY, f64::INFINITY);
    let (mut steps, mut bytes) = (0, 0);
    for _ in 0..repeats {
        let (t, c) = (Instant::now(), cpu_s());
        let r = run_quiet(scenario, None)?;
        plain_cpu = plain_cpu.min(cpu_s() - c);
        plain = (
            plain.0.min(r.wall_s),
            plain.1.min(t.elapsed().as_secs_f64()),
        );
        let (t, c) = (Instant::now(), cpu_s());
        let r = run_quiet(scenario, Some(&path))?;
        logged_cpu = logged_cpu.min(cpu_s() - c);
        logged = (
            logged.0.min(r.wall_s),
            logged.1.min(t.elapsed().as_secs_f64()),
        );
        steps = r.steps;
        bytes = std::fs::metadata(&path)?.len();
    }
    std::fs::remove_dir_all(&dir)?;
    Ok(Case {
        case,
        steps,
        messages_per_step,
        plain_wall_s: plain.0,
        logged_wall_s: logged.0,
        plain_total_s: plain.1,
        logged_total_s: logged.1,
        wall_overhead_pct: 100.0 * (logged.0 / plain.0 - 1.0),
        total_overhead_pct: 100.0 * (logged.1 / plain.1 - 1.0),
        plain_cpu_s: plain_cpu,
        logged_cpu_s: logged_cpu,
        cpu_overhead_pct: 100.0 * (logged_cpu / plain_cpu - 1.0),
        file_bytes: bytes,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let json = args.iter().any(|a| a == "--json");
    let repeats = match args.iter().position(|a| a == "--repeats") {
        Some(i) => args
            .get(i + 1)
            .ok_or("--repeats needs a number")?
            .parse::<usize>()?,
        None => 3,
    }
    .max(1);

    let passive = Scenario::default();
    let mut controlled = Scenario {
        control: Some(ControlSection {
            controller: ControllerKind::I,
            ..ControlSection::default()
        }),
        ..Scenario::default()
    };
    let gain = design_scenario(&controlled)?[0].design.gain;
    if let Some(c) = controlled.control.as_mut() {
        c.gain = Some(gain);
    }
    // Per step: contact force, state per pantograph and the uplift; the loop adds estimate,
    // measurement and control per pantograph.
    let cases = vec![
        measure("passive", &passive, repeats, 5)?,
        measure("closed loop", &controlled, repeats, 11)?,
    ];
    if json {
        println!("{}", serde_json::to_string_pretty(&cases)?);
        return Ok(());
    }
    println!(
        "{:<12} {:>6} {:>4} {:>8} {:>8} {:>7} {:>8} {:>8} {:>7} {:>7} {:>7} {:>6} {:>6}",
        "case",
        "steps",
        "msg",
        "wall s",
        "+log s",
        "wall %",
        "total s",
        "+log s",
        "total %",
        "cpu s",
        "+log s",
        "cpu %",
        "MB"
    );
    for c in &cases {
        println!(
            "{:<12} {:>6} {:>4} {:>8.3} {:>8.3} {:>7.1} {:>8.3} {:>8.3} {:>7.1} {:>7.2} {:>7.2} {:>6.1} {:>6.2}",
            c.case,
            c.steps,
            c.messages_per_step,
            c.plain_wall_s,
            c.logged_wall_s,
            c.wall_overhead_pct,
            c.plain_total_s,
            c.logged_total_s,
            c.total_overhead_pct,
            c.plain_cpu_s,
            c.logged_cpu_s,
            c.cpu_overhead_pct,
            c.file_bytes as f64 / 1e6
        );
    }
    Ok(())
}
