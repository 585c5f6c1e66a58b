//! Zero-order-hold discretisation (Van Loan), its parameter derivatives, and process-noise covariance.
//!
//! With `M = [[A, [Bw Bu]], [0, 0]]`, `exp(M Ts) = [[Ad, [Bwd Bud]], [0, I]]`. For a parameter ε with
//! `∂M = [[∂A, [∂Bw ∂Bu]], [0, 0]]`, the block exponential `exp([[M, ∂M], [0, M]] Ts)` carries
//! `∂exp(M Ts)/∂ε` in its upper-right block (`control-estimation.md` §A.7). Inputs are held
//! constant over each sample (ZOH) for both `u` and `w`.

use nalgebra::DMatrix;

use crate::error::{require_positive, ConfigError};

/// A continuous linear plant `ẋ = A x + Bw w + Bu u` (or, with the same shapes, its derivative
/// with respect to one parameter).
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousModel {
    /// State matrix, n×n.
    pub a: DMatrix<f64>,
    /// Disturbance / process-noise input, n×nw.
    pub b_w: DMatrix<f64>,
    /// Control input, n×nu.
    pub b_u: DMatrix<f64>,
}

/// ZOH-discretised matrices `x_{k+1} = Ad x_k + Bwd w_k + Bud u_k` (or their derivatives).
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteMatrices {
    /// n×n.
    pub ad: DMatrix<f64>,
    /// n×nw.
    pub bwd: DMatrix<f64>,
    /// n×nu.
    pub bud: DMatrix<f64>,
}

