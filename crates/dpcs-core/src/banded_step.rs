//! The low-rank step on the banded factor, with the damping folded into it.
//!
//! **Folding.** On the catenary, Rayleigh damping `C = α_R M + β_R K` and the effective matrix
//! `A = c_M M + c_K K` (`c_M = a₀ + w a₁ α_R`, `c_K = w (1 + a₁ β_R)`) give exactly
//! `K = (A − c_M M)/c_K` and `C = γ_M M + γ_A A` with `γ_A = β_R/c_K`, `γ_M = α_R − γ_A c_M`.
//! The Newmark/HHT load `M p + C q_c + K r` (see [`crate::integrator`]) is therefore
//! `M s + A y` with `s = p + γ_M q_c − (c_M/c_K) r` and `y = γ_A q_c + r/c_K`, and since the
//! catenary block of `A` does not couple to the pantographs, `A⁻¹(M s + A y + f) = A⁻¹(M s + f) + y`:
//! one `M` matvec per step instead of three, and `y` is a per-DOF combination of `(u, v, a)`
//! that never enters a solve. The pantograph rows keep their own small `M`, `C`, `K`.
//!
//! **Passes.** (1) `M s`, the sources formed on the fly, as a vectorised sweep over the mass
//! matrix's diagonals ([`crate::diag_band`]); (2) one banded solve; (3) the contact
//! columns `A⁻¹ v` as window solves around the contact point plus the pantograph's 3-sparse
//! `A⁻¹ e_h`; (4) the active set on the capacitance system; (5) the truncated corrections,
//! then one vectorised pass that adds `y`, forms the new velocity and acceleration and checks
//! divergence,
//! writing into workspace buffers that are swapped into the state only if the step succeeds.

use crate::band::{BandError, BandLdl};
use crate::contact::ContactVector;
use crate::diag_band::DiagBand;
use crate::influence::{Influence, TRUNCATION};
use crate::model::{DropperVec, Model, StepCoefficients};
use crate::sparse::SymPattern;
use crate::state::{State, Workspace};

/// Model data of the banded step (built when the effective matrix is narrow).
#[derive(Debug)]
pub(crate) struct BandedData {
    /// `L D Lᵀ` of the effective matrix (all droppers taut, no contact).
    pub factor: BandLdl,
    /// Catenary block of the mass matrix, by diagonals.
    pub mass: DiagBand,
    /// `s = Σ s_coef · (u, v, a)` on the catenary.
    pub s_coef: [f64; 3],
    /// `y = Σ y_coef · (u, v, a)` on the catenary.
    pub y_coef: [f64; 3],
    /// Half-window [DOFs] of the contact columns' catenary part, from the measured decay.
    pub radius: usize,
    /// Largest DOF span of one contact-wire element.
    pub element_span: usize,
    /// `A⁻¹ e_h` of each pantograph (its stages only).
    pub head_cols: Vec<Influence>,
    /// `A⁻¹ v_d` of each dropper, truncated.
    pub dropper_cols: Vec<Influence>,
    /// `A⁻¹ e_h`, `A⁻¹ d` of each pantograph (with collector variation), 3-sparse.
    pub collector_cols: Vec<Influence>,
}

/// Folding coefficients `(s_coef, y_coef)` for Rayleigh `(alpha_r, beta_r)`.
pub(crate) fn fold_coefficients(
    c: &StepCoefficients,
    alpha_r: f64,
    beta_r: f64,
) -> ([f64; 3], [f64; 3]) {
    let al = c.alpha;
    let w = 1.0 + al;
    let c_m = c.a0 + w * c.a1 * alpha_r;
    let c_k = w * (1.0 + c.a1 * beta_r);
    let g_a = beta_r / c_k;
    let g_m = alpha_r - g_a * c_m;
    // p = a0 u + a2 v + a3 a, q_c = w (a1 u + b1 v + b2 a) + α v, r = α u.
    let s = [
        c.a0 + g_m * w * c.a1 - c_m / c_k * al,
        c.a2 + g_m * (w * c.b1 + al),
        c.a3 + g_m * w * c.b2,
    ];
    let y = [
        g_a * w * c.a1 + al / c_k,
        g_a * (w * c.b1 + al),
        g_a * w * c.b2,
    ];
    (s, y)
}

