//! `dpcs assess FILE` (`dpcs::study::assess`): the checks equal the criteria applied to the same
//! scenarios run directly, the uplift envelope bounds every pantograph's uplift, a criterion
//! built to pass passes and one built to fail fails on a real run, failures are kept, the CSV
//! and the plots are written, and the command line's exit codes.

mod common;

use std::process::Command;

use common::{small_scenario, temp_dir};
use dpcs::run::run_quiet;
use dpcs::scenario::Scenario;
use dpcs::study::assess::{assess, AssessFile, Criteria, Criterion};

fn file_of(speeds: &[f64], spacings: &[f64], criteria: Criteria) -> AssessFile {
    AssessFile {
        base: None,
        speeds_kmh: speeds.to_vec(),
        spacings_m: spacings.to_vec(),
        workers: Some(2),
        criteria,
    }
}

#[test]
fn checks_are_the_criteria_on_the_runs_statistics() {
    let base = small_scenario();
    // Limits picked around the direct run's own statistics so that at each speed some checks
    // pass and some fail by a known margin.
    let mut at_250 = base.clone();
    at_250.speed_kmh = 250.0;
    let direct = run_quiet(&at_250, None).expect("direct run");
    let m0 = direct.pantographs[0].metrics;
    let criteria = Criteria {
        mean_force_lower_n: Some(vec![m0.mean - 5.0]),
        mean_force_upper_n: Some(vec![m0.mean - 1.0]),
        std_ratio_max: Some(0.3),
        stat_min_above_n: Some(0.0),
        max_force_n: Some(m0.max + 10.0),
        uplift_max_mm: Some(m0.uplift_max_mm.expect("uplift recorded") - 0.5),
        loss_pct_max: Some(1.0),
    };
    let spec = file_of(&[250.0, 270.0], &[], criteria.clone());
    spec.validate().expect("valid file");
    let a = assess(&spec, &base, &|_, _| {});
    assert_eq!(a.points.len(), 2);
    assert!(a.points.iter().all(|p| p.ok), "{:?}", a.points);
    // 2 speeds × 2 pantographs × 7 criteria.
    assert_eq!(a.checks.len(), 28);
    assert!(!a.pass);

    for (point, speed) in a.points.iter().zip([250.0, 270.0]) {
        let mut s = base.clone();
        s.speed_kmh = speed;
        let r = run_quiet(&s, None).expect("direct run");
        for (p, pan) in r.pantographs.iter().enumerate() {
            assert_eq!(
                point.metrics[p], pan.metrics,
                "{speed} km/h, pantograph {p}"
            );
            let expected = criteria.check(speed, &pan.metrics);
            let got: Vec<_> = a
                .checks
                .iter()
                .filter(|c| c.speed_kmh == speed && c.pantograph == p)
                .map(|c| (c.criterion, c.value, c.limit, c.margin, c.pass))
                .collect();
            assert_eq!(got, expected, "{speed} km/h, pantograph {p}");
            // The envelope covers both pantographs' windows: its peak bounds each one's uplift.
            let env = point.uplift_envelope.as_ref().expect("envelope");
            let peak = env.peak().0;
            let own = pan.metrics.uplift_max_mm.expect("uplift");
            assert!(peak >= own - 1e-12, "peak {peak} < pantograph {p}'s {own}");
        }
    }
    // At 250 km/h the leading pantograph fails exactly the checks its limits were set to fail.
    let lp_250: Vec<(Criterion, bool)> = a
        .checks
        .iter()
        .filter(|c| c.speed_kmh == 250.0 && c.pantograph == 0)
        .map(|c| (c.criterion, c.pass))
        .collect();
    for (c, pass) in lp_250 {
        let expected = !matches!(c, Criterion::MeanForceUpper | Criterion::UpliftMax);
        assert_eq!(pass, expected, "{c:?}");
    }
    let upper = a
        .checks
        .iter()
        .find(|c| {
            c.speed_kmh == 250.0 && c.pantograph == 0 && c.criterion == Criterion::MeanForceUpper
        })
        .expect("checked");
    assert!((upper.margin + 1.0).abs() < 1e-9, "{upper:?}");

    // CSV: a header and one line per check.
    let csv = a.to_csv();
    assert_eq!(csv.lines().count(), 1 + 28);
    assert!(csv.starts_with(
        "speed_kmh,spacing_m,pantograph,criterion,value,limit,margin,unit,pass,error\n"
    ));
}

