//! One implicit time step: Newmark average acceleration or HHT-α, with unilateral penalty
//! contacts and tension-only droppers.
//!
//! With `w = 1 + α`, the HHT equation at `t_{n+1}` is
//! `M a_{n+1} + w (C v_{n+1} + K q_{n+1} + f(q_{n+1})) − α (C v_n + K q_n + f(q_n)) = w F_{n+1} − α F_n`,
//! where `f` collects the active rank-one terms `φⱼ vⱼ`, `φⱼ = k̃ⱼ vⱼᵀq + hⱼ`:
//! a closed contact (`k̃ = k_c`, `h = k_c c₀`, φ is the contact force) and a slack dropper
//! (`k̃ = −k_d`, `h = −P`: it removes the taut dropper's stiffness and pre-tension that `K`
//! contains). Substituting the Newmark relations gives `A q_{n+1} = b − w Σ_S φⱼ vⱼ` with the
//! constant `A = a₀M + w a₁C + wK`.
//!
//! **Low-rank path** (default): with `z = A⁻¹b` and `Wⱼ = A⁻¹vⱼ` (contacts: solved each step in the
//! same multi-column solve as `z`; droppers: precomputed), the active terms follow from the small
//! system `(diag(1/k̃) + w G_SS) φ_S = V_Sᵀ z + h_S/k̃` with `G = VᵀA⁻¹V`, and
//! `q_{n+1} = z − w Σ_S φⱼ Wⱼ`. Changing the active set costs only this small solve.
//! **Refactor path**: factorises `A + w Σ_S k̃ⱼ vⱼvⱼᵀ` on every active-set iteration.
//!
//! The active set starts from the previous step's and is updated (contact closed iff the
//! penetration is positive, dropper slack iff its tension would be negative) until it repeats.
//!
//! **Time-varying collectors** ([`crate::model::collector`]): the change of pantograph `p`'s (m1, c1, k1)
//! from its configured values adds `a₀ δm₁ e_h e_hᵀ + w (a₁ δc₁ + δk₁) d dᵀ` (at `t_{n+1}`) to
//! `A`, and the matching terms (`δm₁`, `δc₁` at `t_{n+1}`; `δc₁`, `δk₁` at `t_n` in the α part)
//! to `b`. The two rank-one terms per pantograph join the candidates as always-active members with
//! `k̃ = β/w`, `h = 0` (`A⁻¹e_h`, `A⁻¹d` precomputed), so the solve stays exact; the refactor path
//! adds them to the matrix it factorises.

mod active_set;
pub(crate) mod banded_step;
pub mod error;
pub mod simulation;
mod two_thread_step;

use crate::linalg::fork_join::Helper;
use crate::linalg::split_band::SplitLdl;
use crate::model::banded_system::BandedData;
use crate::model::config::ActiveSetSolver;
use crate::model::contact::contact_force;
use crate::model::state::{ContactPoint, State, Workspace};
use crate::model::{spring_entries, Model};
use crate::step::active_set::{active_set_iterations, candidate_coefs, update_set};
use crate::step::error::StepError;
use faer::dyn_stack::MemStack;

