//! Synthesis against independent references: a Riccati bisection and Fridman's published example.

mod common;
use common::fridman_plant;

use dpcs_lmi::synth::{
    synthesise, verify, Controller, EpsSearch, ForceLimit, PolytopicPlant, SynthesisSettings,
    SynthesisStatus, VerifySettings,
};
use dpcs_lmi::LmiError;
use nalgebra::{dmatrix, DMatrix};

/// Matrix sign function by the scaled Newton iteration; `None` if it does not converge
/// (eigenvalues on or near the imaginary axis).
fn sign_function(h: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = h.nrows();
    let mut z = h.clone();
    for _ in 0..100 {
        let zinv = z.clone().try_inverse()?;
        let det = z.determinant().abs();
        let c = if det > 0.0 {
            det.powf(1.0 / n as f64)
        } else {
            1.0
        };
        let next = (&z / c + zinv * c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < 1e-13 {
            // The sign function squares to the identity.
            let err = (&z * &z - DMatrix::identity(n, n)).norm();
            return (err < 1e-6).then_some(z);
        }
    }
    None
}

/// Is γ achievable by state feedback? Standard H∞ ARE (D11 = 0, D12'C1 = 0, D12'D12 = R > 0):
/// `A'X + XA + X(B1B1'/γ² − B2R⁻¹B2')X + C1'C1 = 0` must have a stabilising solution X ⪰ 0.
fn riccati_feasible(
    a: &DMatrix<f64>,
    b1: &DMatrix<f64>,
    b2: &DMatrix<f64>,
    c1: &DMatrix<f64>,
    r: f64,
    gamma: f64,
) -> bool {
    let n = a.nrows();
    let g = b1 * b1.transpose() / (gamma * gamma) - b2 * b2.transpose() / r;
    let mut ham = DMatrix::zeros(2 * n, 2 * n);
    ham.view_mut((0, 0), (n, n)).copy_from(a);
    ham.view_mut((0, n), (n, n)).copy_from(&g);
    ham.view_mut((n, 0), (n, n))
        .copy_from(&(-(c1.transpose() * c1)));
    ham.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let Some(w) = sign_function(&ham) else {
        return false;
    };
    // (W + I) [I; X] = 0  ⇒  [W12; W22 + I] X = −[W11 + I; W21]
    let i = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + &i));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + &i)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    let Ok(x) = lhs.clone().svd(true, true).solve(&rhs, 1e-12) else {
        return false;
    };
    let x = (&x + x.transpose()) * 0.5;
    let residual = a.transpose() * &x + &x * a + &x * &g * &x + c1.transpose() * c1;
    let min_eig = x.clone().symmetric_eigenvalues().min();
    residual.norm() < 1e-6 * (1.0 + x.norm()) && min_eig > -1e-9
}

