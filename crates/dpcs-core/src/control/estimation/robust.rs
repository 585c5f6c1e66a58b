//! Sensitivity-penalised robust recursive estimator with inputs (Zhou 2010/2016 principle,
//! `control-estimation.md` §F.2/§F.3).
//!
//! When a measurement arrives, the prediction `(x̂_{k+1|k}, P_{k+1|k})` minimises over `z = [x; w]`
//!
//! ```text
//! ‖x − x̂_{k|k}‖²_{Π⁻¹} + ‖w‖²_{Q⁻¹} + λ ‖S x + T w + s_k‖²,     s_k = U u_k,
//! ```
//!
//! i.e. it penalises the sensitivity of the one-step residual to the uncertain parameters
//! ([`ModelSensitivity::stacked`] gives S, T, U); the update is then the Kalman update. When
//! nothing arrives, it is the plain Kalman prediction. λ = 0 gives the Kalman filter exactly.
//!
//! The step uses the covariance (Woodbury) form of the §F.3 minimiser, with `N = blkdiag(Π, Q)`
//! and `L = [S T]`:
//!
//! ```text
//! W = I + λ L N Lᵀ,   z̄ = z0 − λ N Lᵀ W⁻¹ (L z0 + s_k),   M⁻¹ = N − λ N Lᵀ W⁻¹ L N,
//! x̂_{k+1|k} = G z̄ + Bu u_k,   P_{k+1|k} = G M⁻¹ Gᵀ,        z0 = [x̂_{k|k}; 0],  G = [A Bw],
//! ```
//!
//! which needs no inverse of Π or Q and reduces term by term to the Kalman prediction at λ = 0.
//! [`closed_form_prediction`] (§F.2 as printed) and [`direct_form_prediction`] (§F.3 information
//! form) are kept as reference implementations; the tests check all three against the full
//! least-squares minimiser. With per-channel arrival the sensitivity rows of missing channels
//! are dropped as well. When every channel arrives, L is replaced by the triangular factor V of
//! its thin QR (`L = Q1 V`, and `s_k` by `Q1ᵀ s_k`), which leaves the minimiser unchanged and
//! shrinks W from (p·m)² to at most (n+nw)².

use nalgebra::{DMatrix, DVector};

use super::kalman::UpdateWorkspace;
use super::small_matrix::{self, Op};
use super::{
    check_initial, check_measurement, check_vector, Arrival, DiscreteModel, EstimationError,
    Estimator, EstimatorMemory, EstimatorState, ModelSensitivity,
};
use crate::error::ConfigError;

/// The robust recursive estimator.
#[derive(Debug, Clone)]
pub struct RobustEstimator {
    model: DiscreteModel,
    lambda: f64,
    state_noise: DMatrix<f64>,
    /// L = [S T], (p·m)×(n+nw).
    l_full: DMatrix<f64>,
    /// U, (p·m)×nu.
    u_full: DMatrix<f64>,
    /// Thin-QR reduction of L for the all-arrived case: L = Q1 V, so ‖L z + s‖² = ‖V z + Q1ᵀ s‖²
    /// + (a term free of z); V is min(p·m, n+nw)×(n+nw) and the minimiser is unchanged.
    l_red: DMatrix<f64>,
    /// Q1ᵀ U.
    u_red: DMatrix<f64>,
    /// G = [A Bw], n×(n+nw).
    g: DMatrix<f64>,
    /// The estimate, its covariance and the steps taken.
    state: EstimatorState,
    /// Workspace for per-channel arrival (masked full L).
    ws: RobustWorkspace,
    /// Workspace for the all-arrived case (reduced L).
    ws_red: RobustWorkspace,
    upd: UpdateWorkspace,
}

impl RobustWorkspace {
    fn new(n: usize, nw: usize, q: usize) -> Self {
        let nz = n + nw;
        Self {
            x_prev: vec![0.0; n],
            ap: DMatrix::zeros(n, n),
            nmat: DMatrix::zeros(nz, nz),
            lm: DMatrix::zeros(q, nz),
            ln: DMatrix::zeros(q, nz),
            w: DMatrix::zeros(q, q),
            wln: DMatrix::zeros(q, nz),
            minv: DMatrix::zeros(nz, nz),
            gm: DMatrix::zeros(n, nz),
            z0: vec![0.0; nz],
            zbar: vec![0.0; nz],
            rq: vec![0.0; q],
            su: vec![0.0; q],
        }
    }
}

