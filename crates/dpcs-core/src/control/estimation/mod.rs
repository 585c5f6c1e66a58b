//! State estimation for the pantograph under randomly missing measurements.
//!
//! * [`discretize`](mod@discretize): ZOH discretisation by Van Loan, its derivatives with respect to uncertain
//!   parameters (block exponential), and process-noise covariance (`control-estimation.md` §A.7).
//! * [`IntermittentKalman`]: Kalman filter with intermittent observations, arrival known (§F.1).
//! * [`RobustEstimator`]: sensitivity-penalised recursive estimator with inputs (§F.2/§F.3);
//!   penalty λ = 0 gives the Kalman filter.
//! * [`UnknownArrivalFilter`]: linear minimum-variance filter when the arrival is not known (§F.4).
//! * [`Sensor`]: which pantograph signals are measured, Gaussian noise, Bernoulli arrival.
//! * [`pantograph_model`](mod@pantograph_model): the estimator model and sensitivities built from a [`PantographParams`](crate::pantograph::PantographParams).
//!
//! All estimators implement [`Estimator`]. After construction a step does not allocate (the
//! workspaces are sized once); `tests/estimator_alloc.rs` checks that with a counting allocator.
//!
//! ```
//! use dpcs_core::control::estimation::{Arrival, DiscreteModel, Estimator, IntermittentKalman};
//! use nalgebra::DMatrix;
//!
//! // A scalar random walk measured directly.
//! let model = DiscreteModel {
//!     a: DMatrix::from_element(1, 1, 1.0),
//!     b_u: DMatrix::from_element(1, 1, 1.0),
//!     b_w: DMatrix::from_element(1, 1, 1.0),
//!     c: DMatrix::from_element(1, 1, 1.0),
//!     q: DMatrix::from_element(1, 1, 0.01),
//!     r: DMatrix::from_element(1, 1, 1.0),
//! };
//! let mut kf = IntermittentKalman::new(model, &[0.0], &DMatrix::from_element(1, 1, 1.0)).unwrap();
//! kf.step(&[0.0], &[2.0], Arrival::All).unwrap();   // P⁻ = 1.01, gain 1.01/2.01
//! assert!((kf.estimate()[0] - 2.0 * 1.01 / 2.01).abs() < 1e-12);
//! kf.step(&[0.5], &[0.0], Arrival::None).unwrap(); // lost: pure prediction
//! assert!((kf.estimate()[0] - (2.0 * 1.01 / 2.01 + 0.5)).abs() < 1e-12);
//! ```

/// The [`Estimator`] methods that every estimator here answers from its `model`'s sizes and its
/// [`EstimatorState`] `state` alone; `plain` adds restart, memory and restore for an estimator
/// that carries nothing else (the unknown-arrival filter writes those three itself, around the
/// state's, for its moments).
macro_rules! estimator_state_methods {
    () => {
        fn n_states(&self) -> usize {
            self.model.n_states()
        }
        fn n_outputs(&self) -> usize {
            self.model.n_outputs()
        }
        fn n_inputs(&self) -> usize {
            self.model.n_inputs()
        }
        fn estimate(&self) -> &[f64] {
            &self.state.x
        }
        fn covariance(&self) -> &DMatrix<f64> {
            &self.state.p
        }
    };
    (plain) => {
        estimator_state_methods!();
        fn reset(&mut self, x0: &[f64], p0: &DMatrix<f64>) -> Result<(), ConfigError> {
            self.state.reset(x0, p0)
        }
        fn memory(&self) -> EstimatorMemory {
            self.state.memory()
        }
        fn restore(&mut self, field: &str, memory: &EstimatorMemory) -> Result<(), ConfigError> {
            self.state.restore(field, false, memory)
        }
    };
}

pub mod discretize;
pub mod kalman;
pub mod model;
pub mod pantograph_model;
pub mod robust;
pub mod sensor;
pub(crate) mod small_matrix;
pub mod unknown_arrival;

