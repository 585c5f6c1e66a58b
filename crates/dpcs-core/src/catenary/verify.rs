//! Independent check of the shape-finding: the full 2D nonlinear truss with the found lengths.
//!
//! Every node moves horizontally and vertically; wire elements are elastic bars of the
//! unstretched lengths that shape-finding produced; droppers are tension-only bars of the found
//! lengths (slack when shorter than that); the wires are anchored at the first support and pulled
//! by their balance-weight tension at the last (free horizontally there); the messenger rests on
//! the interior supports (free horizontally). Loads are the same weights, per unstretched length.
//! Newton's method with the full tangent (material + geometric stiffness) and a backtracking line
//! search finds the equilibrium; the contact-wire heights at the droppers are then compared with
//! their design heights. Nothing here assumes vertical droppers or constant horizontal tension.

use super::geometry::{Layout, Role};
use super::mesh::WireKind;
use super::params::{CatenaryParams, GRAVITY};
use super::shape_finding::Equilibrium;
use super::sparse_lu;
use crate::error::ConfigError;

/// Result of the check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TrussCheck {
    /// Largest |contact-wire height − design height| over the droppers [m].
    pub max_height_error: f64,
    /// Largest horizontal shift of a node from its design station [m].
    pub max_station_shift: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Largest out-of-balance force at the end [N].
    pub max_residual: f64,
}

/// A solved truss.
pub(crate) struct TrussSolution {
    /// (horizontal displacement from the station, height) of every node [m].
    pub pos: Vec<(f64, f64)>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Largest out-of-balance force left [N].
    pub max_residual: f64,
}

const FORCE_TOLERANCE: f64 = 1e-6;
const MAX_ITERATIONS: usize = 60;

struct Dofs {
    x: Vec<Option<usize>>,
    z: Vec<Option<usize>>,
    n: usize,
}

fn number(lay: &Layout) -> Dofs {
    let n_nodes = lay.nodes.len();
    let (mut x, mut z) = (vec![None; n_nodes], vec![None; n_nodes]);
    let last_x = lay.nodes.iter().fold(f64::MIN, |m, nd| m.max(nd.x));
    let mut n = 0;
    for (i, nd) in lay.nodes.iter().enumerate() {
        let (free_x, free_z) = match nd.role {
            Role::Free => (true, true),
            // Anchored at the first support, tensioned (free horizontally) at the last.
            Role::End(_) => ((nd.x - last_x).abs() < 1e-9, false),
            Role::MessengerSupport(_) => (true, false),
            Role::ClampedTo(_) => (false, false),
        };
        if free_x {
            x[i] = Some(n);
            n += 1;
        }
        if free_z {
            z[i] = Some(n);
            n += 1;
        }
    }
    Dofs { x, z, n }
}

/// A bar between nodes `a` and `b` (`pos`: horizontal displacement from the station, height):
/// adds its forces to `r` and its tangent to `jac`. `law(l)` gives the tension and dN/dl.
#[allow(clippy::too_many_arguments)]
fn add_bar(
    lay: &Layout,
    dofs: &Dofs,
    pos: &[(f64, f64)],
    a: usize,
    b: usize,
    law: impl Fn(f64) -> (f64, f64),
    r: &mut [f64],
    jac: &mut Vec<(usize, usize, f64)>,
) {
    let (oa, ob) = (lay.owner(a), lay.owner(b));
    // Stations plus horizontal displacements: differences of small numbers keep the round-off
    // of the out-of-balance forces far below the tolerance.
    let dx = (lay.nodes[ob].x - lay.nodes[oa].x) + (pos[ob].0 - pos[oa].0);
    let dz = pos[ob].1 - pos[oa].1;
    let l = dx.hypot(dz);
    let (ex, ez) = (dx / l, dz / l);
    let (n, kt) = law(l);
    let cols_a = [dofs.x[oa], dofs.z[oa]];
    let cols_b = [dofs.x[ob], dofs.z[ob]];
    let e = [ex, ez];
    for d in 0..2 {
        if let Some(k) = cols_a[d] {
            r[k] += n * e[d];
        }
        if let Some(k) = cols_b[d] {
            r[k] -= n * e[d];
        }
    }
    let g = n / l;
    for i in 0..2 {
        for j in 0..2 {
            let kij = kt * e[i] * e[j] + g * (if i == j { 1.0 } else { 0.0 } - e[i] * e[j]);
            // ∂(force on a)/∂X_b = K, ∂(force on a)/∂X_a = −K; opposite for b.
            for (row, sign_row) in [(cols_a[i], 1.0), (cols_b[i], -1.0)] {
                let Some(row) = row else { continue };
                if let Some(c) = cols_b[j] {
                    jac.push((row, c, sign_row * kij));
                }
                if let Some(c) = cols_a[j] {
                    jac.push((row, c, -sign_row * kij));
                }
            }
        }
    }
}

