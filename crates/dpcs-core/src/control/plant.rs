//! Control-oriented model (COM) of one three-stage pantograph on a catenary of stiffness `k`.
//!
//! The pantograph's head `m1` is pressed against a catenary modelled as a spring of stiffness
//! `k(t)`; the chain is `m1 ─k1,c1─ m2 ─k2,c2─ m3 ─k3,c3─ roof`, the static lift and the actuator act
//! upwards on `m3`, the contact force `Fpc = k (y1 − yc)` acts downwards on `m1`. In deviation
//! coordinates about the equilibrium for a reference force `Fr` ([`equilibrium`]) and with the
//! integral of the force error `ξ = ∫(Fpc − Fr) dt` appended, the state is
//! `x = [ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3', ξ]` (n = 7) and
//!
//! ```text
//! ẋ = A(k) x + B1 d + B2 ũ,        z = C1(k) x + D11 d + D12 ũ,
//! z = [qF (Fpc − Fr); qξ ξ; qu ũ],  d = lumped wire disturbance force on m1 [N].
//! ```
//!
//! `A` is affine in `k` (`A(k) = A(0) + k h e1'`, `h = [0, −1/m1, 0, 0, 0, 0, 1]'`) and multi-affine in
//! `(1/m1, c1, k1, k)`, so robust designs impose their LMIs at the 2 vertices of
//! `k ∈ [k_min, k_max]` ([`stiffness_vertices`]) or the 16 vertices of a box in `(1/m1, c1, k1, k)`
//! ([`box_vertices`]). Everything comes out as plain `nalgebra::DMatrix<f64>` so that `dpcs-lmi`
//! (which knows nothing about railways) can take it directly.
//!
//! ```
//! use dpcs_core::control::plant::{augmented_plant, equilibrium, OutputWeights};
//! use dpcs_core::pantograph::PantographParams;
//!
//! let p = PantographParams::sss400plus();
//! let plant = augmented_plant(&p, 4000.0, &OutputWeights::default()).unwrap();
//! assert_eq!(plant.a.shape(), (7, 7));
//! let eq = equilibrium(&p, 4000.0, 150.0, 0.0).unwrap();
//! assert!((eq.y[0] - 150.0 / 4000.0).abs() < 1e-15);
//! ```
//!
//! Maths: `docs/control-estimation.md` §A.3–§A.5.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::error::{require_finite, require_non_negative, require_positive, ConfigError};
use crate::pantograph::PantographParams;

/// Number of states of the augmented plant.
pub const N_STATES: usize = 7;
/// Index of the integral state ξ in the state vector.
pub const XI_INDEX: usize = 6;

/// Weights of the controlled output `z = [qF (Fpc − Fr); qξ ξ; qu ũ]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputWeights {
    /// Weight on the contact-force error [1/N]; default 1; finite, ≥ 0.
    pub q_force: f64,
    /// Weight on the integral of the force error [1/(N·s)]; default 30; finite, ≥ 0.
    pub q_integral: f64,
    /// Weight on the control deviation ũ [1/N]; default 0.1; finite, ≥ 0 (keep > 0, see §A.4).
    pub q_input: f64,
}

impl Default for OutputWeights {
    fn default() -> Self {
        Self {
            q_force: 1.0,
            q_integral: 30.0,
            q_input: 0.1,
        }
    }
}

impl OutputWeights {
    /// Checks every weight is finite and non-negative.
    pub fn validate(&self) -> Result<(), ConfigError> {
        require_non_negative("weights.q_force", self.q_force)?;
        require_non_negative("weights.q_integral", self.q_integral)?;
        require_non_negative("weights.q_input", self.q_input)
    }
}

