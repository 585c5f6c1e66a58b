//! dpcs-core: the double-pantograph–catenary simulator.
//!
//! A nonlinear finite-element catenary (tensioned beam wires, tension-only droppers, stitch
//! wires, steady arms) found in static equilibrium by shape-finding, N lumped-mass pantographs
//! with penalty contact, implicit time stepping with a reused sparse factorisation, estimators
//! for randomly missing measurements, EN 50318 metrics and MCAP run logs.
//!
//! The shape follows MuJoCo: an immutable [`Model`] built once from a [`SimConfig`], a mutable
//! [`State`] and a preallocated [`Workspace`], and one allocation-free [`step`]; [`simulate`]
//! runs a whole passage and records a [`SimResult`]. The collectors' (m1, c1, k1) may change at
//! every step ([`collector`], the seed's parametric-uncertainty example I) without touching the
//! model or the factorisation.
#![warn(missing_docs)]
// Index loops over several parallel arrays read more clearly in the numerical kernels.
#![allow(clippy::needless_range_loop)]

mod active_set;
pub mod band;
mod banded_step;
mod banded_system;
pub mod build_error;
pub mod catenary;
pub mod collector;
pub mod config;
pub mod contact;
pub mod control;
pub mod dense_solve;
pub mod design_report;
pub mod diag_band;
mod dropper;
pub mod error;
mod fma_kernel;
mod fork_join;
mod influence;
mod initial_equilibrium;
pub mod integrator;
pub mod metrics;
pub mod model;
pub mod newmark;
pub mod pantograph;
pub mod passage;
pub mod portable_f64;
pub mod postprocess;
pub mod record;
pub mod simulation;
pub mod sparse_cholesky;
pub mod split_band;
pub mod state;
pub mod step_error;
pub mod stiffness_profile;
mod two_thread_step;

pub use build_error::{BuildError, BuiltMatrix};
pub use config::{
    ActiveSetSolver, InitialCondition, Integrator, LinearSolver, OutputPlan, PantographSetup,
    Rayleigh, SimConfig,
};
pub use error::ConfigError;
pub use integrator::step;
pub use model::Model;
pub use simulation::{
    advance, simulate, simulate_observed, simulate_with, Actuation, AdvanceError, Driver,
    NoObserver, Observer, PantographTrace, Passive, SimResult,
};
pub use state::{ContactPoint, State, Workspace};
pub use step_error::{Place, StepError};
