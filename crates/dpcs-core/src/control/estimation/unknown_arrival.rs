//! Linear minimum-variance filter when the arrival indicator is **not** known (Nahi 1969 style,
//! `control-estimation.md` §F.4).
//!
//! The measurement is `y = η C x + v` with `η ~ Bernoulli(γ̄)` unseen, so every step uses `y`
//! (a lost packet reads as noise only). Alongside `(x̂, P)` the filter propagates the prior mean
//! `m = E[x]` and second moment `X = E[x xᵀ]`:
//!
//! ```text
//! m ← A m + Bu u,   X ← A X Aᵀ + A m uᵀBuᵀ + Bu u mᵀAᵀ + Bu u uᵀ Buᵀ + Bw Q Bwᵀ
//! S = γ̄² C P⁻ Cᵀ + γ̄(1 − γ̄) C X Cᵀ + R,   K = γ̄ P⁻ Cᵀ S⁻¹,
//! x̂ = x̂⁻ + K (y − γ̄ C x̂⁻),               P = P⁻ − γ̄ K C P⁻.
//! ```
//!
//! `m` and `X` start from the initial estimate: `m0 = x0`, `X0 = P0 + x0 x0ᵀ`. This filter
//! allocates nothing per step either, but it is slower than [`IntermittentKalman`](super::IntermittentKalman)
//! (two extra n×n products).

use nalgebra::DMatrix;

use super::small_matrix::{self, Op};
use super::{
    check_initial, check_measurement, check_vector, Arrival, DiscreteModel, EstimationError,
    Estimator, EstimatorMemory, EstimatorState,
};
use crate::error::ConfigError;

/// Filter for measurements whose arrival the estimator cannot see.
#[derive(Debug, Clone)]
pub struct UnknownArrivalFilter {
    model: DiscreteModel,
    gamma_bar: f64,
    state_noise: DMatrix<f64>,
    /// The estimate, its covariance and the steps taken.
    state: EstimatorState,
    mean: Vec<f64>,
    second: DMatrix<f64>,
    // Workspaces.
    tmp_n: Vec<f64>,
    bu_u: Vec<f64>,
    am: Vec<f64>,
    nn: DMatrix<f64>,
    cp: DMatrix<f64>,
    cx: DMatrix<f64>,
    s: DMatrix<f64>,
    gain_t: DMatrix<f64>,
    resid: Vec<f64>,
}

impl UnknownArrivalFilter {
    /// A filter on `model` with arrival probability `gamma_bar` ∈ (0, 1], from `x0`, `p0`.
    pub fn new(
        model: DiscreteModel,
        gamma_bar: f64,
        x0: &[f64],
        p0: &DMatrix<f64>,
    ) -> Result<Self, ConfigError> {
        model.validate()?;
        super::sensor::require_probability("gamma_bar", gamma_bar)?;
        let n = model.n_states();
        let np = model.n_outputs();
        check_initial(x0, p0, n)?;
        let x0v = nalgebra::DVector::from_column_slice(x0);
        let second = p0 + &x0v * x0v.transpose();
        Ok(Self {
            state_noise: model.state_noise(),
            gamma_bar,
            state: EstimatorState::new(x0, p0),
            mean: x0.to_vec(),
            second,
            tmp_n: vec![0.0; n],
            bu_u: vec![0.0; n],
            am: vec![0.0; n],
            nn: DMatrix::zeros(n, n),
            cp: DMatrix::zeros(np, n),
            cx: DMatrix::zeros(np, n),
            s: DMatrix::zeros(np, np),
            gain_t: DMatrix::zeros(np, n),
            resid: vec![0.0; np],
            model,
        })
    }

    /// Arrival probability γ̄.
    pub fn gamma_bar(&self) -> f64 {
        self.gamma_bar
    }
}

impl Estimator for UnknownArrivalFilter {
    estimator_state_methods!();