impl ContinuousModel {
    /// Checks shapes and finiteness; `path` prefixes field names in errors.
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        let n = self.a.nrows();
        if n == 0 || self.a.ncols() != n {
            return Err(ConfigError::invalid(
                format!("{path}.a"),
                format!("must be square and non-empty, got {}×{}", n, self.a.ncols()),
            ));
        }
        for (name, m) in [("b_w", &self.b_w), ("b_u", &self.b_u)] {
            if m.nrows() != n {
                return Err(ConfigError::invalid(
                    format!("{path}.{name}"),
                    format!(
                        "must have {n} rows (the state dimension), got {}",
                        m.nrows()
                    ),
                ));
            }
        }
        for (name, m) in [("a", &self.a), ("b_w", &self.b_w), ("b_u", &self.b_u)] {
            if m.iter().any(|v| !v.is_finite()) {
                return Err(ConfigError::invalid(
                    format!("{path}.{name}"),
                    "all entries must be finite",
                ));
            }
        }
        Ok(())
    }

    fn same_shape(&self, other: &Self, path: &str) -> Result<(), ConfigError> {
        for (name, x, y) in [
            ("a", &self.a, &other.a),
            ("b_w", &self.b_w, &other.b_w),
            ("b_u", &self.b_u, &other.b_u),
        ] {
            if x.shape() != y.shape() {
                return Err(ConfigError::invalid(
                    format!("{path}.{name}"),
                    format!(
                        "shape {:?} must equal the model's {:?}",
                        y.shape(),
                        x.shape()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The Van Loan generator `[[A, [Bw Bu]], [0, 0]]` scaled by `ts`.
    fn generator(&self, ts: f64) -> DMatrix<f64> {
        let n = self.a.nrows();
        let (nw, nu) = (self.b_w.ncols(), self.b_u.ncols());
        let mut m = DMatrix::zeros(n + nw + nu, n + nw + nu);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * ts));
        m.view_mut((0, n), (n, nw)).copy_from(&(&self.b_w * ts));
        m.view_mut((0, n + nw), (n, nu))
            .copy_from(&(&self.b_u * ts));
        m
    }
}

fn split(
    f: &DMatrix<f64>,
    row0: usize,
    col0: usize,
    n: usize,
    nw: usize,
    nu: usize,
) -> DiscreteMatrices {
    DiscreteMatrices {
        ad: f.view((row0, col0), (n, n)).into_owned(),
        bwd: f.view((row0, col0 + n), (n, nw)).into_owned(),
        bud: f.view((row0, col0 + n + nw), (n, nu)).into_owned(),
    }
}

/// ZOH discretisation with sample time `ts` \[s\] (> 0).
pub fn discretize(model: &ContinuousModel, ts: f64) -> Result<DiscreteMatrices, ConfigError> {
    model.validate("model")?;
    require_positive("ts", ts)?;
    let (n, nw, nu) = (model.a.nrows(), model.b_w.ncols(), model.b_u.ncols());
    Ok(split(&model.generator(ts).exp(), 0, 0, n, nw, nu))
}

/// ZOH discretisation and its derivative with respect to one parameter, whose continuous
/// derivative (∂A, ∂Bw, ∂Bu) is `derivative`. Returns `(value, derivative)`.
pub fn discretize_with_derivative(
    model: &ContinuousModel,
    derivative: &ContinuousModel,
    ts: f64,
) -> Result<(DiscreteMatrices, DiscreteMatrices), ConfigError> {
    model.validate("model")?;
    model.same_shape(derivative, "derivative")?;
    derivative.validate("derivative")?;
    require_positive("ts", ts)?;
    let (n, nw, nu) = (model.a.nrows(), model.b_w.ncols(), model.b_u.ncols());
    let s = n + nw + nu;
    let g = model.generator(ts);
    let dg = derivative.generator(ts);
    let mut big = DMatrix::zeros(2 * s, 2 * s);
    big.view_mut((0, 0), (s, s)).copy_from(&g);
    big.view_mut((s, s), (s, s)).copy_from(&g);
    big.view_mut((0, s), (s, s)).copy_from(&dg);
    let f = big.exp();
    Ok((split(&f, 0, 0, n, nw, nu), split(&f, 0, s, n, nw, nu)))
}

/// Covariance `Qd = ∫₀^Ts e^{As} Bw W Bwᵀ e^{Aᵀs} ds` of the discretised state noise for a
/// continuous white disturbance of spectral density `w_density` (nw×nw, symmetric ≥ 0), by Van Loan.
pub fn white_noise_covariance(
    a: &DMatrix<f64>,
    b_w: &DMatrix<f64>,
    w_density: &DMatrix<f64>,
    ts: f64,
) -> Result<DMatrix<f64>, ConfigError> {
    let model = ContinuousModel {
        a: a.clone(),
        b_w: b_w.clone(),
        b_u: DMatrix::zeros(a.nrows(), 0),
    };
    model.validate("model")?;
    require_positive("ts", ts)?;
    let nw = b_w.ncols();
    if w_density.shape() != (nw, nw) {
        return Err(ConfigError::invalid(
            "w_density",
            format!("must be {nw}×{nw}, got {:?}", w_density.shape()),
        ));
    }
    let n = a.nrows();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(&(-a * ts));
    m.view_mut((0, n), (n, n))
        .copy_from(&(b_w * w_density * b_w.transpose() * ts));
    m.view_mut((n, n), (n, n)).copy_from(&(a.transpose() * ts));
    let f = m.exp();
    let f12 = f.view((0, n), (n, n));
    let f22 = f.view((n, n), (n, n));
    let mut q = f22.transpose() * f12;
    super::small_matrix::symmetrize(&mut q);
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::plant::{augmented_plant, plant_derivatives, OutputWeights};
    use crate::pantograph::PantographParams;

    fn pantograph(k: f64) -> (PantographParams, ContinuousModel) {
        let p = PantographParams::sss400plus();
        let g = augmented_plant(&p, k, &OutputWeights::default()).unwrap();
        (
            p,
            ContinuousModel {
                a: g.a,
                b_w: g.b1,
                b_u: g.b2,
            },
        )
    }

    /// Composite Simpson rule for ∫₀^T f(s) ds with `n` (even) intervals, matrix-valued.
    fn simpson(f: impl Fn(f64) -> DMatrix<f64>, t: f64, n: usize) -> DMatrix<f64> {
        let h = t / n as f64;
        let mut acc = f(0.0) + f(t);
        for i in 1..n {
            acc += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        acc * (h / 3.0)
    }

    #[test]
    fn zoh_input_matrix_matches_quadrature() {
        let (_, m) = pantograph(4000.0);
        let ts = 1e-3;
        let d = discretize(&m, ts).unwrap();
        assert!((&d.ad - (&m.a * ts).exp()).abs().max() < 1e-14);
        let bu = simpson(|s| (&m.a * s).exp() * &m.b_u, ts, 200);
        let bw = simpson(|s| (&m.a * s).exp() * &m.b_w, ts, 200);
        assert!((&d.bud - &bu).abs().max() < 1e-10 * bu.abs().max());
        assert!((&d.bwd - &bw).abs().max() < 1e-10 * bw.abs().max());
    }

    #[test]
    fn white_noise_covariance_matches_quadrature() {
        let (_, m) = pantograph(4000.0);
        let ts = 2e-3;
        let w = DMatrix::from_element(1, 1, 900.0);
        let q = white_noise_covariance(&m.a, &m.b_w, &w, ts).unwrap();
        let reference = simpson(
            |s| {
                let e = (&m.a * s).exp();
                &e * &m.b_w * &w * m.b_w.transpose() * e.transpose()
            },
            ts,
            200,
        );
        assert!((&q - &reference).abs().max() < 1e-9 * reference.abs().max());
    }

    #[test]
    fn van_loan_derivatives_match_central_differences() {
        use crate::control::plant::UncertainParameter as U;
        let k = 4000.0;
        let (p, m) = pantograph(k);
        let rel = |x: &DMatrix<f64>, y: &DMatrix<f64>| (x - y).norm() / y.norm();
        // At 1 ms, ∂Bud/∂k ≈ 1e-18 and ∂Bud/∂k1 ≈ 1e-15 against |Bud| ≈ 2e-4: below what a
        // difference quotient can resolve (measured FD/FD disagreement 1e-2 and 1e-6), so Bud is
        // compared at 10 ms, where every block is resolvable.
        for (ts, check_bud) in [(1e-3, false), (1e-2, true)] {
            for d in plant_derivatives(&p, k).unwrap() {
                let dm = ContinuousModel {
                    a: d.a.clone(),
                    b_w: d.b1.clone(),
                    b_u: d.b2.clone(),
                };
                let (val, der) = discretize_with_derivative(&m, &dm, ts).unwrap();
                assert!((&val.ad - discretize(&m, ts).unwrap().ad).abs().max() < 1e-14);
                // Central differences along the continuous derivative direction (the exact
                // tangent for m1, the exact change for the affine c1, k1, k), step 1e-3 of the value.
                let theta = match d.parameter {
                    U::HeadMass => p.stages[0].mass,
                    U::HeadDamping => p.stages[0].damping,
                    U::HeadStiffness => p.stages[0].stiffness,
                    U::CatenaryStiffness => k,
                };
                let step = 1e-3 * theta;
                let shifted = |sgn: f64| {
                    let e = ContinuousModel {
                        a: &m.a + &dm.a * (sgn * step),
                        b_w: &m.b_w + &dm.b_w * (sgn * step),
                        b_u: &m.b_u + &dm.b_u * (sgn * step),
                    };
                    discretize(&e, ts).unwrap()
                };
                let (hi, lo) = (shifted(1.0), shifted(-1.0));
                let fd_a = (&hi.ad - &lo.ad) / (2.0 * step);
                let fd_w = (&hi.bwd - &lo.bwd) / (2.0 * step);
                let fd_u = (&hi.bud - &lo.bud) / (2.0 * step);
                let (ea, ew, eu) = (
                    rel(&der.ad, &fd_a),
                    rel(&der.bwd, &fd_w),
                    rel(&der.bud, &fd_u),
                );
                assert!(ea < 1e-5, "{:?} ts {ts}: Ad {ea:e}", d.parameter);
                assert!(ew < 1e-5, "{:?} ts {ts}: Bwd {ew:e}", d.parameter);
                if check_bud {
                    assert!(eu < 1e-5, "{:?} ts {ts}: Bud {eu:e}", d.parameter);
                }
            }
        }
    }

    #[test]
    fn bad_shapes_and_sample_time_are_typed_errors() {
        let (_, mut m) = pantograph(4000.0);
        assert!(matches!(
            discretize(&m, 0.0),
            Err(ConfigError::OutOfRange { ref field, .. }) if field == "ts"
        ));
        m.b_u = DMatrix::zeros(6, 1);
        assert!(matches!(
            discretize(&m, 1e-3),
            Err(ConfigError::Invalid { ref field, .. }) if field == "model.b_u"
        ));
    }
}
