//! Faults injected into the estimators through their public API: a NaN or infinite sensor
//! reading, and a covariance that loses definiteness. Each ends in a typed error naming the
//! step (and the channel or the matrix), and a refused measurement leaves the estimator exactly
//! as it was.

use dpcs_core::control::estimation::{
    Arrival, DiscreteModel, EstimationError, Estimator, IntermittentKalman, ModelSensitivity,
    RobustEstimator, UnknownArrivalFilter,
};
use nalgebra::DMatrix;

fn scalar(v: f64) -> DMatrix<f64> {
    DMatrix::from_element(1, 1, v)
}

/// A scalar random walk `x⁺ = a x + u + w`, measured directly: `q`, `r` variances.
fn walk(a: f64) -> DiscreteModel {
    DiscreteModel {
        a: scalar(a),
        b_u: scalar(1.0),
        b_w: scalar(1.0),
        c: scalar(1.0),
        q: scalar(0.01),
        r: scalar(1.0),
    }
}

/// No parameter uncertainty: the robust estimator with any λ is then the Kalman filter.
fn no_sensitivity() -> ModelSensitivity {
    ModelSensitivity {
        d_a: vec![scalar(0.0)],
        d_bw: vec![scalar(0.0)],
        d_bu: vec![scalar(0.0)],
        d_c: vec![scalar(0.0)],
    }
}

fn estimators() -> Vec<(&'static str, Box<dyn Estimator>)> {
    let p0 = scalar(1.0);
    vec![
        (
            "kalman",
            Box::new(IntermittentKalman::new(walk(1.0), &[0.0], &p0).unwrap()),
        ),
        (
            "robust",
            Box::new(RobustEstimator::new(walk(1.0), &no_sensitivity(), 0.5, &[0.0], &p0).unwrap()),
        ),
        (
            "unknown arrival",
            Box::new(UnknownArrivalFilter::new(walk(1.0), 0.9, &[0.0], &p0).unwrap()),
        ),
    ]
}

/// A deterministic measurement record.
fn y(k: usize) -> f64 {
    (k as f64 * 0.7).sin() + 0.1 * k as f64
}

#[test]
fn a_non_finite_reading_is_refused_naming_the_step_and_leaves_the_estimate() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for ((name, mut faulty), (_, mut clean)) in estimators().into_iter().zip(estimators()) {
            for k in 0..5 {
                faulty.step(&[0.1], &[y(k)], Arrival::All).unwrap();
                clean.step(&[0.1], &[y(k)], Arrival::All).unwrap();
            }
            let before = (faulty.estimate().to_vec(), faulty.covariance().clone());
            let e = faulty.step(&[0.1], &[bad], Arrival::All).unwrap_err();
            match e {
                EstimationError::NonFiniteMeasurement {
                    step,
                    channel,
                    value,
                } => {
                    assert_eq!(step, 5, "{name}");
                    assert_eq!(channel, 0, "{name}");
                    assert!(
                        value.is_nan() == bad.is_nan() && !value.is_finite(),
                        "{name}"
                    );
                }
                other => panic!("{name}: expected NonFiniteMeasurement, got {other:?}"),
            }
            assert!(e.to_string().contains("estimator step 5"), "{name}: {e}");
            // Nothing moved: the refused step is as if it had not been made.
            assert_eq!(faulty.estimate(), &before.0[..], "{name}");
            assert_eq!(faulty.covariance(), &before.1, "{name}");
            for k in 5..10 {
                faulty.step(&[0.1], &[y(k)], Arrival::All).unwrap();
                clean.step(&[0.1], &[y(k)], Arrival::All).unwrap();
            }
            assert_eq!(faulty.estimate(), clean.estimate(), "{name}");
        }
    }
}

#[test]
fn a_non_finite_reading_on_a_lost_channel_is_ignored() {
    // Two sensors of one state: the lost one's garbage must not matter.
    let mut model = walk(1.0);
    model.c = DMatrix::from_column_slice(2, 1, &[1.0, 1.0]);
    model.r = DMatrix::identity(2, 2);
    let mut kf = IntermittentKalman::new(model.clone(), &[0.0], &scalar(1.0)).unwrap();
    let mut twin = IntermittentKalman::new(model, &[0.0], &scalar(1.0)).unwrap();
    kf.step(&[0.0], &[1.0, f64::NAN], Arrival::Channels(&[true, false]))
        .unwrap();
    twin.step(&[0.0], &[1.0, 123.0], Arrival::Channels(&[true, false]))
        .unwrap();
    assert_eq!(kf.estimate(), twin.estimate());
    let e = kf
        .step(&[0.0], &[1.0, f64::NAN], Arrival::Channels(&[false, true]))
        .unwrap_err();
    assert!(matches!(
        e,
        EstimationError::NonFiniteMeasurement {
            step: 1,
            channel: 1,
            ..
        }
    ));
}

#[test]
fn a_covariance_that_overflows_is_refused_at_the_first_update_naming_the_step() {
    // a = 1e60: each lost measurement multiplies P by a² = 1e120, so P0 = 1 overflows to +∞ in
    // the third prediction (1e360 > f64::MAX ≈ 1.8e308). Steps 0–2 lose their measurement; the
    // first one to arrive (step 3) meets an innovation covariance that is not positive definite.
    let a: f64 = 1e60;
    let overflow_step = (0..)
        .find(|k: &i32| (2 * (k + 1)) as f64 * a.log10() > f64::MAX.log10())
        .unwrap();
    assert_eq!(overflow_step, 2);
    let mut kf = IntermittentKalman::new(walk(a), &[0.0], &scalar(1.0)).unwrap();
    for _ in 0..=overflow_step {
        kf.step(&[0.0], &[], Arrival::None).unwrap();
    }
    assert!(kf.covariance()[(0, 0)].is_infinite());
    let e = kf.step(&[0.0], &[1.0], Arrival::All).unwrap_err();
    match e {
        EstimationError::NotPositiveDefinite { step, what } => {
            assert_eq!(step, overflow_step as u64 + 1);
            assert_eq!(what, "innovation covariance");
        }
        other => panic!("expected NotPositiveDefinite, got {other:?}"),
    }
    assert!(e.to_string().contains("estimator step 3"), "{e}");
}
