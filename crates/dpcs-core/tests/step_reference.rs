//! Regression of the step against stored traces from the code before the step's speed work
//! (main at 3fe68e8): the contact forces of both pantographs at every step and the number of
//! slack droppers, on the default double-pantograph model, must agree to 1e-9 of the force
//! scale (counts exactly). The traces were written by this test with
//! `DPCS_WRITE_STEP_REFERENCE=1` on that commit; a change to the step's arithmetic that moves a
//! force beyond rounding fails here.

mod common;

use dpcs_core::{step, Integrator, Model, SimConfig, State, Workspace};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// One stored run: per step, both contact forces [N] and the slack-dropper count.
#[derive(Serialize, Deserialize, PartialEq, Debug)]
struct Trace {
    force_lp: Vec<f64>,
    force_tp: Vec<f64>,
    slack: Vec<usize>,
}

fn run(cfg: &SimConfig, steps: usize) -> Trace {
    let m = Model::build(cfg).expect("model");
    let mut s = State::new(&m);
    let mut ws = Workspace::new(&m);
    let mut t = Trace {
        force_lp: Vec::with_capacity(steps),
        force_tp: Vec::with_capacity(steps),
        slack: Vec::with_capacity(steps),
    };
    for k in 0..steps {
        let u = [
            20.0 * (k as f64 * 0.013).sin(),
            -15.0 * (k as f64 * 0.021).cos(),
        ];
        step(&m, &mut s, &mut ws, &u).expect("step");
        t.force_lp.push(s.contacts[0].force);
        t.force_tp.push(s.contacts[1].force);
        t.slack.push(s.dropper_slack.iter().filter(|x| **x).count());
    }
    t
}

fn check(name: &str, got: Trace) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(format!("{name}.json"));
    if std::env::var_os("DPCS_WRITE_STEP_REFERENCE").is_some() {
        std::fs::create_dir_all(path.parent().expect("has a parent")).expect("data dir");
        std::fs::write(&path, serde_json::to_string(&got).expect("serialise")).expect("write");
        println!("wrote {}", path.display());
        return;
    }
    let text = std::fs::read_to_string(&path).expect("stored reference trace");
    let want: Trace = serde_json::from_str(&text).expect("reference parses");
    assert_eq!(got.force_lp.len(), want.force_lp.len());
    let scale = want
        .force_lp
        .iter()
        .chain(&want.force_tp)
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let mut worst = 0.0f64;
    for (g, w) in [
        (&got.force_lp, &want.force_lp),
        (&got.force_tp, &want.force_tp),
    ] {
        for (k, (a, b)) in g.iter().zip(w.iter()).enumerate() {
            let d = (a - b).abs() / scale;
            worst = worst.max(d);
            assert!(
                d < 1e-9,
                "{name} step {k}: {a} vs stored {b} ({d:e} of {scale} N)"
            );
        }
    }
    assert_eq!(got.slack, want.slack, "{name}: slack-dropper counts");
    assert!(got.slack.iter().any(|&c| c > 0), "{name}: no slack dropper");
    println!("{name}: max |ΔF| / max F = {worst:e} (scale {scale} N)");
}

#[test]
fn hht_step_at_360_kmh_matches_the_stored_trace() {
    check(
        "step_reference_hht_360",
        run(&common::default_pair(360.0), 2000),
    );
}

#[test]
fn newmark_step_with_collector_redraws_at_380_kmh_matches_the_stored_trace() {
    let mut cfg = common::default_pair(380.0);
    cfg.integrator = Integrator::Newmark;
    common::redraw_collectors(&mut cfg);
    check("step_reference_newmark_redraw_380", run(&cfg, 1200));
}
