//! The banded split step on two threads (`SimConfig::step_threads = 2`): the caller and the
//! workspace's helper thread ([`crate::linalg::fork_join`]) each take half of the passes that dominate
//! the step, and the rest stays on the caller.
//!
//! Four fork-joins per step:
//! 1. the mass product `M s` by rows, split at a seam near the middle of the catenary
//!    ([`crate::linalg::diag_band::DiagBand::is_seam`]), and the contact columns, one pantograph per
//!    thread;
//! 2. the split solve's block sweeps, blocks 0–1 here and 2–3 on the helper, two lanes each
//!    ([`crate::linalg::split_band`]); each writes its interface values;
//! 3. `t = H g_I` for each group's interface rows and the group's corrections;
//! 4. the fused update by rows.
//!
//! Between them the caller runs the small serial parts (pantograph loads, the active set).
//! Every row is computed by the same operations in the same order as on one thread, so the
//! two give the same state to the bit (tested in `tests/two_thread_step.rs`).

use crate::linalg::fork_join::Helper;
use crate::linalg::split_band::SplitLdl;
use crate::model::banded_system::BandedData;
use crate::model::state::{State, Workspace};
use crate::model::Model;
use crate::step::banded_step;

/// Pass 1: the catenary rows of the load (`M s`) and the contact columns, then the pantograph
/// rows on the caller.
pub(crate) fn load(
    model: &Model,
    bd: &BandedData,
    helper: &mut Helper,
    state: &State,
    ws: &mut Workspace,
) {
    let (nc, seam) = (model.n_cat, bd.mass_seam);
    let src = [&state.q[..], &state.qd[..], &state.qdd[..]];
    let (z0, z1) = ws.z[..nc].split_at_mut(seam);
    let half = ws.cv.len().div_ceil(2);
    let (c0, c1) = ws.contact_cols.split_at_mut(half);
    let cv = &ws.cv;
    helper.join(
        || {
            bd.mass.combined_matvec_rows(bd.s_coef, src, 0..seam, z0);
            banded_step::contact_columns(model, bd, cv, c0, 0);
        },
        || {
            bd.mass.combined_matvec_rows(bd.s_coef, src, seam..nc, z1);
            banded_step::contact_columns(model, bd, cv, c1, half);
        },
    );
    banded_step::load_pantographs(model, state, ws);
}

/// Passes 2 and 3: `ws.z ← A⁻¹ ws.z` by groups of blocks, then [`banded_step::finish`] on the
/// caller.
pub(crate) fn solve(
    model: &Model,
    bd: &BandedData,
    split: &SplitLdl,
    helper: &mut Helper,
    state: &State,
    ws: &mut Workspace,
) -> Option<(usize, bool)> {
    {
        let (x0, x1) = ws.z.split_at_mut(split.group_start());
        let [b0, b1] = &mut ws.pair_lanes;
        let (g0, g1) = ws.g_i.split_at_mut(split.interface_counts().0);
        helper.join(
            || split.pair_solve(0, x0, b0, g0),
            || split.pair_solve(1, x1, b1, g1),
        );
        let g_i = &ws.g_i;
        helper.join(
            || split.pair_correct(0, x0, g_i),
            || split.pair_correct(1, x1, g_i),
        );
    }
    banded_step::finish(model, bd, state, ws)
}

/// Pass 4: [`banded_step::update`] by rows (the pantograph rows with the second half).
pub(crate) fn update(
    model: &Model,
    bd: &BandedData,
    helper: &mut Helper,
    state: &State,
    ws: &mut Workspace,
    limit: f64,
) -> bool {
    let (n, nc) = (model.n_dof, model.n_cat);
    let cut = nc / 2;
    let (q0, q1) = state.q[..n].split_at(cut);
    let (v0, v1) = state.qd[..n].split_at(cut);
    let (a0, a1) = state.qdd[..n].split_at(cut);
    let (z0, z1) = ws.z[..n].split_at_mut(cut);
    let (vn0, vn1) = ws.v_new[..n].split_at_mut(cut);
    let (an0, an1) = ws.a_new[..n].split_at_mut(cut);
    let (bad0, bad1) = helper.join(
        || banded_step::update_part(model, bd, limit, cut, [q0, v0, a0], [z0, vn0, an0]),
        || banded_step::update_part(model, bd, limit, nc - cut, [q1, v1, a1], [z1, vn1, an1]),
    );
    bad0 || bad1
}