impl BandedData {
    /// Factorises `effective` on `pattern` as a band and precomputes the truncated columns.
    /// `stages[p]` is pantograph `p`'s DOF range `(first, count)`.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        pattern: &SymPattern,
        effective: &[f64],
        mass: &[f64],
        n_cat: usize,
        fold: ([f64; 3], [f64; 3]),
        stages: &[(usize, usize)],
        droppers: &[DropperVec],
        contact_dofs: &[[Option<usize>; 4]],
        collector: Option<&[(usize, Option<usize>)]>,
    ) -> Result<(Self, Vec<f64>, Vec<f64>), BandError> {
        let factor = BandLdl::new(pattern, effective)?;
        let mass = DiagBand::from_pattern(pattern, mass, n_cat)?;
        let n = pattern.n();
        let mut x = vec![0.0; n];
        let solve_unit = |x: &mut Vec<f64>, entries: &[(usize, f64)]| {
            x.fill(0.0);
            for &(i, a) in entries {
                x[i] += a;
            }
            factor.solve_in_place(x);
        };

        // Measured decay: how far from its load a column stays above TRUNCATION of its peak.
        let mut radius = 0usize;
        let mut reach = |x: &[f64], at: usize| {
            let cat = &x[..n_cat];
            let peak = cat.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let keep = |v: &f64| v.abs() > TRUNCATION * peak;
            if let (Some(a), Some(b)) = (cat.iter().position(keep), cat.iter().rposition(keep)) {
                radius = radius.max(at.saturating_sub(a)).max(b.saturating_sub(at));
            }
        };
        // Contact-wire DOFs of every 8th element (and the last), each DOF kind.
        let picks = (0..contact_dofs.len())
            .step_by(8)
            .chain(contact_dofs.len().checked_sub(1));
        for e in picks {
            for d in contact_dofs[e].iter().flatten() {
                solve_unit(&mut x, &[(*d, 1.0)]);
                reach(&x, *d);
            }
        }

        let nd = droppers.len();
        let mut dropper_cols = Vec::with_capacity(nd);
        let mut full_cols_dots = vec![0.0; nd * nd];
        for (j, d) in droppers.iter().enumerate() {
            let (e, m) = d.entries();
            solve_unit(&mut x, &e[..m]);
            for (i, di) in droppers.iter().enumerate() {
                full_cols_dots[i * nd + j] = di.dot(&x);
            }
            for &(i, _) in &e[..m] {
                reach(&x, i);
            }
            dropper_cols.push(Influence::truncated(&x, n_cat, (n, 0)));
        }
        // The contact windows span an element's DOFs plus the radius each way; 25 % margin.
        let radius = radius + radius / 4 + 4;
        let element_span = contact_dofs
            .iter()
            .map(|d| {
                let it = d.iter().flatten();
                it.clone().max().unwrap_or(&0) - it.min().unwrap_or(&0)
            })
            .max()
            .unwrap_or(0);

        let head_cols = stages
            .iter()
            .map(|&(first, ns)| {
                solve_unit(&mut x, &[(first, 1.0)]);
                Influence::truncated(&x, n_cat, (first, ns))
            })
            .collect();

        let mut collector_cols = Vec::new();
        let mut collector_gram = Vec::new();
        if let Some(dofs) = collector {
            for (p, &(h, next)) in dofs.iter().enumerate() {
                let (first, ns) = stages[p];
                solve_unit(&mut x, &[(h, 1.0)]);
                collector_cols.push(Influence::truncated(&x, n_cat, (first, ns)));
                match next {
                    Some(j) => solve_unit(&mut x, &[(h, 1.0), (j, -1.0)]),
                    None => solve_unit(&mut x, &[(h, 1.0)]),
                }
                collector_cols.push(Influence::truncated(&x, n_cat, (first, ns)));
            }
            // Row k: v_kᵀ A⁻¹ v_d for every dropper (zero: the columns live on different
            // blocks, kept for the layout), then v_kᵀ A⁻¹ v_j for every collector term.
            let nk = collector_cols.len();
            for k in 0..nk {
                for d in droppers {
                    collector_gram.push(
                        d.upper.map_or(0.0, |u| collector_cols[k].get(u))
                            - d.lower.map_or(0.0, |l| collector_cols[k].get(l)),
                    );
                }
                let (h, next) = dofs[k / 2];
                for col in &collector_cols {
                    collector_gram.push(match next {
                        Some(n1) if k % 2 == 1 => col.get(h) - col.get(n1),
                        _ => col.get(h),
                    });
                }
            }
        }
        Ok((
            Self {
                factor,
                mass,
                s_coef: fold.0,
                y_coef: fold.1,
                radius,
                element_span,
                head_cols,
                dropper_cols,
                collector_cols,
            },
            full_cols_dots,
            collector_gram,
        ))
    }

    /// Values a contact column needs at most (catenary window + pantograph stages).
    pub fn contact_capacity(&self) -> usize {
        2 * self.radius
            + self.element_span
            + 1
            + self.head_cols.iter().map(Influence::len).max().unwrap_or(0)
    }
}

