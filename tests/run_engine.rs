//! The run engine (`dpcs::run::Run` / `ScenarioRun`): chunking does not change a bit of the
//! record, an interrupted run resumes, a serde checkpoint resumes bit-identically, and a
//! divergence or an estimator fault stops the run at its step with the record up to there and a
//! readable partial MCAP log naming the reason.

mod common;

use common::{read_log, small_controlled_scenario, small_scenario, temp_dir};
use dpcs::core::control::closed_loop::LoopError;
use dpcs::core::{NoObserver, SimResult};
use dpcs::run::{build_model, run_quiet, Checkpoint, Run, RunError, ScenarioRun};

fn assert_same_record(a: &SimResult, b: &SimResult) {
    assert_eq!(a.time, b.time);
    assert_eq!(a.pantographs, b.pantographs);
    assert_eq!(a.field_time, b.field_time);
    assert_eq!(a.support_uplift, b.support_uplift);
    assert_eq!(a.dropper_force, b.dropper_force);
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.unsettled_steps, b.unsettled_steps);
}

#[test]
fn chunk_size_does_not_change_a_passive_or_a_controlled_run() {
    for scenario in [small_scenario(), small_controlled_scenario()] {
        let whole = run_quiet(&scenario, None).unwrap();
        let mut run = ScenarioRun::new(scenario.clone(), None).unwrap();
        let mut chunks = 0;
        run.run_to_end(97, &mut NoObserver, |_| {
            chunks += 1;
            true
        })
        .unwrap();
        assert!(chunks > 10, "{chunks} chunks");
        let report = run.finish().unwrap();
        assert_same_record(&report.result, &whole.result);
        for (a, b) in report.pantographs.iter().zip(&whole.pantographs) {
            assert_eq!(a.metrics, b.metrics);
        }
        match (&report.control, &whole.control) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                for (a, b) in a.pantographs.iter().zip(&b.pantographs) {
                    assert_eq!(a.design.gain, b.design.gain);
                    assert_eq!(a.u_max_abs_n, b.u_max_abs_n);
                    assert_eq!(a.estimation_rmse, b.estimation_rmse);
                    assert!(a.u_max_abs_n > 0.0 && a.u_max_abs_n <= 100.0);
                }
            }
            _ => panic!("control report on one side only"),
        }
    }
}

