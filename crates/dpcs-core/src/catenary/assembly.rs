//! From parameters to the linearised [`CatenaryMesh`]: layout, shape-finding, the 2D truss
//! check, then assembly of the tensioned-beam wires about the equilibrium.
//!
//! Assembly: every wire element is a tensioned Hermite beam ([`super::element`]) of its
//! horizontal length, bending stiffness EI and the wire's horizontal tension (the tension the
//! statics balance vertically), with a consistent mass of the element's actual mass (density ×
//! unstretched length). Clamp masses, steady-arm masses and half of each dropper's mass are
//! lumped on the vertical DOFs; steady-arm and messenger-support springs go into
//! `stiffness_linear`; the droppers are listed separately with their pre-tension. Wire ends at
//! the first and last support are held vertically (free to rotate); a stitch-wire end shares the
//! vertical DOF of the messenger node it is clamped to and has its own rotation (a pin).
//! DOFs are numbered along the track, so the matrices are banded.

use serde::{Deserialize, Serialize};

use super::element::{beam_mass, beam_stiffness};
use super::geometry::{layout, Layout, Role};
use super::mesh::{CatenaryMesh, Dropper, Node, Support, Triplets, WireElement, WireKind};
use super::params::{CatenaryParams, RayleighParams};
use super::shape_finding::{find_shape, Equilibrium};
use super::verify;
use crate::error::ConfigError;

/// Shape-finding may leave at most this contact-wire height error at a dropper \[m\].
pub const MAX_HEIGHT_ERROR: f64 = 1e-3;

/// The 2D truss check starts with the contact wire this far from the found equilibrium [m], so
/// that its Newton iterations must find the equilibrium on their own.
const CHECK_START_OFFSET: f64 = -0.01;

/// One dropper at equilibrium.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DropperStatics {
    /// Position along the track \[m\].
    pub x: f64,
    /// Span index (0-based).
    pub span: usize,
    /// Index within the span.
    pub index_in_span: usize,
    /// Whether it hangs from a stitch wire (else from the messenger).
    pub on_stitch: bool,
    /// Unstretched length to cut \[m\].
    pub length: f64,
    /// Tension at equilibrium \[N\].
    pub pretension: f64,
    /// Height of the upper clamp \[m\].
    pub upper_z: f64,
    /// Height of the contact-wire clamp \[m\].
    pub lower_z: f64,
}

/// What shape-finding found and how well.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticReport {
    /// Every dropper, sorted by `x`.
    pub droppers: Vec<DropperStatics>,
    /// Largest |contact-wire height − design height| at a dropper \[m\], measured on the
    /// independent 2D truss equilibrium with the found lengths (solved from a start with the
    /// contact wire 10 mm off).
    pub max_height_error: f64,
    /// Largest horizontal shift of a node from its design station in that truss \[m\].
    pub max_station_shift: f64,
    /// Newton iterations of the shape-finding.
    pub shape_finding_iterations: usize,
    /// Largest out-of-balance force left by the shape-finding \[N\].
    pub shape_finding_residual: f64,
    /// Newton iterations of the 2D truss check.
    pub check_iterations: usize,
    /// Largest out-of-balance force left by the 2D truss check \[N\].
    pub check_residual: f64,
    /// Contact-wire height at every support (the steady arms) \[m\]; not imposed, it follows from
    /// the statics.
    pub support_contact_heights: Vec<f64>,
}

/// A built catenary: its parameters, the linearised mesh and the statics behind it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Catenary {
    /// The parameters it was built from.
    pub params: CatenaryParams,
    /// The mesh for the dynamics.
    pub mesh: CatenaryMesh,
    /// Dropper lengths, pre-tensions and the shape-finding accuracy.
    pub statics: StaticReport,
}

impl Catenary {
    /// Rayleigh damping coefficients of the catenary (`C = α M + β K`).
    pub fn rayleigh(&self) -> RayleighParams {
        self.params.rayleigh
    }
}

impl CatenaryParams {
    /// Builds the catenary; same as [`build`].
    pub fn build(&self) -> Result<Catenary, ConfigError> {
        build(self)
    }
}

