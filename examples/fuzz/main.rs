//! Mutation fuzzer of the scenario parser and validator (TOML and JSON, `[control]` included) and
//! of the LMI builder's input checks, on the stable toolchain: no simulation, no solve.
//!
//! ```text
//! cargo run --release --example fuzz -- --iterations 1000000 [--seed 1] [--json]
//! ```
//!
//! Prints the inputs tried, the count per outcome kind (accepted, or the typed error with the key
//! it names), the slowest input's time, and any panic with its input; exits 1 on a panic or an
//! error that does not name a scenario key. `tests/fuzz_ci.rs` runs the same harness on 2·10⁴
//! inputs.

mod harness;

use std::path::PathBuf;
use std::time::Instant;

fn main() -> std::process::ExitCode {
    let mut iterations: u64 = 100_000;
    let mut seed: u64 = 1;
    let mut json = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = |args: &mut dyn Iterator<Item = String>| -> Option<u64> {
            args.next().and_then(|v| v.parse().ok())
        };
        match a.as_str() {
            "--iterations" => match value(&mut args) {
                Some(n) => iterations = n,
                None => return usage("--iterations needs a count"),
            },
            "--seed" => match value(&mut args) {
                Some(n) => seed = n,
                None => return usage("--seed needs a number"),
            },
            "--json" => json = true,
            other => return usage(&format!("unknown argument {other}")),
        }
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/scenarios");
    let seeds = match harness::load_seeds(&dir) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fuzz: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    let t0 = Instant::now();
    let tally = harness::fuzz(&seeds, iterations, seed, &mut |done, t| {
        if done % 100_000 == 0 {
            eprintln!(
                "{done} inputs, {:.1} s, {} panics",
                t0.elapsed().as_secs_f64(),
                t.panic_count()
            );
        }
    });
    let wall = t0.elapsed().as_secs_f64();
    if json {
        let v = serde_json::json!({
            "inputs": tally.inputs,
            "seed": seed,
            "wall_s": wall,
            "slowest_s": tally.slowest.0,
            "panics": tally.panic_count(),
            "unnamed": tally.unnamed.len(),
            "kinds": tally.kinds,
        });
        println!("{v:#}");
    } else {
        println!(
            "{} inputs (seed {seed}) in {wall:.1} s; slowest input {:.2e} s; {} scenarios and {} LMI inputs accepted",
            tally.inputs,
            tally.slowest.0,
            tally.count("scenario accepted"),
            tally.count("lmi accepted")
        );
        for (kind, n) in &tally.kinds {
            println!("{n:>9}  {kind}");
        }
    }
    for (kind, input) in &tally.panics {
        eprintln!("--- {kind}\n{input}");
    }
    for (kind, input) in &tally.unnamed {
        eprintln!("--- key is not a scenario key: {kind}\n{input}");
    }
    if tally.panic_count() > 0 || !tally.unnamed.is_empty() {
        std::process::ExitCode::from(1)
    } else {
        std::process::ExitCode::SUCCESS
    }
}

fn usage(message: &str) -> std::process::ExitCode {
    eprintln!("fuzz: {message}\nusage: fuzz [--iterations N] [--seed S] [--json]");
    std::process::ExitCode::from(2)
}
