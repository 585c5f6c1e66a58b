//! Wirtinger-based delay LMIs for Controllers II and III ([`super::DelayBound::Wirtinger`]).
//!
//! **Inequality** (Seuret & Gouaisbaut, Automatica 2013): for `R ≻ 0` and `x` on `[a, b]`,
//! `(b − a) ∫ₐᵇ ẋ'Rẋ ≥ ω₁'Rω₁ + 3 ω₂'Rω₂` with `ω₁ = x(b) − x(a)`,
//! `ω₂ = x(b) + x(a) − 2ν`, `ν = (b − a)⁻¹ ∫ₐᵇ x`. Jensen is the first term alone.
//!
//! **Functional.** The averages `ν` only help if `V` couples them to `x`, so the quadratic part is
//! augmented with the integrals of the state (for II, `η = [x; ∫_{t−h}^t x]`):
//!
//! ```text
//! II : V = η'Pη + ∫_{t−h}^t x'Qx + h ∫_{−h}^0 ∫_{t+θ}^t ẋ'Rẋ,         η̇ = [ẋ; x − x(t−h)]
//! III: V = η'Pη + ∫_{t−h}^t x'Sx + h ∫_{−h}^0 ∫_{t+θ}^t ẋ'Rẋ,         (τ(t) ∈ [0, h])
//!      η = [x; ∫_{t−h}^t x] = [x; τ ν₁ + (h − τ) ν₂]
//! III, h1 > 0: η = [x; ∫_{t−h1}^t x; ∫_{t−h2}^{t−h1} x] with S0, S1, R0, R1 as in §D.3.
//! ```
//!
//! `η̇` contains no `τ̇`, so τ may vary arbitrarily fast, as with Jensen.
//!
//! **Bounds.** II: Wirtinger on `[t−h, t]`. III: split `[t−h, t]` (resp. `[t−h2, t−h1]`) at `t−τ`,
//! apply Wirtinger to each piece with `R̃ = diag(R, 3R)`, and combine the two pieces with the
//! reciprocally convex lemma: `(1/α) ξ₁'R̃ξ₁ + (1/(1−α)) ξ₂'R̃ξ₂ ≥ [ξ₁; ξ₂]'[R̃ S; S' R̃][ξ₁; ξ₂]`
//! when `[R̃ S; S' R̃] ⪰ 0` (S full 2n × 2n). For III, `η` depends affinely on τ, hence so does
//! the LMI: it is imposed at τ = h1 and τ = h2 (both LMIs at every vertex).
//!
//! **Synthesis.** The descriptor identity `0 = 2[x'P2' + ẋ'εP2'](A x + B2 K x(t−τ) + B1 w − ẋ)`
//! with `P3 = εP2` is the one of §C.2; congruence with `diag(X, …, X, I, I)`, `X = P2⁻¹`, and
//! `P̄ = diag(X)'P diag(X)`, `Q̄ = X'QX`, …, `Y = KX` make every block affine. With the stacked
//! vector `ζ = (x, ẋ, x(t−h), …, ν…, w, z)` the LMI is
//!
//! ```text
//! Φ = [Jensen-free blocks of §C.2/§D.3/§D.4: He(AX)+Q̄, −X+εX'A', B2Y, εB2Y, −εHe(X)+h²R̄, B1, …]
//!   + He(E₁' P̄ E₂)       (η = E₁ζ, η̇ = E₂ζ)
//!   − Γ' R̃ Γ  (II)   or  − Γ' [R̃ S̄; S̄' R̃] Γ  (III)      (ξ = Γζ)
//!   ≺ 0 at every vertex (and at both ends of the delay interval),
//! ```
//!
//! assembled from constant selection matrices (E₁, E₂, Γ) rather than by hand, so the code
//! follows the derivation line by line.
//!
//! **Positivity and the force bound.** Jensen on the `x'Qx` integrals gives
//! `V ≥ η'(P + diag(0, Q/h))η =: η'Wη` (II; `S/h`, or `S0/h1` and `S1/h12`, for III). So `P` itself
//! need not be definite: the constraint is `W̄ ⪰ δ·diag(I, I/h, …)`, and the energy-to-peak bound
//! uses `V ≥ min_ν η'W̄η`: `[−1  √ρ [Y_i 0]; *  −u_max² W̄] ⪯ 0`.
//!
//! **Jensen is a special case.** With `P̄12 = 0`, `P̄22 = 0` and S̄ nonzero only in the block that
//! couples the two `ω₁` terms, the `ν` rows enter only through `−3ω₂'R̄ω₂` with `ν` free in `ω₂`;
//! the Schur complement over them removes that term and leaves the Jensen LMI of §C.2/§D.3/§D.4
//! exactly, while `W̄ = diag(P̄, Q̄/h)` and the force bound reduce to theirs. So at a fixed ε the
//! Wirtinger γ is never above the Jensen γ (up to the bisection tolerance).

