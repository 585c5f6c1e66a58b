//! The catenary: parameters and presets, geometry, nonlinear shape-finding, and the assembled,
//! linearised mesh ([`mesh::CatenaryMesh`]) the dynamics run on.
//!
//! [`build`] goes from [`CatenaryParams`] to a [`Catenary`]: layout → shape-finding (dropper
//! lengths for the design contact-wire height) → independent 2D truss check → assembly.
mod assembly;
pub mod element;
mod geometry;
pub mod mesh;
pub mod params;
mod presets;
pub mod single_wire;
mod sparse;
mod statics;
mod verify;

pub use assembly::{build, Catenary, DropperStatics, StaticReport, MAX_HEIGHT_ERROR};
pub use mesh::{CatenaryMesh, Dropper, Node, Support, WireElement, WireKind};
pub use params::{
    CatenaryParams, DropperParams, DropperStiffness, MeshParams, RayleighParams, SteadyArmParams,
    StitchParams, WireParams, GRAVITY,
};