/// Advances `state` by one step of `model.dt()` with `actuator_forces[p]` \[N\] (upwards on the
/// last stage of pantograph `p`) applied at the end of the step. Allocation-free.
///
/// On error the state is left at the last completed step.
pub fn step(
    model: &Model,
    state: &mut State,
    ws: &mut Workspace,
    actuator_forces: &[f64],
) -> Result<(), StepError> {
    let np = model.n_pantographs();
    if actuator_forces.len() != np {
        return Err(StepError::ActuatorCount {
            expected: np,
            got: actuator_forces.len(),
        });
    }
    if let Some((p, &value)) = actuator_forces
        .iter()
        .enumerate()
        .find(|(_, f)| !f.is_finite())
    {
        return Err(StepError::ActuatorNotFinite {
            pantograph: p,
            value,
        });
    }
    let c = model.coef;
    let (al, w) = (c.alpha, 1.0 + c.alpha);
    let t1 = state.time + c.dt;
    let step_no = state.step + 1;
    let n = model.n_dof;

    ws.cv.clear();
    ws.cv_at.clear();
    for p in 0..np {
        let x = model.pantograph_x(p, t1);
        match model.contact_vector(p, x) {
            Some((v, e, s)) => {
                ws.cv.push(v);
                ws.cv_at.push((x, e, s));
            }
            None => {
                return Err(StepError::OffTheWire {
                    pantograph: p,
                    x,
                    time: t1,
                })
            }
        }
    }

    if model.collector_varies {
        for p in 0..np {
            ws.collector_next[p] =
                model
                    .collector_at(p, step_no)
                    .ok_or(StepError::CollectorScheduleEnded {
                        pantograph: p,
                        step: step_no,
                    })?;
        }
    }

    if let (Some(bd), ActiveSetSolver::LowRank) = (&model.banded, model.config.solver) {
        // The helper is out of the workspace during the step (its passes borrow the workspace)
        // and back before any return.
        let mut helper = ws.helper.take();
        let two = helper.as_mut().zip(bd.split.as_ref());
        let outcome = banded(model, bd, two, state, ws, actuator_forces, (t1, step_no));
        ws.helper = helper;
        let (iterations, settled) = outcome?;
        std::mem::swap(&mut state.q, &mut ws.z);
        std::mem::swap(&mut state.qd, &mut ws.v_new);
        std::mem::swap(&mut state.qdd, &mut ws.a_new);
        commit(
            model,
            state,
            ws,
            actuator_forces,
            (t1, step_no),
            (iterations, settled),
        );
        return Ok(());
    }

    // b = M p + C q + K r + forces + α f(q_n).
    for i in 0..n {
        let (u, v, a) = (state.q[i], state.qd[i], state.qdd[i]);
        ws.p[i] = c.a0 * u + c.a2 * v + c.a3 * a;
        ws.qc[i] = w * (c.a1 * u + c.b1 * v + c.b2 * a) + al * v;
        ws.r[i] = al * u;
    }
    model.pattern.sym_matvec3(
        [
            (&model.mass, &ws.p),
            (&model.damping, &ws.qc),
            (&model.stiffness, &ws.r),
        ],
        &mut ws.b,
    );
    complete_load(model, state, ws, actuator_forces, |ws| &mut ws.b);
    let (iterations, settled) = match model.config.solver {
        ActiveSetSolver::LowRank => low_rank(model, ws),
        ActiveSetSolver::Refactor => refactor(model, ws),
    }
    .ok_or(StepError::NotPositiveDefinite {
        step: step_no,
        time: t1,
    })?;

    // The new displacement is in ws.p; check it before committing.
    let limit = model.config.divergence_limit;
    if ws.p.iter().any(|u| !u.is_finite() || u.abs() > limit) {
        return Err(divergence(model, state, &ws.p, step_no, t1));
    }
    for i in 0..n {
        let (u, v, a) = (state.q[i], state.qd[i], state.qdd[i]);
        let du = ws.p[i] - u;
        state.qdd[i] = c.a0 * du - c.a2 * v - c.a3 * a;
        state.qd[i] = c.a1 * du - c.b1 * v - c.b2 * a;
        state.q[i] = ws.p[i];
    }
    commit(
        model,
        state,
        ws,
        actuator_forces,
        (t1, step_no),
        (iterations, settled),
    );
    Ok(())
}

/// The banded low-rank step up to the new `(q, v, a)` in `ws.z`, `ws.v_new`, `ws.a_new`, on one
/// thread or, with `two = Some((helper, split))`, on two ([`crate::step::two_thread_step`]).
/// Returns `(iterations, settled)`; `state` is not modified.
fn banded(
    model: &Model,
    bd: &BandedData,
    mut two: Option<(&mut Helper, &SplitLdl)>,
    state: &State,
    ws: &mut Workspace,
    actuator_forces: &[f64],
    (t1, step_no): (f64, u64),
) -> Result<(usize, bool), StepError> {
    match two.as_mut() {
        Some((h, _)) => two_thread_step::load(model, bd, h, state, ws),
        None => banded_step::load(model, bd, state, ws),
    }
    complete_load(model, state, ws, actuator_forces, |ws| &mut ws.z);
    let solved = match two.as_mut() {
        Some((h, split)) => two_thread_step::solve(model, bd, split, h, state, ws),
        None => banded_step::solve(model, bd, state, ws),
    };
    let (iterations, settled) = solved.ok_or(StepError::NotPositiveDefinite {
        step: step_no,
        time: t1,
    })?;
    let limit = model.config.divergence_limit;
    let diverged = match two.as_mut() {
        Some((h, _)) => two_thread_step::update(model, bd, h, state, ws, limit),
        None => banded_step::update(model, bd, state, ws, limit),
    };
    if diverged {
        return Err(divergence(model, state, &ws.z, step_no, t1));
    }
    Ok((iterations, settled))
}