/// Validates `params`, finds the static shape and assembles the mesh about it.
///
/// Errors: an invalid field ([`ConfigError`] naming it), a dropper that would have to push or be
/// of non-positive length, a shape-finding that does not converge or misses the design height by
/// more than [`MAX_HEIGHT_ERROR`].
pub fn build(params: &CatenaryParams) -> Result<Catenary, ConfigError> {
    params.validate()?;
    let lay = layout(params);
    let eq = find_shape(params, &lay)?;
    let check = verify::check(params, &lay, &eq, CHECK_START_OFFSET)?;
    if check.max_height_error > MAX_HEIGHT_ERROR {
        return Err(ConfigError::invalid(
            "catenary",
            format!(
                "the 2D truss with the found dropper lengths puts the contact wire {:.3e} m off its design height (limit {MAX_HEIGHT_ERROR} m)",
                check.max_height_error
            ),
        ));
    }
    let mesh = assemble(params, &lay, &eq);
    let statics = StaticReport {
        droppers: lay
            .droppers
            .iter()
            .enumerate()
            .map(|(j, d)| DropperStatics {
                x: d.x,
                span: d.span,
                index_in_span: d.index_in_span,
                on_stitch: lay.nodes[d.upper].wire == WireKind::Stitch,
                length: eq.dropper_length[j],
                pretension: eq.dropper_tension[j],
                upper_z: eq.z[d.upper],
                lower_z: eq.z[d.lower],
            })
            .collect(),
        max_height_error: check.max_height_error,
        max_station_shift: check.max_station_shift,
        shape_finding_iterations: eq.iterations,
        shape_finding_residual: eq.max_residual,
        check_iterations: check.iterations,
        check_residual: check.max_residual,
        support_contact_heights: lay.supports.iter().map(|s| eq.z[s.contact]).collect(),
    };
    Ok(Catenary {
        params: params.clone(),
        mesh,
        statics,
    })
}

/// Free DOFs of every layout node: `(w, θ)`.
fn number_dofs(prm: &CatenaryParams, lay: &Layout) -> Vec<(Option<usize>, Option<usize>)> {
    let mut dofs: Vec<(Option<usize>, Option<usize>)> = Vec::with_capacity(lay.nodes.len());
    let mut next = 0usize;
    let mut fresh = || {
        next += 1;
        Some(next - 1)
    };
    for n in &lay.nodes {
        let w = match n.role {
            Role::Free => fresh(),
            Role::End(_) => None,
            Role::MessengerSupport(_) => prm.messenger_support_stiffness.and_then(|_| fresh()),
            // The messenger node precedes its stitch-wire end in the layout.
            Role::ClampedTo(m) => dofs[m].0,
        };
        dofs.push((w, fresh()));
    }
    dofs
}

fn push_block(t: &mut Triplets, dofs: &[Option<usize>; 4], m: &[[f64; 4]; 4]) {
    for (i, di) in dofs.iter().enumerate() {
        for (j, dj) in dofs.iter().enumerate() {
            if let (Some(r), Some(c)) = (di, dj) {
                t.push((*r, *c, m[i][j]));
            }
        }
    }
}

fn push_diag(t: &mut Triplets, dof: Option<usize>, v: f64) {
    if let Some(d) = dof {
        if v != 0.0 {
            t.push((d, d, v));
        }
    }
}