/// `vᵀ W` for a contact vector.
#[inline]
fn cv_dot(v: &ContactVector, w: &Influence) -> f64 {
    let mut s = w.get(v.head);
    for (d, wt) in v.dofs.iter().zip(v.weights) {
        if let Some(d) = d {
            s -= wt * w.get(*d);
        }
    }
    s
}

/// `v_dᵀ W` for a dropper.
#[inline]
fn dropper_dot(d: &DropperVec, w: &Influence) -> f64 {
    d.upper.map_or(0.0, |u| w.get(u)) - d.lower.map_or(0.0, |l| w.get(l))
}

/// `v_kᵀ W` for collector term `k`.
#[inline]
fn collector_dot(model: &Model, k: usize, w: &Influence) -> f64 {
    let (h, next) = model.collector_dofs[k / 2];
    match next {
        Some(j) if k % 2 == 1 => w.get(h) - w.get(j),
        _ => w.get(h),
    }
}

/// The load vector `M s + f` (without `A y`) into `ws.z`, and `p`, `q_c`, `r` on the pantograph
/// rows into `ws.p`, `ws.qc`, `ws.r` (the collector terms read them there).
pub(crate) fn load(model: &Model, bd: &BandedData, state: &State, ws: &mut Workspace) {
    let c = model.coef;
    let (al, w) = (c.alpha, 1.0 + c.alpha);
    let (n, nc) = (model.n_dof, model.n_cat);
    bd.mass.combined_matvec(
        bd.s_coef,
        [&state.q, &state.qd, &state.qdd],
        &mut ws.z[..nc],
    );
    for i in nc..n {
        let (u, v, a) = (state.q[i], state.qd[i], state.qdd[i]);
        ws.p[i] = c.a0 * u + c.a2 * v + c.a3 * a;
        ws.qc[i] = w * (c.a1 * u + c.b1 * v + c.b2 * a) + al * v;
        ws.r[i] = al * u;
        ws.z[i] = 0.0;
    }
    // Pantograph block: M p + C q_c + K r (it couples to nothing else).
    let pat = &model.pattern;
    for j in nc..n {
        let mut acc = 0.0;
        for (k, &i) in pat.col_range(j).zip(pat.col_rows(j)) {
            let (m, d, s) = (model.mass[k], model.damping[k], model.stiffness[k]);
            ws.z[i] += m * ws.p[j] + d * ws.qc[j] + s * ws.r[j];
            if i != j {
                acc += m * ws.p[i] + d * ws.qc[i] + s * ws.r[i];
            }
        }
        ws.z[j] += acc;
    }
}

/// `y_i` of the fold at DOF `i` (0 on the pantographs).
#[inline]
fn fold_y(model: &Model, bd: &BandedData, state: &State, i: usize) -> f64 {
    if i < model.n_cat {
        let c = bd.y_coef;
        c[0] * state.q[i] + c[1] * state.qd[i] + c[2] * state.qdd[i]
    } else {
        0.0
    }
}

