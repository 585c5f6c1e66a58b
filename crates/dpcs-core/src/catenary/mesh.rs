//! The assembled catenary handed to the dynamic model: plain data, linearised about the static
//! equilibrium found by shape-finding.
//!
//! Coordinates: `x` along the track \[m\], `z` vertical (up positive) \[m\]. The dynamic unknowns are
//! displacements from the equilibrium; gravity is balanced there by the wire tensions and the
//! dropper pre-tensions, so it does not appear again in the dynamics.
//!
//! Only free DOFs are numbered (`0..n_dof`); a constrained DOF is `None`.
//!
//! Dropper sign convention: with `w_u`, `w_l` the vertical displacements of the upper (messenger
//! or stitch) and lower (contact wire) clamps, the dropper's tension is
//! `N = pretension + stiffness · (w_u − w_l)` while `N > 0`, and `0` when slack. The dynamic
//! force it adds on top of equilibrium is therefore `(N − pretension)` upwards on the lower clamp
//! and downwards on the upper clamp. `stiffness_linear` does **not** contain the droppers.

use serde::{Deserialize, Serialize};

/// What a node belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum WireKind {
    /// The contact wire (the pantographs run under it).
    Contact,
    /// The messenger wire.
    Messenger,
    /// A stitch wire at a support.
    Stitch,
}

/// A mesh node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Position along the track \[m\].
    pub x: f64,
    /// Equilibrium height \[m\] above the rail-level datum.
    pub z: f64,
    /// Which wire.
    pub wire: WireKind,
    /// Free vertical-displacement DOF. A stitch-wire end node shares the DOF of the messenger
    /// node it is clamped to (at the same `x`); every other node has its own.
    pub dof_w: Option<usize>,
    /// Free rotation DOF.
    pub dof_theta: Option<usize>,
}

/// A beam element of a wire (its matrices are already in the assembled mass and stiffness).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WireElement {
    /// Left end position \[m\].
    pub x0: f64,
    /// Length \[m\].
    pub length: f64,
    /// Global DOFs of `[w0, θ0, w1, θ1]`; `None` where constrained.
    pub dofs: [Option<usize>; 4],
}

/// A tension-only dropper (truss) between an upper clamp and a contact-wire clamp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dropper {
    /// Position along the track \[m\].
    pub x: f64,
    /// Span index (0-based) and dropper index within the span.
    pub span: usize,
    /// Dropper index within its span.
    pub index_in_span: usize,
    /// Upper clamp's vertical DOF (messenger or stitch wire).
    pub dof_upper: Option<usize>,
    /// Lower clamp's vertical DOF (contact wire).
    pub dof_lower: Option<usize>,
    /// Axial stiffness when taut [N/m].
    pub stiffness: f64,
    /// Tension at equilibrium \[N\] (> 0 for a hanging dropper).
    pub pretension: f64,
    /// Unstretched length found by shape-finding \[m\].
    pub length: f64,
}

/// A support (registration point) where uplift is reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Support {
    /// Position along the track \[m\].
    pub x: f64,
    /// Contact-wire vertical DOF at the steady arm (its uplift).
    pub dof_contact: Option<usize>,
}

/// Symmetric sparse matrix as triplets `(row, col, value)` over free DOFs; both triangles are
/// present and duplicates are to be summed.
pub type Triplets = Vec<(usize, usize, f64)>;

/// The assembled, linearised catenary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CatenaryMesh {
    /// Number of free DOFs.
    pub n_dof: usize,
    /// Nodes of all wires.
    pub nodes: Vec<Node>,
    /// Mass matrix (wires, clamp and steady-arm lumped masses, half of each dropper's mass at
    /// each clamp).
    pub mass: Triplets,
    /// Linear stiffness (wires: bending + tension; support springs), without droppers.
    pub stiffness_linear: Triplets,
    /// Contact-wire elements, sorted by `x0` and contiguous: the pantographs' path.
    pub contact_wire: Vec<WireElement>,
    /// Tension-only droppers.
    pub droppers: Vec<Dropper>,
    /// Supports, sorted by `x`.
    pub supports: Vec<Support>,
    /// Contact-wire tension \[N\] and linear density [kg/m] (for the wave speed).
    pub contact_tension: f64,
    /// Contact-wire linear density [kg/m].
    pub contact_density: f64,
    /// Span length \[m\] (for reports and the control-oriented model).
    pub span_length: f64,
}

impl CatenaryMesh {
    /// Contact-wire wave speed √(T/ρ) [m/s].
    pub fn wave_speed(&self) -> f64 {
        (self.contact_tension / self.contact_density).sqrt()
    }

    /// Range of `x` the contact wire covers \[m\].
    pub fn contact_range(&self) -> (f64, f64) {
        match (self.contact_wire.first(), self.contact_wire.last()) {
            (Some(a), Some(b)) => (a.x0, b.x0 + b.length),
            _ => (0.0, 0.0),
        }
    }

    /// Index of the contact-wire element containing `x` and the local coordinate in it, or `None`
    /// outside the wire. Binary search: elements are sorted and contiguous.
    pub fn locate(&self, x: f64) -> Option<(usize, f64)> {
        let (a, b) = self.contact_range();
        if !(x >= a && x <= b) {
            return None;
        }
        let i = self
            .contact_wire
            .partition_point(|e| e.x0 + e.length < x)
            .min(self.contact_wire.len() - 1);
        let e = &self.contact_wire[i];
        Some((i, (x - e.x0).clamp(0.0, e.length)))
    }
}