pub use discretize::{
    discretize, discretize_with_derivative, white_noise_covariance, ContinuousModel,
    DiscreteMatrices,
};
pub use kalman::IntermittentKalman;
pub use model::{require_spd, whiten, DiscreteModel, ModelSensitivity};
pub use pantograph_model::{pantograph_model, PantographEstimationModel, PantographModelConfig};
pub use robust::{closed_form_prediction, direct_form_prediction, RobustEstimator};
pub use sensor::{ArrivalMode, Sensor, SensorConfig, SensorMemory, Signal};
pub use unknown_arrival::UnknownArrivalFilter;

use nalgebra::DMatrix;

use crate::error::ConfigError;
use small_matrix::Op;

/// Which channels of the measurement at this step arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrival<'a> {
    /// The whole vector arrived (η = 1).
    All,
    /// Nothing arrived (η = 0): the step is a pure prediction and `y` is not read.
    None,
    /// Per-channel flags, one per measured channel (`true` = arrived).
    Channels(&'a [bool]),
}

impl Arrival<'_> {
    /// The flag for channel `i`.
    pub fn arrived(&self, i: usize) -> bool {
        match self {
            Arrival::All => true,
            Arrival::None => false,
            Arrival::Channels(f) => f.get(i).copied().unwrap_or(false),
        }
    }

    /// True if at least one channel arrived.
    pub fn any(&self) -> bool {
        match self {
            Arrival::All => true,
            Arrival::None => false,
            Arrival::Channels(f) => f.iter().any(|&b| b),
        }
    }
}

/// A failure while running an estimator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimationError {
    /// Bad input (wrong length, non-finite values, …).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A measurement channel that arrived holds NaN or ±∞ (a sensor fault), at the given step.
    #[error("estimator step {step}: measurement channel {channel} arrived as {value} (a non-finite sensor reading; the estimate was left unchanged)")]
    NonFiniteMeasurement {
        /// Index of the step (0 = first call to `step`).
        step: u64,
        /// Measurement channel (row of C).
        channel: usize,
        /// The value received.
        value: f64,
    },
    /// A matrix that must be positive definite was not, at the given step.
    #[error("estimator step {step}: {what} is not positive definite (covariances lost definiteness; check Q, R and the model scaling)")]
    NotPositiveDefinite {
        /// Index of the step (0 = first call to `step`).
        step: u64,
        /// Which matrix, e.g. "innovation covariance".
        what: &'static str,
    },
}

