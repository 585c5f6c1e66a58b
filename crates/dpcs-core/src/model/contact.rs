//! Penalty contact between a pantograph head and the contact wire at a moving point.
//!
//! The wire's vertical displacement at `x` is interpolated with the Hermite shape functions of
//! the element containing `x`: `w(x) = Σ Nᵢ(s) q_{dᵢ}`. With the head displacement `y_h`
//! (measured from the reference height `z_ref`, the wire's equilibrium height at the start
//! position) and the wire's equilibrium height `z₀(x)`, the penetration is
//! `δ = y_h − w(x) + (z_ref − z₀(x)) = vᵀq + c₀` with `v = e_h − Σ Nᵢ e_{dᵢ}`, and the
//! unilateral contact force is `F = k_c · max(δ, 0)`, downwards on the head and upwards on the
//! wire.

use crate::catenary::element::hermite;
use crate::catenary::WireElement;

/// The contact (or any two-point) constraint vector `v` of one pantograph at one position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactVector {
    /// Global DOF of the pantograph head.
    pub head: usize,
    /// Global DOFs of the element's `[w0, θ0, w1, θ1]` (`None` where constrained).
    pub dofs: [Option<usize>; 4],
    /// Shape-function weights `Nᵢ(s)`.
    pub weights: [f64; 4],
    /// Geometric offset `c₀ = z_ref − z₀(x)` \[m\].
    pub offset: f64,
}

impl ContactVector {
    /// The vector at local coordinate `s` of element `e`; `z_ends` are the element's equilibrium
    /// heights at its ends (linearly interpolated for `z₀`).
    pub fn new(head: usize, e: &WireElement, s: f64, z_ends: [f64; 2], z_ref: f64) -> Self {
        let weights = hermite(s, e.length);
        let r = (s / e.length).clamp(0.0, 1.0);
        let z0 = z_ends[0] + r * (z_ends[1] - z_ends[0]);
        Self {
            head,
            dofs: e.dofs,
            weights,
            offset: z_ref - z0,
        }
    }

    /// `vᵀx`.
    #[inline]
    pub fn dot(&self, x: &[f64]) -> f64 {
        let mut s = x[self.head];
        for (d, w) in self.dofs.iter().zip(self.weights) {
            if let Some(d) = d {
                s -= w * x[*d];
            }
        }
        s
    }

    /// `x += a v`.
    #[inline]
    pub fn axpy(&self, a: f64, x: &mut [f64]) {
        x[self.head] += a;
        for (d, w) in self.dofs.iter().zip(self.weights) {
            if let Some(d) = d {
                x[*d] -= a * w;
            }
        }
    }

    /// The non-zero entries `(dof, value)` of `v`; returns how many of the five are used.
    pub fn entries(&self, out: &mut [(usize, f64); 5]) -> usize {
        out[0] = (self.head, 1.0);
        let mut n = 1;
        for (d, w) in self.dofs.iter().zip(self.weights) {
            if let Some(d) = d {
                out[n] = (*d, -w);
                n += 1;
            }
        }
        n
    }

    /// Penetration `δ = vᵀq + c₀` \[m\] (> 0 in contact).
    #[inline]
    pub fn penetration(&self, q: &[f64]) -> f64 {
        self.dot(q) + self.offset
    }
}

/// Contact force \[N\] of a penalty spring `k_c` at penetration `delta` (unilateral).
#[inline]
pub fn contact_force(k_c: f64, delta: f64) -> f64 {
    if delta > 0.0 {
        k_c * delta
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_a_linear_wire_exactly() {
        let e = WireElement {
            x0: 0.0,
            length: 2.0,
            dofs: [Some(0), Some(1), Some(2), Some(3)],
        };
        // w = 0.1 + 0.05 x : nodal w0 = 0.1, θ0 = 0.05, w1 = 0.2, θ1 = 0.05; head DOF 4 at 0.5.
        let q = [0.1, 0.05, 0.2, 0.05, 0.5];
        let v = ContactVector::new(4, &e, 0.6, [1.0, 1.0], 1.0);
        assert!((v.dot(&q) - (0.5 - (0.1 + 0.05 * 0.6))).abs() < 1e-15);
        assert!((v.penetration(&q) - v.dot(&q)).abs() < 1e-15);
        let mut x = [0.0; 5];
        v.axpy(2.0, &mut x);
        // vᵀ(2v) = 2|v|²
        let mut ent = [(0, 0.0); 5];
        let n = v.entries(&mut ent);
        let norm2: f64 = ent[..n].iter().map(|(_, a)| a * a).sum();
        assert!((v.dot(&x) - 2.0 * norm2).abs() < 1e-14);
    }

    #[test]
    fn force_is_unilateral() {
        assert_eq!(contact_force(5e4, -1e-3), 0.0);
        assert!((contact_force(5e4, 2e-3) - 100.0).abs() < 1e-12);
    }
}
