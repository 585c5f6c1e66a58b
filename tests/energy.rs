//! Analytic check 4: Newmark average acceleration conserves the energy of an undamped linear
//! system exactly (the discrete energy is a conserved quantity of the scheme), so over 10⁴ steps
//! only round-off may move it: measured 4.9e-12 (wire) and 9.7e-13 (wire + pantograph) relative;
//! the bound 1e-9 leaves room for round-off on other machines and catches any algorithmic drift
//! (the control below, HHT at α = −0.3, loses 3 % over the same steps).

use dpcs_core::catenary::single_wire::SingleWire;
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{step, Integrator, Model, PantographSetup, Rayleigh, SimConfig, State, Workspace};

fn wire() -> dpcs_core::catenary::CatenaryMesh {
    SingleWire {
        length: 50.0,
        n_elements: 100,
        ei: 195.0,
        tension: 20_000.0,
        density: 1.35,
    }
    .build()
    .unwrap()
}

/// A smooth initial shape: two sine modes and a bump.
fn initial_shape(model: &Model) -> Vec<f64> {
    let mut q = vec![0.0; model.n_dof()];
    let l = 50.0;
    for n in &model.mesh().nodes {
        let x = n.x;
        let k1 = std::f64::consts::PI / l;
        let k3 = 3.0 * k1;
        let b = (-(x - 17.0f64).powi(2) / 2.0).exp();
        let w = 0.02 * (k1 * x).sin() + 0.01 * (k3 * x).sin() + 0.005 * b;
        let th = 0.02 * k1 * (k1 * x).cos() + 0.01 * k3 * (k3 * x).cos() - 0.005 * (x - 17.0) * b;
        if let Some(d) = n.dof_w {
            q[d] = w;
        }
        if let Some(d) = n.dof_theta {
            q[d] = th;
        }
    }
    q
}

fn run_energy(integrator: Integrator, steps: usize) -> (f64, f64) {
    let mut cfg = SimConfig::new(wire(), vec![], 0.0, 10.0);
    cfg.dt = 1e-3;
    cfg.integrator = integrator;
    cfg.rayleigh = Rayleigh::NONE;
    let model = Model::build(&cfg).unwrap();
    let q0 = initial_shape(&model);
    let n = model.n_dof();
    let mut state = State::with_displacement(&model, &q0, &vec![0.0; n]).unwrap();
    let mut ws = Workspace::new(&model);
    let mut scratch = vec![0.0; n];
    let e0 = model.linear_energy(&state.q, &state.qd, &mut scratch);
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        step(&model, &mut state, &mut ws, &[]).unwrap();
        let e = model.linear_energy(&state.q, &state.qd, &mut scratch);
        worst = worst.max(((e - e0) / e0).abs());
    }
    let e = model.linear_energy(&state.q, &state.qd, &mut scratch);
    (worst, (e - e0) / e0)
}

#[test]
fn newmark_conserves_energy_of_undamped_wire() {
    let (worst, end) = run_energy(Integrator::Newmark, 10_000);
    println!("Newmark: max |ΔE/E0| = {worst:.3e}, final {end:.3e}");
    assert!(worst < 1e-9, "energy drift {worst}");
}

#[test]
fn hht_dissipates_energy() {
    // The same system under HHT α = −0.3 must lose energy (numerical damping): a control that the
    // energy measure can see dissipation at all.
    let (_, end) = run_energy(Integrator::Hht { alpha: -0.3 }, 10_000);
    println!("HHT α=-0.3: ΔE/E0 = {end:.3e}");
    assert!(end < -1e-3, "HHT should dissipate, got {end}");
}

/// Undamped stationary pantograph pressing on the wire, permanently in contact: the system is
/// linear with a constant load, so `T + ½qᵀKq + ½k_c δ² − Fᵀq` is conserved.
#[test]
fn newmark_conserves_energy_with_pantograph_in_contact() {
    let mut params = PantographParams::sss400plus();
    for s in &mut params.stages {
        s.damping = 0.0;
    }
    let setup = PantographSetup { params, x0: 21.3 };
    let mut cfg = SimConfig::new(wire(), vec![setup], 0.0, 10.0);
    cfg.dt = 1e-3;
    cfg.integrator = Integrator::Newmark;
    cfg.rayleigh = Rayleigh::NONE;
    let model = Model::build(&cfg).unwrap();
    let n = model.n_dof();
    // Static equilibrium plus a small disturbance of the wire.
    let mut q0 = model.initial_displacement().to_vec();
    let dist = initial_shape(&model);
    for i in 0..model.n_catenary_dof() {
        q0[i] += 0.05 * dist[i];
    }
    let mut state = State::with_displacement(&model, &q0, &vec![0.0; n]).unwrap();
    let mut ws = Workspace::new(&model);
    let mut scratch = vec![0.0; n];
    let kc = cfg.contact_stiffness;
    let lift: Vec<(usize, f64)> = (0..3)
        .map(|s| {
            let f =
                dpcs_core::pantograph::dynamics::constant_forces(&cfg.pantographs[0].params, 0.0);
            (model.pantograph_dof(0, s), f[s])
        })
        .collect();
    let energy = |s: &State, scratch: &mut [f64]| {
        let lin = model.linear_energy(&s.q, &s.qd, scratch);
        let pen = s.contacts[0].penetration.max(0.0);
        let work: f64 = lift.iter().map(|(d, f)| f * s.q[*d]).sum();
        lin + 0.5 * kc * pen * pen - work
    };
    let e0 = energy(&state, &mut scratch);
    let scale = model.linear_energy(&state.q, &state.qd, &mut scratch).abs();
    let mut worst: f64 = 0.0;
    for _ in 0..10_000 {
        step(&model, &mut state, &mut ws, &[0.0]).unwrap();
        assert!(
            state.contacts[0].force > 0.0,
            "contact must stay closed for this check"
        );
        worst = worst.max((energy(&state, &mut scratch) - e0).abs() / scale);
    }
    println!("with pantograph: max |ΔE|/E = {worst:.3e}");
    assert!(worst < 1e-9, "energy drift {worst}");
}