/// Adds the pantograph, actuator, HHT-history and collector terms to the load vector `load(ws)`
/// and starts the active set from the previous step's.
fn complete_load(
    model: &Model,
    state: &State,
    ws: &mut Workspace,
    actuator_forces: &[f64],
    load: fn(&mut Workspace) -> &mut Vec<f64>,
) {
    // Taken out of the workspace: the collector terms read other workspace buffers.
    let mut b = std::mem::take(load(ws));
    add_loads(model, state, actuator_forces, &mut b);
    if model.collector_varies {
        collector_terms(model, state, ws, &mut b);
    }
    *load(ws) = b;
    initial_set(model, state, ws);
}

/// Pantograph forces, actuators and the HHT history of the active terms, added to `b`.
fn add_loads(model: &Model, state: &State, actuator_forces: &[f64], b: &mut [f64]) {
    let al = model.coef.alpha;
    let w = 1.0 + al;
    let np = model.n_pantographs();
    for p in 0..np {
        let first = model.panto_first[p];
        let f = &model.panto_force[p];
        for (k, fk) in f.iter().enumerate() {
            b[first + k] += fk;
        }
        b[first + f.len() - 1] += w * actuator_forces[p] - al * state.actuator[p];
    }
    if al != 0.0 {
        for p in 0..np {
            let cp = &state.contacts[p];
            if cp.force > 0.0 {
                if let Some((v, _, _)) = model.contact_vector(p, cp.x) {
                    v.axpy(al * cp.force, b);
                }
            }
        }
        for (d, &slack) in model.droppers.iter().zip(&state.dropper_slack) {
            if slack {
                let phi = -(d.pretension + d.stiffness * d.dot(&state.q));
                d.axpy(al * phi, b);
            }
        }
    }
}

/// The initial active set: the previous step's.
fn initial_set(model: &Model, state: &State, ws: &mut Workspace) {
    let np = model.n_pantographs();
    for p in 0..np {
        ws.in_set[p] = state.contacts[p].force > 0.0;
    }
    for (k, &slack) in state.dropper_slack.iter().enumerate() {
        ws.in_set[np + k] = slack;
    }
    let nd = model.droppers.len();
    for (c, &beta) in ws.collector_beta.iter().enumerate() {
        ws.in_set[np + nd + c] = beta != 0.0;
    }
}

/// The divergence error for the rejected displacement `q_new`: the first non-finite value (or,
/// if the inputs already were, the first non-finite input), else the largest.
fn divergence(model: &Model, state: &State, q_new: &[f64], step: u64, time: f64) -> StepError {
    let n = model.n_dof;
    let mut worst = (0usize, 0.0f64);
    for (i, &u) in q_new.iter().enumerate() {
        if !u.is_finite() {
            worst = (i, u);
            break;
        }
        if u.abs() > worst.1.abs() {
            worst = (i, u);
        }
    }
    if !worst.1.is_finite() {
        // The solve spreads a NaN over every DOF; a non-finite input points at the source.
        let source = (0..n).find(|&i| {
            !(state.q[i].is_finite() && state.qd[i].is_finite() && state.qdd[i].is_finite())
        });
        if let Some(i) = source {
            worst = (i, q_new[i]);
        }
    }
    StepError::Diverged {
        step,
        time,
        place: model.place(worst.0),
        value: worst.1,
        limit: model.config.divergence_limit,
    }
}

