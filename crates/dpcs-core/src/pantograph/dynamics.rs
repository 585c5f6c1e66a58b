//! Pantograph dynamics: the lumped chain's mass, stiffness and damping entries in the global
//! system, and its external forces.
//!
//! Stage `i` has one vertical DOF, its displacement (up positive) from the unloaded reference in
//! which the head touches the contact wire's equilibrium height at the start position. Gravity on
//! the stages is not modelled: the static lift is the net upward force of the real mechanism, as
//! in the published lumped models. Stage `i`'s spring and damper act between stages `i` and
//! `i + 1`, the last stage's between it and the (rigid) car roof.

use super::params::PantographParams;

/// Appends the chain's `(row, col, value)` entries of one matrix, with `coef(stage)` giving the
/// stage's stiffness or damping, at global offset `first_dof`.
fn chain_triplets(
    n: usize,
    first_dof: usize,
    coef: impl Fn(usize) -> f64,
    out: &mut Vec<(usize, usize, f64)>,
) {
    for i in 0..n {
        let k = coef(i);
        let a = first_dof + i;
        out.push((a, a, k));
        if i + 1 < n {
            let b = a + 1;
            out.push((b, b, k));
            out.push((a, b, -k));
            out.push((b, a, -k));
        }
    }
}

/// Mass entries (diagonal) of a pantograph whose head DOF is `first_dof`.
pub fn mass_triplets(p: &PantographParams, first_dof: usize, out: &mut Vec<(usize, usize, f64)>) {
    for (i, s) in p.stages.iter().enumerate() {
        out.push((first_dof + i, first_dof + i, s.mass));
    }
}

/// Stiffness entries of the chain (both triangles).
pub fn stiffness_triplets(
    p: &PantographParams,
    first_dof: usize,
    out: &mut Vec<(usize, usize, f64)>,
) {
    chain_triplets(p.n_stages(), first_dof, |i| p.stages[i].stiffness, out);
}

/// Damping entries of the chain (both triangles).
pub fn damping_triplets(
    p: &PantographParams,
    first_dof: usize,
    out: &mut Vec<(usize, usize, f64)>,
) {
    chain_triplets(p.n_stages(), first_dof, |i| p.stages[i].damping, out);
}

/// Constant external force on each stage \[N\] at `speed_kmh`: static lift on the last stage and
/// aerodynamic uplift on `aero_stage` (the actuator force is added per step).
pub fn constant_forces(p: &PantographParams, speed_kmh: f64) -> Vec<f64> {
    let mut f = vec![0.0; p.n_stages()];
    let last = p.n_stages() - 1;
    f[last] += p.static_lift;
    f[p.aero_stage] += p.aero.force(speed_kmh);
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_stiffness_rows_sum_to_roof_spring_only() {
        let p = PantographParams::sss400plus();
        let mut k = Vec::new();
        stiffness_triplets(&p, 10, &mut k);
        // A rigid upward translation of all stages only stretches the roof spring.
        let mut f = [0.0; 3];
        for (r, _, v) in &k {
            f[r - 10] += v;
        }
        assert!(f[0].abs() < 1e-12 && f[1].abs() < 1e-12);
        assert!((f[2] - p.stages[2].stiffness).abs() < 1e-12);
    }

    #[test]
    fn static_force_total_is_lift_plus_aero() {
        let p = PantographParams::sss400plus();
        let f = constant_forces(&p, 300.0);
        let total: f64 = f.iter().sum();
        assert!((total - (70.0 + 85.81)).abs() < 1e-9);
        assert!((f[1] - 85.81).abs() < 1e-9 && (f[2] - 70.0).abs() < 1e-12);
    }
}