/// Continuous augmented plant of §A.4 at one stiffness.
#[derive(Debug, Clone, PartialEq)]
pub struct AugmentedPlant {
    /// Catenary stiffness this plant was built for [N/m].
    pub stiffness: f64,
    /// State matrix A(k), 7×7.
    pub a: DMatrix<f64>,
    /// Disturbance input B1 (force d on m1, also subtracted in ξ̇), 7×1.
    pub b1: DMatrix<f64>,
    /// Control input B2 (actuator ũ on m3), 7×1.
    pub b2: DMatrix<f64>,
    /// Controlled output C1(k), 3×7.
    pub c1: DMatrix<f64>,
    /// Disturbance feedthrough D11, 3×1.
    pub d11: DMatrix<f64>,
    /// Control feedthrough D12, 3×1.
    pub d12: DMatrix<f64>,
}

/// Equilibrium of the pantograph pressed with a reference force, and the feedforward that holds it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Equilibrium {
    /// Reference contact force Fr \[N\].
    pub reference_force: f64,
    /// Nominal catenary stiffness k0 used [N/m].
    pub stiffness: f64,
    /// Equilibrium displacements y1*, y2*, y3* \[m\] (upwards; wire at rest at 0).
    pub y: [f64; 3],
    /// Feedforward actuator force u0 \[N\] (upwards on m3).
    pub u0: f64,
}

/// The collector parameters the robust designs treat as uncertain, plus the catenary stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum UncertainParameter {
    /// Head mass m1 \[kg\].
    HeadMass,
    /// Head damping c1 [N·s/m].
    HeadDamping,
    /// Head stiffness k1 [N/m].
    HeadStiffness,
    /// Catenary stiffness k [N/m].
    CatenaryStiffness,
}

impl UncertainParameter {
    /// All four, in the order (m1, c1, k1, k).
    pub const ALL: [Self; 4] = [
        Self::HeadMass,
        Self::HeadDamping,
        Self::HeadStiffness,
        Self::CatenaryStiffness,
    ];
}

/// Partial derivatives of the continuous plant with respect to one physical parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantDerivative {
    /// Which parameter.
    pub parameter: UncertainParameter,
    /// ∂A/∂ε, 7×7.
    pub a: DMatrix<f64>,
    /// ∂B1/∂ε, 7×1.
    pub b1: DMatrix<f64>,
    /// ∂B2/∂ε, 7×1 (always zero for these parameters; kept for uniformity).
    pub b2: DMatrix<f64>,
}

/// Relative half-widths of the collector uncertainty box (default ±5 % on each).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UncertaintyBox {
    /// Relative half-width on m1 (the box is taken in 1/m1 ∈ [1/(m1(1+r)), 1/(m1(1−r))]); default 0.05; [0, 1).
    pub m1: f64,
    /// Relative half-width on c1; default 0.05; [0, 1).
    pub c1: f64,
    /// Relative half-width on k1; default 0.05; [0, 1).
    pub k1: f64,
}

impl Default for UncertaintyBox {
    fn default() -> Self {
        Self {
            m1: 0.05,
            c1: 0.05,
            k1: 0.05,
        }
    }
}

impl UncertaintyBox {
    /// Checks each half-width is in [0, 1).
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (field, v) in [
            ("uncertainty.m1", self.m1),
            ("uncertainty.c1", self.c1),
            ("uncertainty.k1", self.k1),
        ] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(ConfigError::out_of_range(field, v, "in [0, 1)"));
            }
        }
        Ok(())
    }
}

/// One vertex of an uncertainty polytope: the parameter values and the plant built from them.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantVertex {
    /// 1/m1 at this vertex [1/kg].
    pub inv_m1: f64,
    /// c1 at this vertex [N·s/m].
    pub c1: f64,
    /// k1 at this vertex [N/m].
    pub k1: f64,
    /// Catenary stiffness at this vertex [N/m].
    pub k: f64,
    /// The plant at these values.
    pub plant: AugmentedPlant,
}

/// The physical numbers the plant matrices are built from (head uses 1/m1 so the box is multi-affine).
#[derive(Debug, Clone, Copy)]
struct ChainNumbers {
    inv_m1: f64,
    c1: f64,
    k1: f64,
    m2: f64,
    c2: f64,
    k2: f64,
    m3: f64,
    c3: f64,
    k3: f64,
}

