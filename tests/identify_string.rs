//! The contact-point identification of `dpcs::identify` against a closed form: a pantograph pressing
//! the middle of a long tensioned string (FEM single wire, EI = 0, no damping). Until the waves
//! reflected at the ends come back, the string's point impedance is a pure dashpot 2√(T·ρ) (two
//! outgoing waves), in series here with the penalty contact spring.

use std::f64::consts::PI;

use dpcs::core::catenary::single_wire::SingleWire;
use dpcs::core::config::PantographSetup;
use dpcs::core::pantograph::{AeroUplift, PantographParams};
use dpcs::core::{simulate_with, Integrator, Model, Passive, Rayleigh, SimConfig};
use dpcs::identify::{
    fit_spring_dashpot, frf_from_runs, impedance_from_frf, ProbeActuation, ProbeNoise,
    ProbeSettings,
};
use nalgebra::Complex;

const LENGTH: f64 = 600.0;
const TENSION: f64 = 20_000.0;
const DENSITY: f64 = 1.35;
const CONTACT: f64 = 1.0e6;

#[test]
fn string_point_impedance_is_the_dashpot_two_sqrt_t_rho() {
    let mesh = SingleWire {
        length: LENGTH,
        n_elements: 1200,
        ei: 0.0,
        tension: TENSION,
        density: DENSITY,
    }
    .build()
    .unwrap();
    let mut p = PantographParams::sss400plus();
    p.static_lift = 20.0;
    p.aero = AeroUplift::NONE;
    let wave = (TENSION / DENSITY).sqrt();
    // Reflections from the ends reach the middle after LENGTH / wave = 4.93 s.
    let t_back = LENGTH / wave;
    let duration = t_back - 0.1;
    let mut cfg = SimConfig::new(
        mesh,
        vec![PantographSetup {
            params: p.clone(),
            x0: LENGTH / 2.0,
        }],
        0.0,
        duration,
    );
    cfg.rayleigh = Rayleigh::NONE;
    cfg.integrator = Integrator::Newmark;
    cfg.contact_stiffness = CONTACT;
    let model = Model::build(&cfg).unwrap();
    let passive = simulate_with(&model, &mut Passive).unwrap();
    let noise = ProbeNoise::new(1.0, 20.0, 1.0 / model.dt(), 10.0, 3).unwrap();
    let probe = simulate_with(&model, &mut ProbeActuation::new(vec![noise])).unwrap();
    assert!(
        probe.pantographs[0].contact_force.iter().all(|f| *f > 0.0),
        "contact held"
    );
    let settings = ProbeSettings {
        segment_s: 1.0,
        ..Default::default()
    };
    let start = probe.time.iter().position(|t| *t >= 0.3).unwrap();
    let range = start..probe.time.len();
    let frf = frf_from_runs(
        &probe.pantographs[0].actuator,
        &probe.pantographs[0].contact_force,
        &passive.pantographs[0].contact_force,
        range,
        1.0 / model.dt(),
        &settings,
    )
    .unwrap();
    let z = impedance_from_frf(&p, &frf).unwrap();
    let c_exact = 2.0 * (TENSION * DENSITY).sqrt();
    let mut checked = 0;
    for (i, zi) in z.iter().enumerate() {
        let omega = 2.0 * PI * zi.frequency_hz;
        let wire = Complex::new(0.0, omega * c_exact);
        let exact = wire * CONTACT / (wire + CONTACT);
        let got = Complex::new(zi.re, zi.im);
        let err = (got - exact).norm() / exact.norm();
        println!(
            "{:5.1} Hz: γ² {:.3}, Z = {:8.0} {:+8.0}j, exact {:8.0} {:+8.0}j, error {:.3}",
            zi.frequency_hz, frf.coherence[i], got.re, got.im, exact.re, exact.im, err
        );
        if frf.coherence[i] > 0.9 && zi.frequency_hz <= 15.0 {
            assert!(err < 0.1, "{} Hz: {got} vs {exact}", zi.frequency_hz);
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} coherent bins");
    let fit = fit_spring_dashpot(&p, &frf, 1.0, 0.9).unwrap();
    println!(
        "fit k = {:.1} N/m, c_w = {:.1} N·s/m, exact 0 and {c_exact:.1}",
        fit.k, fit.c_w
    );
    assert!(
        (fit.c_w - c_exact).abs() < 0.05 * c_exact,
        "c_w {} vs {c_exact}",
        fit.c_w
    );
    // No stiffness before the reflections: |k| well under the dashpot's ω·c at 1 Hz (2060 N/m).
    assert!(fit.k.abs() < 200.0, "k = {}", fit.k);
}
