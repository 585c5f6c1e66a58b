//! The catenary: element kernels ([`element`]) and the assembled, linearised mesh ([`mesh`]).
//! Geometry, presets and shape-finding build a [`mesh::CatenaryMesh`].
pub mod element;
pub mod mesh;
pub mod single_wire;

pub use mesh::{CatenaryMesh, Dropper, Node, Support, WireElement, WireKind};