/// `A⁻¹ v` of contact vector `v` into `out`: a window solve of the catenary part around the
/// element plus the pantograph's head column.
fn contact_column(
    model: &Model,
    bd: &BandedData,
    p: usize,
    v: &ContactVector,
    out: &mut Influence,
) {
    let nc = model.n_cat;
    let (mut lo_d, mut hi_d) = (usize::MAX, 0);
    for d in v.dofs.iter().flatten() {
        lo_d = lo_d.min(*d);
        hi_d = hi_d.max(*d);
    }
    out.vals.clear();
    if lo_d <= hi_d {
        let lo = lo_d.saturating_sub(bd.radius);
        let hi = (hi_d + bd.radius + 1).min(nc);
        out.vals.resize(hi - lo, 0.0);
        for (d, wt) in v.dofs.iter().zip(v.weights) {
            if let Some(d) = d {
                out.vals[d - lo] -= wt;
            }
        }
        bd.factor.solve_local_in_place(&mut out.vals, lo);
        out.cat_start = lo;
        out.cat_len = hi - lo;
    } else {
        out.cat_start = 0;
        out.cat_len = 0;
    }
    let head = &bd.head_cols[p];
    out.vals.extend_from_slice(&head.vals[head.cat_len..]);
    out.pan_start = head.pan_start;
    out.pan_len = head.pan_len;
}

/// `vᵢᵀ A⁻¹ vⱼ` for candidates `i`, `j` on the banded data.
#[inline]
fn gram(model: &Model, ws: &Workspace, i: usize, j: usize) -> f64 {
    let np = ws.cv.len();
    let nd = model.droppers.len();
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    if j >= np + nd {
        let k = j - np - nd;
        return if i < np {
            collector_dot(model, k, &ws.contact_cols[i])
        } else {
            model.collector_gram[k * (nd + ws.collector_beta.len()) + (i - np)]
        };
    }
    match (i < np, j < np) {
        (true, true) => cv_dot(&ws.cv[i], &ws.contact_cols[j]),
        (true, false) => dropper_dot(&model.droppers[j - np], &ws.contact_cols[i]),
        _ => model.dropper_gram[(i - np) * nd + (j - np)],
    }
}

/// The rest of the low-rank step once the load is in `ws.z`: solve, active set, corrections and
/// the fused update into `ws.z` (new `q`), `ws.v_new`, `ws.a_new`. Returns `(iterations,
/// settled)`, `None` if the capacitance system is singular. `state` is not modified.
pub(crate) fn solve(
    model: &Model,
    bd: &BandedData,
    state: &State,
    ws: &mut Workspace,
) -> Option<(usize, bool)> {
    let np = ws.cv.len();
    let nd = model.droppers.len();
    let w = 1.0 + model.coef.alpha;
    bd.factor.solve_in_place(&mut ws.z);
    for p in 0..np {
        let v = ws.cv[p];
        let mut col = std::mem::take(&mut ws.contact_cols[p]);
        contact_column(model, bd, p, &v, &mut col);
        ws.contact_cols[p] = col;
    }
    // vᵀz with z = A⁻¹(M s + f) + y.
    let zy = |i: usize| ws.z[i] + fold_y(model, bd, state, i);
    for p in 0..np {
        let v = &ws.cv[p];
        let mut s = zy(v.head);
        for (d, wt) in v.dofs.iter().zip(v.weights) {
            if let Some(d) = d {
                s -= wt * zy(*d);
            }
        }
        ws.vz[p] = s;
    }
    for (k, d) in model.droppers.iter().enumerate() {
        ws.vz[np + k] = d.upper.map_or(0.0, zy) - d.lower.map_or(0.0, zy);
    }
    for k in 0..ws.collector_beta.len() {
        let (h, next) = model.collector_dofs[k / 2];
        ws.vz[np + nd + k] = match next {
            Some(j) if k % 2 == 1 => zy(h) - zy(j),
            _ => zy(h),
        };
    }
    let (it, settled) = crate::integrator::active_set_iterations(model, ws, w, gram)?;
    for b in 0..ws.set.len() {
        let j = ws.set[b];
        let f = -w * ws.phi[b];
        let col = if j < np {
            &ws.contact_cols[j]
        } else if j < np + nd {
            &bd.dropper_cols[j - np]
        } else {
            &bd.collector_cols[j - np - nd]
        };
        col.axpy(f, &mut ws.z);
    }
    Some((it, settled))
}

