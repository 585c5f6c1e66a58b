//! A single tensioned wire between two pinned ends: the fixture of the analytic checks
//! (string stiffness, pinned-beam frequencies, wave speed, energy balance).

use super::element::{beam_mass, beam_stiffness};
use super::mesh::{CatenaryMesh, Node, Triplets, WireElement, WireKind};
use crate::error::{require_non_negative, require_positive, ConfigError};

/// A pinned–pinned tensioned beam of `n_elements` equal elements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleWire {
    /// Length \[m\]; > 0.
    pub length: f64,
    /// Number of elements; ≥ 1.
    pub n_elements: usize,
    /// Bending stiffness [N·m²]; ≥ 0.
    pub ei: f64,
    /// Axial tension \[N\]; > 0.
    pub tension: f64,
    /// Linear density [kg/m]; > 0.
    pub density: f64,
}

impl SingleWire {
    /// Assembles the wire. Vertical displacement is fixed at both ends; rotations are free (pinned).
    /// The wire is the "contact wire" of the returned mesh, so pantographs can run on it.
    pub fn build(&self) -> Result<CatenaryMesh, ConfigError> {
        require_positive("single_wire.length", self.length)?;
        require_non_negative("single_wire.ei", self.ei)?;
        require_positive("single_wire.tension", self.tension)?;
        require_positive("single_wire.density", self.density)?;
        if self.n_elements == 0 {
            return Err(ConfigError::out_of_range(
                "single_wire.n_elements",
                0.0,
                ">= 1",
            ));
        }
        let n = self.n_elements;
        let l = self.length / n as f64;
        // DOF numbering: θ0, then (w_i, θ_i) for interior nodes, then θ_n.
        let mut next = 0usize;
        let mut nodes = Vec::with_capacity(n + 1);
        for i in 0..=n {
            let dof_w = if i == 0 || i == n {
                None
            } else {
                next += 1;
                Some(next - 1)
            };
            next += 1;
            nodes.push(Node {
                x: i as f64 * l,
                z: 0.0,
                wire: WireKind::Contact,
                dof_w,
                dof_theta: Some(next - 1),
            });
        }
        let ke = beam_stiffness(self.ei, self.tension, l);
        let me = beam_mass(self.density, l);
        let mut mass: Triplets = Vec::with_capacity(16 * n);
        let mut stiffness: Triplets = Vec::with_capacity(16 * n);
        let mut elements = Vec::with_capacity(n);
        for e in 0..n {
            let (a, b) = (nodes[e], nodes[e + 1]);
            let dofs = [a.dof_w, a.dof_theta, b.dof_w, b.dof_theta];
            for (i, di) in dofs.iter().enumerate() {
                for (j, dj) in dofs.iter().enumerate() {
                    if let (Some(r), Some(c)) = (di, dj) {
                        mass.push((*r, *c, me[i][j]));
                        stiffness.push((*r, *c, ke[i][j]));
                    }
                }
            }
            elements.push(WireElement {
                x0: a.x,
                length: l,
                dofs,
            });
        }
        Ok(CatenaryMesh {
            n_dof: next,
            nodes,
            mass,
            stiffness_linear: stiffness,
            contact_wire: elements,
            droppers: Vec::new(),
            supports: Vec::new(),
            contact_tension: self.tension,
            contact_density: self.density,
            span_length: self.length,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dof_count_and_pattern() {
        let m = SingleWire {
            length: 10.0,
            n_elements: 4,
            ei: 195.0,
            tension: 20_000.0,
            density: 1.35,
        }
        .build()
        .expect("valid wire");
        // 5 nodes × 2 DOFs − 2 fixed displacements.
        assert_eq!(m.n_dof, 8);
        assert_eq!(m.contact_wire.len(), 4);
        assert!(m.mass.iter().all(|&(r, c, _)| r < 8 && c < 8));
        let (a, b) = m.contact_range();
        assert!((a - 0.0).abs() < 1e-15 && (b - 10.0).abs() < 1e-12);
        assert_eq!(m.locate(2.6).map(|(i, _)| i), Some(1));
        assert!(m.locate(10.5).is_none());
    }

    #[test]
    fn zero_tension_is_rejected() {
        let e = SingleWire {
            length: 10.0,
            n_elements: 4,
            ei: 195.0,
            tension: 0.0,
            density: 1.35,
        }
        .build()
        .unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "single_wire.tension")
        );
    }
}
