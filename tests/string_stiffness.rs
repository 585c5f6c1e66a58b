//! Static point-load stiffness of a tensioned string (EI → 0) against the analytic
//! `k = T·L / (a·(L − a))`, on the single pinned wire fixture.

use dpcs::core::catenary::single_wire::SingleWire;
use dpcs::core::catenary::CatenaryMesh;
use nalgebra::{DMatrix, DVector};

fn dense_stiffness(m: &CatenaryMesh) -> DMatrix<f64> {
    let mut k = DMatrix::zeros(m.n_dof, m.n_dof);
    for &(r, c, v) in &m.stiffness_linear {
        k[(r, c)] += v;
    }
    k
}

/// Deflection under a unit load at node `i` → stiffness F / w.
fn point_stiffness(m: &CatenaryMesh, i: usize) -> f64 {
    let dof = m.nodes[i].dof_w.expect("interior node is free");
    let mut f = DVector::zeros(m.n_dof);
    f[dof] = 1.0;
    let w = dense_stiffness(m)
        .lu()
        .solve(&f)
        .expect("tensioned string is regular");
    1.0 / w[dof]
}

#[test]
fn string_point_stiffness_matches_t_l_over_a_l_minus_a() {
    // The exact deflection has a kink under the load that the C¹ Hermite elements round off over
    // one element, so the error scales with h/a; 400 elements of 0.125 m keep it well inside 1 %.
    let (length, tension, n) = (50.0, 20_000.0, 400);
    for ei in [0.0, 1e-3] {
        let mesh = SingleWire {
            length,
            n_elements: n,
            ei,
            tension,
            density: 1.35,
        }
        .build()
        .expect("valid wire");
        for node in [20, 40, 100, 200, 308] {
            let a = mesh.nodes[node].x;
            let exact = tension * length / (a * (length - a));
            let k = point_stiffness(&mesh, node);
            let rel = (k - exact).abs() / exact;
            println!("EI {ei}: a = {a} m: k = {k:.3} N/m, exact {exact:.3} N/m, error {rel:.2e}");
            assert!(rel < 0.01, "a = {a}: {k} vs {exact}");
        }
    }
}

#[test]
fn bending_stiffens_the_string() {
    // With EI > 0 the wire is stiffer than the string (a physical sanity check on the sign of the
    // bending term), and the excess shrinks as EI/T·L² → 0.
    let base = SingleWire {
        length: 20.0,
        n_elements: 80,
        ei: 0.0,
        tension: 20_000.0,
        density: 1.35,
    };
    let k0 = point_stiffness(&base.build().expect("valid"), 40);
    let k1 = point_stiffness(
        &SingleWire { ei: 195.0, ..base }.build().expect("valid"),
        40,
    );
    let k2 = point_stiffness(&SingleWire { ei: 19.5, ..base }.build().expect("valid"), 40);
    assert!(k1 > k2 && k2 > k0, "{k1} > {k2} > {k0}");
}