fn chain_numbers(p: &PantographParams) -> Result<ChainNumbers, ConfigError> {
    p.validate("pantograph")?;
    if p.n_stages() != 3 {
        return Err(ConfigError::invalid(
            "pantograph.stages",
            format!(
                "the control-oriented model needs exactly 3 stages (head, upper frame, lower frame), got {}",
                p.n_stages()
            ),
        ));
    }
    let s = &p.stages;
    Ok(ChainNumbers {
        inv_m1: 1.0 / s[0].mass,
        c1: s[0].damping,
        k1: s[0].stiffness,
        m2: s[1].mass,
        c2: s[1].damping,
        k2: s[1].stiffness,
        m3: s[2].mass,
        c3: s[2].damping,
        k3: s[2].stiffness,
    })
}

fn check_stiffness(field: &str, k: f64) -> Result<(), ConfigError> {
    require_positive(field, k)
}

fn build(n: &ChainNumbers, k: f64, c_w: f64, w: &OutputWeights) -> AugmentedPlant {
    let ChainNumbers {
        inv_m1,
        c1,
        k1,
        m2,
        c2,
        k2,
        m3,
        c3,
        k3,
    } = *n;
    let mut a = DMatrix::zeros(N_STATES, N_STATES);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = -(k1 + k) * inv_m1;
    a[(1, 1)] = -(c1 + c_w) * inv_m1;
    a[(1, 2)] = k1 * inv_m1;
    a[(1, 3)] = c1 * inv_m1;
    a[(2, 3)] = 1.0;
    a[(3, 0)] = k1 / m2;
    a[(3, 1)] = c1 / m2;
    a[(3, 2)] = -(k1 + k2) / m2;
    a[(3, 3)] = -(c1 + c2) / m2;
    a[(3, 4)] = k2 / m2;
    a[(3, 5)] = c2 / m2;
    a[(4, 5)] = 1.0;
    a[(5, 2)] = k2 / m3;
    a[(5, 3)] = c2 / m3;
    a[(5, 4)] = -(k2 + k3) / m3;
    a[(5, 5)] = -(c2 + c3) / m3;
    a[(XI_INDEX, 0)] = k;
    a[(XI_INDEX, 1)] = c_w;

    let mut b1 = DMatrix::zeros(N_STATES, 1);
    b1[(1, 0)] = inv_m1;
    b1[(XI_INDEX, 0)] = -1.0;
    let mut b2 = DMatrix::zeros(N_STATES, 1);
    b2[(5, 0)] = 1.0 / m3;

    let mut c1m = DMatrix::zeros(3, N_STATES);
    c1m[(0, 0)] = w.q_force * k;
    c1m[(0, 1)] = w.q_force * c_w;
    c1m[(1, XI_INDEX)] = w.q_integral;
    let mut d11 = DMatrix::zeros(3, 1);
    d11[(0, 0)] = -w.q_force;
    let mut d12 = DMatrix::zeros(3, 1);
    d12[(2, 0)] = w.q_input;
    AugmentedPlant {
        stiffness: k,
        a,
        b1,
        b2,
        c1: c1m,
        d11,
        d12,
    }
}

/// Builds the continuous augmented plant of §A.4 for a three-stage pantograph at catenary stiffness `k` [N/m].
///
/// Errors: invalid pantograph parameters, a chain that is not three stages (`pantograph.stages`),
/// `k` not finite and > 0 (`stiffness`), invalid weights (`weights.*`).
pub fn augmented_plant(
    p: &PantographParams,
    k: f64,
    weights: &OutputWeights,
) -> Result<AugmentedPlant, ConfigError> {
    let n = chain_numbers(p)?;
    check_stiffness("stiffness", k)?;
    weights.validate()?;
    Ok(build(&n, k, 0.0, weights))
}

