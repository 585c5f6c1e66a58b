//! Estimator checks against independent references: the Kalman filter (λ = 0), the full
//! least-squares minimiser of the robust cost, a reduced-model Kalman update (per-channel
//! arrival), and Monte-Carlo error statistics.

use dpcs_core::control::estimation::{
    closed_form_prediction, direct_form_prediction, pantograph_model, Arrival, DiscreteModel,
    Estimator, IntermittentKalman, ModelSensitivity, PantographModelConfig, RobustEstimator,
    SensorConfig, Signal, UnknownArrivalFilter,
};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::ConfigError;
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

fn randn(rng: &mut StdRng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.sample::<f64, _>(StandardNormal))
}

fn spd(rng: &mut StdRng, n: usize, floor: f64) -> DMatrix<f64> {
    let g = randn(rng, n, n);
    let mut m = &g * g.transpose() * (1.0 / n as f64) + DMatrix::identity(n, n) * floor;
    m = (&m + m.transpose()) * 0.5;
    m
}

struct Random {
    model: DiscreteModel,
    sens: ModelSensitivity,
}

fn random_problem(rng: &mut StdRng, n: usize, nw: usize, nu: usize, p: usize, m: usize) -> Random {
    let a = randn(rng, n, n) * (0.9 / (n as f64).sqrt());
    let model = DiscreteModel {
        a,
        b_u: randn(rng, n, nu),
        b_w: randn(rng, n, nw),
        c: randn(rng, p, n),
        q: spd(rng, nw, 0.3),
        r: spd(rng, p, 0.3),
    };
    let sens = ModelSensitivity {
        d_a: (0..m).map(|_| randn(rng, n, n) * 0.3).collect(),
        d_bw: (0..m).map(|_| randn(rng, n, nw) * 0.3).collect(),
        d_bu: (0..m).map(|_| randn(rng, n, nu) * 0.3).collect(),
        d_c: (0..m).map(|_| randn(rng, p, n) * 0.3).collect(),
    };
    Random { model, sens }
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

fn relv(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let s: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / s.max(f64::MIN_POSITIVE)
}

#[test]
fn robust_with_zero_penalty_is_the_kalman_filter() {
    let mut rng = StdRng::seed_from_u64(7);
    let pr = random_problem(&mut rng, 6, 2, 1, 4, 3);
    let x0 = vec![0.3, -0.1, 0.0, 0.5, 1.0, -2.0];
    let p0 = spd(&mut rng, 6, 0.1);
    let mut kf = IntermittentKalman::new(pr.model.clone(), &x0, &p0).unwrap();
    let mut rb = RobustEstimator::new(pr.model.clone(), &pr.sens, 0.0, &x0, &p0).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..300 {
        let u = [rng.sample::<f64, _>(StandardNormal)];
        let y: Vec<f64> = (0..4)
            .map(|_| rng.sample::<f64, _>(StandardNormal))
            .collect();
        let flags: Vec<bool> = (0..4).map(|_| rng.random::<f64>() < 0.6).collect();
        let arrival = match k % 3 {
            0 => Arrival::All,
            1 => Arrival::Channels(&flags),
            _ => {
                if flags[0] {
                    Arrival::All
                } else {
                    Arrival::None
                }
            }
        };
        kf.step(&u, &y, arrival).unwrap();
        rb.step(&u, &y, arrival).unwrap();
        worst = worst
            .max(relv(rb.estimate(), kf.estimate()))
            .max(rel(rb.covariance(), kf.covariance()));
    }
    eprintln!("λ = 0 vs Kalman: {worst:e}");
    assert!(worst < 1e-12, "λ = 0 differs from Kalman by {worst:e}");
}

/// The full least-squares minimiser of J + the residual term, by the normal equations (LU).
#[allow(clippy::too_many_arguments)]
fn full_least_squares(
    model: &DiscreteModel,
    s: &DMatrix<f64>,
    t: &DMatrix<f64>,
    s_k: &DVector<f64>,
    lambda: f64,
    x_hat: &DVector<f64>,
    pi: &DMatrix<f64>,
    u: &DVector<f64>,
    y: &DVector<f64>,
) -> (DVector<f64>, DMatrix<f64>) {
    let (n, nw) = (model.a.nrows(), model.b_w.ncols());
    let mut g = DMatrix::zeros(n, n + nw);
    g.view_mut((0, 0), (n, n)).copy_from(&model.a);
    g.view_mut((0, n), (n, nw)).copy_from(&model.b_w);
    let mut l = DMatrix::zeros(s.nrows(), n + nw);
    l.view_mut((0, 0), (s.nrows(), n)).copy_from(s);
    l.view_mut((0, n), (s.nrows(), nw)).copy_from(t);
    let h = &model.c * &g;
    let r_inv = model.r.clone().try_inverse().unwrap();
    let pi_inv = pi.clone().try_inverse().unwrap();
    let mut hess = l.transpose() * &l * lambda + h.transpose() * &r_inv * &h;
    let mut top = hess.view_mut((0, 0), (n, n));
    top += &pi_inv;
    let mut bot = hess.view_mut((n, n), (nw, nw));
    bot += model.q.clone().try_inverse().unwrap();
    let mut rhs = DVector::zeros(n + nw);
    rhs.rows_mut(0, n).copy_from(&(&pi_inv * x_hat));
    rhs -= l.transpose() * s_k * lambda;
    rhs += h.transpose() * &r_inv * (y - &model.c * &model.b_u * u);
    let lu = hess.clone().lu();
    let z = lu.solve(&rhs).unwrap();
    let hinv = lu.try_inverse().unwrap();
    (&g * z + &model.b_u * u, &g * hinv * g.transpose())
}

/// Kalman measurement update written out with explicit inverses (a second implementation).
fn reference_update(
    model: &DiscreteModel,
    x: &DVector<f64>,
    p: &DMatrix<f64>,
    y: &DVector<f64>,
) -> (DVector<f64>, DMatrix<f64>) {
    let c = &model.c;
    let s = c * p * c.transpose() + &model.r;
    let k = p * c.transpose() * s.try_inverse().unwrap();
    (x + &k * (y - c * x), p - &k * c * p)
}

#[test]
fn closed_direct_recursive_and_least_squares_forms_agree() {
    let mut rng = StdRng::seed_from_u64(11);
    let mut worst: f64 = 0.0;
    for trial in 0..20 {
        let (n, nw, p, m) = (3 + trial % 5, 1 + trial % 3, 2 + trial % 4, 1 + trial % 3);
        let pr = random_problem(&mut rng, n, nw, 1, p, m);
        let (s, t, umat) = pr.sens.stacked(&pr.model);
        let lambda = [0.0, 0.1, 1.0, 10.0][trial % 4];
        let x_hat = DVector::from_fn(n, |_, _| rng.sample::<f64, _>(StandardNormal));
        let pi = spd(&mut rng, n, 0.2);
        let y = DVector::from_fn(p, |_, _| rng.sample::<f64, _>(StandardNormal));
        for with_input in [false, true] {
            // s_k = U u is zero without input: then the §F.2 closed form applies too.
            let u = DVector::from_element(1, if with_input { 0.7 } else { 0.0 });
            let s_k = &umat * &u;
            let (gz, p_dir) = direct_form_prediction(
                &pr.model.a,
                &pr.model.b_w,
                &pr.model.q,
                &s,
                &t,
                &s_k,
                lambda,
                &x_hat,
                &pi,
            )
            .unwrap();
            let x_dir = gz + &pr.model.b_u * &u;
            if !with_input {
                let (ax, p_cl) = closed_form_prediction(
                    &pr.model.a,
                    &pr.model.b_w,
                    &pr.model.q,
                    &s,
                    &t,
                    lambda,
                    &x_hat,
                    &pi,
                )
                .unwrap();
                worst = worst.max(rel(&p_cl, &p_dir));
                worst = worst.max((&ax - (&x_dir - &pr.model.b_u * &u)).norm() / x_dir.norm());
            }
            let (x_ls, p_ls) =
                full_least_squares(&pr.model, &s, &t, &s_k, lambda, &x_hat, &pi, &u, &y);
            let (x_dir_up, p_dir_up) = reference_update(&pr.model, &x_dir, &p_dir, &y);
            worst = worst.max((&x_dir_up - &x_ls).norm() / x_ls.norm());
            worst = worst.max(rel(&p_dir_up, &p_ls));
            let mut est =
                RobustEstimator::new(pr.model.clone(), &pr.sens, lambda, x_hat.as_slice(), &pi)
                    .unwrap();
            est.step(u.as_slice(), y.as_slice(), Arrival::All).unwrap();
            worst = worst.max(relv(est.estimate(), x_ls.as_slice()));
            worst = worst.max(rel(est.covariance(), &p_ls));
        }
    }
    eprintln!("closed/direct/recursive vs least squares: {worst:e}");
    assert!(worst < 1e-10, "forms disagree by {worst:e}");
}

#[test]
fn per_channel_arrival_equals_the_reduced_model_update() {
    let mut rng = StdRng::seed_from_u64(3);
    let pr = random_problem(&mut rng, 5, 2, 1, 4, 2);
    let x0 = vec![0.1, 0.2, -0.3, 0.0, 1.0];
    let p0 = spd(&mut rng, 5, 0.3);
    let flags = [true, false, true, false];
    let y = [0.5, 99.0, -0.2, 42.0];
    let u = [0.3];
    for lambda in [0.0, 2.0] {
        let mut full = RobustEstimator::new(pr.model.clone(), &pr.sens, lambda, &x0, &p0).unwrap();
        full.step(&u, &y, Arrival::Channels(&flags)).unwrap();
        // Reduced model: keep rows 0 and 2 of C, R and of every ∂C; same for the sensitivity rows.
        let keep = [0usize, 2];
        let pick = |m: &DMatrix<f64>| DMatrix::from_fn(2, m.ncols(), |i, j| m[(keep[i], j)]);
        let mut reduced = pr.model.clone();
        reduced.c = pick(&pr.model.c);
        reduced.r = DMatrix::from_fn(2, 2, |i, j| pr.model.r[(keep[i], keep[j])]);
        let sens = ModelSensitivity {
            d_c: pr.sens.d_c.iter().map(pick).collect(),
            ..pr.sens.clone()
        };
        let mut small = RobustEstimator::new(reduced, &sens, lambda, &x0, &p0).unwrap();
        small.step(&u, &[y[0], y[2]], Arrival::All).unwrap();
        assert!(relv(full.estimate(), small.estimate()) < 1e-12);
        assert!(rel(full.covariance(), small.covariance()) < 1e-12);
    }
}

fn pantograph_setup(channels: Vec<Signal>, noise: Vec<f64>) -> (DiscreteModel, ModelSensitivity) {
    let sensor = SensorConfig {
        channels,
        noise_std: noise,
        ..Default::default()
    };
    let m = pantograph_model(
        &PantographParams::sss400plus(),
        &sensor,
        &PantographModelConfig::default(),
    )
    .unwrap();
    (m.model, m.sensitivity)
}

/// Builds a fresh estimator from (x0, P0).
type MakeEstimator = dyn Fn(&[f64], &DMatrix<f64>) -> Box<dyn Estimator>;

fn chol(m: &DMatrix<f64>) -> DMatrix<f64> {
    m.clone().cholesky().unwrap().l()
}

/// Runs `runs` Monte-Carlo trajectories of the exact model and returns, at `check` steps, the
/// filter covariance and the empirical error covariance.
fn monte_carlo(
    model: &DiscreteModel,
    make: &MakeEstimator,
    gamma_bar: f64,
    runs: usize,
    check: &[usize],
) -> Vec<(DMatrix<f64>, DMatrix<f64>)> {
    let n = model.a.nrows();
    let p = model.c.nrows();
    let mut rng = StdRng::seed_from_u64(2024);
    let x0 = vec![0.0; n];
    let p0 = DMatrix::from_diagonal(&DVector::from_fn(
        n,
        |i, _| {
            if i % 2 == 0 {
                4e-6
            } else {
                1e-2
            }
        },
    ));
    let (l0, lq, lr) = (chol(&p0), chol(&model.q), chol(&model.r));
    let last = *check.iter().max().unwrap();
    let mut sums: Vec<DMatrix<f64>> = check.iter().map(|_| DMatrix::zeros(n, n)).collect();
    let mut covs: Vec<DMatrix<f64>> = check.iter().map(|_| DMatrix::zeros(n, n)).collect();
    for _ in 0..runs {
        let mut est = make(&x0, &p0);
        let mut x = &l0 * DVector::from_fn(n, |_, _| rng.sample::<f64, _>(StandardNormal));
        for k in 1..=last {
            let u = DVector::from_element(1, 10.0 * (0.05 * k as f64).sin());
            let w = &lq
                * DVector::from_fn(model.q.nrows(), |_, _| rng.sample::<f64, _>(StandardNormal));
            x = &model.a * &x + &model.b_u * &u + &model.b_w * w;
            let v = &lr * DVector::from_fn(p, |_, _| rng.sample::<f64, _>(StandardNormal));
            let eta = rng.random::<f64>() < gamma_bar;
            let y = if eta { &model.c * &x + v } else { v };
            let arrival = if eta { Arrival::All } else { Arrival::None };
            est.step(u.as_slice(), y.as_slice(), arrival).unwrap();
            if let Some(i) = check.iter().position(|&c| c == k) {
                let e = &x - DVector::from_column_slice(est.estimate());
                sums[i] += &e * e.transpose();
                covs[i] = est.covariance().clone();
            }
        }
    }
    sums.into_iter()
        .zip(covs)
        .map(|(s, c)| (c, s / runs as f64))
        .collect()
}

/// max over entries of |P^{-1/2} Σ P^{-1/2} − I|: 0 when the empirical covariance Σ equals P.
fn whitened_deviation(p: &DMatrix<f64>, sigma: &DMatrix<f64>) -> f64 {
    let l = chol(p);
    let li = l.try_inverse().unwrap();
    let e = &li * sigma * li.transpose();
    (e - DMatrix::identity(p.nrows(), p.nrows())).abs().max()
}

#[test]
fn kalman_covariance_matches_monte_carlo_errors() {
    // Exact model, no drops: the filter covariance is the true error covariance.
    let (model, _) = pantograph_setup(
        vec![
            Signal::Displacement(0),
            Signal::Displacement(2),
            Signal::Velocity(0),
        ],
        vec![1e-3, 1e-3, 0.02],
    );
    let m2 = model.clone();
    let make = move |x0: &[f64], p0: &DMatrix<f64>| -> Box<dyn Estimator> {
        Box::new(IntermittentKalman::new(m2.clone(), x0, p0).unwrap())
    };
    for (p, sigma) in monte_carlo(&model, &make, 1.0, 20_000, &[3, 30, 120]) {
        for i in 0..p.nrows() {
            let r = sigma[(i, i)] / p[(i, i)];
            assert!(
                (r - 1.0).abs() < 0.05,
                "state {i}: empirical/predicted variance {r}"
            );
        }
        let dev = whitened_deviation(&p, &sigma);
        eprintln!("kalman MC whitened deviation {dev:.4}");
        assert!(dev < 0.05, "whitened covariance deviates by {dev}");
    }
}

#[test]
fn unknown_arrival_covariance_matches_monte_carlo_errors() {
    let (model, _) = pantograph_setup(
        vec![
            Signal::Displacement(0),
            Signal::Displacement(1),
            Signal::Displacement(2),
        ],
        vec![1e-3, 1e-3, 1e-3],
    );
    let m2 = model.clone();
    let make = move |x0: &[f64], p0: &DMatrix<f64>| -> Box<dyn Estimator> {
        Box::new(UnknownArrivalFilter::new(m2.clone(), 0.7, x0, p0).unwrap())
    };
    for (p, sigma) in monte_carlo(&model, &make, 0.7, 20_000, &[3, 30, 120]) {
        for i in 0..p.nrows() {
            let r = sigma[(i, i)] / p[(i, i)];
            assert!(
                (r - 1.0).abs() < 0.05,
                "state {i}: empirical/predicted variance {r}"
            );
        }
        let dev = whitened_deviation(&p, &sigma);
        eprintln!("unknown-arrival MC whitened deviation {dev:.4}");
        assert!(dev < 0.05);
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let mut rng = StdRng::seed_from_u64(5);
    let pr = random_problem(&mut rng, 4, 1, 1, 2, 1);
    let x0 = [0.0; 4];
    let p0 = DMatrix::identity(4, 4);
    let field_of = |e: ConfigError| match e {
        ConfigError::OutOfRange { field, .. } | ConfigError::Invalid { field, .. } => field,
    };
    // Non-SPD covariances.
    let mut m = pr.model.clone();
    m.q = DMatrix::from_element(1, 1, -1.0);
    assert_eq!(
        field_of(IntermittentKalman::new(m, &x0, &p0).unwrap_err()),
        "model.q"
    );
    let mut m = pr.model.clone();
    m.r[(0, 1)] += 0.5; // asymmetric
    assert_eq!(
        field_of(IntermittentKalman::new(m, &x0, &p0).unwrap_err()),
        "model.r"
    );
    let mut p_bad = DMatrix::identity(4, 4);
    p_bad[(3, 3)] = 0.0;
    assert_eq!(
        field_of(IntermittentKalman::new(pr.model.clone(), &x0, &p_bad).unwrap_err()),
        "p0"
    );
    // Dimension mismatches.
    let mut m = pr.model.clone();
    m.c = DMatrix::zeros(2, 3);
    assert_eq!(
        field_of(IntermittentKalman::new(m, &x0, &p0).unwrap_err()),
        "model.c"
    );
    assert_eq!(
        field_of(IntermittentKalman::new(pr.model.clone(), &[0.0; 3], &p0).unwrap_err()),
        "x0"
    );
    let mut sens = pr.sens.clone();
    sens.d_bw[0] = DMatrix::zeros(4, 2);
    assert_eq!(
        field_of(RobustEstimator::new(pr.model.clone(), &sens, 1.0, &x0, &p0).unwrap_err()),
        "sensitivity.d_bw[0]"
    );
    assert_eq!(
        field_of(RobustEstimator::new(pr.model.clone(), &pr.sens, -1.0, &x0, &p0).unwrap_err()),
        "lambda"
    );
    let mut kf = IntermittentKalman::new(pr.model.clone(), &x0, &p0).unwrap();
    let e = kf.step(&[0.0], &[1.0, 2.0, 3.0], Arrival::All).unwrap_err();
    assert!(
        matches!(e, dpcs_core::control::estimation::EstimationError::Config(ConfigError::Invalid { ref field, .. }) if field == "y")
    );
    let e = kf.step(&[0.0, 1.0], &[1.0, 2.0], Arrival::All).unwrap_err();
    assert!(
        matches!(e, dpcs_core::control::estimation::EstimationError::Config(ConfigError::Invalid { ref field, .. }) if field == "u")
    );
    let e = kf
        .step(&[0.0], &[1.0, 2.0], Arrival::Channels(&[true]))
        .unwrap_err();
    assert!(
        matches!(e, dpcs_core::control::estimation::EstimationError::Config(ConfigError::Invalid { ref field, .. }) if field == "arrival")
    );
    // γ̄ outside (0, 1].
    for g in [0.0, -0.5, 1.0001, f64::INFINITY] {
        let e = UnknownArrivalFilter::new(pr.model.clone(), g, &x0, &p0).unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "gamma_bar"));
    }
}