#[derive(Debug, Clone)]
struct RobustWorkspace {
    x_prev: Vec<f64>,
    ap: DMatrix<f64>,
    /// blkdiag(Π, Q).
    nmat: DMatrix<f64>,
    /// Masked L.
    lm: DMatrix<f64>,
    /// Lm N.
    ln: DMatrix<f64>,
    /// W, then its Cholesky factor.
    w: DMatrix<f64>,
    /// W⁻¹ Lm N.
    wln: DMatrix<f64>,
    /// M⁻¹.
    minv: DMatrix<f64>,
    /// G M⁻¹.
    gm: DMatrix<f64>,
    z0: Vec<f64>,
    zbar: Vec<f64>,
    rq: Vec<f64>,
    su: Vec<f64>,
}

impl RobustEstimator {
    /// A robust estimator on `model` with parameter sensitivities `sensitivity` and penalty
    /// `lambda` (≥ 0), starting from `x0`, `p0`.
    ///
    /// Errors: shape mismatches, non-SPD Q/R/P0, `lambda` negative or not finite.
    pub fn new(
        model: DiscreteModel,
        sensitivity: &ModelSensitivity,
        lambda: f64,
        x0: &[f64],
        p0: &DMatrix<f64>,
    ) -> Result<Self, ConfigError> {
        model.validate()?;
        sensitivity.validate(&model)?;
        crate::error::require_non_negative("lambda", lambda)?;
        let (n, nw, np) = (model.n_states(), model.n_noise(), model.n_outputs());
        check_initial(x0, p0, n)?;
        let (s, t, u_full) = sensitivity.stacked(&model);
        let q = s.nrows();
        let nz = n + nw;
        let mut l_full = DMatrix::zeros(q, nz);
        l_full.view_mut((0, 0), (q, n)).copy_from(&s);
        l_full.view_mut((0, n), (q, nw)).copy_from(&t);
        let mut g = DMatrix::zeros(n, nz);
        g.view_mut((0, 0), (n, n)).copy_from(&model.a);
        g.view_mut((0, n), (n, nw)).copy_from(&model.b_w);
        let qr = l_full.clone().qr();
        let q1 = qr.q();
        let l_red = qr.r();
        let u_red = q1.transpose() * &u_full;
        let ws = RobustWorkspace::new(n, nw, q);
        let ws_red = RobustWorkspace::new(n, nw, l_red.nrows());
        Ok(Self {
            state_noise: model.state_noise(),
            lambda,
            l_full,
            u_full,
            l_red,
            u_red,
            g,
            state: EstimatorState::new(x0, p0),
            ws,
            ws_red,
            upd: UpdateWorkspace::new(n, np),
            model,
        })
    }

    /// The penalty λ.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Changes the penalty λ (≥ 0).
    pub fn set_lambda(&mut self, lambda: f64) -> Result<(), ConfigError> {
        crate::error::require_non_negative("lambda", lambda)?;
        self.lambda = lambda;
        Ok(())
    }

    /// The model the estimator runs on.
    pub fn model(&self) -> &DiscreteModel {
        &self.model
    }

    fn plain_prediction(&mut self, u: &[f64]) {
        self.state.predict(
            &self.model,
            &self.state_noise,
            u,
            &mut self.ws.x_prev,
            &mut self.ws.ap,
        );
    }

