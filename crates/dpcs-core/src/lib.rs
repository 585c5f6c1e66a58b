//! dpcs-core: the double-pantograph–catenary simulator.
//!
//! A nonlinear finite-element catenary (tensioned beam wires, tension-only droppers, stitch
//! wires, steady arms) found in static equilibrium by shape-finding, N lumped-mass pantographs
//! with penalty contact, implicit time stepping with a reused sparse factorisation, estimators
//! for randomly missing measurements, EN 50318 metrics and MCAP run logs.
//!
//! The shape follows MuJoCo: an immutable `Model` built once, a mutable `State`, one `step`.
#![warn(missing_docs)]

pub mod actuator;
pub mod catenary;
pub mod control_model;
pub mod error;
pub mod estimation;
pub mod metrics;
pub mod pantograph;
pub mod static_stiffness;

pub use error::ConfigError;
