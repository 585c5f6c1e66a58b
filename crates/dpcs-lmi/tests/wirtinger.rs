//! The Wirtinger-based delay LMIs against independent references: the exact delay margin of a
//! classic example (characteristic equation), published LMI delay bounds, the Jensen LMIs they
//! contain, and an a-posteriori frequency-domain check of the designed gain.

mod common;
use common::fridman_plant;

use dpcs_lmi::synth::{
    certify, synthesise, verify, Controller, DelayBound, EpsSearch, GammaMethod, PolytopicPlant,
    SynthesisSettings, SynthesisStatus, VerifySettings,
};
use nalgebra::{dmatrix, DMatrix};

/// The classic stability example `ẋ = A x + Ad x(t − h)` with `A = [−2 0; 0 −0.9]`,
/// `Ad = [−1 0; −1 −1]`, written as a plant with `B2 = Ad`, `K = I` and no disturbance path.
fn classic() -> (PolytopicPlant, DMatrix<f64>) {
    let plant = PolytopicPlant::new(
        vec![dmatrix![-2.0, 0.0; 0.0, -0.9]],
        vec![DMatrix::zeros(2, 1)],
        vec![DMatrix::zeros(1, 2)],
        dmatrix![-1.0, 0.0; -1.0, -1.0],
        DMatrix::zeros(1, 1),
        DMatrix::zeros(1, 2),
    )
    .unwrap();
    (plant, DMatrix::identity(2, 2))
}

/// Exact constant-delay margin of the classic example. `A` and `Ad` are lower triangular, so the
/// characteristic function is `(s + 2 + e^{−sh})(s + 0.9 + e^{−sh})`; the first factor is stable
/// for every h (|e^{−sh}| = 1 < 2), the second crosses at `s = jω` with `cos ωh = −0.9`,
/// `sin ωh = ω`.
fn exact_margin() -> f64 {
    let omega = (1.0f64 - 0.81).sqrt();
    (std::f64::consts::PI - 0.9f64.acos()) / omega
}

fn stability_settings(bound: DelayBound) -> SynthesisSettings {
    SynthesisSettings {
        method: GammaMethod::Bisection,
        delay_bound: bound,
        // No disturbance path: any γ in the bracket is certified iff the loop is proven stable.
        gamma_min: 0.5,
        gamma_max: 2.0,
        rel_tol: 0.2,
        search_tol: 0.2,
        eps: EpsSearch::Grid {
            values: vec![0.1, 0.3, 1.0, 3.0, 10.0],
            refine: 4,
        },
        ..Default::default()
    }
}

