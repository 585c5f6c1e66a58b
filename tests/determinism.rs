//! Same scenario and seeds → bit-identical results: two runs of a closed loop with random
//! actuator delays, sensor noise and packet losses in one process, and the same scenario run on
//! two threads at once against a run on the main thread.

use dpcs::run::{run_quiet, RunReport};
use dpcs::scenario::control::{ControlSection, ControllerKind, DelayKind};
use dpcs::scenario::Scenario;

/// Two pantographs 50 m apart on 6 spans with 1 m elements, Controller I against a random
/// 0–10 ms delay, 20 % packet loss, the Kalman filter.
fn noisy(seed: u64) -> Scenario {
    let mut s = Scenario::default();
    s.catenary.n_spans = Some(6);
    s.catenary.element_length_m = Some(1.0);
    s.passage.analysed_spans = 2;
    s.pantographs[1].offset_m = 50.0;
    let mut c = ControlSection {
        controller: ControllerKind::I,
        ..ControlSection::default()
    };
    c.delay.kind = DelayKind::Networked;
    c.delay.max_ms = Some(10.0);
    c.sensors.arrival_probability = 0.8;
    c.sensors.seed = seed;
    c.estimator.kind = dpcs::scenario::control::EstimatorChoice::Kalman;
    s.control = Some(c);
    s
}

/// Every recorded number of a report, as bits, in a fixed order (wall times excluded).
fn bits(r: &RunReport) -> Vec<u64> {
    let mut out: Vec<u64> = Vec::new();
    let mut push = |v: &[f64]| out.extend(v.iter().map(|x| x.to_bits()));
    push(&r.result.time);
    for p in &r.result.pantographs {
        push(&p.x);
        push(&p.contact_force);
        push(&p.actuator);
        for d in p.displacement.iter().chain(&p.velocity) {
            push(d);
        }
    }
    push(&r.result.field_time);
    for u in &r.result.support_uplift {
        push(u);
    }
    let c = r.control.as_ref().expect("controlled run");
    for p in &c.pantographs {
        push(&p.design.gain);
        push(&p.estimation_rmse);
        push(&[
            p.u_max_abs_n,
            p.commands as f64,
            p.saturated_commands as f64,
        ]);
    }
    for p in &r.pantographs {
        let m = &p.metrics;
        push(&[m.mean, m.std, m.max, m.min, m.loss_pct]);
    }
    out
}

#[test]
fn the_same_seeds_give_bit_identical_runs_in_a_process_and_across_threads() {
    let first = bits(&run_quiet(&noisy(7), None).unwrap());
    let second = bits(&run_quiet(&noisy(7), None).unwrap());
    assert_eq!(first.len(), second.len());
    assert!(first == second, "two runs of one scenario differ");
    // Two threads at once (the shape of `run_many` with 2 threads) agree with the main thread.
    let threaded: Vec<Vec<u64>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..2)
            .map(|_| scope.spawn(|| bits(&run_quiet(&noisy(7), None).unwrap())))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for t in &threaded {
        assert!(*t == first, "a run on a worker thread differs");
    }
    // The seed matters: another one changes the noise, hence the result (the comparison can fail).
    let other = bits(&run_quiet(&noisy(8), None).unwrap());
    assert!(other != first, "seed 8 gave the same run as seed 7");
}
