//! MCAP run logs read back with the `mcap` crate: the channel set, message counts, values equal
//! to the in-memory result, the scenario metadata, the end-of-run metrics; a diverging run leaves
//! a readable partial file and an error.

mod common;

use common::{read_log, temp_dir};

use dpcs::run::run_quiet;
use dpcs::scenario::Scenario;
use dpcs_core::record::{ContactForce, PantographState, RunMetrics, SCENARIO_METADATA};

/// [`common::small_scenario`] logging every `recording_decimation` steps.
fn small_scenario(recording_decimation: usize) -> Scenario {
    let mut s = common::small_scenario();
    s.recording.decimation = recording_decimation;
    s
}

#[test]
fn run_log_holds_the_in_memory_result() {
    let dir = temp_dir("ok");
    let path = dir.join("run.mcap");
    let dec = 4;
    let scenario = small_scenario(dec);
    let report = run_quiet(&scenario, Some(&path)).unwrap();
    assert_eq!(report.mcap.as_deref(), Some(path.as_path()));
    let log = read_log(&path);

    let topics: Vec<&str> = log.messages.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        [
            "/catenary/uplift",
            "/lp/contact_force",
            "/lp/state",
            "/run/metrics",
            "/tp/contact_force",
            "/tp/state"
        ]
    );
    // Samples at steps 0, d, 2d, …: steps / d + 1 of them.
    let n = (report.steps / dec as u64 + 1) as usize;
    for t in [
        "/lp/contact_force",
        "/lp/state",
        "/tp/contact_force",
        "/tp/state",
        "/catenary/uplift",
    ] {
        assert_eq!(log.messages[t].len(), n, "{t}");
    }
    assert_eq!(log.messages["/run/metrics"].len(), 1);

    // Values equal the in-memory result (recorded every step, so sample k·d).
    let res = &report.result;
    for (p, prefix) in ["/lp", "/tp"].iter().enumerate() {
        let tr = &res.pantographs[p];
        for (k, (t_ns, v)) in log.messages[&format!("{prefix}/contact_force")]
            .iter()
            .enumerate()
        {
            let i = k * dec;
            assert_eq!(*t_ns, (res.time[i] * 1e9).round() as u64);
            let msg: ContactForce = serde_json::from_value(v.clone()).unwrap();
            assert_eq!(msg.force_n, tr.contact_force[i]);
            assert_eq!(msg.x_m, tr.x[i]);
        }
        for (k, (_, v)) in log.messages[&format!("{prefix}/state")].iter().enumerate() {
            let i = k * dec;
            let msg: PantographState = serde_json::from_value(v.clone()).unwrap();
            assert_eq!(msg.displacement_m.len(), 3);
            for s in 0..3 {
                assert_eq!(msg.displacement_m[s], tr.displacement[s][i]);
                assert_eq!(msg.velocity_m_s[s], tr.velocity[s][i]);
            }
        }
    }
    for (k, (_, v)) in log.messages["/catenary/uplift"].iter().enumerate() {
        let up = v["uplift_m"].as_array().unwrap();
        assert_eq!(up.len(), res.support_uplift.len());
        for (s, u) in up.iter().enumerate() {
            assert_eq!(u.as_f64().unwrap(), res.support_uplift[s][k * dec]);
        }
    }
    let metrics: RunMetrics =
        serde_json::from_value(log.messages["/run/metrics"][0].1.clone()).unwrap();
    assert_eq!(metrics.steps, report.steps);
    assert_eq!(metrics.pantographs.len(), 2);
    assert_eq!(metrics.pantographs[1].pantograph, "/tp");
    assert_eq!(
        metrics.pantographs[1].metrics,
        report.pantographs[1].metrics
    );

    // The scenario is stored and reads back as the same scenario.
    let json = &log.metadata[SCENARIO_METADATA]["json"];
    assert_eq!(Scenario::from_json_str(json).unwrap(), scenario);
    assert_eq!(log.metadata["dpcs.status"]["status"], "finished");

    // The same run without a log gives the same signals (recording does not perturb it).
    let plain = run_quiet(&scenario, None).unwrap();
    assert_eq!(plain.result.pantographs, report.result.pantographs);
    assert!(plain.mcap.is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn diverging_run_leaves_a_readable_partial_log_and_an_error() {
    let dir = temp_dir("div");
    let path = dir.join("run.mcap");
    let mut scenario = small_scenario(1);
    common::diverge_part_way(&mut scenario);
    let err = run_quiet(&scenario, Some(&path)).unwrap_err();
    let (step, log) = common::divergence(err);
    assert!(
        step > 10,
        "diverged at step {step}: the test wants a run that gets going"
    );
    assert!(!path.exists(), "a failed run must not get the final name");
    let partial = log.unwrap();
    assert_eq!(partial, dir.join("run.partial.mcap"));
    let read = read_log(&partial);
    // Steps 0..step−1 were completed and logged; the failing step was not.
    assert_eq!(read.messages["/lp/contact_force"].len() as u64, step);
    assert!(!read.messages.contains_key("/run/metrics"));
    assert_eq!(read.metadata["dpcs.status"]["status"], "aborted");
    let reason = &read.metadata["dpcs.status"]["reason"];
    assert!(
        reason.starts_with(&format!("diverged at step {step},")),
        "{reason}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