/// Largest constant delay the LMI proves stable, by bisection to 1e-3 relative.
fn lmi_delay_margin(bound: DelayBound) -> f64 {
    let (plant, k) = classic();
    let settings = stability_settings(bound);
    let proven = |h: f64| {
        let s = certify(&plant, Controller::ConstantDelay { h }, &k, None, &settings).unwrap();
        s.status == SynthesisStatus::Feasible
    };
    let (mut lo, mut hi) = (1.0, 8.0);
    assert!(proven(lo), "h = {lo} must be provable");
    assert!(!proven(hi), "h = {hi} is beyond the exact margin");
    while hi / lo - 1.0 > 1e-3 {
        let mid = 0.5 * (lo + hi);
        if proven(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn classic_example_delay_margins_match_the_published_lmi_bounds() {
    let exact = exact_margin();
    assert!((exact - 6.1725).abs() < 1e-3, "exact margin {exact}");
    let jensen = lmi_delay_margin(DelayBound::Jensen);
    let wirtinger = lmi_delay_margin(DelayBound::Wirtinger);
    println!("delay margin: Jensen {jensen:.4}, Wirtinger {wirtinger:.4}, exact {exact:.4}");
    // No sufficient condition may prove stability beyond the exact margin.
    assert!(wirtinger <= exact && jensen <= exact);
    // Published (recalled, Seuret & Gouaisbaut 2013, Example 1, constant delay): Jensen-based
    // LKF 4.472, Wirtinger-based Theorem 5 6.059.
    assert!(
        (jensen - 4.472).abs() < 0.01 * 4.472,
        "Jensen {jensen} vs 4.472"
    );
    assert!(
        (wirtinger - 6.059).abs() < 0.01 * 6.059,
        "Wirtinger {wirtinger} vs 6.059"
    );
}

/// Fridman's plant with a second vertex (A21 0.1 → 0.3), so the polytope matters.
fn two_vertex_plant() -> PolytopicPlant {
    PolytopicPlant::new(
        vec![dmatrix![1.0, 0.5; 0.1, -1.0], dmatrix![1.0, 0.5; 0.3, -1.0]],
        vec![dmatrix![0.0; 1.0], dmatrix![0.0; 1.0]],
        vec![dmatrix![0.0, 1.0], dmatrix![0.0, 1.0]],
        dmatrix![1.3; -1.0],
        dmatrix![0.0],
        dmatrix![0.1],
    )
    .unwrap()
}

fn gamma_of(plant: &PolytopicPlant, controller: Controller, settings: &SynthesisSettings) -> f64 {
    let s = synthesise(plant, controller, None, settings).unwrap();
    assert_eq!(s.status, SynthesisStatus::Feasible, "{controller:?}: {s:?}");
    s.gamma.unwrap()
}

#[test]
fn wirtinger_gamma_is_never_above_jensen_gamma() {
    let controllers = [
        Controller::ConstantDelay { h: 0.3 },
        Controller::IntervalDelay { h1: 0.0, h2: 0.3 },
        Controller::IntervalDelay { h1: 0.1, h2: 0.3 },
    ];
    for (name, plant) in [
        ("Fridman", fridman_plant()),
        ("two-vertex", two_vertex_plant()),
    ] {
        for controller in controllers {
            for eps in [0.5, 0.7] {
                let settings = |bound| SynthesisSettings {
                    method: GammaMethod::Bisection,
                    eps: EpsSearch::Fixed(eps),
                    delay_bound: bound,
                    ..Default::default()
                };
                let gj = gamma_of(&plant, controller, &settings(DelayBound::Jensen));
                let gw = gamma_of(&plant, controller, &settings(DelayBound::Wirtinger));
                println!("{name} {controller:?} ε = {eps}: Jensen {gj:.6}, Wirtinger {gw:.6}");
                // At a fixed ε the Wirtinger LMI contains the Jensen one: equal γ at worst, up to
                // the bisection tolerance (1e-5 relative).
                assert!(gw <= gj * (1.0 + 2e-5), "{name} {controller:?} ε = {eps}");
            }
        }
    }
}

#[test]
fn wirtinger_gain_passes_the_independent_frequency_check() {
    let plant = two_vertex_plant();
    let settings = SynthesisSettings {
        delay_bound: DelayBound::Wirtinger,
        ..Default::default()
    };
    for controller in [
        Controller::ConstantDelay { h: 0.3 },
        Controller::IntervalDelay { h1: 0.0, h2: 0.3 },
    ] {
        let s = synthesise(&plant, controller, None, &settings).unwrap();
        assert_eq!(s.status, SynthesisStatus::Feasible, "{s:?}");
        let (k, gamma) = (s.gain.unwrap(), s.gamma.unwrap());
        let v = verify(
            &plant,
            &k,
            gamma,
            controller.delay_range(),
            None,
            None,
            &VerifySettings::default(),
        );
        println!(
            "{controller:?}: γ = {gamma:.5}, K = {k:.4}, peak {:.5}, abscissa {:?}",
            v.peak_max, v.spectral_abscissa
        );
        assert!(v.spectral_abscissa.iter().all(|a| *a < 0.0), "{v:?}");
        assert!(v.peak_below_gamma, "peak {} > γ {gamma}", v.peak_max);
        // The peak at τ = h must be positive and of the order of γ (a sanity bound on the check).
        assert!(v.peak_max > 0.5 * gamma, "peak {} vs γ {gamma}", v.peak_max);
    }
}

#[test]
fn certify_rejects_a_gain_of_the_wrong_shape() {
    let plant = fridman_plant();
    let err = certify(
        &plant,
        Controller::ConstantDelay { h: 0.3 },
        &DMatrix::zeros(2, 2),
        None,
        &SynthesisSettings::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("gain"), "{err}");
}
