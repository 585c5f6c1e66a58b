//! Twin tests of the banded step (banded `L D Lᵀ`, damping folded into the factor, truncated
//! influence columns, fused passes) against the reference sparse step (faer Cholesky, the three
//! matvecs of the unfolded Newmark/HHT load, full columns) on the default double-pantograph
//! model: the contact forces must agree to 1e-9 of their scale over a passage with droppers
//! slackening, with and without per-step collector redraws.

mod common;

use dpcs_core::{step, Integrator, LinearSolver, Model, SimConfig, State, Workspace};

/// Runs both twins for `steps` steps with a varying actuator; returns (max |ΔF| / max |F|,
/// dropper-steps slack, max |Δq| / max |q|).
fn run_twins(cfg: &SimConfig, steps: usize) -> (f64, usize, f64) {
    let mut band_cfg = cfg.clone();
    band_cfg.linear_solver = LinearSolver::Banded;
    let mut sparse_cfg = cfg.clone();
    sparse_cfg.linear_solver = LinearSolver::Sparse;
    let mb = Model::build(&band_cfg).expect("banded model");
    let ms = Model::build(&sparse_cfg).expect("sparse model");
    assert_eq!(
        mb.half_bandwidth(),
        Some(8),
        "natural order: half-bandwidth 8"
    );
    assert_eq!(ms.half_bandwidth(), None);
    let (mut sb, mut ss) = (State::new(&mb), State::new(&ms));
    let (mut wb, mut wsp) = (Workspace::new(&mb), Workspace::new(&ms));
    let (mut df, mut fmax, mut slack) = (0.0f64, 0.0f64, 0usize);
    for k in 0..steps {
        let u = [
            20.0 * (k as f64 * 0.013).sin(),
            -15.0 * (k as f64 * 0.021).cos(),
        ];
        step(&mb, &mut sb, &mut wb, &u).expect("banded step");
        step(&ms, &mut ss, &mut wsp, &u).expect("sparse step");
        for p in 0..2 {
            df = df.max((sb.contacts[p].force - ss.contacts[p].force).abs());
            fmax = fmax.max(ss.contacts[p].force.abs());
        }
        slack += ss.dropper_slack.iter().filter(|s| **s).count();
        assert_eq!(sb.dropper_slack, ss.dropper_slack, "step {k}");
    }
    let scale = ss.q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dq =
        sb.q.iter()
            .zip(&ss.q)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    (df / fmax, slack, dq / scale)
}

#[test]
fn banded_step_reproduces_the_sparse_step_on_the_default_model() {
    let (df, slack, dq) = run_twins(&common::default_pair(360.0), 2500);
    println!("max |ΔF|/max F = {df:.3e}, max |Δq|/max q = {dq:.3e}, slack dropper-steps {slack}");
    assert!(slack > 0, "the twin must exercise slack droppers");
    assert!(df < 1e-9, "contact forces differ by {df:e} of their scale");
    assert!(dq < 1e-9, "displacements differ by {dq:e} of their scale");
}

#[test]
fn banded_step_reproduces_the_sparse_step_with_newmark_and_collector_redraws() {
    let mut cfg = common::default_pair(380.0);
    cfg.integrator = Integrator::Newmark;
    common::redraw_collectors(&mut cfg);
    let (df, slack, dq) = run_twins(&cfg, 1500);
    println!("max |ΔF|/max F = {df:.3e}, max |Δq|/max q = {dq:.3e}, slack dropper-steps {slack}");
    assert!(df < 1e-9, "contact forces differ by {df:e} of their scale");
    assert!(dq < 1e-9, "displacements differ by {dq:e} of their scale");
}

#[test]
fn influence_radius_is_measured_and_the_window_is_local() {
    let m = Model::build(&common::default_pair(360.0)).expect("model");
    let r = m.influence_radius().expect("banded by default");
    // Within 10–40 m of 0.5 m elements on two interleaved wires (about 4–8 DOFs per metre).
    println!("influence radius {r} DOFs of {}", m.n_dof());
    assert!(r > 20 && r < m.n_dof() / 10, "radius {r}");
}