fn assemble(prm: &CatenaryParams, lay: &Layout, eq: &Equilibrium) -> CatenaryMesh {
    let dofs = number_dofs(prm, lay);
    let n_dof = dofs
        .iter()
        .flat_map(|&(w, t)| [w, t])
        .flatten()
        .max()
        .map_or(0, |m| m + 1);
    let nodes: Vec<Node> = lay
        .nodes
        .iter()
        .zip(&dofs)
        .zip(&eq.z)
        .map(|((n, &(w, t)), &z)| Node {
            x: n.x,
            z,
            wire: n.wire,
            dof_w: w,
            dof_theta: t,
        })
        .collect();

    let mut mass: Triplets = Vec::with_capacity(16 * lay.elements.len() + 4 * lay.droppers.len());
    let mut stiffness: Triplets = Vec::with_capacity(16 * lay.elements.len());
    let mut contact_wire = Vec::new();
    let (mut contact_mass, mut contact_length) = (0.0, 0.0);
    for (e, &rest) in lay.elements.iter().zip(&eq.element_rest_length) {
        let [a, b] = e.nodes;
        let dx = lay.nodes[b].x - lay.nodes[a].x;
        let el_dofs = [dofs[a].0, dofs[a].1, dofs[b].0, dofs[b].1];
        let density = e.wire.density * rest / dx;
        push_block(&mut mass, &el_dofs, &beam_mass(density, dx));
        push_block(
            &mut stiffness,
            &el_dofs,
            &beam_stiffness(e.wire.ei, e.horizontal_tension, dx),
        );
        if lay.nodes[a].wire == WireKind::Contact {
            contact_mass += density * dx;
            contact_length += dx;
            contact_wire.push(WireElement {
                x0: lay.nodes[a].x,
                length: dx,
                dofs: el_dofs,
            });
        }
    }
    contact_wire.sort_by(|p, q| p.x0.total_cmp(&q.x0));

    let dp = &prm.droppers;
    let mut droppers = Vec::with_capacity(lay.droppers.len());
    for (j, d) in lay.droppers.iter().enumerate() {
        let length = eq.dropper_length[j];
        let half = 0.5 * dp.density * length;
        let (up, lo) = (dofs[d.upper].0, dofs[d.lower].0);
        push_diag(&mut mass, up, dp.clamp_mass_upper + half);
        push_diag(&mut mass, lo, dp.clamp_mass_lower + half);
        droppers.push(Dropper {
            x: d.x,
            span: d.span,
            index_in_span: d.index_in_span,
            dof_upper: up,
            dof_lower: lo,
            stiffness: dp.stiffness.spring(length),
            pretension: eq.dropper_tension[j],
            length,
        });
    }

    let mut supports = Vec::with_capacity(lay.supports.len());
    for s in &lay.supports {
        let w = dofs[s.contact].0;
        if !s.is_end {
            push_diag(&mut mass, w, prm.steady_arm.mass);
            if let Some(k) = prm.steady_arm.stiffness {
                push_diag(&mut stiffness, w, k);
            }
            if let Some(k) = prm.messenger_support_stiffness {
                push_diag(&mut stiffness, dofs[s.messenger].0, k);
            }
        }
        supports.push(Support {
            x: s.x,
            dof_contact: w,
        });
    }

    CatenaryMesh {
        n_dof,
        nodes,
        mass,
        stiffness_linear: stiffness,
        contact_wire,
        droppers,
        supports,
        contact_tension: prm.contact_wire.tension,
        contact_density: contact_mass / contact_length,
        span_length: prm.span_length,
    }
}

#[cfg(test)]
mod tests {
    use super::super::sparse_lu;
    use super::*;

    fn dense(n: usize, t: &Triplets) -> Vec<Vec<f64>> {
        let mut m = vec![vec![0.0; n]; n];
        for &(r, c, v) in t {
            m[r][c] += v;
        }
        m
    }

    #[test]
    fn mesh_is_consistent() {
        let mut p = CatenaryParams::benchmark_55m();
        p.n_spans = 3;
        let c = build(&p).expect("builds");
        let m = &c.mesh;
        assert!(m
            .mass
            .iter()
            .chain(&m.stiffness_linear)
            .all(|&(r, c, _)| r < m.n_dof && c < m.n_dof));
        let k = dense(m.n_dof, &m.stiffness_linear);
        let ms = dense(m.n_dof, &m.mass);
        for i in 0..m.n_dof {
            for j in 0..i {
                assert!((k[i][j] - k[j][i]).abs() <= 1e-9 * k[i][i].abs());
                assert!((ms[i][j] - ms[j][i]).abs() <= 1e-12);
            }
        }
        // Contiguous contact wire over the whole model.
        for w in m.contact_wire.windows(2) {
            assert!((w[0].x0 + w[0].length - w[1].x0).abs() < 1e-9);
        }
        assert_eq!(m.contact_range().1, 165.0);
        assert_eq!(m.droppers.len(), 27);
        assert!(m
            .droppers
            .iter()
            .all(|d| d.pretension > 0.0 && d.dof_upper.is_some()));
        // Ends held, interior supports free (steady arm on a spring).
        assert!(m.supports[0].dof_contact.is_none() && m.supports[3].dof_contact.is_none());
        assert!(m.supports[1].dof_contact.is_some());
    }