/// [`augmented_plant`] on a spring+dashpot catenary `F = k ỹ1 + c_w ỹ1'`: the wire radiates
/// waves, so its point impedance has a dashpot `c_w` [N·s/m] (≈ 2√(T·ρ) of the contact wire; identify
/// it from the FEM with `dpcs::design::identify`). The head row gets `−(k ỹ1 + c_w ỹ1')/m1`, the force output
/// and the ξ row `+ c_w ỹ1'`. Errors as [`augmented_plant`], and `c_w` not finite and ≥ 0 (`c_w`).
pub fn augmented_plant_with_damping(
    p: &PantographParams,
    k: f64,
    c_w: f64,
    weights: &OutputWeights,
) -> Result<AugmentedPlant, ConfigError> {
    let n = chain_numbers(p)?;
    check_stiffness("stiffness", k)?;
    require_non_negative("c_w", c_w)?;
    weights.validate()?;
    Ok(build(&n, k, c_w, weights))
}

/// The vector `h` of `A(k) = A(0) + k h e1'` (7×1): `[0, −1/m1, 0, 0, 0, 0, 1]'`.
pub fn stiffness_direction(p: &PantographParams) -> Result<DMatrix<f64>, ConfigError> {
    let n = chain_numbers(p)?;
    let mut h = DMatrix::zeros(N_STATES, 1);
    h[(1, 0)] = -n.inv_m1;
    h[(XI_INDEX, 0)] = 1.0;
    Ok(h)
}

/// Equilibrium of §A.3 for reference force `fr` \[N\] at nominal stiffness `k0` [N/m], with an extra
/// upward force `uplift` \[N\] on stage `p.aero_stage` (the aerodynamic uplift, e.g.
/// `p.aero.force(speed_kmh)`; pass 0 for §A.3 as written).
///
/// `y1* = Fr/k0`, and each spring above the uplift carries `Fr`, each below carries `Fr − uplift`;
/// the feedforward is `u0 = (Fr − uplift) + k3 y3* − Fl`. Errors: invalid parameters; `k0` not > 0
/// (`stiffness`); `fr` or `uplift` not finite (`reference_force`, `uplift`); `k1` or `k2` = 0
/// (no equilibrium, `pantograph.stages[i].stiffness`).
pub fn equilibrium(
    p: &PantographParams,
    k0: f64,
    fr: f64,
    uplift: f64,
) -> Result<Equilibrium, ConfigError> {
    let n = chain_numbers(p)?;
    check_stiffness("stiffness", k0)?;
    require_finite("reference_force", fr)?;
    require_finite("uplift", uplift)?;
    require_positive("pantograph.stages[0].stiffness", n.k1)?;
    require_positive("pantograph.stages[1].stiffness", n.k2)?;
    // Spring i (between stage i and i+1) carries Fr minus the upward external forces on stages 0..=i.
    let carried = |i: usize| if p.aero_stage <= i { fr - uplift } else { fr };
    let y1 = fr / k0;
    let y2 = y1 + carried(0) / n.k1;
    let y3 = y2 + carried(1) / n.k2;
    let u0 = carried(2) + n.k3 * y3 - p.static_lift;
    Ok(Equilibrium {
        reference_force: fr,
        stiffness: k0,
        y: [y1, y2, y3],
        u0,
    })
}

impl Equilibrium {
    /// The mechanical equilibrium state `[y1*, 0, y2*, 0, y3*, 0]` [m, m/s].
    pub fn mechanical_state(&self) -> [f64; 6] {
        [self.y[0], 0.0, self.y[1], 0.0, self.y[2], 0.0]
    }
}

