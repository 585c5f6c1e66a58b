//! The two-thread step (`step_threads = 2`) against the one-thread step on the default
//! double-pantograph model: every displacement, velocity, acceleration and contact force equal
//! to the bit after a passage with droppers slackening, with a varying actuator, with and
//! without per-step collector redraws, Newmark and HHT; and a bad thread count is a typed error.
//!
//! A program of its own (`harness = false`) so that a process allowed one CPU only (where the
//! workspace takes no helper thread) reports the two-thread comparisons as skipped, not passed
//! or failed.

mod common;

use dpcs_core::{step, BuildError, ConfigError, Integrator, Model, SimConfig, State, Workspace};

/// Runs the one- and two-thread twins for `steps` steps; returns the dropper-steps slack.
fn twins_agree_to_the_bit(cfg: &SimConfig, steps: usize) -> usize {
    let mut two_cfg = cfg.clone();
    two_cfg.step_threads = 2;
    let (m1, m2) = (Model::build(cfg).unwrap(), Model::build(&two_cfg).unwrap());
    let (mut s1, mut s2) = (State::new(&m1), State::new(&m2));
    let (mut w1, mut w2) = (Workspace::new(&m1), Workspace::new(&m2));
    assert_eq!((w1.step_threads(), w2.step_threads()), (1, 2));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut slack = 0;
    for k in 0..steps {
        let u = [
            20.0 * (k as f64 * 0.013).sin(),
            -15.0 * (k as f64 * 0.021).cos(),
        ];
        step(&m1, &mut s1, &mut w1, &u).unwrap();
        step(&m2, &mut s2, &mut w2, &u).unwrap();
        for p in 0..2 {
            assert_eq!(
                s1.contacts[p].force.to_bits(),
                s2.contacts[p].force.to_bits(),
                "step {k}, pantograph {p}"
            );
        }
        assert_eq!(s1.dropper_slack, s2.dropper_slack, "step {k}");
        assert_eq!(
            s1.active_set_iterations, s2.active_set_iterations,
            "step {k}"
        );
        slack += s1.dropper_slack.iter().filter(|s| **s).count();
    }
    assert!(bits(&s1.q) == bits(&s2.q), "displacements differ");
    assert!(bits(&s1.qd) == bits(&s2.qd), "velocities differ");
    assert!(bits(&s1.qdd) == bits(&s2.qdd), "accelerations differ");
    assert!(s1.contacts.iter().all(|c| c.force > 0.0));
    slack
}

fn main() {
    let two_cpus = std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2;
    let checks: [(&str, fn(), bool); 3] = [
        (
            "two_threads_give_the_one_thread_step_to_the_bit",
            two_threads_give_the_one_thread_step_to_the_bit,
            true,
        ),
        (
            "two_threads_to_the_bit_with_collector_redraws_and_newmark",
            two_threads_to_the_bit_with_collector_redraws_and_newmark,
            true,
        ),
        (
            "a_step_thread_count_other_than_one_or_two_is_refused",
            a_step_thread_count_other_than_one_or_two_is_refused,
            false,
        ),
    ];
    for (name, check, needs_two_cpus) in checks {
        if needs_two_cpus && !two_cpus {
            println!("test {name} ... skipped: this process may use one CPU only");
        } else {
            check();
            println!("test {name} ... ok");
        }
    }
}

fn two_threads_give_the_one_thread_step_to_the_bit() {
    let slack = twins_agree_to_the_bit(&common::default_pair(360.0), 2000);
    assert!(slack > 0, "the twin must exercise slack droppers");
}

fn two_threads_to_the_bit_with_collector_redraws_and_newmark() {
    let mut cfg = common::default_pair(320.0);
    common::redraw_collectors(&mut cfg);
    twins_agree_to_the_bit(&cfg, 800);
    let mut cfg = common::default_pair(300.0);
    cfg.integrator = Integrator::Newmark;
    twins_agree_to_the_bit(&cfg, 800);
}

fn a_step_thread_count_other_than_one_or_two_is_refused() {
    for bad in [0, 3, 64] {
        let mut cfg = common::default_pair(300.0);
        cfg.step_threads = bad;
        match Model::build(&cfg) {
            Err(BuildError::Config(ConfigError::OutOfRange { field, value, .. })) => {
                assert_eq!((field.as_str(), value), ("step_threads", bad as f64));
            }
            other => panic!("step_threads = {bad}: expected an out-of-range error, got {other:?}"),
        }
    }
}
