//! Element kernels: the tensioned Euler–Bernoulli (Hermite cubic) beam in the vertical plane.
//!
//! Local DOFs are `[w0, θ0, w1, θ1]`: vertical displacement (up positive) and rotation at each end.
//! The stiffness is bending plus the geometric (string) stiffness of the axial tension `T`:
//!
//! ```text
//! K = EI/l³ [12 6l −12 6l; 6l 4l² −6l 2l²; …] + T/(30 l) [36 3l −36 3l; 3l 4l² −3l −l²; …]
//! M = ρ l / 420 [156 22l 54 −13l; 22l 4l² 13l −3l²; …]
//! ```

/// A 4×4 element matrix, row-major.
pub type Mat4 = [[f64; 4]; 4];

/// Stiffness of a beam of bending stiffness `ei` [N·m²] under tension `tension` \[N\], length `l` \[m\].
pub fn beam_stiffness(ei: f64, tension: f64, l: f64) -> Mat4 {
    let b = ei / (l * l * l);
    let g = tension / (30.0 * l);
    let l2 = l * l;
    [
        [
            12.0 * b + 36.0 * g,
            6.0 * l * b + 3.0 * l * g,
            -12.0 * b - 36.0 * g,
            6.0 * l * b + 3.0 * l * g,
        ],
        [
            6.0 * l * b + 3.0 * l * g,
            4.0 * l2 * b + 4.0 * l2 * g,
            -6.0 * l * b - 3.0 * l * g,
            2.0 * l2 * b - l2 * g,
        ],
        [
            -12.0 * b - 36.0 * g,
            -6.0 * l * b - 3.0 * l * g,
            12.0 * b + 36.0 * g,
            -6.0 * l * b - 3.0 * l * g,
        ],
        [
            6.0 * l * b + 3.0 * l * g,
            2.0 * l2 * b - l2 * g,
            -6.0 * l * b - 3.0 * l * g,
            4.0 * l2 * b + 4.0 * l2 * g,
        ],
    ]
}

/// Consistent mass of a beam of linear density `rho` [kg/m] and length `l` \[m\].
pub fn beam_mass(rho: f64, l: f64) -> Mat4 {
    let c = rho * l / 420.0;
    let l2 = l * l;
    [
        [156.0 * c, 22.0 * l * c, 54.0 * c, -13.0 * l * c],
        [22.0 * l * c, 4.0 * l2 * c, 13.0 * l * c, -3.0 * l2 * c],
        [54.0 * c, 13.0 * l * c, 156.0 * c, -22.0 * l * c],
        [-13.0 * l * c, -3.0 * l2 * c, -22.0 * l * c, 4.0 * l2 * c],
    ]
}

/// Hermite shape functions at `s ∈ [0, l]` along an element of length `l`: the weights of
/// `[w0, θ0, w1, θ1]` in the vertical displacement at `s`.
pub fn hermite(s: f64, l: f64) -> [f64; 4] {
    let x = s / l;
    let x2 = x * x;
    let x3 = x2 * x;
    [
        1.0 - 3.0 * x2 + 2.0 * x3,
        l * (x - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        l * (x3 - x2),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn symmetric(m: &Mat4) -> bool {
        (0..4).all(|i| (0..4).all(|j| (m[i][j] - m[j][i]).abs() <= 1e-12 * m[i][i].abs().max(1.0)))
    }

    fn apply(m: &Mat4, v: [f64; 4]) -> [f64; 4] {
        let mut r = [0.0; 4];
        for i in 0..4 {
            r[i] = (0..4).map(|j| m[i][j] * v[j]).sum();
        }
        r
    }

    #[test]
    fn matrices_are_symmetric() {
        assert!(symmetric(&beam_stiffness(195.0, 30_000.0, 0.4)));
        assert!(symmetric(&beam_mass(1.35, 0.4)));
    }

    #[test]
    fn rigid_modes_are_stress_free() {
        let l = 0.5;
        // Translation carries no force under bending or tension.
        let k = beam_stiffness(195.0, 30_000.0, l);
        for f in apply(&k, [1.0, 0.0, 1.0, 0.0]) {
            assert!(f.abs() < 1e-9 * 30_000.0, "translation force {f}");
        }
        // A rigid rotation (w = s − l/2, θ = 1) is stress-free in bending; under tension it is not
        // (the string's second-order energy T·θ²·l/2), which the next test checks.
        let kb = beam_stiffness(195.0, 0.0, l);
        for f in apply(&kb, [-l / 2.0, 1.0, l / 2.0, 1.0]) {
            assert!(f.abs() < 1e-9 * 195.0 / l, "rotation force {f}");
        }
    }

    #[test]
    fn geometric_energy_of_rotation_is_t_theta2_l_over_2() {
        let (t, l) = (30_000.0, 0.5);
        let kg = beam_stiffness(0.0, t, l);
        let v = [-l / 2.0, 1.0, l / 2.0, 1.0];
        let kv = apply(&kg, v);
        let energy: f64 = 0.5 * (0..4).map(|i| v[i] * kv[i]).sum::<f64>();
        assert!((energy - t * l / 2.0).abs() < 1e-9 * t);
    }

    #[test]
    fn mass_integrates_to_total_mass() {
        let (rho, l) = (1.35, 0.25);
        let m = beam_mass(rho, l);
        // uᵀ M u with u = translation gives ρ l.
        let u = [1.0, 0.0, 1.0, 0.0];
        let mu = apply(&m, u);
        let total: f64 = (0..4).map(|i| u[i] * mu[i]).sum();
        assert!((total - rho * l).abs() < 1e-14);
    }

    #[test]
    fn hermite_interpolates_end_values() {
        let l = 0.7;
        let n0 = hermite(0.0, l);
        let n1 = hermite(l, l);
        assert_eq!(n0, [1.0, 0.0, 0.0, 0.0]);
        assert!((n1[2] - 1.0).abs() < 1e-15 && n1[0].abs() < 1e-15);
        // Partition of unity for translation.
        let n = hermite(0.3, l);
        assert!((n[0] + n[2] - 1.0).abs() < 1e-15);
    }
}