/// Everything derived from the new `q`: contacts, dropper states, inputs, time, diagnostics.
fn commit(
    model: &Model,
    state: &mut State,
    ws: &Workspace,
    actuator_forces: &[f64],
    (t1, step_no): (f64, u64),
    (iterations, settled): (usize, bool),
) {
    let kc = model.config.contact_stiffness;
    for p in 0..model.n_pantographs() {
        let (x, element, s) = ws.cv_at[p];
        let pen = ws.cv[p].penetration(&state.q);
        state.contacts[p] = ContactPoint {
            x,
            element,
            s,
            penetration: pen,
            force: contact_force(kc, pen),
        };
    }
    for (k, d) in model.droppers.iter().enumerate() {
        let g = d.dot(&state.q);
        state.dropper_tension[k] = d.tension(g);
        state.dropper_slack[k] = d.pretension + d.stiffness * g <= 0.0;
    }
    state.actuator.copy_from_slice(actuator_forces);
    state.collector.copy_from_slice(&ws.collector_next);
    state.time = t1;
    state.step = step_no;
    state.active_set_iterations = iterations;
    if !settled {
        state.unsettled_steps += 1;
    }
}

/// The collector corrections of the step: adds the terms to `b` and sets `ws.collector_beta`
/// (reads `p`, `q_c`, `r` on the pantograph rows from `ws`).
fn collector_terms(model: &Model, state: &State, ws: &mut Workspace, b: &mut [f64]) {
    let c = model.coef;
    let (al, w) = (c.alpha, 1.0 + c.alpha);
    for p in 0..model.n_pantographs() {
        let nom = model.collector_nominal[p];
        let (new, old) = (ws.collector_next[p], state.collector[p]);
        let dofs = model.collector_dofs[p];
        let h = dofs.0;
        // Mass at t_{n+1}: M p.
        b[h] += (new.mass - nom.mass) * ws.p[h];
        // Along d: C_{n+1} on the Newmark part of qc, C_n and K_n on the α part.
        let (e, m) = spring_entries(dofs);
        let e = &e[..m];
        let dot = |x: &[f64]| e.iter().map(|&(i, a)| a * x[i]).sum::<f64>();
        let dv = dot(&state.qd);
        let force = (new.damping - nom.damping) * (dot(&ws.qc) - al * dv)
            + (old.damping - nom.damping) * al * dv
            + (old.stiffness - nom.stiffness) * dot(&ws.r);
        for &(i, a) in e {
            b[i] += a * force;
        }
        ws.collector_beta[2 * p] = c.a0 * (new.mass - nom.mass);
        ws.collector_beta[2 * p + 1] =
            w * (c.a1 * (new.damping - nom.damping) + (new.stiffness - nom.stiffness));
    }
}

/// `vᵀx` for collector candidate `k` (pantograph `k / 2`; `e_h` for even `k`, `d` for odd).
#[inline]
fn collector_dot(model: &Model, k: usize, x: &[f64]) -> f64 {
    let (h, next) = model.collector_dofs[k / 2];
    match next {
        Some(j) if k % 2 == 1 => x[h] - x[j],
        _ => x[h],
    }
}

/// Entries of collector candidate `k`'s vector.
fn collector_entries(model: &Model, k: usize) -> ([(usize, f64); 2], usize) {
    let dofs = model.collector_dofs[k / 2];
    if k.is_multiple_of(2) {
        ([(dofs.0, 1.0), (dofs.0, 0.0)], 1)
    } else {
        spring_entries(dofs)
    }
}

/// `A⁻¹ v` of collector candidate `k`.
#[inline]
fn collector_col(model: &Model, k: usize) -> &[f64] {
    let n = model.n_dof;
    &model.collector_cols[k * n..(k + 1) * n]
}

/// `vᵢᵀ A⁻¹ vⱼ` for candidates `i`, `j`.
#[inline]
fn gram(model: &Model, ws: &Workspace, i: usize, j: usize) -> f64 {
    let np = ws.cv.len();
    let nd = model.droppers.len();
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    if j >= np + nd {
        // A collector term (j) with anything: precomputed, or v_jᵀ (A⁻¹ v_i) for a contact i
        // (its column is this step's).
        let k = j - np - nd;
        return if i < np {
            collector_dot(model, k, ws.rhs.col_as_slice(1 + i))
        } else {
            model.collector_gram[k * (nd + ws.collector_beta.len()) + (i - np)]
        };
    }
    match (i < np, j < np) {
        (true, true) => ws.cv[i].dot(ws.rhs.col_as_slice(1 + j)),
        (true, false) => model.droppers[j - np].dot(ws.rhs.col_as_slice(1 + i)),
        _ => model.dropper_gram[(i - np) * nd + (j - np)],
    }
}