/// A recursive state estimator driven by the applied control and intermittently arriving measurements.
///
/// One [`step`](Estimator::step) is the prediction with the applied (delayed) input `u_k` followed
/// by the update with `y_{k+1}` if (part of) it arrived. The two are one call because the robust
/// estimator's prediction depends on whether the next measurement arrives (its sensitivity term
/// exists only when there is a residual).
pub trait Estimator {
    /// State dimension n.
    fn n_states(&self) -> usize;
    /// Measurement dimension p.
    fn n_outputs(&self) -> usize;
    /// Input dimension nu.
    fn n_inputs(&self) -> usize;
    /// Predict with input `u` (length nu), then update with `y` (length p) for the channels in `arrival`.
    fn step(&mut self, u: &[f64], y: &[f64], arrival: Arrival<'_>) -> Result<(), EstimationError>;
    /// A step without any measurement.
    fn predict(&mut self, u: &[f64]) -> Result<(), EstimationError> {
        self.step(u, &[], Arrival::None)
    }
    /// Current estimate x̂_{k|k} (length n).
    fn estimate(&self) -> &[f64];
    /// Current (pseudo-)covariance P_{k|k} (n×n).
    fn covariance(&self) -> &DMatrix<f64>;
    /// Restarts from estimate `x0` with covariance `p0` (symmetric positive definite).
    fn reset(&mut self, x0: &[f64], p0: &DMatrix<f64>) -> Result<(), ConfigError>;
    /// What the estimator carries from step to step, for a checkpoint.
    fn memory(&self) -> EstimatorMemory;
    /// Continues from `memory` (taken with [`memory`](Estimator::memory) on an estimator of the
    /// same kind and model): the following steps are bit-identical to the original's.
    ///
    /// Errors: sizes that do not match, non-finite entries, missing or unexpected moments
    /// (`field.*`).
    fn restore(&mut self, field: &str, memory: &EstimatorMemory) -> Result<(), ConfigError>;
}

/// What every estimator carries from step to step and hands out: the estimate x̂, its
/// (pseudo-)covariance P and the steps taken, with the [`Estimator`] methods that only touch
/// them (restart, memory, restore) written once for the three estimators.
#[derive(Debug, Clone)]
pub(crate) struct EstimatorState {
    /// Estimate x̂ (length n).
    pub x: Vec<f64>,
    /// (Pseudo-)covariance P (n×n).
    pub p: DMatrix<f64>,
    /// Steps taken.
    pub steps: u64,
}

impl EstimatorState {
    /// Estimate `x0` with covariance `p0` (checked by the caller), no step taken.
    pub fn new(x0: &[f64], p0: &DMatrix<f64>) -> Self {
        Self {
            x: x0.to_vec(),
            p: p0.clone(),
            steps: 0,
        }
    }

    /// The prediction without a measurement: `x̂ ← A x̂ + Bu u`, `P ← A P Aᵀ + Bw Q Bwᵀ`
    /// (`state_noise`), symmetrised; `x_prev` (n) and `ap` (n×n) are the caller's workspace.
    /// The Kalman time update and the robust estimator's step without arrivals.
    pub fn predict(
        &mut self,
        model: &DiscreteModel,
        state_noise: &DMatrix<f64>,
        u: &[f64],
        x_prev: &mut [f64],
        ap: &mut DMatrix<f64>,
    ) {
        x_prev.copy_from_slice(&self.x);
        small_matrix::gemv(&mut self.x, 1.0, &model.a, Op::N, x_prev, 0.0);
        small_matrix::gemv(&mut self.x, 1.0, &model.b_u, Op::N, u, 1.0);
        small_matrix::gemm(ap, 1.0, &model.a, Op::N, &self.p, Op::N, 0.0);
        self.p.copy_from(state_noise);
        small_matrix::gemm(&mut self.p, 1.0, ap, Op::N, &model.a, Op::T, 1.0);
        small_matrix::symmetrize(&mut self.p);
    }

    /// [`Estimator::reset`]: checks `x0` and `p0` against the state's size, then restarts from
    /// them; nothing changes on a refusal.
    pub fn reset(&mut self, x0: &[f64], p0: &DMatrix<f64>) -> Result<(), ConfigError> {
        check_initial(x0, p0, self.x.len())?;
        self.x.copy_from_slice(x0);
        self.p.copy_from(p0);
        self.steps = 0;
        Ok(())
    }

    /// The memory of these (no moments).
    pub fn memory(&self) -> EstimatorMemory {
        EstimatorMemory {
            estimate: self.x.clone(),
            covariance: self.p.clone(),
            steps: self.steps,
            moments: None,
        }
    }

    /// [`check`](EstimatorMemory::check)s `memory` against the state's size (moments present
    /// exactly when `with_moments`), then copies the estimate, covariance and step count in (the
    /// moments are the caller's to copy); nothing changes on a refusal.
    pub fn restore(
        &mut self,
        field: &str,
        with_moments: bool,
        memory: &EstimatorMemory,
    ) -> Result<(), ConfigError> {
        memory.check(field, self.x.len(), with_moments)?;
        self.x.copy_from_slice(&memory.estimate);
        self.p.copy_from(&memory.covariance);
        self.steps = memory.steps;
        Ok(())
    }
}

/// An estimator's memory between steps ([`Estimator::memory`]): serialisable, so a run with a
/// closed loop can be checkpointed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EstimatorMemory {
    /// Estimate x̂ (length n).
    pub estimate: Vec<f64>,
    /// (Pseudo-)covariance P (n×n).
    pub covariance: DMatrix<f64>,
    /// Steps taken.
    pub steps: u64,
    /// The unknown-arrival filter's first and second moments of the state (none for the others).
    pub moments: Option<(Vec<f64>, DMatrix<f64>)>,
}

