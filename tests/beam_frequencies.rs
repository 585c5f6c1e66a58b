//! First ten natural frequencies of a pinned–pinned tensioned beam against
//! `ωₙ = (nπ/L)² √(EI/ρ) √(1 + T L²/(EI n²π²))`, by a dense generalized eigen-solve
//! (Cholesky of M, symmetric eigen of L⁻¹ K L⁻ᵀ).

use dpcs::core::catenary::mesh::Triplets;
use dpcs::core::catenary::single_wire::SingleWire;
use nalgebra::DMatrix;
use std::f64::consts::PI;

fn dense(n: usize, t: &Triplets) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(n, n);
    for &(r, c, v) in t {
        m[(r, c)] += v;
    }
    m
}

#[test]
fn pinned_tensioned_beam_frequencies_within_half_a_percent() {
    let (length, ei, tension, density) = (20.0, 195.0, 20_000.0, 1.35);
    let mesh = SingleWire {
        length,
        n_elements: 80,
        ei,
        tension,
        density,
    }
    .build()
    .expect("valid wire");
    let k = dense(mesh.n_dof, &mesh.stiffness_linear);
    let m = dense(mesh.n_dof, &mesh.mass);
    let chol = m.cholesky().expect("consistent mass is positive definite");
    let l = chol.l();
    let l_inv = l
        .clone()
        .solve_lower_triangular(&DMatrix::identity(mesh.n_dof, mesh.n_dof))
        .expect("regular");
    let a = &l_inv * &k * l_inv.transpose();
    let a = 0.5 * (&a + a.transpose());
    let mut lambda: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
    lambda.sort_by(f64::total_cmp);
    for n in 1..=10 {
        let nf = n as f64;
        let exact = (nf * PI / length).powi(2)
            * (ei / density).sqrt()
            * (1.0 + tension * length * length / (ei * nf * nf * PI * PI)).sqrt();
        let omega = lambda[n - 1].sqrt();
        let rel = (omega - exact).abs() / exact;
        println!("mode {n}: ω = {omega:.4} rad/s, exact {exact:.4} rad/s, error {rel:.2e}");
        assert!(rel < 0.005, "mode {n}: {omega} vs {exact}");
    }
}