fn low_rank(model: &Model, ws: &mut Workspace) -> Option<(usize, bool)> {
    let np = ws.cv.len();
    let n = model.n_dof;
    let w = 1.0 + model.coef.alpha;
    {
        let mut rhs = ws.rhs.as_mut();
        rhs.fill(0.0);
    }
    ws.rhs.col_as_slice_mut(0).copy_from_slice(&ws.b);
    for p in 0..np {
        let v = ws.cv[p];
        v.axpy(1.0, ws.rhs.col_as_slice_mut(1 + p));
    }
    model
        .factor
        .solve_in_place(ws.rhs.as_mut(), MemStack::new(&mut ws.buf));
    {
        let z = ws.rhs.col_as_slice(0);
        for p in 0..np {
            ws.vz[p] = ws.cv[p].dot(z);
        }
        for (k, d) in model.droppers.iter().enumerate() {
            ws.vz[np + k] = d.dot(z);
        }
        let nd = model.droppers.len();
        for k in 0..ws.collector_beta.len() {
            ws.vz[np + nd + k] = collector_dot(model, k, z);
        }
    }
    let (it, settled) = active_set_iterations(model, ws, w, gram)?;
    ws.p.copy_from_slice(ws.rhs.col_as_slice(0));
    for b in 0..ws.set.len() {
        let j = ws.set[b];
        let f = w * ws.phi[b];
        let nd = model.droppers.len();
        let col = if j < np {
            ws.rhs.col_as_slice(1 + j)
        } else if j < np + nd {
            &model.dropper_cols[(j - np) * n..(j - np + 1) * n]
        } else {
            collector_col(model, j - np - nd)
        };
        for i in 0..n {
            ws.p[i] -= f * col[i];
        }
    }
    Some((it, settled))
}