/// Fused update: `q' = z + y` (in place in `ws.z`), `a' = a₀(q' − q) − a₂ v − a₃ a`,
/// `v' = a₁(q' − q) − b₁ v − b₂ a` into `ws.a_new`, `ws.v_new`, in one pass (vectorised: no
/// branch or bounds check inside the catenary and pantograph loops). Returns whether some `q'`
/// is not finite or exceeds `limit` in magnitude.
pub(crate) fn update(
    model: &Model,
    bd: &BandedData,
    state: &State,
    ws: &mut Workspace,
    limit: f64,
) -> bool {
    let n = model.n_dof;
    let args = UpdateArgs {
        c: model.coef,
        yc: bd.y_coef,
        nc: model.n_cat,
        limit,
    };
    let src = [&state.q[..n], &state.qd[..n], &state.qdd[..n]];
    let out = [&mut ws.z[..n], &mut ws.v_new[..n], &mut ws.a_new[..n]];
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { update_avx512(&args, src, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { update_avx2(&args, src, out) };
        }
    }
    update_kernel(&args, src, out)
}

/// Constants of the update pass.
struct UpdateArgs {
    c: StepCoefficients,
    yc: [f64; 3],
    nc: usize,
    limit: f64,
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn update_avx512(args: &UpdateArgs, src: [&[f64]; 3], out: [&mut [f64]; 3]) -> bool {
    update_kernel(args, src, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn update_avx2(args: &UpdateArgs, src: [&[f64]; 3], out: [&mut [f64]; 3]) -> bool {
    update_kernel(args, src, out)
}

/// The update on `src = [q, v, a]`, `out = [z (→ q'), v', a']`: the catenary rows with the
/// fold's `y`, the pantograph rows without.
#[inline(always)]
fn update_kernel(args: &UpdateArgs, src: [&[f64]; 3], out: [&mut [f64]; 3]) -> bool {
    let nc = args.nc;
    let [q, qd, qdd] = src;
    let [z, vn, an] = out;
    let (z_cat, z_pan) = z.split_at_mut(nc);
    let (v_cat, v_pan) = vn.split_at_mut(nc);
    let (a_cat, a_pan) = an.split_at_mut(nc);
    let cat = update_rows::<true>(
        args,
        [&q[..nc], &qd[..nc], &qdd[..nc]],
        [z_cat, v_cat, a_cat],
    );
    let pan = update_rows::<false>(
        args,
        [&q[nc..], &qd[nc..], &qdd[nc..]],
        [z_pan, v_pan, a_pan],
    );
    cat + pan > 0
}

/// One range of rows (equal-length slices); returns how many `q'` are past the limit or NaN,
/// counted without a floating-point chain across rows. The arithmetic is written out (no
/// `mul_add`), so every target rounds alike.
#[inline(always)]
fn update_rows<const FOLD: bool>(
    args: &UpdateArgs,
    [q, qd, qdd]: [&[f64]; 3],
    [z, vn, an]: [&mut [f64]; 3],
) -> usize {
    let (c, yc, limit) = (args.c, args.yc, args.limit);
    let mut bad = 0usize;
    for (((((zi, vi_new), ai_new), &u), &v), &a) in z
        .iter_mut()
        .zip(vn.iter_mut())
        .zip(an.iter_mut())
        .zip(q)
        .zip(qd)
        .zip(qdd)
    {
        let y = if FOLD {
            yc[0] * u + yc[1] * v + yc[2] * a
        } else {
            0.0
        };
        let qn = *zi + y;
        let du = qn - u;
        *ai_new = c.a0 * du - c.a2 * v - c.a3 * a;
        *vi_new = c.a1 * du - c.b1 * v - c.b2 * a;
        *zi = qn;
        let fine = qn.abs() <= limit;
        bad += usize::from(!fine);
    }
    bad
}
