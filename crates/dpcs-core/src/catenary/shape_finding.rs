//! Nonlinear static shape-finding: the dropper lengths that put the contact wire at its design
//! height at every dropper, and the equilibrium they produce.
//!
//! Every wire is a chain of elastic cable (truss) elements; gravity acts on the wires (per
//! unstretched length), the clamps, the steady arms and the droppers (half of each at each end).
//! Shape-finding fixes the horizontal station of every node at its design `x` — that is what the
//! installer cuts the wires to — and the droppers are vertical. Horizontal equilibrium then holds
//! exactly when each wire's horizontal tension `H` is constant between junctions (the balance
//! weight's tension; under a stitch wire the messenger carries its tension minus the stitch
//! wire's), so only the vertical equilibrium remains, and it is geometrically nonlinear:
//!
//! ```text
//! element a→b:  N = H·l/Δx,  l = √(Δx² + Δz²),  L₀ = l / (1 + N/EA),  weight ρ g L₀
//! node i:       Σ H·(z_j − z_i)/Δx  −  ½ Σ ρ g L₀  −  m_i g  ±  dropper tensions  =  0
//! ```
//!
//! At a dropper's contact-wire node the height is the design height and the unknown is the
//! dropper's tension instead; the system stays square and is solved by Newton's method with the
//! exact Jacobian (faer sparse LU). The dropper's unstretched length then follows from its
//! tension and stiffness. [`super::verify`] re-solves the full 2D truss (horizontal and vertical
//! node motion, tension-only droppers of those lengths) as an independent check.

use super::geometry::{Layout, Role};
use super::params::{CatenaryParams, DropperStiffness, GRAVITY};
use super::sparse_lu;
use crate::error::ConfigError;

/// Newton stops when the largest out-of-balance force is below this [N].
const FORCE_TOLERANCE: f64 = 1e-7;
/// Newton gives up after this many iterations (it needs about four: the problem is mildly
/// nonlinear, through the slope dependence of the wire weights).
const MAX_ITERATIONS: usize = 50;

/// The static equilibrium found by shape-finding.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Equilibrium {
    /// Height of every layout node [m] (a stitch-wire end has its messenger node's).
    pub z: Vec<f64>,
    /// Tension of every dropper [N] (> 0).
    pub dropper_tension: Vec<f64>,
    /// Unstretched length of every dropper [m].
    pub dropper_length: Vec<f64>,
    /// Axial tension of every wire element [N].
    pub element_tension: Vec<f64>,
    /// Unstretched length of every wire element [m].
    pub element_rest_length: Vec<f64>,
    /// Newton iterations (linear solves) taken.
    pub iterations: usize,
    /// Largest vertical out-of-balance force at the solution [N].
    pub max_residual: f64,
}

/// Unstretched length of a dropper of stretched length `l` under tension `p`, and its
/// derivatives with respect to `l` and `p`.
fn dropper_rest_length(s: DropperStiffness, l: f64, p: f64) -> (f64, f64, f64) {
    match s {
        DropperStiffness::Spring(k) => (l - p / k, 1.0, -1.0 / k),
        DropperStiffness::Axial(ea) => {
            let f = 1.0 + p / ea;
            (l / f, 1.0 / f, -l / (ea * f * f))
        }
    }
}

/// Which unknown each node's equation solves for.
struct Numbering {
    /// Equation (and unknown) index of every node with a free vertical equilibrium.
    eq: Vec<Option<usize>>,
    /// For a dropper's contact-wire node, the dropper whose tension is its unknown.
    dropper_at: Vec<Option<usize>>,
    n: usize,
}

impl Numbering {
    fn new(lay: &Layout) -> Self {
        let mut eq = vec![None; lay.nodes.len()];
        let mut n = 0;
        for (i, node) in lay.nodes.iter().enumerate() {
            if node.role == Role::Free {
                eq[i] = Some(n);
                n += 1;
            }
        }
        let mut dropper_at = vec![None; lay.nodes.len()];
        for (j, d) in lay.droppers.iter().enumerate() {
            dropper_at[d.lower] = Some(j);
        }
        Self { eq, dropper_at, n }
    }

    /// Column of node `i`'s height, if it is an unknown.
    fn z_col(&self, lay: &Layout, i: usize) -> Option<usize> {
        let o = lay.owner(i);
        match self.dropper_at[o] {
            Some(_) => None,
            None => self.eq[o],
        }
    }
}

