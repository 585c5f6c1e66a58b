//! Lumped-mass pantographs: parameters and presets ([`params`]) and their contribution to the
//! global dynamic system ([`dynamics`]).
pub mod dynamics;
pub mod params;

pub use params::{AeroUplift, PantographParams, Stage};