use super::assembly::{
    force_constraints, positive, BuildSpec, Built, Descriptor, GammaBlocks, Structure,
};
use super::plant::PolytopicPlant;
use crate::error::LmiError;
use crate::expr::{Expr, SymBlocks};
use crate::problem::Problem;
use nalgebra::DMatrix;

/// Block layout of the stacked vector ζ: row selectors built from `(block, coefficient)` pairs.
struct Layout {
    offsets: Vec<usize>,
    total: usize,
    n: usize,
}

impl Layout {
    fn new(sizes: &[usize], n: usize) -> Self {
        let mut offsets = Vec::with_capacity(sizes.len());
        let mut acc = 0;
        for s in sizes {
            offsets.push(acc);
            acc += s;
        }
        Self {
            offsets,
            total: acc,
            n,
        }
    }

    /// The n × total matrix `Σ coef · [0 … I … 0]` picking the given (state-sized) blocks.
    fn pick(&self, terms: &[(usize, f64)]) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.n, self.total);
        for &(block, coef) in terms {
            let o = self.offsets[block];
            for i in 0..self.n {
                m[(i, o + i)] += coef;
            }
        }
        m
    }
}

/// Rows stacked vertically.
fn stack(rows: &[DMatrix<f64>]) -> DMatrix<f64> {
    let cols = rows.first().map_or(0, |r| r.ncols());
    let total: usize = rows.iter().map(|r| r.nrows()).sum();
    let mut m = DMatrix::zeros(total, cols);
    let mut r0 = 0;
    for r in rows {
        m.view_mut((r0, 0), r.shape()).copy_from(r);
        r0 += r.nrows();
    }
    m
}

/// `M' G M` for a symmetric expression G.
fn quad(g: &Expr, m: &DMatrix<f64>) -> Expr {
    g.left_mul(&m.transpose()).right_mul(m)
}

/// `He(E1' P E2)`.
fn he_cross(p: &Expr, e1: &DMatrix<f64>, e2: &DMatrix<f64>) -> Expr {
    p.left_mul(&e1.transpose()).right_mul(e2).he()
}

/// `diag(R, 3R)`, the Wirtinger weight.
fn wirtinger_weight(r: &Expr, n: usize) -> Expr {
    let mut b = SymBlocks::new(&[n, n]);
    b.set(0, 0, r.clone());
    b.set(1, 1, r.scale(3.0));
    b.build()
}

/// `[R̃ S; S' R̃]`, the reciprocally convex matrix of the two Wirtinger pieces.
fn rc_matrix(r_tilde: &Expr, s: &Expr, n: usize) -> Expr {
    let mut b = SymBlocks::new(&[2 * n, 2 * n]);
    b.set(0, 0, r_tilde.clone());
    b.set(0, 1, s.clone());
    b.set(1, 1, r_tilde.clone());
    b.build()
}

/// `blockdiag(0_n, a_1 M_1, a_2 M_2, …)` of size `n (1 + k)`.
fn lower_diag(n: usize, parts: &[(f64, &Expr)]) -> Expr {
    let sizes = vec![n; 1 + parts.len()];
    let mut b = SymBlocks::new(&sizes);
    for (i, (a, m)) in parts.iter().enumerate() {
        b.set(i + 1, i + 1, m.scale(*a));
    }
    b.build()
}