impl EstimatorMemory {
    /// Checks the sizes and finiteness against an estimator of `n` states, and that moments are
    /// present exactly when `with_moments`.
    pub(crate) fn check(
        &self,
        field: &str,
        n: usize,
        with_moments: bool,
    ) -> Result<(), ConfigError> {
        check_vector(&format!("{field}.estimate"), &self.estimate, n)?;
        check_matrix(&format!("{field}.covariance"), &self.covariance, n)?;
        match (&self.moments, with_moments) {
            (Some((m, s)), true) => {
                check_vector(&format!("{field}.moments.0"), m, n)?;
                check_matrix(&format!("{field}.moments.1"), s, n)
            }
            (None, false) => Ok(()),
            (_, true) => Err(ConfigError::invalid(
                format!("{field}.moments"),
                "this estimator (unknown arrival) needs the state's moments",
            )),
            (_, false) => Err(ConfigError::invalid(
                format!("{field}.moments"),
                "this estimator carries no moments: the memory is of another kind",
            )),
        }
    }
}

/// Checks a square matrix's size and finiteness.
fn check_matrix(field: &str, m: &DMatrix<f64>, n: usize) -> Result<(), ConfigError> {
    if m.shape() != (n, n) {
        return Err(ConfigError::invalid(
            field,
            format!("must be {n}×{n}, got {}×{}", m.nrows(), m.ncols()),
        ));
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(ConfigError::invalid(field, "all entries must be finite"));
    }
    Ok(())
}

/// Checks a runtime vector's length and finiteness.
pub(crate) fn check_vector(field: &str, v: &[f64], len: usize) -> Result<(), ConfigError> {
    if v.len() != len {
        return Err(ConfigError::invalid(
            field,
            format!("must have length {len}, got {}", v.len()),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(ConfigError::invalid(field, "all entries must be finite"));
    }
    Ok(())
}

/// Checks the arrival flags and, if anything arrived, the measurement vector of step `step`:
/// a wrong length is bad input ([`EstimationError::Config`]), a non-finite value on an arrived
/// channel a sensor fault ([`EstimationError::NonFiniteMeasurement`]). Runs before any state
/// changes, so a refused step leaves the estimator as it was.
pub(crate) fn check_measurement(
    y: &[f64],
    arrival: &Arrival<'_>,
    p: usize,
    step: u64,
) -> Result<(), EstimationError> {
    if let Arrival::Channels(f) = arrival {
        if f.len() != p {
            return Err(ConfigError::invalid(
                "arrival",
                format!("needs one flag per measured channel ({p}), got {}", f.len()),
            )
            .into());
        }
    }
    if arrival.any() {
        if y.len() != p {
            return Err(ConfigError::invalid(
                "y",
                format!("must have length {p}, got {}", y.len()),
            )
            .into());
        }
        for (i, v) in y.iter().enumerate() {
            if arrival.arrived(i) && !v.is_finite() {
                return Err(EstimationError::NonFiniteMeasurement {
                    step,
                    channel: i,
                    value: *v,
                });
            }
        }
    }
    Ok(())
}

/// Checks an initial estimate and covariance.
pub(crate) fn check_initial(x0: &[f64], p0: &DMatrix<f64>, n: usize) -> Result<(), ConfigError> {
    check_vector("x0", x0, n)?;
    require_spd("p0", p0, n)
}