#[test]
fn a_run_that_fails_is_kept_and_fails_the_assessment() {
    let mut base = small_scenario();
    // A step too long for the mesh at any speed is refused when the run is built.
    base.integrator.dt_s = 0.05;
    let spec = file_of(
        &[250.0],
        &[],
        Criteria {
            std_ratio_max: Some(0.3),
            ..Criteria::default()
        },
    );
    let a = assess(&spec, &base, &|_, _| {});
    assert_eq!(a.points.len(), 1);
    assert!(
        !a.points[0].ok && a.points[0].error.is_some(),
        "{:?}",
        a.points
    );
    assert!(a.checks.is_empty() && !a.pass);
    let csv = a.to_csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 2, "{csv}");
    assert!(lines[1].starts_with("250,,,run,,,,,False,"), "{csv}");
}

#[test]
fn spacings_set_the_second_pantographs_offset() {
    let base = small_scenario();
    let spec = file_of(
        &[250.0],
        &[40.0, 60.0],
        Criteria {
            stat_min_above_n: Some(0.0),
            ..Criteria::default()
        },
    );
    let points = spec.points();
    assert_eq!(points, vec![(250.0, Some(40.0)), (250.0, Some(60.0))]);
    let a = assess(&spec, &base, &|_, _| {});
    for (p, spacing) in a.points.iter().zip([40.0, 60.0]) {
        let mut s = base.clone();
        s.speed_kmh = 250.0;
        s.pantographs[1].offset_m = spacing;
        let r = run_quiet(&s, None).expect("direct run");
        assert_eq!(p.spacing_m, Some(spacing));
        assert_eq!(p.metrics[1], r.pantographs[1].metrics, "spacing {spacing}");
    }
    // A single-pantograph base refuses spacings, naming the key.
    let mut single = Scenario::default();
    single.pantographs.truncate(1);
    let dir = temp_dir("assess-single");
    std::fs::write(dir.join("one.json"), single.to_json()).unwrap();
    let mut spec = spec.clone();
    spec.base = Some("one.json".into());
    let err = spec.base_scenario(&dir).unwrap_err();
    assert!(err.to_string().starts_with("spacings_m:"), "{err}");
}

#[test]
fn the_command_line_writes_the_table_and_plots_and_says_pass_or_fail() {
    let dir = temp_dir("assess-cli");
    std::fs::write(dir.join("base.json"), small_scenario().to_json()).unwrap();
    let write = |name: &str, criteria: &str| {
        let path = dir.join(name);
        std::fs::write(
            &path,
            format!("base = \"base.json\"\nspeeds_kmh = [250.0]\nworkers = 1\n\n[criteria]\n{criteria}\n"),
        )
        .unwrap();
        path
    };
    let run = |path: &std::path::Path, extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_dpcs"))
            .arg("assess")
            .arg(path)
            .args(extra)
            .output()
            .unwrap()
    };
    // σ ≤ 0.9 F_m and F_m − 3σ > −1 kN hold on any sane run; F_m ≤ 1 N on none.
    let pass = write(
        "pass.toml",
        "std_ratio_max = 0.9\nstat_min_above_n = -1000.0",
    );
    let csv = dir.join("checks.csv");
    let plots = dir.join("plots");
    let out = run(
        &pass,
        &[
            "--csv",
            csv.to_str().unwrap(),
            "--plots",
            plots.to_str().unwrap(),
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("assessment: pass"));
    let table = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(table.lines().count(), 1 + 2 * 2);
    for svg in ["force_vs_speed.svg", "uplift_envelope.svg"] {
        let text = std::fs::read_to_string(plots.join(svg)).unwrap();
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{svg}"
        );
    }

    let fail = write("fail.toml", "mean_force_upper_n = [1.0]");
    let out = run(&fail, &["--json"]);
    assert_eq!(out.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["pass"], serde_json::Value::Bool(false));
    assert_eq!(doc["checks"].as_array().map(Vec::len), Some(2));
    assert!(doc["checks"][0]["margin"].as_f64().unwrap() < 0.0);

    let bad = write("bad.toml", "std_ratio_max = -0.3");
    let out = run(&bad, &[]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("criteria.std_ratio_max"), "{err}");
    let unknown = write("unknown.toml", "sigma_max = 0.3");
    let out = run(&unknown, &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("sigma_max"));
}
