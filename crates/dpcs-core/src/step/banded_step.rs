//! The low-rank step on the banded factor, with the damping folded into it.
//!
//! **Folding.** On the catenary, Rayleigh damping `C = α_R M + β_R K` and the effective matrix
//! `A = c_M M + c_K K` (`c_M = a₀ + w a₁ α_R`, `c_K = w (1 + a₁ β_R)`) give exactly
//! `K = (A − c_M M)/c_K` and `C = γ_M M + γ_A A` with `γ_A = β_R/c_K`, `γ_M = α_R − γ_A c_M`.
//! The Newmark/HHT load `M p + C q_c + K r` (see [`crate::step`](mod@crate::step)) is therefore
//! `M s + A y` with `s = p + γ_M q_c − (c_M/c_K) r` and `y = γ_A q_c + r/c_K`, and since the
//! catenary block of `A` does not couple to the pantographs, `A⁻¹(M s + A y + f) = A⁻¹(M s + f) + y`:
//! one `M` matvec per step instead of three, and `y` is a per-DOF combination of `(u, v, a)`
//! that never enters a solve. The pantograph rows keep their own small `M`, `C`, `K`.
//!
//! **Passes.** (1) `M s`, the sources formed on the fly, as a vectorised sweep over the mass
//! matrix's diagonals ([`crate::linalg::diag_band`]); (2) one banded solve; (3) the contact
//! columns `A⁻¹ v` as window solves around the contact point plus the pantograph's 3-sparse
//! `A⁻¹ e_h`; (4) the active set on the capacitance system; (5) the truncated corrections,
//! then one vectorised pass that adds `y`, forms the new velocity and acceleration and checks
//! divergence,
//! writing into workspace buffers that are swapped into the state only if the step succeeds.

use crate::linalg::influence::Influence;
use crate::model::banded_system::BandedData;
use crate::model::contact::ContactVector;
use crate::model::dropper::DropperVec;
use crate::model::state::{State, Workspace};
use crate::model::{Model, StepCoefficients};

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
    bd.mass.combined_matvec(
        bd.s_coef,
        [&state.q, &state.qd, &state.qdd],
        &mut ws.z[..model.n_cat],
    );
    load_pantographs(model, state, ws);
}

/// The pantograph rows of [`load`].
pub(crate) fn load_pantographs(model: &Model, state: &State, ws: &mut Workspace) {
    let c = model.coef;
    let (al, w) = (c.alpha, 1.0 + c.alpha);
    let (n, nc) = (model.n_dof, model.n_cat);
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

/// [`contact_column`] of pantographs `first..first + cols.len()` into `cols`.
pub(crate) fn contact_columns(
    model: &Model,
    bd: &BandedData,
    cv: &[ContactVector],
    cols: &mut [Influence],
    first: usize,
) {
    for (k, col) in cols.iter_mut().enumerate() {
        contact_column(model, bd, first + k, &cv[first + k], col);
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

/// The rest of the low-rank step once the load is in `ws.z`: solve, contact columns, then
/// [`finish`]. Returns `(iterations, settled)`, `None` if the capacitance system is singular.
/// `state` is not modified.
pub(crate) fn solve(
    model: &Model,
    bd: &BandedData,
    state: &State,
    ws: &mut Workspace,
) -> Option<(usize, bool)> {
    bd.solve_in_place(&mut ws.z, &mut ws.lanes);
    contact_columns(model, bd, &ws.cv, &mut ws.contact_cols, 0);
    finish(model, bd, state, ws)
}

/// Once `ws.z = A⁻¹(M s + f)` and the contact columns are in place: the active set on the
/// capacitance system and its corrections to `ws.z`. Returns `(iterations, settled)`, `None` if
/// the capacitance system is singular.
pub(crate) fn finish(
    model: &Model,
    bd: &BandedData,
    state: &State,
    ws: &mut Workspace,
) -> Option<(usize, bool)> {
    let np = ws.cv.len();
    let nd = model.droppers.len();
    let w = 1.0 + model.coef.alpha;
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
    let (it, settled) = crate::step::active_set::active_set_iterations(model, ws, w, gram)?;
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
    let src = [&state.q[..n], &state.qd[..n], &state.qdd[..n]];
    let out = [&mut ws.z[..n], &mut ws.v_new[..n], &mut ws.a_new[..n]];
    update_part(model, bd, limit, model.n_cat, src, out)
}

/// [`update`] on a range of rows (equal-length slices `src = [q, v, a]`, `out = [z, v', a']`)
/// whose first `nc` rows are catenary rows and the rest pantograph rows.
pub(crate) fn update_part(
    model: &Model,
    bd: &BandedData,
    limit: f64,
    nc: usize,
    src: [&[f64]; 3],
    out: [&mut [f64]; 3],
) -> bool {
    let args = UpdateArgs {
        c: model.coef,
        yc: bd.y_coef,
        nc,
        limit,
    };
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