    /// Flexibility (deflection per newton) at contact-wire points `xs` from the assembled mesh
    /// (droppers taut) and, by a 10 N finite difference, from the nonlinear 2D truss, which shares
    /// nothing with the assembly but the layout and the found lengths. EI is set to 0 because
    /// the truss has no bending.
    fn linear_vs_truss(mut p: CatenaryParams, xs: &[f64]) -> Vec<(f64, f64, f64)> {
        for w in [&mut p.contact_wire, &mut p.messenger_wire] {
            w.ei = 0.0;
        }
        if let Some(s) = p.stitch_wire.as_mut() {
            s.wire.ei = 0.0;
        }
        let lay = layout(&p);
        let eq = find_shape(&p, &lay).expect("shape");
        let mesh = assemble(&p, &lay, &eq);
        let mut k = mesh.stiffness_linear.clone();
        for d in &mesh.droppers {
            let (u, l) = (d.dof_upper.expect("free"), d.dof_lower.expect("free"));
            let s = d.stiffness;
            k.extend([(u, u, s), (l, l, s), (u, l, -s), (l, u, -s)]);
        }
        let start: Vec<(f64, f64)> = eq.z.iter().map(|&z| (0.0, z)).collect();
        let force = -10.0;
        xs.iter()
            .map(|&x| {
                let node = lay
                    .nodes
                    .iter()
                    .position(|n| n.wire == WireKind::Contact && (n.x - x).abs() < 1e-9)
                    .expect("contact node at x");
                let dof = mesh.nodes[node].dof_w.expect("free");
                let mut f = vec![0.0; mesh.n_dof];
                f[dof] = force;
                let w = sparse_lu::solve(mesh.n_dof, &k, &f).expect("regular")[dof];
                let pos = verify::solve_truss(&p, &lay, &eq, start.clone(), &[(node, force)])
                    .expect("truss")
                    .pos;
                let dz = pos[node].1 - eq.z[node];
                println!(
                    "{} x = {x}: mesh {:.6e} m/N, truss {:.6e} m/N",
                    p.name,
                    w / force,
                    dz / force
                );
                (x, w / force, dz / force)
            })
            .collect()
    }

    #[test]
    fn linear_mesh_matches_the_nonlinear_truss_on_a_simple_catenary() {
        // Support (steady arm), first dropper, between droppers, mid-span dropper.
        let mut p = CatenaryParams::en50318_2002();
        p.n_spans = 4;
        p.mesh.element_length = 0.125;
        for (x, mesh, truss) in linear_vs_truss(p, &[120.0, 124.5, 127.0, 150.0]) {
            assert!(
                (mesh - truss).abs() < 0.01 * truss,
                "x = {x}: {mesh} vs {truss}"
            );
        }
    }

    /// On a stitched span the linear mesh does not reach the 1 % of the simple catenary: the
    /// stitch wire and the messenger between its clamps form a closed elastic loop whose
    /// tension changes under load (Irvine-type stiffening), which the constant-tension beam
    /// model leaves out, so the mesh is softer. Pinned at the measured gap — 0.39 % at the stitch
    /// dropper (104.5 m), 1.24 % at 108 m, 2.44 % at mid-span (125 m) — so a change that widens
    /// it (or flips its sign) fails here.
    #[test]
    fn linear_mesh_matches_the_nonlinear_truss_on_a_stitched_catenary() {
        let mut p = CatenaryParams::wuhan_guangzhou();
        p.n_spans = 4;
        p.mesh.element_length = 0.125;
        let bounds = [0.0045, 0.013, 0.025];
        for ((x, mesh, truss), bound) in linear_vs_truss(p, &[104.5, 108.0, 125.0])
            .into_iter()
            .zip(bounds)
        {
            let gap = (mesh - truss) / truss;
            assert!(
                gap > 0.0 && gap < bound,
                "x = {x}: {mesh} vs {truss} ({:.2} %, bound {:.2} %)",
                gap * 1e2,
                bound * 1e2
            );
        }
    }
}