fn residual(
    prm: &CatenaryParams,
    lay: &Layout,
    eq: &Equilibrium,
    dofs: &Dofs,
    pos: &[(f64, f64)],
    loads: &[(f64, f64)],
) -> (Vec<f64>, Vec<(usize, usize, f64)>) {
    let mut r = vec![0.0; dofs.n];
    for (i, &(fx, fz)) in loads.iter().enumerate() {
        if let Some(k) = dofs.x[i] {
            r[k] += fx;
        }
        if let Some(k) = dofs.z[i] {
            r[k] += fz;
        }
    }
    let mut jac = Vec::with_capacity(16 * (lay.elements.len() + lay.droppers.len()));
    for (e, &l0) in lay.elements.iter().zip(&eq.element_rest_length) {
        let ea = e.wire.ea;
        let law = |l: f64| (ea * (l - l0) / l0, ea / l0);
        add_bar(
            lay, dofs, pos, e.nodes[0], e.nodes[1], law, &mut r, &mut jac,
        );
    }
    for (d, &l0) in lay.droppers.iter().zip(&eq.dropper_length) {
        let k = prm.droppers.stiffness.spring(l0);
        let law = |l: f64| {
            if l > l0 {
                (k * (l - l0), k)
            } else {
                (0.0, 0.0)
            }
        };
        add_bar(lay, dofs, pos, d.lower, d.upper, law, &mut r, &mut jac);
    }
    (r, jac)
}

/// External loads on every owner node: weights, and the balance-weight pulls at the last support.
fn external_loads(prm: &CatenaryParams, lay: &Layout, eq: &Equilibrium) -> Vec<(f64, f64)> {
    let g = GRAVITY;
    let mut f = vec![(0.0, 0.0); lay.nodes.len()];
    for (e, &l0) in lay.elements.iter().zip(&eq.element_rest_length) {
        let w = e.wire.density * g * l0;
        for n in e.nodes {
            f[lay.owner(n)].1 -= 0.5 * w;
        }
    }
    let dp = &prm.droppers;
    for (d, &l0) in lay.droppers.iter().zip(&eq.dropper_length) {
        let hw = 0.5 * dp.density * g * l0;
        f[lay.owner(d.upper)].1 -= hw + dp.clamp_mass_upper * g;
        f[d.lower].1 -= hw + dp.clamp_mass_lower * g;
    }
    for s in lay.supports.iter().filter(|s| !s.is_end) {
        f[s.contact].1 -= prm.steady_arm.mass * g;
    }
    if let Some(last) = lay.supports.last() {
        f[last.contact].0 += prm.contact_wire.tension;
        f[last.messenger].0 += prm.messenger_wire.tension;
    }
    f
}