/// Analytic derivatives ∂A/∂ε, ∂B1/∂ε, ∂B2/∂ε of the continuous plant at stiffness `k` for each of
/// (m1, c1, k1, k) (§F.5), in [`UncertainParameter::ALL`] order.
pub fn plant_derivatives(
    p: &PantographParams,
    k: f64,
) -> Result<Vec<PlantDerivative>, ConfigError> {
    let n = chain_numbers(p)?;
    check_stiffness("stiffness", k)?;
    let plant = build(&n, k, 0.0, &OutputWeights::default());
    let zero_a = || DMatrix::<f64>::zeros(N_STATES, N_STATES);
    let zero_b = || DMatrix::<f64>::zeros(N_STATES, 1);
    let mut out = Vec::with_capacity(4);
    for par in UncertainParameter::ALL {
        let (mut da, mut db1) = (zero_a(), zero_b());
        match par {
            UncertainParameter::HeadMass => {
                // Row 2 of A and B1 scale as 1/m1: d(f/m1)/dm1 = −(f/m1)/m1.
                for j in 0..N_STATES {
                    da[(1, j)] = -plant.a[(1, j)] * n.inv_m1;
                }
                db1[(1, 0)] = -n.inv_m1 * n.inv_m1;
            }
            UncertainParameter::HeadDamping => {
                da[(1, 1)] = -n.inv_m1;
                da[(1, 3)] = n.inv_m1;
                da[(3, 1)] = 1.0 / n.m2;
                da[(3, 3)] = -1.0 / n.m2;
            }
            UncertainParameter::HeadStiffness => {
                da[(1, 0)] = -n.inv_m1;
                da[(1, 2)] = n.inv_m1;
                da[(3, 0)] = 1.0 / n.m2;
                da[(3, 2)] = -1.0 / n.m2;
            }
            UncertainParameter::CatenaryStiffness => {
                da[(1, 0)] = -n.inv_m1;
                da[(XI_INDEX, 0)] = 1.0;
            }
        }
        out.push(PlantDerivative {
            parameter: par,
            a: da,
            b1: db1,
            b2: zero_b(),
        });
    }
    Ok(out)
}

fn check_range(k_min: f64, k_max: f64) -> Result<(), ConfigError> {
    check_stiffness("k_min", k_min)?;
    check_stiffness("k_max", k_max)?;
    if k_max < k_min {
        return Err(ConfigError::out_of_range(
            "k_max",
            k_max,
            format!(">= k_min = {k_min}"),
        ));
    }
    Ok(())
}

/// The two vertices `k ∈ {k_min, k_max}` of the stiffness polytope (§A.5), nominal collector.
pub fn stiffness_vertices(
    p: &PantographParams,
    k_min: f64,
    k_max: f64,
    weights: &OutputWeights,
) -> Result<Vec<PlantVertex>, ConfigError> {
    stiffness_vertices_with_damping(p, k_min, k_max, 0.0, weights)
}

/// [`stiffness_vertices`] on the spring+dashpot catenary (wire damping `c_w` [N·s/m], ≥ 0, the same
/// at both vertices; see [`augmented_plant_with_damping`]).
pub fn stiffness_vertices_with_damping(
    p: &PantographParams,
    k_min: f64,
    k_max: f64,
    c_w: f64,
    weights: &OutputWeights,
) -> Result<Vec<PlantVertex>, ConfigError> {
    let n = chain_numbers(p)?;
    check_range(k_min, k_max)?;
    require_non_negative("c_w", c_w)?;
    weights.validate()?;
    Ok([k_min, k_max]
        .into_iter()
        .map(|k| PlantVertex {
            inv_m1: n.inv_m1,
            c1: n.c1,
            k1: n.k1,
            k,
            plant: build(&n, k, c_w, weights),
        })
        .collect())
}

/// The 16 vertices of the box `1/m1 × c1 × k1 × k` (§A.5): the collector box is relative to `p`'s
/// head stage (`1/m1 ∈ [1/(m1(1+r_m)), 1/(m1(1−r_m))]`, `c1(1 ± r_c)`, `k1(1 ± r_k)`) and
/// `k ∈ [k_min, k_max]`. Vertex `v` takes the upper bound of coordinate `i` (order 1/m1, c1, k1, k)
/// when bit `i` of `v` is set.
pub fn box_vertices(
    p: &PantographParams,
    k_min: f64,
    k_max: f64,
    uncertainty: &UncertaintyBox,
    weights: &OutputWeights,
) -> Result<Vec<PlantVertex>, ConfigError> {
    box_vertices_with_damping(p, k_min, k_max, 0.0, uncertainty, weights)
}

