//! Every way into a run gives the numbers of the one engine: the CLI, the seed's cases and the
//! core's `simulate` against a `Run`/`ScenarioRun` of the same input, compared to 1e-12 relative
//! (they share the engine, so in practice bit for bit). Python's `Simulation` is compared in
//! `python/tests/test_control.py`, the sweep rows in `tests/sweep.rs`, the assessment in
//! `tests/assess.rs`.

mod common;

use std::process::Command;

use dpcs::core::metrics::En50318Metrics;
use dpcs::core::pantograph::PantographParams;
use dpcs::core::{simulate, Model, NoObserver};
use dpcs::run::cases::{run_passage, Passage};
use dpcs::run::{build_model, run_quiet, Run};
use serde_json::Value;

/// `|a − b| ≤ 1e-12 · max(|a|, |b|, 1)`.
fn close(what: &str, a: f64, b: f64) {
    let scale = a.abs().max(b.abs()).max(1.0);
    assert!(
        (a - b).abs() <= 1e-12 * scale,
        "{what}: {a} vs {b} (relative {:.2e})",
        (a - b).abs() / scale
    );
}

fn same_metrics(tag: &str, a: &En50318Metrics, b: &En50318Metrics) {
    close(&format!("{tag} mean"), a.mean, b.mean);
    close(&format!("{tag} std"), a.std, b.std);
    close(&format!("{tag} max"), a.max, b.max);
    close(&format!("{tag} min"), a.min, b.min);
    close(&format!("{tag} stat_max"), a.stat_max, b.stat_max);
    close(&format!("{tag} stat_min"), a.stat_min, b.stat_min);
    close(&format!("{tag} loss"), a.loss_pct, b.loss_pct);
    match (a.uplift_max_mm, b.uplift_max_mm) {
        (Some(x), Some(y)) => close(&format!("{tag} uplift"), x, y),
        (x, y) => assert_eq!(x, y, "{tag} uplift"),
    }
}

#[test]
fn the_command_line_reports_the_numbers_of_the_library_run() {
    for (tag, scenario) in [
        ("passive", common::small_scenario()),
        ("controlled", common::small_controlled_scenario()),
    ] {
        let dir = common::temp_dir(&format!("entry-{tag}"));
        let file = dir.join("scenario.json");
        std::fs::write(&file, serde_json::to_string(&scenario).unwrap()).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_dpcs"))
            .arg("run")
            .arg(&file)
            .arg("--json")
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cli: Value = serde_json::from_slice(&out.stdout).unwrap();
        let lib = run_quiet(&scenario, None).unwrap();
        assert_eq!(cli["steps"].as_u64(), Some(lib.steps));
        for (p, rep) in lib.pantographs.iter().enumerate() {
            let m: En50318Metrics =
                serde_json::from_value(cli["pantographs"][p]["metrics"].clone()).unwrap();
            same_metrics(&format!("{tag} pantograph {p}"), &m, &rep.metrics);
        }
        if let Some(c) = &lib.control {
            for (p, l) in c.pantographs.iter().enumerate() {
                let u = cli["control"]["pantographs"][p]["u_max_abs_n"]
                    .as_f64()
                    .unwrap();
                close(&format!("{tag} |u|max {p}"), u, l.u_max_abs_n);
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn the_seed_cases_runner_gives_the_scenario_runs_numbers() {
    // `cases::run_passage` (the paper example, the studies) on the catenary the scenario builds,
    // with the scenario's speed, pantographs and section: the same plant and the same passage.
    let scenario = common::small_scenario();
    let built = scenario.build().unwrap();
    let passage = Passage {
        speed_kmh: scenario.speed_kmh,
        plant: PantographParams::sss400plus(),
        nominal: PantographParams::sss400plus(),
        analysed_spans: scenario.passage.analysed_spans,
        offsets_m: scenario.pantographs.iter().map(|p| p.offset_m).collect(),
        control: None,
        collector_redraw: None,
    };
    let case = run_passage(&built.catenary, &passage).unwrap();
    let lib = run_quiet(&scenario, None).unwrap();
    for (p, (f, rep)) in case.force.iter().zip(&lib.pantographs).enumerate() {
        let m = &rep.metrics;
        close(&format!("case mean {p}"), f.mean, m.mean);
        close(&format!("case std {p}"), f.std, m.std);
        close(&format!("case max {p}"), f.max, m.max);
        close(&format!("case min {p}"), f.min, m.min);
        close(&format!("case loss {p}"), f.loss_pct, m.loss_pct);
    }
}

#[test]
fn the_core_simulate_records_what_a_run_records() {
    // `simulate` (the double_pantograph and convergence examples) and `Run` step the same model.
    let model: Model = build_model(&common::small_scenario().build().unwrap()).unwrap();
    let direct = simulate(&model).unwrap();
    let mut run = Run::new(model, None, None);
    run.advance(u64::MAX, &mut NoObserver).unwrap();
    let res = run.result();
    assert_eq!(res.time.len(), direct.time.len());
    for (a, b) in res.pantographs.iter().zip(&direct.pantographs) {
        assert_eq!(a.contact_force.len(), b.contact_force.len());
        for (x, y) in a.contact_force.iter().zip(&b.contact_force) {
            close("contact force", *x, *y);
        }
    }
}