/// Vertical out-of-balance forces and their Jacobian at heights `z` and dropper tensions `p`.
fn residual(
    prm: &CatenaryParams,
    lay: &Layout,
    num: &Numbering,
    z: &[f64],
    p: &[f64],
) -> (Vec<f64>, Vec<(usize, usize, f64)>) {
    let g = GRAVITY;
    let mut r = vec![0.0; num.n];
    let mut jac = Vec::with_capacity(9 * lay.elements.len() + 6 * lay.droppers.len());
    let add_r = |r: &mut Vec<f64>, i: usize, f: f64| {
        if let Some(k) = num.eq[lay.owner(i)] {
            r[k] += f;
        }
    };
    for e in &lay.elements {
        let [a, b] = e.nodes;
        let h = e.horizontal_tension;
        let dx = lay.nodes[b].x - lay.nodes[a].x;
        let dz = z[lay.owner(b)] - z[lay.owner(a)];
        let l = dx.hypot(dz);
        let c = h / (dx * e.wire.ea);
        let weight = e.wire.density * g * l / (1.0 + c * l);
        // d(weight)/d(dz)
        let dw = e.wire.density * g / ((1.0 + c * l) * (1.0 + c * l)) * dz / l;
        let fa = h * dz / dx - 0.5 * weight;
        let fb = -h * dz / dx - 0.5 * weight;
        add_r(&mut r, a, fa);
        add_r(&mut r, b, fb);
        // ∂f/∂dz for each end; ∂dz/∂z_b = 1, ∂dz/∂z_a = −1.
        let dfa = h / dx - 0.5 * dw;
        let dfb = -h / dx - 0.5 * dw;
        let (ea_row, eb_row) = (num.eq[lay.owner(a)], num.eq[lay.owner(b)]);
        let (ca, cb) = (num.z_col(lay, a), num.z_col(lay, b));
        for (row, df) in [(ea_row, dfa), (eb_row, dfb)] {
            if let Some(row) = row {
                if let Some(cb) = cb {
                    jac.push((row, cb, df));
                }
                if let Some(ca) = ca {
                    jac.push((row, ca, -df));
                }
            }
        }
    }
    let dp = &prm.droppers;
    for (j, d) in lay.droppers.iter().enumerate() {
        let l = z[lay.owner(d.upper)] - z[d.lower];
        let (rest, drest_dl, drest_dp) = dropper_rest_length(dp.stiffness, l, p[j]);
        let half_weight = 0.5 * dp.density * g * rest;
        add_r(
            &mut r,
            d.upper,
            -p[j] - half_weight - dp.clamp_mass_upper * g,
        );
        add_r(
            &mut r,
            d.lower,
            p[j] - half_weight - dp.clamp_mass_lower * g,
        );
        let dhw_dl = 0.5 * dp.density * g * drest_dl;
        let dhw_dp = 0.5 * dp.density * g * drest_dp;
        let p_col = num.eq[d.lower];
        let zu_col = num.z_col(lay, d.upper);
        // The contact node's height is fixed at its target here, so l depends on z_upper only.
        for (row, dfdp) in [
            (num.eq[lay.owner(d.upper)], -1.0 - dhw_dp),
            (num.eq[d.lower], 1.0 - dhw_dp),
        ] {
            if let Some(row) = row {
                if let Some(pc) = p_col {
                    jac.push((row, pc, dfdp));
                }
                if let Some(zc) = zu_col {
                    jac.push((row, zc, -dhw_dl));
                }
            }
        }
    }
    if prm.steady_arm.mass > 0.0 {
        for s in lay.supports.iter().filter(|s| !s.is_end) {
            add_r(&mut r, s.contact, -prm.steady_arm.mass * g);
        }
    }
    (r, jac)
}

