//! The discrete model an estimator runs on, its parameter sensitivities, and their validation.
//!
//! ```text
//! x_{k+1} = A x_k + Bu u_k + Bw w_k,   w ~ (0, Q)
//! y_k     = η_k C x_k + v_k,           v ~ (0, R),  η_k ∈ {0, 1} (per vector or per channel)
//! ```

use nalgebra::DMatrix;

use super::small_matrix;
use crate::error::ConfigError;

/// A discrete linear model with noise covariances.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteModel {
    /// State transition A, n×n.
    pub a: DMatrix<f64>,
    /// Control input Bu, n×nu (the input is the applied, i.e. delayed, control).
    pub b_u: DMatrix<f64>,
    /// Process-noise input Bw, n×nw.
    pub b_w: DMatrix<f64>,
    /// Measurement matrix C, p×n.
    pub c: DMatrix<f64>,
    /// Process-noise covariance Q, nw×nw, symmetric positive definite.
    pub q: DMatrix<f64>,
    /// Measurement-noise covariance R, p×p, symmetric positive definite.
    pub r: DMatrix<f64>,
}

/// Derivatives of the discrete model with respect to m uncertain parameters ε_i at ε = 0.
///
/// Each vector has one entry per parameter, all of the model's shapes: ∂A_i (n×n), ∂Bw_i (n×nw),
/// ∂Bu_i (n×nu), ∂C_i (p×n). The estimator penalises the sensitivity of the one-step residual
/// `∂[C (A x + Bu u + Bw w)]/∂ε_i`, so the scaling of ε_i (e.g. relative to an uncertainty
/// half-width) sets how strongly each parameter counts.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSensitivity {
    /// ∂A/∂ε_i.
    pub d_a: Vec<DMatrix<f64>>,
    /// ∂Bw/∂ε_i.
    pub d_bw: Vec<DMatrix<f64>>,
    /// ∂Bu/∂ε_i.
    pub d_bu: Vec<DMatrix<f64>>,
    /// ∂C/∂ε_i.
    pub d_c: Vec<DMatrix<f64>>,
}

/// Checks that `m` is a finite, symmetric positive definite `n×n` matrix; errors name `field`.
pub fn require_spd(field: &str, m: &DMatrix<f64>, n: usize) -> Result<(), ConfigError> {
    if m.shape() != (n, n) {
        return Err(ConfigError::invalid(
            field,
            format!("must be {n}×{n}, got {}×{}", m.nrows(), m.ncols()),
        ));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(ConfigError::invalid(field, "all entries must be finite"));
    }
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    for j in 0..n {
        for i in j + 1..n {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-12 * scale {
                return Err(ConfigError::invalid(
                    field,
                    format!(
                        "must be symmetric: entry ({i},{j}) = {} but ({j},{i}) = {}",
                        m[(i, j)],
                        m[(j, i)]
                    ),
                ));
            }
        }
    }
    let mut l = m.clone();
    if !small_matrix::cholesky_in_place(&mut l) {
        return Err(ConfigError::invalid(
            field,
            "must be positive definite (Cholesky factorisation failed)",
        ));
    }
    Ok(())
}

fn require_shape(field: &str, m: &DMatrix<f64>, shape: (usize, usize)) -> Result<(), ConfigError> {
    if m.shape() != shape {
        return Err(ConfigError::invalid(
            field,
            format!(
                "must be {}×{}, got {}×{}",
                shape.0,
                shape.1,
                m.nrows(),
                m.ncols()
            ),
        ));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(ConfigError::invalid(field, "all entries must be finite"));
    }
    Ok(())
}

impl DiscreteModel {
    /// State dimension n.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }
    /// Measurement dimension p.
    pub fn n_outputs(&self) -> usize {
        self.c.nrows()
    }
    /// Input dimension nu.
    pub fn n_inputs(&self) -> usize {
        self.b_u.ncols()
    }
    /// Process-noise dimension nw.
    pub fn n_noise(&self) -> usize {
        self.b_w.ncols()
    }

    /// Checks all shapes agree and Q, R are symmetric positive definite.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let n = self.a.nrows();
        if n == 0 {
            return Err(ConfigError::invalid("model.a", "must be non-empty"));
        }
        require_shape("model.a", &self.a, (n, n))?;
        require_shape("model.b_u", &self.b_u, (n, self.b_u.ncols()))?;
        require_shape("model.b_w", &self.b_w, (n, self.b_w.ncols()))?;
        if self.c.nrows() == 0 {
            return Err(ConfigError::invalid(
                "model.c",
                "needs at least one measured channel",
            ));
        }
        require_shape("model.c", &self.c, (self.c.nrows(), n))?;
        require_spd("model.q", &self.q, self.b_w.ncols())?;
        require_spd("model.r", &self.r, self.c.nrows())
    }

    /// Full state-noise covariance `Bw Q Bwᵀ` (n×n).
    pub fn state_noise(&self) -> DMatrix<f64> {
        let mut q = &self.b_w * &self.q * self.b_w.transpose();
        small_matrix::symmetrize(&mut q);
        q
    }
}

