//! Shape-finding on the three presets: the contact wire sits at its design height at every
//! dropper (checked on the independent 2D truss), and the dropper pre-tensions carry exactly the
//! weight of the contact wire and what hangs on it (vertical force balance of the whole wire).

use dpcs::core::catenary::{build, Catenary, CatenaryParams, WireKind, GRAVITY};
use dpcs::core::model::stiffness_profile::contact_stiffness;

fn presets() -> Vec<CatenaryParams> {
    vec![
        CatenaryParams::wuhan_guangzhou(),
        CatenaryParams::en50318_2002(),
        CatenaryParams::benchmark_55m(),
    ]
}

#[test]
fn contact_wire_sits_at_design_height_on_every_preset() {
    for p in presets() {
        let c = build(&p).expect("preset builds");
        let s = &c.statics;
        println!(
            "{}: n_dof {}, shape-finding {} iterations (residual {:.1e} N), truss check {} iterations (residual {:.1e} N), max height error {:.2e} m, max station shift {:.2e} m",
            p.name,
            c.mesh.n_dof,
            s.shape_finding_iterations,
            s.shape_finding_residual,
            s.check_iterations,
            s.check_residual,
            s.max_height_error,
            s.max_station_shift
        );
        // The truss's Newton converges to round-off (measured ≤ 6.8e-12 m on the presets);
        // build() itself only refuses beyond MAX_HEIGHT_ERROR = 1 mm.
        assert!(
            s.max_height_error < 1e-9,
            "{}: {} m",
            p.name,
            s.max_height_error
        );
        // The reported error is the truss's; recompute it from the droppers' clamp heights.
        for d in &s.droppers {
            let target = p.design_height(d.x - d.span as f64 * p.span_length);
            assert!((d.lower_z - target).abs() < 1e-9, "{}: {d:?}", p.name);
            assert!(d.pretension > 0.0 && d.length > 0.0 && d.upper_z > d.lower_z);
        }
        assert_eq!(s.droppers.len(), p.n_spans * p.droppers.positions.len());
    }
}

/// Σ dropper tensions = contact-wire weight + lower clamps + lower halves of the droppers +
/// interior steady arms − vertical reactions of the two anchors.
fn vertical_balance_error(c: &Catenary) -> (f64, f64) {
    let p = &c.params;
    let g = GRAVITY;
    let w = &p.contact_wire;
    let nodes: Vec<_> = c
        .mesh
        .nodes
        .iter()
        .filter(|n| n.wire == WireKind::Contact)
        .collect();
    let element_weight = |i: usize| {
        let (a, b) = (nodes[i], nodes[i + 1]);
        let dx = b.x - a.x;
        let l = dx.hypot(b.z - a.z);
        let axial = w.tension * l / dx;
        w.density * g * l / (1.0 + axial / w.ea)
    };
    let n_el = nodes.len() - 1;
    let wire_weight: f64 = (0..n_el).map(element_weight).sum();
    let slope = |i: usize| (nodes[i + 1].z - nodes[i].z) / (nodes[i + 1].x - nodes[i].x);
    let r_left = 0.5 * element_weight(0) - w.tension * slope(0);
    let r_right = 0.5 * element_weight(n_el - 1) + w.tension * slope(n_el - 1);
    let dp = &p.droppers;
    let hanging: f64 = c
        .mesh
        .droppers
        .iter()
        .map(|d| (dp.clamp_mass_lower + 0.5 * dp.density * d.length) * g)
        .sum();
    let arms = p.steady_arm.mass * g * (p.n_spans - 1) as f64;
    let carried = wire_weight + hanging + arms - r_left - r_right;
    let tensions: f64 = c.mesh.droppers.iter().map(|d| d.pretension).sum();
    (tensions, carried)
}

#[test]
fn dropper_pretensions_carry_the_contact_wire() {
    for p in presets() {
        let c = build(&p).expect("preset builds");
        let (tensions, carried) = vertical_balance_error(&c);
        let rel = (tensions - carried).abs() / carried;
        println!("{}: Σ dropper tensions {tensions:.4} N, weight carried {carried:.4} N, relative gap {rel:.1e}", p.name);
        assert!(rel < 1e-9, "{}: {tensions} vs {carried}", p.name);
    }
}

#[test]
fn mid_span_droppers_carry_their_share_of_the_wire() {
    // Without pre-sag an interior dropper far from the supports carries about the contact wire
    // between the neighbouring mid-points plus its clamp and the lower half of itself.
    let p = CatenaryParams::en50318_2002();
    let c = build(&p).expect("builds");
    let spacing = p.droppers.positions[5] - p.droppers.positions[4];
    let d = c
        .statics
        .droppers
        .iter()
        .find(|d| d.span == 5 && d.index_in_span == 4)
        .expect("mid-span dropper");
    let share = (p.contact_wire.density * spacing
        + p.droppers.clamp_mass_lower
        + 0.5 * p.droppers.density * d.length)
        * GRAVITY;
    assert!(
        (d.pretension - share).abs() < 0.01 * share,
        "{} vs {share}",
        d.pretension
    );
}

#[test]
fn default_mesh_size_and_dof_numbering() {
    for h in [0.5, 0.25] {
        let mut p = CatenaryParams::wuhan_guangzhou();
        p.mesh.element_length = h;
        let c = build(&p).expect("builds");
        let m = &c.mesh;
        let count = |k: WireKind| m.nodes.iter().filter(|n| n.wire == k).count();
        let (nc, nm, ns) = (
            count(WireKind::Contact),
            count(WireKind::Messenger),
            count(WireKind::Stitch),
        );
        let stitches = p.n_spans - 1;
        // Contact: w held at both ends. Messenger: w held at both ends and every interior
        // (fixed) support. Stitch: w shared with the messenger at both clamps.
        let expected = (2 * nc - 2) + (2 * nm - 2 - stitches) + (2 * ns - 2 * stitches);
        println!(
            "element length {h} m: n_dof {} ({} contact, {} messenger, {} stitch nodes)",
            m.n_dof, nc, nm, ns
        );
        assert_eq!(m.n_dof, expected);
        assert!(m.contact_wire.iter().all(|e| e.length <= h + 1e-12));
    }
}

#[test]
fn static_stiffness_is_mirror_symmetric_about_the_central_support() {
    // Reported for the control-oriented model. Every preset has an even number of spans, so the
    // model is mirror-symmetric about its central support: k(x₀ + ξ) = k(x₀ − ξ).
    for p in presets() {
        let c = build(&p).expect("builds");
        let l = p.span_length;
        let x0 = 0.5 * p.total_length();
        let xs: Vec<f64> = (-20..=20).map(|i| x0 + l * i as f64 / 20.0).collect();
        let prof = contact_stiffness(&c.mesh, &xs).expect("stiffness");
        println!(
            "{}: k(support) {:.0} N/m, k(mid-span) {:.0} N/m, min {:.0}, max {:.0}, variation (max−min)/(max+min) {:.1} %",
            p.name,
            prof.k[20],
            prof.k[30],
            prof.k_min(),
            prof.k_max(),
            100.0 * (prof.k_max() - prof.k_min()) / (prof.k_max() + prof.k_min())
        );
        for i in 0..20 {
            let (a, b) = (prof.k[20 + i], prof.k[20 - i]);
            assert!(
                (a - b).abs() < 1e-6 * a,
                "{}: {a} vs {b} at ±{}",
                p.name,
                xs[20 + i] - x0
            );
        }
    }
}
