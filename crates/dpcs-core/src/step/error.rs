//! Errors of a running simulation: what went wrong, when and where.

use crate::model::place::Place;

/// A step that could not be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The solution became non-finite or exceeded the divergence limit.
    #[error("diverged at step {step}, t = {time:.6} s: {value} at {place} (limit {limit} m)")]
    Diverged {
        /// Step index (1-based: the step being computed).
        step: u64,
        /// Time at the end of that step \[s\].
        time: f64,
        /// Where the largest (or first non-finite) value is.
        place: Place,
        /// The offending value.
        value: f64,
        /// The divergence limit in force \[m\].
        limit: f64,
    },
    /// `actuator_forces` does not have one entry per pantograph.
    #[error("actuator_forces has {got} entries, the model has {expected} pantographs")]
    ActuatorCount {
        /// Pantographs in the model.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A non-finite actuator force.
    #[error("actuator_forces[{pantograph}] = {value} is not finite")]
    ActuatorNotFinite {
        /// Pantograph index.
        pantograph: usize,
        /// The value given.
        value: f64,
    },
    /// A pantograph left the contact wire (stepping beyond the configured duration).
    #[error("pantograph {pantograph} at x = {x:.3} m left the contact wire at t = {time:.6} s")]
    OffTheWire {
        /// Pantograph index.
        pantograph: usize,
        /// Its position \[m\].
        x: f64,
        /// Time \[s\].
        time: f64,
    },
    /// A [`crate::model::collector::CollectorSchedule::Sequence`] has no entry for this step (stepping
    /// beyond the duration it was given for).
    #[error("collector_variation[{pantograph}] has no entry for step {step}")]
    CollectorScheduleEnded {
        /// Pantograph index.
        pantograph: usize,
        /// The step being computed.
        step: u64,
    },
    /// The refactored system matrix was not positive definite.
    #[error("system matrix not positive definite at step {step}, t = {time:.6} s")]
    NotPositiveDefinite {
        /// Step index.
        step: u64,
        /// Time \[s\].
        time: f64,
    },
}