/// Whitens the measurements: with `R = L Lᵀ` (Cholesky), returns the model with `C ← L⁻¹C`,
/// `R ← I`, the sensitivities with `∂C ← L⁻¹∂C`, and `L⁻¹`, by which the caller multiplies each
/// measurement vector. The Kalman filter is unchanged by this; the robust estimator's penalty
/// `λ‖S x + T w + s‖²` is then counted in units of the measurement-noise standard deviation, so
/// channels of different units (m, m/s, N) weigh alike.
pub fn whiten(
    model: &DiscreteModel,
    sensitivity: &ModelSensitivity,
) -> Result<(DiscreteModel, ModelSensitivity, DMatrix<f64>), ConfigError> {
    model.validate()?;
    sensitivity.validate(model)?;
    let p = model.n_outputs();
    let l_inv = model
        .r
        .clone()
        .cholesky()
        .map(|c| c.l())
        .and_then(|l| l.try_inverse())
        .ok_or_else(|| ConfigError::invalid("model.r", "must be symmetric positive definite"))?;
    let mut out = model.clone();
    out.c = &l_inv * &model.c;
    out.r = DMatrix::identity(p, p);
    let mut sens = sensitivity.clone();
    for dc in &mut sens.d_c {
        *dc = &l_inv * &*dc;
    }
    Ok((out, sens, l_inv))
}

impl ModelSensitivity {
    /// Number of uncertain parameters m.
    pub fn n_parameters(&self) -> usize {
        self.d_a.len()
    }

    /// Checks every derivative has its model matrix's shape and there is at least one parameter.
    pub fn validate(&self, model: &DiscreteModel) -> Result<(), ConfigError> {
        let m = self.d_a.len();
        if m == 0 {
            return Err(ConfigError::invalid(
                "sensitivity.d_a",
                "needs at least one parameter",
            ));
        }
        for (name, len) in [
            ("sensitivity.d_bw", self.d_bw.len()),
            ("sensitivity.d_bu", self.d_bu.len()),
            ("sensitivity.d_c", self.d_c.len()),
        ] {
            if len != m {
                return Err(ConfigError::invalid(
                    name,
                    format!("must have one entry per parameter ({m}, as d_a), got {len}"),
                ));
            }
        }
        for i in 0..m {
            require_shape(
                &format!("sensitivity.d_a[{i}]"),
                &self.d_a[i],
                model.a.shape(),
            )?;
            require_shape(
                &format!("sensitivity.d_bw[{i}]"),
                &self.d_bw[i],
                model.b_w.shape(),
            )?;
            require_shape(
                &format!("sensitivity.d_bu[{i}]"),
                &self.d_bu[i],
                model.b_u.shape(),
            )?;
            require_shape(
                &format!("sensitivity.d_c[{i}]"),
                &self.d_c[i],
                model.c.shape(),
            )?;
        }
        Ok(())
    }

    /// The stacked sensitivity matrices of §F.2 for this model:
    /// `S = col_i(C ∂A_i + ∂C_i A)` ((p·m)×n), `T = col_i(C ∂Bw_i + ∂C_i Bw)` ((p·m)×nw) and
    /// `U = col_i(C ∂Bu_i + ∂C_i Bu)` ((p·m)×nu, so that `s_k = U u_k`). Row `i·p + r` belongs to
    /// parameter i, channel r.
    pub fn stacked(&self, model: &DiscreteModel) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (n, p) = (model.n_states(), model.n_outputs());
        let m = self.n_parameters();
        let mut s = DMatrix::zeros(p * m, n);
        let mut t = DMatrix::zeros(p * m, model.n_noise());
        let mut u = DMatrix::zeros(p * m, model.n_inputs());
        for i in 0..m {
            let si = &model.c * &self.d_a[i] + &self.d_c[i] * &model.a;
            let ti = &model.c * &self.d_bw[i] + &self.d_c[i] * &model.b_w;
            let ui = &model.c * &self.d_bu[i] + &self.d_c[i] * &model.b_u;
            s.view_mut((i * p, 0), (p, n)).copy_from(&si);
            t.view_mut((i * p, 0), (p, model.n_noise())).copy_from(&ti);
            u.view_mut((i * p, 0), (p, model.n_inputs())).copy_from(&ui);
        }
        (s, t, u)
    }
}
