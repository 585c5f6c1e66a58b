//! Analytic check 3: a pulse travels along a tensioned wire at c = √(T/ρ).
//!
//! A Gaussian pulse (σ = 2 m, so bending adds only ≈ EI/(T σ²) ≈ 0.2 % to the speed) released at
//! rest in the middle of a 300 m pinned wire splits into two halves running at ±c. The speed is
//! measured from the centroid of w² of the right-running half at two times.

use dpcs_core::catenary::single_wire::SingleWire;
use dpcs_core::{step, Integrator, Model, Rayleigh, SimConfig, State, Workspace};

const LENGTH: f64 = 300.0;
const X0: f64 = 150.0;
const SIGMA: f64 = 2.0;

fn right_centroid(model: &Model, q: &[f64]) -> f64 {
    let (mut sw, mut swx) = (0.0, 0.0);
    for n in &model.mesh().nodes {
        if let Some(d) = n.dof_w {
            if n.x > X0 {
                let w2 = q[d] * q[d];
                sw += w2;
                swx += w2 * n.x;
            }
        }
    }
    swx / sw
}

fn measured_speed(tension: f64, density: f64, ei: f64) -> f64 {
    let mesh = SingleWire {
        length: LENGTH,
        n_elements: 1200,
        ei,
        tension,
        density,
    }
    .build()
    .unwrap();
    let mut cfg = SimConfig::new(mesh, vec![], 0.0, 1.0);
    cfg.dt = 5e-4;
    cfg.integrator = Integrator::Newmark;
    cfg.rayleigh = Rayleigh::NONE;
    let model = Model::build(&cfg).unwrap();
    let n = model.n_dof();
    let mut q0 = vec![0.0; n];
    for node in &model.mesh().nodes {
        let r = node.x - X0;
        let w = 0.01 * (-r * r / (2.0 * SIGMA * SIGMA)).exp();
        if let Some(d) = node.dof_w {
            q0[d] = w;
        }
        if let Some(d) = node.dof_theta {
            q0[d] = -r / (SIGMA * SIGMA) * w;
        }
    }
    let mut state = State::with_displacement(&model, &q0, &vec![0.0; n]).unwrap();
    let mut ws = Workspace::new(&model);
    let (t1, t2) = (0.3, 0.8);
    let mut x1 = f64::NAN;
    while state.time < t2 - 1e-9 {
        step(&model, &mut state, &mut ws, &[]).unwrap();
        if (state.time - t1).abs() < 1e-9 {
            x1 = right_centroid(&model, &state.q);
        }
    }
    let x2 = right_centroid(&model, &state.q);
    (x2 - x1) / (t2 - t1)
}

#[test]
fn pulse_travels_at_sqrt_t_over_rho() {
    for (t, rho) in [(20_000.0f64, 1.35f64), (30_000.0, 1.35), (16_000.0, 1.07)] {
        let c = (t / rho).sqrt();
        let v = measured_speed(t, rho, 195.0);
        let err = (v - c).abs() / c;
        println!(
            "T = {t} N, ρ = {rho} kg/m: c = {c:.3} m/s, measured {v:.3} m/s ({:.3} %)",
            100.0 * err
        );
        assert!(err < 0.01, "wave speed {v} vs {c}: {:.3} %", 100.0 * err);
    }
}