    fn penalised_prediction(
        &mut self,
        u: &[f64],
        arrival: &Arrival<'_>,
    ) -> Result<(), EstimationError> {
        let n = self.model.n_states();
        let nw = self.model.n_noise();
        let np = self.model.n_outputs();
        let lam = self.lambda;
        let all = match arrival {
            Arrival::Channels(f) => f.iter().all(|&b| b),
            _ => true,
        };
        let (l_use, u_use, ws) = if all {
            (&self.l_red, &self.u_red, &mut self.ws_red)
        } else {
            (&self.l_full, &self.u_full, &mut self.ws)
        };
        let q = ws.lm.nrows();
        // N = blkdiag(Π, Q).
        ws.nmat.fill(0.0);
        ws.nmat.view_mut((0, 0), (n, n)).copy_from(&self.state.p);
        ws.nmat.view_mut((n, n), (nw, nw)).copy_from(&self.model.q);
        // Masked L and s_k = U u.
        small_matrix::gemv(&mut ws.su, 1.0, u_use, Op::N, u, 0.0);
        if all {
            ws.lm.copy_from(l_use);
        } else {
            for row in 0..q {
                let on = arrival.arrived(row % np);
                for j in 0..n + nw {
                    ws.lm[(row, j)] = if on { l_use[(row, j)] } else { 0.0 };
                }
                if !on {
                    ws.su[row] = 0.0;
                }
            }
        }
        small_matrix::gemm(&mut ws.ln, 1.0, &ws.lm, Op::N, &ws.nmat, Op::N, 0.0);
        ws.w.fill_with_identity();
        small_matrix::gemm(&mut ws.w, lam, &ws.ln, Op::N, &ws.lm, Op::T, 1.0);
        if !small_matrix::cholesky_in_place(&mut ws.w) {
            return Err(EstimationError::NotPositiveDefinite {
                step: self.state.steps,
                what: "sensitivity Gram matrix I + λ L N Lᵀ",
            });
        }
        // r = L z0 + s_k, z0 = [x̂; 0].
        ws.z0[..n].copy_from_slice(&self.state.x);
        ws.z0[n..].fill(0.0);
        ws.rq.copy_from_slice(&ws.su);
        small_matrix::gemv(&mut ws.rq, 1.0, &ws.lm, Op::N, &ws.z0, 1.0);
        small_matrix::cholesky_solve_vec(&ws.w, &mut ws.rq);
        ws.zbar.copy_from_slice(&ws.z0);
        small_matrix::gemv(&mut ws.zbar, -lam, &ws.ln, Op::T, &ws.rq, 1.0);
        // M⁻¹ = N − λ (LN)ᵀ W⁻¹ (LN).
        ws.wln.copy_from(&ws.ln);
        small_matrix::cholesky_solve_in_place(&ws.w, &mut ws.wln);
        ws.minv.copy_from(&ws.nmat);
        small_matrix::gemm(&mut ws.minv, -lam, &ws.ln, Op::T, &ws.wln, Op::N, 1.0);
        // x̂⁻ = G z̄ + Bu u,  P⁻ = G M⁻¹ Gᵀ.
        small_matrix::gemv(&mut self.state.x, 1.0, &self.g, Op::N, &ws.zbar, 0.0);
        small_matrix::gemv(&mut self.state.x, 1.0, &self.model.b_u, Op::N, u, 1.0);
        small_matrix::gemm(&mut ws.gm, 1.0, &self.g, Op::N, &ws.minv, Op::N, 0.0);
        small_matrix::gemm(&mut self.state.p, 1.0, &ws.gm, Op::N, &self.g, Op::T, 0.0);
        small_matrix::symmetrize(&mut self.state.p);
        Ok(())
    }
}

impl Estimator for RobustEstimator {
    estimator_state_methods!(plain);
    fn step(&mut self, u: &[f64], y: &[f64], arrival: Arrival<'_>) -> Result<(), EstimationError> {
        check_vector("u", u, self.model.n_inputs())?;
        check_measurement(y, &arrival, self.model.n_outputs(), self.state.steps)?;
        if arrival.any() {
            self.penalised_prediction(u, &arrival)?;
            self.upd.update(
                &self.model,
                &mut self.state.x,
                &mut self.state.p,
                y,
                &arrival,
                self.state.steps,
            )?;
        } else {
            self.plain_prediction(u);
        }
        self.state.steps += 1;
        Ok(())
    }
}

fn inverse(field: &'static str, m: &DMatrix<f64>) -> Result<DMatrix<f64>, ConfigError> {
    m.clone()
        .cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| ConfigError::invalid(field, "must be symmetric positive definite"))
}

