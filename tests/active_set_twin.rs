//! Twin tests of the step: the low-rank (Woodbury) active-set path against the refactoring path
//! on a real catenary with slackening droppers, and the static initial state as a fixed point.

use dpcs_core::catenary::{Catenary, CatenaryParams};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{step, ActiveSetSolver, Model, PantographSetup, SimConfig, State, Workspace};

fn small_catenary() -> Catenary {
    let mut p = CatenaryParams::en50318_2002();
    p.n_spans = 4;
    p.mesh.element_length = 1.0;
    p.build().expect("preset builds")
}

fn config(cat: &Catenary, speed_kmh: f64, solver: ActiveSetSolver) -> SimConfig {
    let mut params = PantographParams::en50318();
    // A hard push so that droppers near the pantograph slacken.
    params.static_lift = 250.0;
    let p = PantographSetup { params, x0: 50.0 };
    let mut cfg = SimConfig::for_catenary(cat, vec![p], speed_kmh, 1.0);
    cfg.solver = solver;
    cfg
}

#[test]
fn low_rank_and_refactor_paths_agree() {
    let cat = small_catenary();
    let ma = Model::build(&config(&cat, 300.0, ActiveSetSolver::LowRank)).unwrap();
    let mb = Model::build(&config(&cat, 300.0, ActiveSetSolver::Refactor)).unwrap();
    let (mut sa, mut sb) = (State::new(&ma), State::new(&mb));
    let (mut wa, mut wb) = (Workspace::new(&ma), Workspace::new(&mb));
    let mut slack_seen = 0usize;
    let mut worst_force: f64 = 0.0;
    for k in 0..1000 {
        // Vary the actuator to exercise the HHT history of the input as well.
        let u = [30.0 * (k as f64 * 0.02).sin()];
        step(&ma, &mut sa, &mut wa, &u).unwrap();
        step(&mb, &mut sb, &mut wb, &u).unwrap();
        slack_seen += sa.dropper_slack.iter().filter(|s| **s).count();
        assert_eq!(sa.dropper_slack, sb.dropper_slack, "step {k}");
        worst_force = worst_force.max((sa.contacts[0].force - sb.contacts[0].force).abs());
    }
    let scale = sa.q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff =
        sa.q.iter()
            .zip(&sb.q)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    println!("slack dropper-steps {slack_seen}, max |ΔF| {worst_force:.3e} N, max |Δq| {diff:.3e} of {scale:.3e}");
    assert!(slack_seen > 0, "the twin must exercise slack droppers");
    assert!(diff < 1e-8 * scale, "Δq {diff}");
    assert!(worst_force < 1e-6, "ΔF {worst_force}");
}

#[test]
fn static_start_is_a_fixed_point_at_standstill() {
    let cat = small_catenary();
    let model = Model::build(&config(&cat, 0.0, ActiveSetSolver::LowRank)).unwrap();
    let mut s = State::new(&model);
    let q0 = s.q.clone();
    let f0 = s.contacts[0].force;
    // Lift 250 N (no aero for this pantograph) is carried by the contact, less the frame's
    // 50 N/m roof spring times its static displacement.
    let y_frame = s.stage_displacement(&model, 0, 1);
    assert!(
        (f0 - (250.0 - 50.0 * y_frame)).abs() < 1e-6,
        "static contact force {f0}"
    );
    let slack0 = s.dropper_slack.iter().filter(|x| **x).count();
    let mut ws = Workspace::new(&model);
    for _ in 0..200 {
        step(&model, &mut s, &mut ws, &[0.0]).unwrap();
    }
    let drift =
        s.q.iter()
            .zip(&q0)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    println!("static force {f0:.3} N, slack droppers {slack0}, drift {drift:.3e} m");
    assert!(drift < 1e-9, "the static state drifted by {drift} m");
}