/// Finds the equilibrium and dropper lengths. `prm` must be valid and `lay` its layout.
pub(crate) fn find_shape(prm: &CatenaryParams, lay: &Layout) -> Result<Equilibrium, ConfigError> {
    let num = Numbering::new(lay);
    let support_z = prm.contact_height + prm.encumbrance;
    let mut z: Vec<f64> = lay
        .nodes
        .iter()
        .map(|n| match n.role {
            Role::End(h) | Role::MessengerSupport(h) => h,
            _ if n.wire == super::mesh::WireKind::Contact => prm.contact_height,
            _ => support_z,
        })
        .collect();
    for d in &lay.droppers {
        z[d.lower] = d.target_z;
    }
    let mut p = vec![0.0; lay.droppers.len()];
    let mut iterations = 0;
    let max_residual = loop {
        let (r, jac) = residual(prm, lay, &num, &z, &p);
        let worst = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if !worst.is_finite() {
            return Err(ConfigError::invalid(
                "catenary",
                format!("shape-finding diverged (non-finite force) at iteration {iterations}"),
            ));
        }
        if worst < FORCE_TOLERANCE {
            break worst;
        }
        if iterations == MAX_ITERATIONS {
            return Err(ConfigError::invalid(
                "catenary",
                format!(
                    "shape-finding did not converge in {MAX_ITERATIONS} Newton iterations (out-of-balance force {worst:.3e} N)"
                ),
            ));
        }
        let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
        let du = sparse_lu::solve(num.n, &jac, &rhs).ok_or_else(|| {
            ConfigError::invalid(
                "catenary",
                format!("shape-finding Jacobian is singular at iteration {iterations}"),
            )
        })?;
        for (i, node_eq) in num.eq.iter().enumerate() {
            if let Some(k) = *node_eq {
                match num.dropper_at[i] {
                    Some(j) => p[j] += du[k],
                    None => z[i] += du[k],
                }
            }
        }
        for i in 0..z.len() {
            z[i] = z[lay.owner(i)];
        }
        iterations += 1;
    };

    let mut dropper_length = Vec::with_capacity(p.len());
    for (j, d) in lay.droppers.iter().enumerate() {
        let field = format!("catenary.droppers.positions[{}]", d.index_in_span);
        let l = z[lay.owner(d.upper)] - z[d.lower];
        if p[j] <= 0.0 {
            return Err(ConfigError::invalid(
                field,
                format!(
                    "the dropper at x = {:.3} m (span {}) would have to push ({:.2} N) to hold the contact wire at its design height",
                    d.x, d.span, p[j]
                ),
            ));
        }
        let (rest, _, _) = dropper_rest_length(prm.droppers.stiffness, l, p[j]);
        if rest <= 0.0 {
            return Err(ConfigError::invalid(
                field,
                format!(
                    "the dropper at x = {:.3} m (span {}) would need length {rest:.4} m: the messenger sags below the contact wire (increase the encumbrance or the messenger tension)",
                    d.x, d.span
                ),
            ));
        }
        dropper_length.push(rest);
    }
    let mut element_tension = Vec::with_capacity(lay.elements.len());
    let mut element_rest_length = Vec::with_capacity(lay.elements.len());
    for e in &lay.elements {
        let [a, b] = e.nodes;
        let dx = lay.nodes[b].x - lay.nodes[a].x;
        let l = dx.hypot(z[b] - z[a]);
        let n = e.horizontal_tension * l / dx;
        element_tension.push(n);
        element_rest_length.push(l / (1.0 + n / e.wire.ea));
    }
    Ok(Equilibrium {
        z,
        dropper_tension: p,
        dropper_length,
        element_tension,
        element_rest_length,
        iterations,
        max_residual,
    })
}

#[cfg(test)]
mod tests {
    use super::super::geometry::layout;
    use super::*;

    #[test]
    fn newton_converges_quadratically_on_the_default_preset() {
        let p = CatenaryParams::wuhan_guangzhou();
        let lay = layout(&p);
        let eq = find_shape(&p, &lay).expect("shape-finding converges");
        assert!(eq.iterations <= 8, "iterations {}", eq.iterations);
        assert!(eq.max_residual < FORCE_TOLERANCE);
        for d in &lay.droppers {
            assert!((eq.z[d.lower] - d.target_z).abs() < 1e-12);
        }
    }

    #[test]
    fn symmetric_span_gives_symmetric_droppers() {
        // An interior span of a long, symmetric model: droppers mirror each other.
        let p = CatenaryParams::en50318_2002();
        let lay = layout(&p);
        let eq = find_shape(&p, &lay).expect("converges");
        let span = 4; // spans 4 and 5 meet at the model's centre; span 4 mirrors span 5
        let a: Vec<f64> = lay
            .droppers
            .iter()
            .zip(&eq.dropper_tension)
            .filter(|(d, _)| d.span == span)
            .map(|(_, t)| *t)
            .collect();
        let b: Vec<f64> = lay
            .droppers
            .iter()
            .zip(&eq.dropper_tension)
            .filter(|(d, _)| d.span == 9 - span)
            .map(|(_, t)| *t)
            .collect();
        for (x, y) in a.iter().zip(b.iter().rev()) {
            assert!((x - y).abs() < 1e-6 * x, "{x} vs {y}");
        }
    }
}