/// Positivity of V and the force bound through `W̄ = P̄ + blockdiag(0, …)` (module docs); `y`
/// is the gain variable Y (its columns are the n states).
fn positivity_and_force(
    p: &mut Problem,
    gam: &GammaBlocks,
    spec: &BuildSpec,
    pb: &Expr,
    w_extra: Expr,
    inv_lengths: &[f64],
    y: &Expr,
) -> Result<(), LmiError> {
    let n = y.ncols();
    let m = pb.nrows();
    let w = pb + &w_extra;
    let mut floor = DMatrix::identity(m, m) * spec.delta_pos;
    for (k, s) in inv_lengths.iter().enumerate() {
        for i in 0..n {
            let j = (k + 1) * n + i;
            floor[(j, j)] = spec.delta_pos * s;
        }
    }
    p.positive_semidefinite(
        "W = P + diag(0, Q/h, ...) > 0",
        &(&w - &Expr::constant(floor)),
    )?;
    let pad = DMatrix::from_fn(n, m, |i, j| if i == j { 1.0 } else { 0.0 });
    force_constraints(p, gam, spec.bound, &y.right_mul(&pad), &w, m)
}

/// Builds the Wirtinger-based LMI problem of `spec.structure` (II or III).
pub(crate) fn build(plant: &PolytopicPlant, spec: &BuildSpec) -> Result<Built, LmiError> {
    match spec.structure {
        Structure::NoDelay => Err(LmiError::Shape {
            context: "settings.delay_bound".into(),
            detail: "the Wirtinger bound applies to delayed controllers only".into(),
        }),
        Structure::Constant { h } => constant(plant, spec, h),
        Structure::Interval { h1: 0.0, h2 } => interval_from_zero(plant, spec, h2),
        Structure::Interval { h1, h2 } => interval(plant, spec, h1, h2),
    }
}

/// The problem skeleton shared by the three forms, with its γ blocks.
fn start(spec: &BuildSpec) -> (Problem, GammaBlocks) {
    let mut p = Problem::new();
    let gam = GammaBlocks::new(&mut p, &spec.gamma);
    (p, gam)
}

/// Controller II, blocks (x, ẋ, x(t−h), ν, w, z).
fn constant(plant: &PolytopicPlant, spec: &BuildSpec, h: f64) -> Result<Built, LmiError> {
    let (n, _, nw, nz) = dims(plant);
    let (mut p, gblk) = start(spec);
    let xv = p.full("X", n, n);
    let pv = p.symmetric("P", 2 * n);
    let qv = p.symmetric("Q", n);
    let rv = p.symmetric("R", n);
    let (x, pb, qb, rb) = (xv.expr(), pv.expr(), qv.expr(), rv.expr());

    let (bx, bd, bh, bn) = (0, 1, 2, 3);
    let (yv, desc) = Descriptor::new(&mut p, spec, plant, &gblk, &x, [bx, bd, bh, 4, 5]);
    let lay = Layout::new(&[n, n, n, n, nw, nz], n);
    let e1 = stack(&[lay.pick(&[(bx, 1.0)]), lay.pick(&[(bn, h)])]);
    let e2 = stack(&[lay.pick(&[(bd, 1.0)]), lay.pick(&[(bx, 1.0), (bh, -1.0)])]);
    let gam = stack(&[
        lay.pick(&[(bx, 1.0), (bh, -1.0)]),
        lay.pick(&[(bx, 1.0), (bh, 1.0), (bn, -2.0)]),
    ]);
    let bounds = he_cross(&pb, &e1, &e2) - quad(&wirtinger_weight(&rb, n), &gam);

    for j in 0..plant.n_vertices() {
        let mut s = SymBlocks::new(&[n, n, n, n, nw, nz]);
        desc.head(&mut s, j, &qb, None, None);
        s.set(bx, bh, desc.b2y.clone());
        desc.middle(&mut s, j, &[rb.scale(h * h)]);
        s.set(bh, bh, -&qb);
        desc.delayed_output(&mut s);
        desc.performance(&mut s);
        p.negative_definite(
            &format!("Wirtinger delay vertex {j}"),
            &(s.build() + &bounds),
        )?;
    }
    positive(&mut p, "Q > 0", &qv, spec.delta_pos)?;
    positive(&mut p, "R > 0", &rv, spec.delta_pos)?;
    let w_extra = lower_diag(n, &[(1.0 / h, &qb)]);
    positivity_and_force(&mut p, &gblk, spec, &pb, w_extra, &[1.0 / h], &desc.y)?;
    Ok(Built::new(p, xv, yv, gblk.variable()))
}

