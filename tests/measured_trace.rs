//! A measured contact-force trace against a simulated run (`dpcs::study::measured_trace`): a trace
//! made of the run's own unfiltered force compares equal; a shifted and a scaled one give the
//! known differences (the filter is linear with unit gain at DC); a trace that misses the
//! section and bad files are refused naming the row and the column.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use common::{small_scenario, temp_dir};
use dpcs::run::{run_quiet, RunReport};
use dpcs::scenario::Scenario;
use dpcs::study::measured_trace::{compare_run, MeasuredTrace, TraceComparison};

/// Writes `(x, f(force))` of pantograph `p` of `r` for the samples `keep` selects.
fn write_trace(
    dir: &Path,
    name: &str,
    r: &RunReport,
    p: usize,
    f: impl Fn(f64) -> f64,
    keep: impl Fn(f64) -> bool,
) -> PathBuf {
    let tr = &r.result.pantographs[p];
    let mut text = String::from("position_m,force_n\n");
    for (&x, &force) in tr.x.iter().zip(&tr.contact_force) {
        if keep(x) {
            // Shortest round-trip form: the file holds the record's numbers bit for bit.
            writeln!(text, "{x},{}", f(force)).unwrap();
        }
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn stat(c: &TraceComparison, name: &str) -> (f64, f64, f64) {
    let s = c
        .statistics
        .iter()
        .find(|s| s.statistic == name)
        .unwrap_or_else(|| panic!("no {name}"));
    (s.simulated, s.measured, s.difference)
}

#[test]
fn own_shifted_and_scaled_traces_compare_as_expected() {
    let dir = temp_dir("measured");
    let s: Scenario = small_scenario();
    let r = run_quiet(&s, None).unwrap();
    for p in 0..2 {
        let own = write_trace(&dir, "own.csv", &r, p, |f| f, |_| true);
        let c = compare_run(&s, &r, p, &MeasuredTrace::read(&own).unwrap()).unwrap();
        // The simulated column is the report's statistics.
        let m = &r.pantographs[p].metrics;
        for (name, v) in [
            ("mean", m.mean),
            ("std", m.std),
            ("max", m.max),
            ("min", m.min),
            ("stat_max", m.stat_max),
            ("stat_min", m.stat_min),
            ("loss_pct", m.loss_pct),
        ] {
            let (sim, meas, diff) = stat(&c, name);
            assert_eq!(sim, v, "{name}");
            assert!(diff.abs() < 1e-9, "pantograph {p} {name}: {sim} vs {meas}");
        }
        let worst = c
            .simulated_n
            .iter()
            .zip(&c.measured_n)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("pantograph {p}: own trace, largest filtered difference {worst:e} N");
        assert!(worst < 1e-9);
        assert_eq!(c.position_m.len(), c.simulated_n.len());

        // +10 N: every force statistic moves by 10 N, σ stays (unit DC gain, linear filter).
        let shifted = write_trace(&dir, "shift.csv", &r, p, |f| f + 10.0, |_| true);
        let c = compare_run(&s, &r, p, &MeasuredTrace::read(&shifted).unwrap()).unwrap();
        for name in ["mean", "max", "min", "stat_max", "stat_min"] {
            let (_, _, d) = stat(&c, name);
            assert!((d - 10.0).abs() < 1e-8, "{name}: {d}");
        }
        assert!(stat(&c, "std").2.abs() < 1e-8);
        // ×1.2: every force statistic scales, the difference is 0.2 × the simulated value.
        let scaled = write_trace(&dir, "scale.csv", &r, p, |f| 1.2 * f, |_| true);
        let c = compare_run(&s, &r, p, &MeasuredTrace::read(&scaled).unwrap()).unwrap();
        for name in ["mean", "std", "max", "min", "stat_max", "stat_min"] {
            let (sim, _, d) = stat(&c, name);
            assert!(
                (d - 0.2 * sim).abs() < 1e-9 * sim.abs().max(1.0),
                "{name}: {d} vs {sim}"
            );
        }
        // Loss of contact counts F ≤ 0: unchanged by a positive scale.
        assert_eq!(stat(&c, "loss_pct").2, 0.0);
    }
}

#[test]
fn a_trace_must_cover_the_section_and_bad_files_name_row_and_column() {
    let dir = temp_dir("measured-bad");
    let s = small_scenario();
    let r = run_quiet(&s, None).unwrap();
    let (xa, _) = r.section_m;
    let short = write_trace(&dir, "short.csv", &r, 0, |f| f, |x| x > xa + 10.0);
    let err = compare_run(&s, &r, 0, &MeasuredTrace::read(&short).unwrap()).unwrap_err();
    assert_eq!(err.field(), "trace");
    assert!(err.to_string().contains("must cover"), "{err}");
    let err = compare_run(&s, &r, 5, &MeasuredTrace::read(&short).unwrap()).unwrap_err();
    assert_eq!(err.field(), "pantograph");

    let cases = [
        (
            "position_m,force_n\n1,150\n2,x\n",
            "row 2 (line 3), column force_n",
        ),
        (
            "position_m,force_n\n1,150\n1,151\n",
            "row 2 (line 3), column position_m",
        ),
        (
            "position_m,force_n\n1,150\n,151\n",
            "row 2 (line 3), column position_m",
        ),
        (
            "position_m,force\n1,150\n",
            "header: unknown column 'force'",
        ),
        ("position_m\n1\n", "header: missing column 'force_n'"),
        ("position_m,force_n\n1,150\n2\n", "row 2 (line 3)"),
        ("position_m,force_n\n1,150\n", "at least 2 rows"),
    ];
    for (i, (body, place)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{i}.csv"));
        std::fs::write(&path, body).unwrap();
        let err = MeasuredTrace::read(&path).unwrap_err();
        assert_eq!(err.field(), "trace");
        let msg = err.to_string();
        println!("{msg}");
        assert!(
            msg.contains(place) && msg.contains(&format!("bad{i}.csv")),
            "{msg}"
        );
    }
}
