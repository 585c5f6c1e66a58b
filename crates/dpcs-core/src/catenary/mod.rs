//! The catenary: parameters and presets, geometry, nonlinear shape-finding, and the assembled,
//! linearised mesh ([`mesh::CatenaryMesh`]) the dynamics run on.
//!
//! [`build`] goes from [`CatenaryParams`] to a [`Catenary`]: layout → shape-finding (dropper
//! lengths for the design contact-wire height) → independent 2D truss check → assembly.
//!
//! ```
//! use dpcs_core::catenary::{build, CatenaryParams};
//! let mut p = CatenaryParams::en50318_2002();
//! p.n_spans = 4;
//! let cat = build(&p)?;
//! assert!(cat.statics.max_height_error < 1e-3);
//! let (alpha, beta) = (cat.rayleigh().alpha, cat.rayleigh().beta);
//! println!("{} DOFs, c = {:.1} m/s, α = {alpha}, β = {beta}", cat.mesh.n_dof, cat.mesh.wave_speed());
//! # Ok::<(), dpcs_core::ConfigError>(())
//! ```
mod assembly;
pub mod element;
mod geometry;
pub mod mesh;
pub mod params;
mod presets;
mod shape_finding;
pub mod single_wire;
mod sparse_lu;
mod verify;

pub use assembly::{build, Catenary, DropperStatics, StaticReport, MAX_HEIGHT_ERROR};
pub use mesh::{CatenaryMesh, Dropper, Node, Support, WireElement, WireKind};
pub use params::{
    CatenaryParams, DropperParams, DropperStiffness, HeightErrors, MeshParams, RayleighParams,
    SteadyArmParams, StitchParams, WireParams, GRAVITY, MAX_HEIGHT_ERROR_STD, MAX_WIRE_ELEMENTS,
};