/// Controller III on [0, h], blocks (x, ẋ, x(t−h), x(t−τ), ν₁, ν₂, w, z).
fn interval_from_zero(plant: &PolytopicPlant, spec: &BuildSpec, h: f64) -> Result<Built, LmiError> {
    let (n, _, nw, nz) = dims(plant);
    let (mut p, gblk) = start(spec);
    let xv = p.full("X", n, n);
    let pv = p.symmetric("P", 2 * n);
    let sv = p.symmetric("S", n);
    let rv = p.symmetric("R", n);
    let s12v = p.full("S12", 2 * n, 2 * n);
    let (x, pb, sb, rb, s12) = (xv.expr(), pv.expr(), sv.expr(), rv.expr(), s12v.expr());

    let (bx, bd, bh, bt, bn1, bn2, bw, bz) = (0, 1, 2, 3, 4, 5, 6, 7);
    let sizes = [n, n, n, n, n, n, nw, nz];
    let (yv, desc) = Descriptor::new(&mut p, spec, plant, &gblk, &x, [bx, bd, bt, bw, bz]);
    let lay = Layout::new(&sizes, n);
    let e2 = stack(&[lay.pick(&[(bd, 1.0)]), lay.pick(&[(bx, 1.0), (bh, -1.0)])]);
    let gam = stack(&[
        lay.pick(&[(bx, 1.0), (bt, -1.0)]),
        lay.pick(&[(bx, 1.0), (bt, 1.0), (bn1, -2.0)]),
        lay.pick(&[(bt, 1.0), (bh, -1.0)]),
        lay.pick(&[(bt, 1.0), (bh, 1.0), (bn2, -2.0)]),
    ]);
    let rc = rc_matrix(&wirtinger_weight(&rb, n), &s12, n);
    let rc_term = quad(&rc, &gam);
    // η depends on τ affinely: the LMI at τ = 0 and τ = h covers [0, h].
    let ends: Vec<Expr> = [0.0, h]
        .iter()
        .map(|&tau| {
            let e1 = stack(&[
                lay.pick(&[(bx, 1.0)]),
                lay.pick(&[(bn1, tau), (bn2, h - tau)]),
            ]);
            he_cross(&pb, &e1, &e2) - &rc_term
        })
        .collect();

    for j in 0..plant.n_vertices() {
        let mut s = SymBlocks::new(&sizes);
        desc.head(&mut s, j, &sb, None, None);
        s.set(bx, bt, desc.b2y.clone());
        desc.middle(&mut s, j, &[rb.scale(h * h)]);
        s.set(bh, bh, -&sb);
        desc.delayed_output(&mut s);
        desc.performance(&mut s);
        let base = s.build();
        for (end, extra) in ["tau = 0", "tau = h"].iter().zip(&ends) {
            p.negative_definite(
                &format!("Wirtinger interval-delay vertex {j}, {end}"),
                &(&base + extra),
            )?;
        }
    }
    p.positive_semidefinite("[R~ S12; * R~] >= 0", &rc)?;
    positive(&mut p, "S > 0", &sv, spec.delta_pos)?;
    positive(&mut p, "R > 0", &rv, spec.delta_pos)?;
    let w_extra = lower_diag(n, &[(1.0 / h, &sb)]);
    positivity_and_force(&mut p, &gblk, spec, &pb, w_extra, &[1.0 / h], &desc.y)?;
    Ok(Built::new(p, xv, yv, gblk.variable()))
}