fn worst(r: &[f64]) -> f64 {
    r.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// Solves the 2D truss starting from the shape-finding heights shifted by `contact_offset` on the
/// contact wire (0 for the plain check; tests start elsewhere to show the answer does not depend
/// on the start).
pub(crate) fn check(
    prm: &CatenaryParams,
    lay: &Layout,
    eq: &Equilibrium,
    contact_offset: f64,
) -> Result<TrussCheck, ConfigError> {
    // (horizontal displacement from the station, height) of every node.
    let start: Vec<(f64, f64)> = lay
        .nodes
        .iter()
        .zip(&eq.z)
        .map(|(n, &z)| {
            let moved = n.wire == WireKind::Contact && n.role == Role::Free;
            (0.0, if moved { z + contact_offset } else { z })
        })
        .collect();
    let TrussSolution {
        pos,
        iterations,
        max_residual,
    } = solve_truss(prm, lay, eq, start, &[])?;
    let max_height_error = lay
        .droppers
        .iter()
        .map(|d| (pos[d.lower].1 - d.target_z).abs())
        .fold(0.0, f64::max);
    let max_station_shift = pos.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    Ok(TrussCheck {
        max_height_error,
        max_station_shift,
        iterations,
        max_residual,
    })
}

/// Newton solve of the truss from `pos` (horizontal displacement, height per node) with extra
/// vertical point loads `(node, force)`.
pub(crate) fn solve_truss(
    prm: &CatenaryParams,
    lay: &Layout,
    eq: &Equilibrium,
    mut pos: Vec<(f64, f64)>,
    extra: &[(usize, f64)],
) -> Result<TrussSolution, ConfigError> {
    let dofs = number(lay);
    let mut loads = external_loads(prm, lay, eq);
    for &(node, f) in extra {
        loads[lay.owner(node)].1 += f;
    }
    let mut iterations = 0;
    let (mut r, mut jac) = residual(prm, lay, eq, &dofs, &pos, &loads);
    while worst(&r) >= FORCE_TOLERANCE {
        if iterations == MAX_ITERATIONS || !worst(&r).is_finite() {
            return Err(ConfigError::invalid(
                "catenary",
                format!(
                    "2D truss check of the shape-finding did not converge after {iterations} iterations (out-of-balance force {:.3e} N)",
                    worst(&r)
                ),
            ));
        }
        let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
        let du = sparse_lu::solve(dofs.n, &jac, &rhs).ok_or_else(|| {
            ConfigError::invalid(
                "catenary",
                format!("2D truss check: singular tangent at iteration {iterations}"),
            )
        })?;
        // Backtracking: accept the largest step (1, ½, ¼, …) that reduces the worst force.
        let base = worst(&r);
        let mut step = 1.0;
        loop {
            let mut trial = pos.clone();
            for (i, p) in trial.iter_mut().enumerate() {
                if let Some(k) = dofs.x[i] {
                    p.0 += step * du[k];
                }
                if let Some(k) = dofs.z[i] {
                    p.1 += step * du[k];
                }
            }
            for i in 0..trial.len() {
                trial[i] = trial[lay.owner(i)];
            }
            let (rt, jt) = residual(prm, lay, eq, &dofs, &trial, &loads);
            if worst(&rt) < base || step < 1e-3 {
                pos = trial;
                r = rt;
                jac = jt;
                break;
            }
            step *= 0.5;
        }
        iterations += 1;
    }
    Ok(TrussSolution {
        pos,
        iterations,
        max_residual: worst(&r),
    })
}

#[cfg(test)]
mod tests {
    use super::super::geometry::layout;
    use super::super::shape_finding::find_shape;
    use super::*;

    #[test]
    fn truss_from_a_displaced_start_returns_to_the_design_heights() {
        for p in [
            CatenaryParams::en50318_2002(),
            CatenaryParams::benchmark_55m(),
        ] {
            let lay = layout(&p);
            let eq = find_shape(&p, &lay).expect("shape found");
            let c = check(&p, &lay, &eq, -0.02).expect("truss converges");
            assert!(c.iterations >= 2, "a displaced start needs iterations");
            assert!(
                c.max_height_error < 1e-6,
                "{}: {}",
                p.name,
                c.max_height_error
            );
            assert!(
                c.max_station_shift < 1e-6,
                "{}: {}",
                p.name,
                c.max_station_shift
            );
        }
    }

    #[test]
    fn a_wrong_dropper_length_moves_the_contact_wire() {
        // The check is not blind: shorten one dropper by 5 mm and its clamp rises by nearly that.
        let p = CatenaryParams::en50318_2002();
        let lay = layout(&p);
        let mut eq = find_shape(&p, &lay).expect("shape found");
        eq.dropper_length[40] -= 0.005;
        let c = check(&p, &lay, &eq, 0.0).expect("truss converges");
        assert!(
            c.max_height_error > 0.002 && c.max_height_error < 0.005,
            "{}",
            c.max_height_error
        );
    }
}
