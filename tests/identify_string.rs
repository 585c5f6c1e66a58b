//! The contact-point identification of `dpcs::design::identify` against a closed form: a pantograph pressing
//! the middle of a long tensioned string (FEM single wire, EI = 0, no damping). Until the waves
//! reflected at the ends come back, the string's point impedance is a pure dashpot 2√(T·ρ) (two
//! outgoing waves), in series here with the penalty contact spring.

use std::f64::consts::PI;

use dpcs::core::catenary::single_wire::SingleWire;
use dpcs::core::model::config::PantographSetup;
use dpcs::core::pantograph::{AeroUplift, PantographParams};
use dpcs::core::{simulate_with, Integrator, Model, Passive, Rayleigh, SimConfig};
use dpcs::design::identify::{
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

/// Position-synchronised averaging on a synthetic record: every passage carries the same large
/// passive force (span harmonics, 30 N) plus its own response to its own probe through a known
/// filter, plus sensor noise; the averaging removes the passive part and recovers the filter
/// (the `N/(N − 1)` rescaling included), where plain Welch against the raw force does not.
#[test]
fn synchronous_averaging_removes_the_passive_part_and_keeps_the_response() {
    let fs = 1000.0;
    let n = 20_000;
    let settings = ProbeSettings::default();
    // Known response: a first-order low-pass of gain 0.8 at 6 Hz corner (exact discrete form).
    let a = (-2.0 * PI * 6.0 / fs).exp();
    let gain = |f: f64| {
        let z1 = Complex::new(0.0, -2.0 * PI * f / fs).exp();
        (1.0 - a) * 0.8 / (Complex::new(1.0, 0.0) - z1 * a)
    };
    let passive: Vec<f64> = (0..n)
        .map(|k| {
            let t = k as f64 / fs;
            30.0 * (2.0 * PI * 2.0 * t).sin() + 12.0 * (2.0 * PI * 11.0 * t + 0.3).sin()
        })
        .collect();
    let mut records = Vec::new();
    for pass in 0..6u64 {
        let mut probe = ProbeNoise::new(1.0, 20.0, fs, 20.0, 40 + pass).unwrap();
        let mut noise = ProbeNoise::new(1.0, 400.0, fs, 2.0, 900 + pass).unwrap();
        let u: Vec<f64> = (0..n).map(|_| probe.next_sample()).collect();
        let mut state = 0.0;
        let y: Vec<f64> = u
            .iter()
            .zip(&passive)
            .map(|(u, p)| {
                state = a * state + (1.0 - a) * 0.8 * u;
                p + state + noise.next_sample()
            })
            .collect();
        records.push((u, y));
    }
    let passes: Vec<(&[f64], &[f64])> = records
        .iter()
        .map(|(u, y)| (u.as_slice(), y.as_slice()))
        .collect();
    let frf = dpcs::design::identify::frf_synchronous(&passes, fs, &settings).unwrap();
    let raw = dpcs::design::identify::welch_frf(&records[0].0, &records[0].1, fs, 2000, 1.0, 20.0)
        .unwrap();
    let mut worst: f64 = 0.0;
    let mut worst_raw: f64 = 0.0;
    for (i, f) in frf.frequency_hz.iter().enumerate() {
        let want = gain(*f);
        worst = worst.max(((frf.at(i) - want) / want).norm());
        worst_raw = worst_raw.max(((raw.at(i) - want) / want).norm());
    }
    println!("synchronous averaging: worst relative error {worst:.4}, plain Welch {worst_raw:.4}");
    assert!(
        worst < 0.1,
        "synchronous averaging off by {:.1} %",
        100.0 * worst
    );
    // The passive harmonics at 2 and 11 Hz spoil the plain estimate there.
    assert!(
        worst_raw > 3.0 * worst,
        "plain Welch {worst_raw}, averaged {worst}"
    );
}