/// §F.2 closed form of the penalised prediction, for `s_k = 0`, exactly as printed (explicit
/// inverses; a reference implementation, it allocates). Returns `(Â x̂, P_{k+1|k})`; add `Bu u`
/// to the first for the predicted estimate.
///
/// `P̂ = (Π⁻¹ + λSᵀS)⁻¹`, `Q̂ = (Q⁻¹ + λTᵀ(I + λSΠSᵀ)⁻¹T)⁻¹`, `B̂ = B − λAP̂SᵀT`,
/// `Â = (A − λB̂Q̂TᵀS)(I − λP̂SᵀS)`, `P_{k+1|k} = AP̂Aᵀ + B̂Q̂B̂ᵀ`.
#[allow(clippy::too_many_arguments)]
pub fn closed_form_prediction(
    a: &DMatrix<f64>,
    b_w: &DMatrix<f64>,
    q: &DMatrix<f64>,
    s: &DMatrix<f64>,
    t: &DMatrix<f64>,
    lambda: f64,
    x_hat: &DVector<f64>,
    pi: &DMatrix<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), ConfigError> {
    let n = a.nrows();
    let pi_inv = inverse("pi", pi)?;
    let q_inv = inverse("q", q)?;
    let p_hat = inverse("pi", &(&pi_inv + s.transpose() * s * lambda))?;
    let inner = inverse(
        "pi",
        &(DMatrix::identity(s.nrows(), s.nrows()) + s * pi * s.transpose() * lambda),
    )?;
    let q_hat = inverse("q", &(&q_inv + t.transpose() * &inner * t * lambda))?;
    let b_hat = b_w - a * &p_hat * s.transpose() * t * lambda;
    let a_hat = (a - &b_hat * &q_hat * t.transpose() * s * lambda)
        * (DMatrix::identity(n, n) - &p_hat * s.transpose() * s * lambda);
    let p_pred = a * &p_hat * a.transpose() + &b_hat * &q_hat * b_hat.transpose();
    Ok((a_hat * x_hat, p_pred))
}

/// §F.3 direct (information) form of the penalised prediction, for any `s_k` (reference
/// implementation with Cholesky solves; it allocates). Returns `(G z̄, G M⁻¹ Gᵀ)`; add `Bu u`.
///
/// `M = blkdiag(Π⁻¹, Q⁻¹) + λLᵀL`, `b = [Π⁻¹x̂; 0] − λLᵀs_k`, `z̄ = M⁻¹b`, with `L = [S T]`, `G = [A Bw]`.
#[allow(clippy::too_many_arguments)]
pub fn direct_form_prediction(
    a: &DMatrix<f64>,
    b_w: &DMatrix<f64>,
    q: &DMatrix<f64>,
    s: &DMatrix<f64>,
    t: &DMatrix<f64>,
    s_k: &DVector<f64>,
    lambda: f64,
    x_hat: &DVector<f64>,
    pi: &DMatrix<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), ConfigError> {
    let (n, nw) = (a.nrows(), b_w.ncols());
    let pi_chol = pi
        .clone()
        .cholesky()
        .ok_or_else(|| ConfigError::invalid("pi", "must be symmetric positive definite"))?;
    let q_inv = inverse("q", q)?;
    let mut l = DMatrix::zeros(s.nrows(), n + nw);
    l.view_mut((0, 0), (s.nrows(), n)).copy_from(s);
    l.view_mut((0, n), (s.nrows(), nw)).copy_from(t);
    let mut m = l.transpose() * &l * lambda;
    let pi_inv = pi_chol.inverse();
    let mut top = m.view_mut((0, 0), (n, n));
    top += &pi_inv;
    let mut bottom = m.view_mut((n, n), (nw, nw));
    bottom += &q_inv;
    let mut b = DVector::zeros(n + nw);
    b.rows_mut(0, n).copy_from(&pi_chol.solve(x_hat));
    b -= l.transpose() * s_k * lambda;
    let m_chol = m
        .cholesky()
        .ok_or_else(|| ConfigError::invalid("lambda", "made the information matrix indefinite"))?;
    let zbar = m_chol.solve(&b);
    let mut g = DMatrix::zeros(n, n + nw);
    g.view_mut((0, 0), (n, n)).copy_from(a);
    g.view_mut((0, n), (n, nw)).copy_from(b_w);
    let m_inv_gt = m_chol.solve(&g.transpose());
    Ok((&g * zbar, &g * m_inv_gt))
}