/// Controller III on [h1, h2], h1 > 0, blocks
/// (x, ẋ, x(t−h1), x(t−τ), x(t−h2), ν₀, ν₁, ν₂, w, z).
fn interval(plant: &PolytopicPlant, spec: &BuildSpec, h1: f64, h2: f64) -> Result<Built, LmiError> {
    let (n, _, nw, nz) = dims(plant);
    let h12 = h2 - h1;
    let (mut p, gblk) = start(spec);
    let xv = p.full("X", n, n);
    let pv = p.symmetric("P", 3 * n);
    let s0v = p.symmetric("S0", n);
    let s1v = p.symmetric("S1", n);
    let r0v = p.symmetric("R0", n);
    let r1v = p.symmetric("R1", n);
    let s12v = p.full("S12", 2 * n, 2 * n);
    let (x, pb, s0, s1, r0, r1, s12) = (
        xv.expr(),
        pv.expr(),
        s0v.expr(),
        s1v.expr(),
        r0v.expr(),
        r1v.expr(),
        s12v.expr(),
    );

    let (bx, bd, b1h, bt, b2h, bn0, bn1, bn2, bw, bz) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9);
    let sizes = [n, n, n, n, n, n, n, n, nw, nz];
    let (yv, desc) = Descriptor::new(&mut p, spec, plant, &gblk, &x, [bx, bd, bt, bw, bz]);
    let lay = Layout::new(&sizes, n);
    let e2 = stack(&[
        lay.pick(&[(bd, 1.0)]),
        lay.pick(&[(bx, 1.0), (b1h, -1.0)]),
        lay.pick(&[(b1h, 1.0), (b2h, -1.0)]),
    ]);
    let gam0 = stack(&[
        lay.pick(&[(bx, 1.0), (b1h, -1.0)]),
        lay.pick(&[(bx, 1.0), (b1h, 1.0), (bn0, -2.0)]),
    ]);
    let gam1 = stack(&[
        lay.pick(&[(b1h, 1.0), (bt, -1.0)]),
        lay.pick(&[(b1h, 1.0), (bt, 1.0), (bn1, -2.0)]),
        lay.pick(&[(bt, 1.0), (b2h, -1.0)]),
        lay.pick(&[(bt, 1.0), (b2h, 1.0), (bn2, -2.0)]),
    ]);
    let rc = rc_matrix(&wirtinger_weight(&r1, n), &s12, n);
    let bounds = quad(&wirtinger_weight(&r0, n), &gam0) + quad(&rc, &gam1);
    let ends: Vec<Expr> = [h1, h2]
        .iter()
        .map(|&tau| {
            let e1 = stack(&[
                lay.pick(&[(bx, 1.0)]),
                lay.pick(&[(bn0, h1)]),
                lay.pick(&[(bn1, tau - h1), (bn2, h2 - tau)]),
            ]);
            he_cross(&pb, &e1, &e2) - &bounds
        })
        .collect();

    for j in 0..plant.n_vertices() {
        let mut s = SymBlocks::new(&sizes);
        desc.head(&mut s, j, &s0, None, None);
        s.set(bx, bt, desc.b2y.clone());
        desc.middle(&mut s, j, &[r0.scale(h1 * h1), r1.scale(h12 * h12)]);
        s.set(b1h, b1h, &s1 - &s0);
        desc.delayed_output(&mut s);
        s.set(b2h, b2h, -&s1);
        desc.performance(&mut s);
        let base = s.build();
        for (end, extra) in ["tau = h1", "tau = h2"].iter().zip(&ends) {
            p.negative_definite(
                &format!("Wirtinger interval-delay vertex {j}, {end}"),
                &(&base + extra),
            )?;
        }
    }
    p.positive_semidefinite("[R1~ S12; * R1~] >= 0", &rc)?;
    for (name, v) in [
        ("S0 > 0", &s0v),
        ("S1 > 0", &s1v),
        ("R0 > 0", &r0v),
        ("R1 > 0", &r1v),
    ] {
        positive(&mut p, name, v, spec.delta_pos)?;
    }
    let w_extra = lower_diag(n, &[(1.0 / h1, &s0), (1.0 / h12, &s1)]);
    positivity_and_force(
        &mut p,
        &gblk,
        spec,
        &pb,
        w_extra,
        &[1.0 / h1, 1.0 / h12],
        &desc.y,
    )?;
    Ok(Built::new(p, xv, yv, gblk.variable()))
}

fn dims(plant: &PolytopicPlant) -> (usize, usize, usize, usize) {
    (
        plant.n_states(),
        plant.n_inputs(),
        plant.n_disturbances(),
        plant.n_outputs(),
    )
}