/// Refactoring active-set solve; writes `q_{n+1}` into `ws.p`. `None` if a factorisation fails.
fn refactor(model: &Model, ws: &mut Workspace) -> Option<(usize, bool)> {
    let np = ws.cv.len();
    let w = 1.0 + model.coef.alpha;
    let pat = &model.full_pattern;
    let max_it = model.config.max_active_set_iterations;
    let mut ent = [(0usize, 0.0f64); 5];
    let mut it = 0;
    let mut settled = false;
    while it < max_it {
        it += 1;
        ws.full_values.copy_from_slice(&model.full_effective);
        ws.p.copy_from_slice(&ws.b);
        for i in 0..ws.in_set.len() {
            if !ws.in_set[i] {
                continue;
            }
            let (kt, hk) = candidate_coefs(model, ws, i);
            if i < np {
                let v = ws.cv[i];
                let m = v.entries(&mut ent);
                pat.add_rank_one(w * kt, &ent[..m], &mut ws.full_values);
                v.axpy(-w * kt * hk, &mut ws.p);
            } else if i >= np + model.droppers.len() {
                let (e, m) = collector_entries(model, i - np - model.droppers.len());
                pat.add_rank_one(w * kt, &e[..m], &mut ws.full_values);
            } else {
                let d = model.droppers[i - np];
                let (e, m) = d.entries();
                pat.add_rank_one(w * kt, &e[..m], &mut ws.full_values);
                d.axpy(-w * kt * hk, &mut ws.p);
            }
        }
        let f = ws.full_factor.as_mut()?;
        f.refactor(pat, &ws.full_values, MemStack::new(&mut ws.buf))
            .ok()?;
        {
            ws.rhs.col_as_slice_mut(0).copy_from_slice(&ws.p);
            let col = ws.rhs.as_mut().subcols_mut(0, 1);
            f.solve_in_place(col, MemStack::new(&mut ws.buf));
        }
        ws.p.copy_from_slice(ws.rhs.col_as_slice(0));
        for i in 0..np {
            ws.g[i] = ws.cv[i].dot(&ws.p);
        }
        for (k, d) in model.droppers.iter().enumerate() {
            ws.g[np + k] = d.dot(&ws.p);
        }
        if !update_set(model, ws) {
            settled = true;
            break;
        }
    }
    Some((it, settled))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::passage::train_on_catenary;
    use crate::catenary::CatenaryParams;
    use crate::model::collector::{CollectorBox, CollectorParams, CollectorSchedule};
    use crate::model::config::{ActiveSetSolver, SimConfig};
    use crate::pantograph::PantographParams;

    /// Two SSS400+ 150 m apart on a 10-span Wuhan–Guangzhou catenary, both collectors redrawn
    /// every step in the seed's ±5 % box (seeds 0 and 1).
    fn redrawn_pair(solver: ActiveSetSolver) -> SimConfig {
        let mut params = CatenaryParams::wuhan_guangzhou();
        params.n_spans = 10;
        let cat = params.build().expect("preset builds");
        let sss = PantographParams::sss400plus();
        let (mut cfg, _) =
            train_on_catenary(&cat, &sss, &[0.0, 150.0], 2, 300.0).expect("valid passage");
        cfg.solver = solver;
        let bounds = CollectorBox::relative(&sss, 0.05).expect("box");
        cfg.collector_variation = (0..2)
            .map(|seed| Some(CollectorSchedule::Uniform { bounds, seed }))
            .collect();
        cfg
    }

    /// A collector redraw the step cannot factorise — the trailing head's mass drawn at −50×
    /// nominal from step 51, which validation rules out for any input (mass > 0) and which here
    /// stands in for a corrupted draw — stops that step with `NotPositiveDefinite` naming the
    /// step and time, leaves the state as it was after step 50, and once the draw is good again
    /// the run continues bit-identically to one that never saw the fault (nothing of the failed
    /// factorisation survives in the workspace). The refactoring active-set solver (a sparse
    /// Cholesky per iteration): the low-rank one solves the capacitance system by LU and does
    /// not test definiteness, so it steps through this draw (unreachable from valid input).
    #[test]
    fn an_unfactorisable_collector_redraw_stops_its_step_and_leaves_the_state() {
        let solver = ActiveSetSolver::Refactor;
        let cfg = redrawn_pair(solver);
        let good = cfg.collector_variation[1].clone();
        let mut model = Model::build(&cfg).expect("model builds");
        let (mut state, mut ws) = (State::new(&model), Workspace::new(&model));
        let (mut twin, mut twin_ws) = (State::new(&model), Workspace::new(&model));
        for _ in 0..50 {
            step(&model, &mut state, &mut ws, &[0.0, 0.0]).expect("good step");
            step(&model, &mut twin, &mut twin_ws, &[0.0, 0.0]).expect("good step");
        }
        let mut values: Vec<CollectorParams> = (0..=50)
            .map(|k| model.collector_at(1, k).expect("drawn"))
            .collect();
        let nominal = model.collector_nominal[1];
        values.push(CollectorParams {
            mass: -50.0 * nominal.mass,
            ..nominal
        });
        model.config.collector_variation[1] = Some(CollectorSchedule::Sequence { values });
        let before = state.clone();
        let err = step(&model, &mut state, &mut ws, &[0.0, 0.0]).expect_err("bad draw");
        let dt = model.coef.dt;
        assert!(
            matches!(err, StepError::NotPositiveDefinite { step: 51, time }
                if (time - 51.0 * dt).abs() < 1e-12),
            "{solver:?}: {err}"
        );
        assert_eq!(
            state, before,
            "{solver:?}: the failed step changed the state"
        );
        assert!(err.to_string().contains("step 51"), "{err}");

        model.config.collector_variation[1] = good;
        for _ in 0..20 {
            step(&model, &mut state, &mut ws, &[0.0, 0.0]).expect("good again");
            step(&model, &mut twin, &mut twin_ws, &[0.0, 0.0]).expect("twin");
        }
        assert_eq!(state, twin, "{solver:?}: the fault left a trace");
    }
}