#[test]
fn an_interrupted_run_resumes_where_it_stopped() {
    let scenario = small_scenario();
    let whole = run_quiet(&scenario, None).unwrap();
    let dir = temp_dir("interrupt");
    let path = dir.join("run.mcap");
    let mut run = ScenarioRun::new(scenario, Some(&path)).unwrap();
    let e = run
        .run_to_end(50, &mut NoObserver, |p| p.step < 300)
        .unwrap_err();
    let partial = match e {
        RunError::Interrupted { step, log, .. } => {
            assert_eq!(step, 300);
            log.unwrap()
        }
        other => panic!("expected an interruption, got {other}"),
    };
    let read = read_log(&partial);
    assert_eq!(read.metadata["dpcs.status"]["status"], "aborted");
    // The initial sample and 300 steps.
    assert_eq!(read.messages["/lp/contact_force"].len(), 301);
    assert_eq!(run.run().state().step, 300);
    run.run_to_end(1000, &mut NoObserver, |_| true).unwrap();
    let report = run.finish().unwrap();
    assert_same_record(&report.result, &whole.result);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_json_checkpoint_resumes_bit_identically() {
    let scenario = small_scenario();
    let built = scenario.build().unwrap();
    let mut whole = Run::new(build_model(&built).unwrap(), None, None);
    whole.advance(u64::MAX, &mut NoObserver).unwrap();

    let mut first = Run::new(build_model(&built).unwrap(), None, None);
    first.advance(1234, &mut NoObserver).unwrap();
    let text = serde_json::to_string(&first.checkpoint().unwrap()).unwrap();
    drop(first);
    let checkpoint: Checkpoint = serde_json::from_str(&text).unwrap();
    assert_eq!(checkpoint.state.step, 1234);
    let mut resumed = Run::resume(build_model(&built).unwrap(), None, checkpoint, None).unwrap();
    resumed.advance(u64::MAX, &mut NoObserver).unwrap();
    assert!(resumed.progress().is_done());
    assert_same_record(resumed.result(), whole.result());
    assert_eq!(resumed.state(), whole.state());
}

#[test]
fn a_checkpoint_of_another_model_is_refused_with_the_field() {
    let built = small_scenario().build().unwrap();
    let mut run = Run::new(build_model(&built).unwrap(), None, None);
    run.advance(10, &mut NoObserver).unwrap();
    let mut checkpoint = run.checkpoint().unwrap();
    checkpoint.state.q.pop();
    let e = Run::resume(build_model(&built).unwrap(), None, checkpoint, None).unwrap_err();
    assert!(e.to_string().contains("checkpoint.state.q"), "{e}");
    assert!(e.is_bad_input());
}

/// [`small_scenario`] in closed loop with everything that carries memory between steps: the
/// robust estimator, packet loss, a time-varying random delay and the learning feedforward.
fn small_scenario_with_loop_memory() -> dpcs::scenario::Scenario {
    let mut s = small_controlled_scenario();
    let c = s.control.as_mut().unwrap();
    c.delay.kind = dpcs::scenario::control::DelayKind::TimeVarying;
    c.delay.min_ms = Some(0.0);
    c.delay.max_ms = Some(20.0);
    c.sensors.arrival_probability = 0.8;
    c.feedforward = Some(Default::default());
    s
}

#[test]
fn a_json_checkpoint_of_a_controlled_run_resumes_bit_identically() {
    let scenario = small_scenario_with_loop_memory();
    let whole = run_quiet(&scenario, None).unwrap();

    let mut first = ScenarioRun::without_log(scenario.clone()).unwrap();
    // Mid-run: commands in flight, the learner inside a span, the estimator after losses.
    first.advance(1234, &mut NoObserver).unwrap();
    let text = serde_json::to_string(&first.checkpoint().unwrap()).unwrap();
    drop(first);
    let checkpoint: Checkpoint = serde_json::from_str(&text).unwrap();
    assert!(checkpoint.control.is_some());
    let mut resumed = ScenarioRun::resume(scenario, checkpoint, None).unwrap();
    assert_eq!(resumed.run().state().step, 1234);
    resumed.run_to_end(500, &mut NoObserver, |_| true).unwrap();
    let report = resumed.finish().unwrap();
    assert_same_record(&report.result, &whole.result);
    for (a, b) in report.pantographs.iter().zip(&whole.pantographs) {
        assert_eq!(a.metrics, b.metrics);
    }
    let (a, b) = (report.control.unwrap(), whole.control.unwrap());
    for (a, b) in a.pantographs.iter().zip(&b.pantographs) {
        assert_eq!(a.design.gain, b.design.gain);
        assert_eq!(a.u_max_abs_n, b.u_max_abs_n);
        assert_eq!(a.saturated_commands, b.saturated_commands);
        assert_eq!(a.commands, b.commands);
        assert_eq!(a.estimation_rmse, b.estimation_rmse);
        let (fa, fb) = (
            a.feedforward.as_ref().unwrap(),
            b.feedforward.as_ref().unwrap(),
        );
        assert_eq!(
            serde_json::to_value(fa).unwrap(),
            serde_json::to_value(fb).unwrap()
        );
        // The learner did learn before the checkpoint and after it.
        assert!(fa.harmonics.iter().any(|h| h.coefficient != [0.0; 2]));
    }
}

#[test]
fn a_checkpoint_resumes_only_a_run_of_its_own_kind() {
    let controlled = small_scenario_with_loop_memory();
    let mut run = ScenarioRun::without_log(controlled.clone()).unwrap();
    run.advance(50, &mut NoObserver).unwrap();
    let with_loop = run.checkpoint().unwrap();
    let built = controlled.build().unwrap();
    let e = Run::resume(build_model(&built).unwrap(), None, with_loop.clone(), None).unwrap_err();
    assert!(e.to_string().contains("checkpoint.control"), "{e}");
    assert!(e.is_bad_input());

    let passive = {
        let mut p = Run::new(build_model(&built).unwrap(), None, None);
        p.advance(50, &mut NoObserver).unwrap();
        p.checkpoint().unwrap()
    };
    let e = ScenarioRun::resume(controlled.clone(), passive, None).unwrap_err();
    assert!(e.to_string().contains("checkpoint.control"), "{e}");

    // A loop memory of another delay line (40 ms max instead of 20 ms) is refused by name.
    let mut longer = controlled;
    longer.control.as_mut().unwrap().delay.max_ms = Some(40.0);
    let e = ScenarioRun::resume(longer, with_loop, None).unwrap_err();
    assert!(
        e.to_string()
            .contains("checkpoint.control.loops[0].actuator.pending"),
        "{e}"
    );
}

#[test]
fn a_divergence_stops_at_its_step_and_keeps_the_record_and_a_partial_log() {
    let dir = temp_dir("kick");
    let path = dir.join("run.mcap");
    let mut run = ScenarioRun::new(small_scenario(), Some(&path)).unwrap();
    run.advance(400, &mut NoObserver).unwrap();
    // A kick to a contact-wire node of twice the divergence limit: beyond it at the next step.
    let limit = run.run().model().config().divergence_limit;
    let dof = run.run().model().mesh().supports[2].dof_contact.unwrap();
    run.run_mut().state_mut().q[dof] += 2.0 * limit;
    let e = run.advance(100, &mut NoObserver).unwrap_err();
    let (step, log) = common::divergence(e);
    let log = log.unwrap();
    assert_eq!(step, 401, "the first step after the kick");
    assert_eq!(
        run.run().state().step,
        400,
        "the state before the failed step"
    );
    assert_eq!(run.run().result().steps, 400);
    assert_eq!(run.run().result().time.len(), 401);
    assert!(!path.exists());
    let read = read_log(&log);
    assert_eq!(read.messages["/lp/contact_force"].len(), 401);
    assert_eq!(read.metadata["dpcs.status"]["status"], "aborted");
    assert!(
        read.metadata["dpcs.status"]["reason"].starts_with("diverged at step 401"),
        "{}",
        read.metadata["dpcs.status"]["reason"]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_non_finite_measurement_stops_the_loop_at_its_control_instant() {
    let dir = temp_dir("nan");
    let path = dir.join("run.mcap");
    let mut scenario = small_controlled_scenario();
    // Every packet arrives, so the NaN is read at the first control instant after it.
    if let Some(c) = scenario.control.as_mut() {
        c.sensors.arrival_probability = 1.0;
    }
    let mut run = ScenarioRun::new(scenario, Some(&path)).unwrap();
    let dt = run.run().model().dt();
    // To a control instant (every 1 ms), then a NaN in the trailing pantograph's head velocity.
    let steps = (0.05 / dt).round() as u64;
    run.advance(steps, &mut NoObserver).unwrap();
    let dof = run.run().model().pantograph_dof(1, 0);
    run.run_mut().state_mut().qd[dof] = f64::NAN;
    let e = run.advance(100, &mut NoObserver).unwrap_err();
    let (source, log) = match e {
        RunError::Loop { source, log } => (source, log.unwrap()),
        other => panic!("expected a closed-loop failure, got {other}"),
    };
    match &source {
        LoopError::NonFiniteMeasurement {
            pantograph,
            time,
            channel,
            ..
        } => {
            assert_eq!(*pantograph, 1);
            assert!((time - steps as f64 * dt).abs() < 1e-9, "t = {time}");
            assert_eq!(*channel, "y1'");
        }
        other => panic!("expected a non-finite measurement, got {other}"),
    }
    assert!(
        source.to_string().contains("pantograph 1 at t = 0.0500 s"),
        "{source}"
    );
    assert_eq!(run.run().state().step, steps, "stopped before the step");
    let read = read_log(&log);
    assert_eq!(read.metadata["dpcs.status"]["status"], "aborted");
    assert!(read.metadata["dpcs.status"]["reason"].starts_with("closed loop: pantograph 1"));
    std::fs::remove_dir_all(&dir).unwrap();
}