    /// `arrival` is ignored (the filter cannot see it); `y` is always read.
    fn step(&mut self, u: &[f64], y: &[f64], _arrival: Arrival<'_>) -> Result<(), EstimationError> {
        let np = self.model.n_outputs();
        check_vector("u", u, self.model.n_inputs())?;
        check_measurement(y, &Arrival::All, np, self.state.steps)?;
        let (a, g) = (&self.model.a, self.gamma_bar);
        small_matrix::gemv(&mut self.bu_u, 1.0, &self.model.b_u, Op::N, u, 0.0);
        // Second moment, using the old mean: X ← A X Aᵀ + (A m)(Bu u)ᵀ + (Bu u)(A m)ᵀ + (Bu u)(Bu u)ᵀ + BQBᵀ.
        small_matrix::gemv(&mut self.am, 1.0, a, Op::N, &self.mean, 0.0);
        small_matrix::gemm(&mut self.nn, 1.0, a, Op::N, &self.second, Op::N, 0.0);
        self.second.copy_from(&self.state_noise);
        small_matrix::gemm(&mut self.second, 1.0, &self.nn, Op::N, a, Op::T, 1.0);
        let n = self.model.n_states();
        for j in 0..n {
            for i in 0..n {
                self.second[(i, j)] += self.am[i] * self.bu_u[j]
                    + self.bu_u[i] * self.am[j]
                    + self.bu_u[i] * self.bu_u[j];
            }
        }
        small_matrix::symmetrize(&mut self.second);
        for i in 0..n {
            self.mean[i] = self.am[i] + self.bu_u[i];
        }
        // Prediction of the estimate.
        self.tmp_n.copy_from_slice(&self.state.x);
        small_matrix::gemv(&mut self.state.x, 1.0, a, Op::N, &self.tmp_n, 0.0);
        for i in 0..n {
            self.state.x[i] += self.bu_u[i];
        }
        small_matrix::gemm(&mut self.nn, 1.0, a, Op::N, &self.state.p, Op::N, 0.0);
        self.state.p.copy_from(&self.state_noise);
        small_matrix::gemm(&mut self.state.p, 1.0, &self.nn, Op::N, a, Op::T, 1.0);
        // Update.
        let c = &self.model.c;
        small_matrix::gemm(&mut self.cp, 1.0, c, Op::N, &self.state.p, Op::N, 0.0);
        small_matrix::gemm(&mut self.cx, 1.0, c, Op::N, &self.second, Op::N, 0.0);
        self.s.copy_from(&self.model.r);
        small_matrix::gemm(&mut self.s, g * g, &self.cp, Op::N, c, Op::T, 1.0);
        small_matrix::gemm(&mut self.s, g * (1.0 - g), &self.cx, Op::N, c, Op::T, 1.0);
        if !small_matrix::cholesky_in_place(&mut self.s) {
            return Err(EstimationError::NotPositiveDefinite {
                step: self.state.steps,
                what: "innovation covariance",
            });
        }
        self.resid.copy_from_slice(y);
        small_matrix::gemv(&mut self.resid, -g, c, Op::N, &self.state.x, 1.0);
        self.gain_t.copy_from(&self.cp);
        small_matrix::cholesky_solve_in_place(&self.s, &mut self.gain_t);
        // K = γ̄ (S⁻¹ C P⁻)ᵀ;  P −= γ̄ K C P⁻ = γ̄² (C P⁻)ᵀ S⁻¹ C P⁻.
        small_matrix::gemv(&mut self.state.x, g, &self.gain_t, Op::T, &self.resid, 1.0);
        small_matrix::gemm(
            &mut self.state.p,
            -g * g,
            &self.cp,
            Op::T,
            &self.gain_t,
            Op::N,
            1.0,
        );
        small_matrix::symmetrize(&mut self.state.p);
        self.state.steps += 1;
        Ok(())
    }
    fn reset(&mut self, x0: &[f64], p0: &DMatrix<f64>) -> Result<(), ConfigError> {
        self.state.reset(x0, p0)?;
        self.mean.copy_from_slice(x0);
        let x0v = nalgebra::DVector::from_column_slice(x0);
        self.second = p0 + &x0v * x0v.transpose();
        Ok(())
    }
    fn memory(&self) -> EstimatorMemory {
        EstimatorMemory {
            moments: Some((self.mean.clone(), self.second.clone())),
            ..self.state.memory()
        }
    }
    fn restore(&mut self, field: &str, memory: &EstimatorMemory) -> Result<(), ConfigError> {
        self.state.restore(field, true, memory)?;
        if let Some((mean, second)) = &memory.moments {
            self.mean.copy_from_slice(mean);
            self.second.copy_from(second);
        }
        Ok(())
    }
}