#[test]
fn controller_i_matches_the_riccati_h_infinity_optimum() {
    let a = dmatrix![0.5, 1.0, 0.0; 0.0, -1.0, 1.0; 1.0, 0.0, -2.0];
    let b1 = dmatrix![1.0; 0.0; 0.5];
    let b2 = dmatrix![0.0; 0.0; 1.0];
    let qu = 0.5;
    let c1 = dmatrix![1.0, 0.0, 0.0; 0.0, 1.0, 0.0; 0.0, 0.0, 0.0];
    let d12 = dmatrix![0.0; 0.0; qu];
    let d11 = DMatrix::zeros(3, 1);

    // Independent reference: bisection on the Hamiltonian/Riccati test.
    let (mut lo, mut hi) = (1e-3, 1e3);
    assert!(
        riccati_feasible(&a, &b1, &b2, &c1, qu * qu, hi)
            && !riccati_feasible(&a, &b1, &b2, &c1, qu * qu, lo)
    );
    while hi / lo - 1.0 > 1e-8 {
        let mid = (lo * hi).sqrt();
        if riccati_feasible(&a, &b1, &b2, &c1, qu * qu, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let gamma_ref = hi;

    let plant = PolytopicPlant::new(vec![a], vec![b1], vec![c1], b2, d11, d12).unwrap();
    let s = synthesise(
        &plant,
        Controller::NoDelay,
        None,
        &SynthesisSettings::default(),
    )
    .unwrap();
    assert_eq!(s.status, SynthesisStatus::Feasible);
    let gamma = s.gamma.unwrap();
    let rel = (gamma - gamma_ref).abs() / gamma_ref;
    assert!(
        rel < 1e-3,
        "LMI γ = {gamma}, Riccati γ = {gamma_ref}, rel {rel:e}"
    );
    // The certified γ can only be above the true optimum.
    assert!(gamma >= gamma_ref * (1.0 - 1e-6));
    let v = verify(
        &plant,
        s.gain.as_ref().unwrap(),
        gamma,
        [0.0, 0.0],
        None,
        None,
        &VerifySettings::default(),
    );
    assert!(v.spectral_abscissa[0] < 0.0 && v.peak_below_gamma, "{v:?}");
}

#[test]
fn controller_iii_reproduces_fridmans_example() {
    // Fridman 2014, p. 211: τ(t) ∈ [0, 0.3], fast-varying; published γ at two values of ε.
    let plant = fridman_plant();
    for (eps, gamma_ref, k_ref) in [
        (0.7, 1.06887, [-3.0235, -1.2892]),
        (0.5, 1.05897, [-3.1480, -1.3682]),
    ] {
        let settings = SynthesisSettings {
            eps: EpsSearch::Fixed(eps),
            ..Default::default()
        };
        let s = synthesise(
            &plant,
            Controller::IntervalDelay { h1: 0.0, h2: 0.3 },
            None,
            &settings,
        )
        .unwrap();
        assert_eq!(s.status, SynthesisStatus::Feasible, "{s:?}");
        let gamma = s.gamma.unwrap();
        assert!(
            (gamma - gamma_ref).abs() < 1e-3,
            "ε = {eps}: γ = {gamma}, reference {gamma_ref}"
        );
        let k = s.gain.unwrap();
        // The gain at the optimum is not unique; only a loose check.
        assert!(
            (k[(0, 0)] - k_ref[0]).abs() < 0.1 && (k[(0, 1)] - k_ref[1]).abs() < 0.1,
            "K = {k}"
        );
    }
}

#[test]
fn interval_form_with_positive_lower_bound_reproduces_the_zero_based_one() {
    // §D.4 remark: the §D.3 LMI with h1 → 0⁺ reproduces γ = 1.06887 at ε = 0.7.
    let plant = fridman_plant();
    let settings = SynthesisSettings {
        eps: EpsSearch::Fixed(0.7),
        rel_tol: 1e-4,
        ..Default::default()
    };
    let s = synthesise(
        &plant,
        Controller::IntervalDelay { h1: 0.1, h2: 0.3 },
        None,
        &settings,
    )
    .unwrap();
    let gamma = s.gamma.unwrap();
    assert!((gamma - 1.06887).abs() < 2e-3, "γ = {gamma}");
}

#[test]
fn unstabilisable_plant_is_infeasible_and_returns_no_gain() {
    let plant = PolytopicPlant::new(
        vec![dmatrix![1.0, 0.0; 0.0, -1.0]],
        vec![dmatrix![1.0; 1.0]],
        vec![dmatrix![1.0, 1.0]],
        dmatrix![0.0; 1.0],
        dmatrix![0.0],
        dmatrix![1.0],
    )
    .unwrap();
    let s = synthesise(
        &plant,
        Controller::NoDelay,
        None,
        &SynthesisSettings::default(),
    )
    .unwrap();
    assert_eq!(s.status, SynthesisStatus::Infeasible);
    assert!(s.gain.is_none() && s.gamma.is_none());
}

#[test]
fn bad_input_is_a_typed_error_naming_the_argument() {
    let ok = fridman_plant();
    let a = || vec![dmatrix![1.0, 0.5; 0.1, -1.0]];
    let err = PolytopicPlant::new(
        vec![dmatrix![1.0, 0.5; 0.1, -1.0], dmatrix![1.0]],
        vec![dmatrix![0.0; 1.0]],
        vec![dmatrix![0.0, 1.0]],
        dmatrix![1.3; -1.0],
        dmatrix![0.0],
        dmatrix![0.1],
    )
    .unwrap_err();
    assert!(
        matches!(&err, LmiError::Shape { context, .. } if context == "plant.A[1]"),
        "{err}"
    );
    let err = PolytopicPlant::new(
        a(),
        vec![dmatrix![0.0; 1.0]],
        vec![dmatrix![0.0, 1.0]],
        dmatrix![1.3; f64::NAN],
        dmatrix![0.0],
        dmatrix![0.1],
    )
    .unwrap_err();
    assert!(
        matches!(&err, LmiError::NonFinite { argument, row: 1, .. } if argument == "plant.B2"),
        "{err}"
    );
    let err = PolytopicPlant::new(
        a(),
        vec![dmatrix![0.0; 1.0]],
        vec![dmatrix![0.0, 1.0]],
        dmatrix![1.3; -1.0],
        dmatrix![0.0],
        dmatrix![0.1, 0.0],
    )
    .unwrap_err();
    assert!(
        matches!(&err, LmiError::Shape { context, .. } if context == "plant.D12"),
        "{err}"
    );

    let settings = SynthesisSettings::default();
    let err = synthesise(
        &ok,
        Controller::IntervalDelay { h1: 0.2, h2: 0.1 },
        None,
        &settings,
    )
    .unwrap_err();
    assert!(
        matches!(&err, LmiError::OutOfRange { argument, .. } if argument == "delay.h2"),
        "{err}"
    );
    let err = synthesise(&ok, Controller::ConstantDelay { h: -0.1 }, None, &settings).unwrap_err();
    assert!(
        matches!(&err, LmiError::OutOfRange { argument, .. } if argument == "delay.h"),
        "{err}"
    );
    let force = ForceLimit {
        u_max: vec![0.0],
        rho: 1.0,
    };
    let err = synthesise(&ok, Controller::NoDelay, Some(&force), &settings).unwrap_err();
    assert!(
        matches!(&err, LmiError::OutOfRange { argument, .. } if argument == "force.u_max[0]"),
        "{err}"
    );
    let force = ForceLimit {
        u_max: vec![1.0, 2.0],
        rho: 1.0,
    };
    let err = synthesise(&ok, Controller::NoDelay, Some(&force), &settings).unwrap_err();
    assert!(
        matches!(&err, LmiError::Shape { context, .. } if context == "force.u_max"),
        "{err}"
    );
}

#[test]
fn rescaling_the_data_leaves_gamma_and_the_gain_unchanged() {
    // §A.6: states, input and time scaled; disturbance scaled by sw ⇒ γ_phys = γs / sw.
    use dpcs_lmi::synth::Scaling;
    let plant = fridman_plant();
    let plain = SynthesisSettings {
        eps: EpsSearch::Fixed(0.7),
        ..Default::default()
    };
    let scaled = SynthesisSettings {
        scaling: Scaling {
            state: vec![2.0, 0.5],
            input: 3.0,
            disturbance: 4.0,
            time: 0.5,
        },
        // ε is in the LMI's time unit: the same descriptor weight in physical time is ε / T0.
        eps: EpsSearch::Fixed(0.7 / 0.5),
        ..Default::default()
    };
    let ctrl = Controller::IntervalDelay { h1: 0.0, h2: 0.3 };
    let a = synthesise(&plant, ctrl, None, &plain).unwrap();
    let b = synthesise(&plant, ctrl, None, &scaled).unwrap();
    let (ga, gb) = (a.gamma.unwrap(), b.gamma.unwrap());
    assert!((ga - gb).abs() / ga < 1e-4, "γ {ga} vs {gb}");
    assert!((b.gamma_scaled.unwrap() / 4.0 - gb).abs() < 1e-12);
    let (ka, kb) = (a.gain.unwrap(), b.gain.unwrap());
    assert!((&ka - &kb).amax() < 1e-2 * ka.amax(), "K {ka} vs {kb}");
}
