//! Lumped-mass pantographs: parameters and presets ([`params`]), dynamics (added by the simulator).
pub mod params;

pub use params::{AeroUplift, PantographParams, Stage};
