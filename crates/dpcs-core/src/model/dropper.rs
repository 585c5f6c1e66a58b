//! A dropper as a vector in the global numbering: the tension-only spring between a messenger
//! node and a contact-wire node, as the step and the statics see it.

use crate::catenary::Dropper;

/// A dropper in global numbering: `v = e_upper − e_lower`, elongation `g = vᵀq`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DropperVec {
    pub upper: Option<usize>,
    pub lower: Option<usize>,
    pub stiffness: f64,
    pub pretension: f64,
}

impl DropperVec {
    /// The dropper `d` of the mesh.
    pub(crate) fn of(d: &Dropper) -> Self {
        Self {
            upper: d.dof_upper,
            lower: d.dof_lower,
            stiffness: d.stiffness,
            pretension: d.pretension,
        }
    }

    #[inline]
    pub fn dot(&self, x: &[f64]) -> f64 {
        self.upper.map_or(0.0, |u| x[u]) - self.lower.map_or(0.0, |l| x[l])
    }

    #[inline]
    pub fn axpy(&self, a: f64, x: &mut [f64]) {
        if let Some(u) = self.upper {
            x[u] += a;
        }
        if let Some(l) = self.lower {
            x[l] -= a;
        }
    }

    pub fn entries(&self) -> ([(usize, f64); 2], usize) {
        let mut e = [(0, 0.0); 2];
        let mut n = 0;
        if let Some(u) = self.upper {
            e[n] = (u, 1.0);
            n += 1;
        }
        if let Some(l) = self.lower {
            e[n] = (l, -1.0);
            n += 1;
        }
        (e, n)
    }

    /// Tension at elongation `g` (0 when slack).
    #[inline]
    pub fn tension(&self, g: f64) -> f64 {
        (self.pretension + self.stiffness * g).max(0.0)
    }
}
