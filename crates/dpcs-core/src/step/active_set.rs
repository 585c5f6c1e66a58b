//! The active set of one step, shared by the low-rank solvers (sparse and banded): the candidates'
//! coefficients, the set update from the constraint values, and the iterations on the
//! capacitance system.

use crate::linalg::dense_solve;
use crate::model::state::Workspace;
use crate::model::Model;

/// `(k̃, h/k̃)` of candidate `i` (contacts first, then droppers, then collector terms).
#[inline]
pub(crate) fn candidate_coefs(model: &Model, ws: &Workspace, i: usize) -> (f64, f64) {
    let np = ws.cv.len();
    let nd = model.droppers.len();
    if i < np {
        (model.config.contact_stiffness, ws.cv[i].offset)
    } else if i < np + nd {
        let d = &model.droppers[i - np];
        (-d.stiffness, d.pretension / d.stiffness)
    } else {
        (
            ws.collector_beta[i - np - nd] / (1.0 + model.coef.alpha),
            0.0,
        )
    }
}

/// Updates `ws.in_set` from `ws.g`; returns whether anything changed.
pub(crate) fn update_set(model: &Model, ws: &mut Workspace) -> bool {
    let np = ws.cv.len();
    let mut changed = false;
    for i in 0..ws.g.len() {
        let now = if i < np {
            ws.g[i] + ws.cv[i].offset > 0.0
        } else {
            let d = &model.droppers[i - np];
            d.pretension + d.stiffness * ws.g[i] <= 0.0
        };
        changed |= now != ws.in_set[i];
        ws.in_set[i] = now;
    }
    changed
}

/// Low-rank (Woodbury) active-set solve; writes `q_{n+1}` into `ws.p`. `None` if the small
/// system is singular.
/// The active-set iteration shared by the sparse and the banded low-rank solves: with
/// `ws.vz = vᵢᵀz` and `gram(model, ws, i, j) = vᵢᵀA⁻¹vⱼ`, solves the capacitance system of the
/// current set, updates the gaps `ws.g` and the set until it settles or the iteration limit.
/// Returns `(iterations, settled)`, or `None` when the capacitance system is singular.
pub(crate) fn active_set_iterations(
    model: &Model,
    ws: &mut Workspace,
    w: f64,
    gram: impl Fn(&Model, &Workspace, usize, usize) -> f64,
) -> Option<(usize, bool)> {
    let max_it = model.config.max_active_set_iterations;
    let mut it = 0;
    let mut settled = false;
    while it < max_it {
        it += 1;
        ws.set.clear();
        for i in 0..ws.in_set.len() {
            if ws.in_set[i] {
                ws.set.push(i);
            }
        }
        let m = ws.set.len();
        for a in 0..m {
            let (kt, hk) = candidate_coefs(model, ws, ws.set[a]);
            for b in 0..m {
                ws.cap[a * m + b] = w * gram(model, ws, ws.set[a], ws.set[b]);
            }
            ws.cap[a * m + a] += 1.0 / kt;
            ws.phi[a] = ws.vz[ws.set[a]] + hk;
        }
        if !dense_solve::solve_in_place(&mut ws.cap[..m * m], m, &mut ws.phi[..m]) {
            return None;
        }
        for i in 0..ws.g.len() {
            let mut g = ws.vz[i];
            for b in 0..m {
                g -= w * gram(model, ws, i, ws.set[b]) * ws.phi[b];
            }
            ws.g[i] = g;
        }
        if !update_set(model, ws) {
            settled = true;
            break;
        }
    }
    Some((it, settled))
}
