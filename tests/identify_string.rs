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
    fit_spring_dashpot, force_response, frf_from_runs, impedance_from_frf, ProbeActuation,
    ProbeNoise, ProbeSettings,
};
use nalgebra::Complex;

const LENGTH: f64 = 1600.0;
const TENSION: f64 = 20_000.0;
const DENSITY: f64 = 1.35;
const CONTACT: f64 = 1.0e6;

#[test]
fn string_point_impedance_is_the_dashpot_two_sqrt_t_rho() {
    let mesh = SingleWire {
        length: LENGTH,
        n_elements: 3200,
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
    // Reflections from the ends reach the middle after LENGTH / wave = 13.1 s.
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
        segment_s: 2.0,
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
    let n = probe.time.len() - start;
    let seg = (settings.segment_s / model.dt()).round() as usize;
    let segments = (n - seg) / (seg / 2) + 1;
    let c_exact = 2.0 * (TENSION * DENSITY).sqrt();
    // H = dF/du is what the probe measures; Z follows by inverting the pantograph, which amplifies
    // the estimate's error where F is insensitive to Z (near the frame's anti-resonances).
    let (mut checked, mut z_errors) = (0, Vec::new());
    for (i, zi) in z.iter().enumerate() {
        let omega = 2.0 * PI * zi.frequency_hz;
        let wire = Complex::new(0.0, omega * c_exact);
        let exact = wire * CONTACT / (wire + CONTACT);
        let got = Complex::new(zi.re, zi.im);
        let z_err = (got - exact).norm() / exact.norm();
        let h_exact = force_response(&p, exact, omega).unwrap();
        let h_err = (frf.at(i) - h_exact).norm() / h_exact.norm();
        println!(
            "{:5.1} Hz: γ² {:.3}, H error {:.3}; Z = {:8.0} {:+8.0}j, exact {:6.0} {:+8.0}j, error {:.3}",
            zi.frequency_hz, frf.coherence[i], h_err, got.re, got.im, exact.re, exact.im, z_err
        );
        // Normalised random error of an H1 estimate from n_d segments (Bendat & Piersol):
        // ε = √(1 − γ²)/(γ·√(2 n_d)); allow 3ε plus 1 % for the hold's half-step lag.
        let g2 = frf.coherence[i];
        let eps = ((1.0 - g2) / (2.0 * segments as f64 * g2)).sqrt();
        if g2 > 0.9 {
            assert!(
                h_err < 3.0 * eps + 0.01,
                "{} Hz: H {} vs {h_exact} (3ε = {:.3})",
                zi.frequency_hz,
                frf.at(i),
                3.0 * eps
            );
            checked += 1;
        }
        z_errors.push(z_err);
    }
    assert!(checked >= 30, "only {checked} coherent bins");
    z_errors.sort_by(f64::total_cmp);
    let median = z_errors[z_errors.len() / 2];
    assert!(median < 0.06, "median impedance error {median}");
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
    assert!(fit.k.abs() < 100.0, "k = {}", fit.k);
}