/// [`box_vertices`] on the spring+dashpot catenary (wire damping `c_w` [N·s/m], ≥ 0).
pub fn box_vertices_with_damping(
    p: &PantographParams,
    k_min: f64,
    k_max: f64,
    c_w: f64,
    uncertainty: &UncertaintyBox,
    weights: &OutputWeights,
) -> Result<Vec<PlantVertex>, ConfigError> {
    let n = chain_numbers(p)?;
    check_range(k_min, k_max)?;
    require_non_negative("c_w", c_w)?;
    uncertainty.validate()?;
    weights.validate()?;
    let m1 = 1.0 / n.inv_m1;
    let ranges = [
        [
            1.0 / (m1 * (1.0 + uncertainty.m1)),
            1.0 / (m1 * (1.0 - uncertainty.m1)),
        ],
        [n.c1 * (1.0 - uncertainty.c1), n.c1 * (1.0 + uncertainty.c1)],
        [n.k1 * (1.0 - uncertainty.k1), n.k1 * (1.0 + uncertainty.k1)],
        [k_min, k_max],
    ];
    Ok((0..16usize)
        .map(|v| {
            let pick = |i: usize| ranges[i][(v >> i) & 1];
            let numbers = ChainNumbers {
                inv_m1: pick(0),
                c1: pick(1),
                k1: pick(2),
                ..n
            };
            let k = pick(3);
            PlantVertex {
                inv_m1: numbers.inv_m1,
                c1: numbers.c1,
                k1: numbers.k1,
                k,
                plant: build(&numbers, k, c_w, weights),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pantograph::Stage;

    fn p() -> PantographParams {
        PantographParams::sss400plus()
    }

    #[test]
    fn dimensions_match_section_a4() {
        let g = augmented_plant(&p(), 4000.0, &OutputWeights::default()).unwrap();
        assert_eq!(g.a.shape(), (7, 7));
        assert_eq!(g.b1.shape(), (7, 1));
        assert_eq!(g.b2.shape(), (7, 1));
        assert_eq!(g.c1.shape(), (3, 7));
        assert_eq!(g.d11.shape(), (3, 1));
        assert_eq!(g.d12.shape(), (3, 1));
    }

    #[test]
    fn a_is_affine_in_k() {
        let w = OutputWeights::default();
        let h = stiffness_direction(&p()).unwrap();
        let a0 = {
            // A(0) by extrapolation from two stiffnesses, independent of h.
            let a1 = augmented_plant(&p(), 1000.0, &w).unwrap().a;
            let a2 = augmented_plant(&p(), 2000.0, &w).unwrap().a;
            &a1 * 2.0 - a2
        };
        let mut e1 = DMatrix::zeros(1, 7);
        e1[(0, 0)] = 1.0;
        for k in [2500.0, 4321.5, 7000.0] {
            let a = augmented_plant(&p(), k, &w).unwrap().a;
            let diff = (&a - (&a0 + &h * &e1 * k)).abs().max();
            assert!(diff < 1e-9, "k = {k}: {diff}");
        }
    }

    #[test]
    fn wire_damping_enters_the_head_row_the_force_output_and_xi() {
        let w = OutputWeights::default();
        let (k, c_w) = (4000.0, 350.0);
        let g0 = augmented_plant(&p(), k, &w).unwrap();
        let g = augmented_plant_with_damping(&p(), k, c_w, &w).unwrap();
        let m1 = p().stages[0].mass;
        // A(k, c_w) − A(k, 0) = c_w · h · e2' with h = [0, −1/m1, 0, 0, 0, 0, 1]'.
        let h = stiffness_direction(&p()).unwrap();
        let mut e2 = DMatrix::zeros(1, 7);
        e2[(0, 1)] = 1.0;
        assert!((&g.a - &g0.a - &h * &e2 * c_w).abs().max() < 1e-12);
        assert!((g.a[(1, 1)] + (p().stages[0].damping + c_w) / m1).abs() < 1e-12);
        assert_eq!(g.c1[(0, 1)], w.q_force * c_w);
        assert_eq!(g.b1, g0.b1);
        let v = stiffness_vertices_with_damping(&p(), 3000.0, 5000.0, c_w, &w).unwrap();
        assert_eq!(v[1].plant.a[(XI_INDEX, 1)], c_w);
        let e = augmented_plant_with_damping(&p(), k, -1.0, &w).unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "c_w"));
    }

    #[test]
    fn integrator_gives_a_zero_eigenvalue() {
        let g = augmented_plant(&p(), 4000.0, &OutputWeights::default()).unwrap();
        // Column ξ of A is zero, so A is singular with e7 in its null space.
        assert!(g.a.column(XI_INDEX).abs().max() == 0.0);
        let det = g.a.clone().determinant();
        assert!(det.abs() < 1e-9 * g.a.norm().powi(7));
    }

    #[test]
    fn equilibrium_is_a_fixed_point_of_the_absolute_dynamics() {
        let mut par = p();
        par.aero_stage = 1;
        let (k0, fr, uplift) = (4200.0, 160.0, 25.0);
        let eq = equilibrium(&par, k0, fr, uplift).unwrap();
        let g = augmented_plant(&par, k0, &OutputWeights::default()).unwrap();
        // Absolute dynamics: ẋ = A x + B2 (Fl + u0) + e_aero uplift/m_aero − B1·0 (wire at rest);
        // the A rows already contain −k y1 for the contact force.
        let x = eq.mechanical_state();
        let mut xdot = [0.0; 6];
        for (i, xd) in xdot.iter_mut().enumerate() {
            *xd = (0..6).map(|j| g.a[(i, j)] * x[j]).sum::<f64>()
                + g.b2[(i, 0)] * (par.static_lift + eq.u0);
        }
        xdot[3] += uplift / par.stages[1].mass;
        for (i, v) in xdot.iter().enumerate() {
            assert!(v.abs() < 1e-9, "row {i}: {v}");
        }
        // Integral row: ξ̇ = Fpc − Fr = k0 y1* − Fr.
        assert!((g.a[(XI_INDEX, 0)] * x[0] - fr).abs() < 1e-9);
    }

    #[test]
    fn equilibrium_without_uplift_matches_a3_formulas() {
        let par = p();
        let eq = equilibrium(&par, 4000.0, 100.0, 0.0).unwrap();
        let y1 = 100.0 / 4000.0;
        let y2 = y1 + 100.0 / 10_000.0;
        let y3 = y2 + 100.0 / 14_100.0;
        assert!((eq.y[0] - y1).abs() < 1e-15);
        assert!((eq.y[1] - y2).abs() < 1e-15);
        assert!((eq.y[2] - y3).abs() < 1e-15);
        assert!((eq.u0 - (100.0 + 0.1 * y3 - 70.0)).abs() < 1e-12);
    }

    /// Multi-affine interpolation: a parameter point inside the box is the weighted sum of the
    /// vertex plants with product weights; if the point is inside, all weights are in [0, 1].
    fn interpolate(vertices: &[PlantVertex], theta: [f64; 4]) -> (DMatrix<f64>, DMatrix<f64>, f64) {
        let lo = [
            vertices[0].inv_m1,
            vertices[0].c1,
            vertices[0].k1,
            vertices[0].k,
        ];
        let hi = [
            vertices[15].inv_m1,
            vertices[15].c1,
            vertices[15].k1,
            vertices[15].k,
        ];
        let t: Vec<f64> = (0..4)
            .map(|i| (theta[i] - lo[i]) / (hi[i] - lo[i]))
            .collect();
        let mut a = DMatrix::zeros(7, 7);
        let mut b1 = DMatrix::zeros(7, 1);
        let mut min_weight = f64::INFINITY;
        for (v, vert) in vertices.iter().enumerate() {
            let wgt: f64 = (0..4)
                .map(|i| if (v >> i) & 1 == 1 { t[i] } else { 1.0 - t[i] })
                .product();
            min_weight = min_weight.min(wgt);
            a += &vert.plant.a * wgt;
            b1 += &vert.plant.b1 * wgt;
        }
        (a, b1, min_weight)
    }

    #[test]
    fn box_vertices_contain_the_seed_examples() {
        let par = p();
        let w = OutputWeights::default();
        let verts = box_vertices(&par, 3000.0, 5000.0, &UncertaintyBox::default(), &w).unwrap();
        assert_eq!(verts.len(), 16);
        for (m1, c1, k1) in [(5.80, 9.81, 10368.02), (6.25, 10.27, 9898.33)] {
            for k in [3000.0, 4100.0, 5000.0] {
                let mut q = par.clone();
                q.stages[0] = Stage {
                    mass: m1,
                    stiffness: k1,
                    damping: c1,
                };
                let exact = augmented_plant(&q, k, &w).unwrap();
                let (a, b1, min_w) = interpolate(&verts, [1.0 / m1, c1, k1, k]);
                assert!(min_w >= 0.0, "seed example outside the box: {min_w}");
                assert!((&a - &exact.a).abs().max() < 1e-8 * exact.a.abs().max());
                assert!((&b1 - &exact.b1).abs().max() < 1e-12);
            }
        }
        // A point outside (m1 = 6.5 kg, +8 %) gets a negative weight.
        let (_, _, min_w) = interpolate(&verts, [1.0 / 6.5, 10.0, 10_000.0, 4000.0]);
        assert!(min_w < 0.0);
    }

    #[test]
    fn stiffness_vertices_are_the_range_ends() {
        let v = stiffness_vertices(&p(), 3000.0, 5000.0, &OutputWeights::default()).unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].plant.a[(6, 0)], 3000.0);
        assert_eq!(v[1].plant.c1[(0, 0)], 5000.0);
    }

    #[test]
    fn analytic_derivatives_match_finite_differences() {
        let base = p();
        let k = 4000.0;
        let w = OutputWeights::default();
        let derivs = plant_derivatives(&base, k).unwrap();
        for d in &derivs {
            let (lo, hi, step) = {
                let mut lo = base.clone();
                let mut hi = base.clone();
                let (mut klo, mut khi) = (k, k);
                let step = match d.parameter {
                    UncertainParameter::HeadMass => {
                        lo.stages[0].mass -= 1e-4;
                        hi.stages[0].mass += 1e-4;
                        1e-4
                    }
                    UncertainParameter::HeadDamping => {
                        lo.stages[0].damping -= 1e-3;
                        hi.stages[0].damping += 1e-3;
                        1e-3
                    }
                    UncertainParameter::HeadStiffness => {
                        lo.stages[0].stiffness -= 1.0;
                        hi.stages[0].stiffness += 1.0;
                        1.0
                    }
                    UncertainParameter::CatenaryStiffness => {
                        klo -= 1.0;
                        khi += 1.0;
                        1.0
                    }
                };
                (
                    augmented_plant(&lo, klo, &w).unwrap(),
                    augmented_plant(&hi, khi, &w).unwrap(),
                    step,
                )
            };
            let fd_a = (&hi.a - &lo.a) / (2.0 * step);
            let fd_b = (&hi.b1 - &lo.b1) / (2.0 * step);
            assert!((&fd_a - &d.a).abs().max() < 1e-6 * fd_a.abs().max().max(1.0));
            assert!((&fd_b - &d.b1).abs().max() < 1e-8);
        }
    }

    #[test]
    fn bad_inputs_name_the_field() {
        let w = OutputWeights::default();
        let two = PantographParams::en50318();
        let e = augmented_plant(&two, 4000.0, &w).unwrap_err();
        assert!(
            matches!(e, ConfigError::Invalid { ref field, .. } if field == "pantograph.stages")
        );
        let e = augmented_plant(&p(), -1.0, &w).unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "stiffness"));
        let e = stiffness_vertices(&p(), 5000.0, 3000.0, &w).unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "k_max"));
        let bad_box = UncertaintyBox {
            c1: 1.5,
            ..Default::default()
        };
        let e = box_vertices(&p(), 3000.0, 5000.0, &bad_box, &w).unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "uncertainty.c1")
        );
        let bad_w = OutputWeights {
            q_input: f64::NAN,
            ..Default::default()
        };
        let e = augmented_plant(&p(), 4000.0, &bad_w).unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "weights.q_input")
        );
        let mut massless = p();
        massless.stages[2].mass = 0.0;
        let e = equilibrium(&massless, 4000.0, 100.0, 0.0).unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "pantograph.stages[2].mass")
        );
    }
}
