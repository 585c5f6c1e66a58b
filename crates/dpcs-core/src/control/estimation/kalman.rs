//! Kalman filter with intermittent observations (Sinopoli et al. 2004), arrival known to the filter.
//!
//! ```text
//! predict: x⁻ = A x + Bu u,          P⁻ = A P Aᵀ + Bw Q Bwᵀ
//! update:  K = P⁻ Cᵀ (C P⁻ Cᵀ + R)⁻¹, x = x⁻ + K (y − C x⁻),  P = P⁻ − K C P⁻   (only if arrived)
//! ```
//!
//! With per-channel arrival the missing rows of C (and of R) are dropped, which is done without
//! resizing by zeroing those rows and decoupling them in the innovation covariance.

use nalgebra::DMatrix;

use super::small_matrix::{self, Op};
use super::{
    check_initial, check_measurement, check_vector, Arrival, DiscreteModel, EstimationError,
    Estimator, EstimatorMemory, EstimatorState,
};
use crate::error::ConfigError;

/// Preallocated buffers for the measurement update (shared by the Kalman and robust estimators).
#[derive(Debug, Clone)]
pub(crate) struct UpdateWorkspace {
    /// C with the missing rows zeroed, p×n.
    cm: DMatrix<f64>,
    /// Cm P⁻, p×n.
    cp: DMatrix<f64>,
    /// S⁻¹ Cm P⁻, p×n.
    gain_t: DMatrix<f64>,
    /// Innovation covariance, then its Cholesky factor, p×p.
    s: DMatrix<f64>,
    /// Residual, p.
    resid: Vec<f64>,
}

impl UpdateWorkspace {
    pub(crate) fn new(n: usize, p: usize) -> Self {
        Self {
            cm: DMatrix::zeros(p, n),
            cp: DMatrix::zeros(p, n),
            gain_t: DMatrix::zeros(p, n),
            s: DMatrix::zeros(p, p),
            resid: vec![0.0; p],
        }
    }

    /// In-place measurement update of `(x, p)` with `y` on the arrived channels.
    pub(crate) fn update(
        &mut self,
        model: &DiscreteModel,
        x: &mut [f64],
        p: &mut DMatrix<f64>,
        y: &[f64],
        arrival: &Arrival<'_>,
        step: u64,
    ) -> Result<(), EstimationError> {
        if !arrival.any() {
            return Ok(());
        }
        let (c, r) = (&model.c, &model.r);
        let (np, n) = c.shape();
        for i in 0..np {
            let on = arrival.arrived(i);
            let mut cx = 0.0;
            for j in 0..n {
                let v = if on { c[(i, j)] } else { 0.0 };
                self.cm[(i, j)] = v;
                cx += v * x[j];
            }
            self.resid[i] = if on { y[i] - cx } else { 0.0 };
            for j in 0..np {
                self.s[(i, j)] = if on && arrival.arrived(j) {
                    r[(i, j)]
                } else if i == j {
                    1.0
                } else {
                    0.0
                };
            }
        }
        small_matrix::gemm(&mut self.cp, 1.0, &self.cm, Op::N, p, Op::N, 0.0);
        small_matrix::gemm(&mut self.s, 1.0, &self.cp, Op::N, &self.cm, Op::T, 1.0);
        if !small_matrix::cholesky_in_place(&mut self.s) {
            return Err(EstimationError::NotPositiveDefinite {
                step,
                what: "innovation covariance",
            });
        }
        self.gain_t.copy_from(&self.cp);
        small_matrix::cholesky_solve_in_place(&self.s, &mut self.gain_t);
        // x += Kr with K = (S⁻¹ Cm P⁻)ᵀ; P −= (Cm P⁻)ᵀ S⁻¹ Cm P⁻.
        small_matrix::gemv(x, 1.0, &self.gain_t, Op::T, &self.resid, 1.0);
        small_matrix::gemm(p, -1.0, &self.cp, Op::T, &self.gain_t, Op::N, 1.0);
        small_matrix::symmetrize(p);
        Ok(())
    }
}

/// Kalman filter with intermittent observations.
#[derive(Debug, Clone)]
pub struct IntermittentKalman {
    model: DiscreteModel,
    /// Bw Q Bwᵀ, n×n.
    state_noise: DMatrix<f64>,
    /// The estimate, its covariance and the steps taken.
    state: EstimatorState,
    // Workspaces.
    x_prev: Vec<f64>,
    ap: DMatrix<f64>,
    upd: UpdateWorkspace,
}

impl IntermittentKalman {
    /// A filter on `model` starting from estimate `x0` with covariance `p0`.
    ///
    /// Errors: any shape mismatch, non-finite entries, Q, R or P0 not symmetric positive definite.
    pub fn new(model: DiscreteModel, x0: &[f64], p0: &DMatrix<f64>) -> Result<Self, ConfigError> {
        model.validate()?;
        let n = model.n_states();
        check_initial(x0, p0, n)?;
        let state_noise = model.state_noise();
        let p = model.n_outputs();
        Ok(Self {
            state_noise,
            state: EstimatorState::new(x0, p0),
            x_prev: vec![0.0; n],
            ap: DMatrix::zeros(n, n),
            upd: UpdateWorkspace::new(n, p),
            model,
        })
    }

    /// The model the filter runs on.
    pub fn model(&self) -> &DiscreteModel {
        &self.model
    }

    /// Time update only (x̂_{k+1|k}, P_{k+1|k}); [`Estimator::step`] = this + [`Self::update`].
    pub fn time_update(&mut self, u: &[f64]) -> Result<(), EstimationError> {
        check_vector("u", u, self.model.n_inputs())?;
        self.state.predict(
            &self.model,
            &self.state_noise,
            u,
            &mut self.x_prev,
            &mut self.ap,
        );
        Ok(())
    }

    /// Measurement update only, with `y` on the arrived channels.
    pub fn update(&mut self, y: &[f64], arrival: Arrival<'_>) -> Result<(), EstimationError> {
        check_measurement(y, &arrival, self.model.n_outputs(), self.state.steps)?;
        self.upd.update(
            &self.model,
            &mut self.state.x,
            &mut self.state.p,
            y,
            &arrival,
            self.state.steps,
        )
    }
}

impl Estimator for IntermittentKalman {
    estimator_state_methods!(plain);
    fn step(&mut self, u: &[f64], y: &[f64], arrival: Arrival<'_>) -> Result<(), EstimationError> {
        check_measurement(y, &arrival, self.model.n_outputs(), self.state.steps)?;
        self.time_update(u)?;
        self.update(y, arrival)?;
        self.state.steps += 1;
        Ok(())
    }
}
