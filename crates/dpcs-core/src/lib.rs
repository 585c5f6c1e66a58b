//! dpcs-core: the double-pantograph–catenary simulator.
//!
//! A nonlinear finite-element catenary (tensioned beam wires, tension-only droppers, stitch
//! wires, steady arms) found in static equilibrium by shape-finding, N lumped-mass pantographs
//! with penalty contact, implicit time stepping with a reused sparse factorisation, estimators
//! for randomly missing measurements, EN 50318 metrics and MCAP run logs.
//!
//! The shape follows MuJoCo: an immutable [`Model`] built once from a [`SimConfig`], a mutable
//! [`State`] and a preallocated [`Workspace`], and one allocation-free [`step()`]; [`simulate`]
//! runs a whole passage and records a [`SimResult`]. The collectors' (m1, c1, k1) may change at
//! every step ([`model::collector`], the seed's parametric-uncertainty example I) without touching the
//! model or the factorisation.
//!
//! The tree follows the layers, each depending only on those listed before it:
//! - [`error`] (the input error every layer returns), [`linalg`] (the band, split-band and
//!   sparse-Cholesky kernels, the influence columns, the step's helper thread);
//! - [`catenary`] and [`pantograph`] (the physical parts), [`model`] (the compiled
//!   [`Model`] with its [`State`], [`Workspace`], [`SimConfig`], contact, droppers, collectors,
//!   the static start and the build errors);
//! - [`step`](mod@step) (one time step, the active set, the banded and two-thread steps, the stepping loop
//!   [`advance`] and [`simulate`], [`StepError`]);
//! - [`metrics`] (EN 50318 statistics and beyond), [`analysis`] (a passage's windows and
//!   metrics, the post-processing, the static design report), [`record`] (MCAP run logs) and
//!   [`control`] (the control-oriented model, estimators, actuator, closed loop).
#![warn(missing_docs)]
// Index loops over several parallel arrays read more clearly in the numerical kernels.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod catenary;
pub mod control;
pub mod error;
pub mod linalg;
pub mod metrics;
pub mod model;
pub mod pantograph;
pub mod portable_f64;
pub mod record;
pub mod step;

pub use error::ConfigError;
pub use model::config::{
    ActiveSetSolver, InitialCondition, Integrator, LinearSolver, OutputPlan, PantographSetup,
    Rayleigh, SimConfig,
};
pub use model::error::{BuildError, BuiltMatrix};
pub use model::place::Place;
pub use model::state::{ContactPoint, State, Workspace};
pub use model::Model;
pub use step::error::StepError;
pub use step::simulation::{
    advance, simulate, simulate_observed, simulate_with, Actuation, AdvanceError, Driver,
    NoObserver, Observer, PantographTrace, Passive, SimResult,
};
pub use step::step;
