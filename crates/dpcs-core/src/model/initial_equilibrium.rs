//! The static initial condition: catenary and pantographs in contact at their start positions,
//! under static lift and aerodynamic uplift, with tension-only droppers.
//!
//! Solves `(K + Σ_active k̃ⱼ vⱼvⱼᵀ) q = F − Σ_active hⱼ vⱼ` and iterates on the active set
//! (contact closed where the penetration is positive, dropper slack where its tension would be
//! negative) until it no longer changes, refactoring the full-pattern stiffness each time
//! (symbolic analysis once). A handful of iterations: this runs once per model.

use crate::linalg::sparse_cholesky::{Cholesky, FactorError, SymPattern};
use crate::model::contact::ContactVector;
use crate::model::dropper::DropperVec;
use crate::model::error::{BuildError, BuiltMatrix};
use crate::model::place::Place;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::Mat;

const MAX_ITERATIONS: usize = 100;

/// What the static problem needs of a model: the stiffness on its full pattern, the contacts at
/// the start positions, the droppers and the pantographs' static forces.
pub(crate) struct StaticProblem<'a> {
    /// The symmetric pattern of `k_full`.
    pub pattern: &'a SymPattern,
    /// Stiffness values on `pattern` (all droppers taut, no contact).
    pub k_full: &'a [f64],
    /// Penalty contact stiffness [N/m].
    pub contact_stiffness: f64,
    /// Contact vector of each pantograph at its start position.
    pub contacts: Vec<ContactVector>,
    /// Every dropper.
    pub droppers: &'a [DropperVec],
    /// Static force on each stage of each pantograph [N] (lift and aerodynamic uplift).
    pub panto_force: &'a [Vec<f64>],
    /// First DOF of each pantograph.
    pub panto_first: &'a [usize],
    /// What each DOF is (for errors).
    pub dof_place: &'a [Place],
}

/// Static displacement of the pantographs pressing on the catenary at their start positions.
pub(crate) fn static_equilibrium(problem: &StaticProblem<'_>) -> Result<Vec<f64>, BuildError> {
    let StaticProblem {
        pattern: pat,
        k_full,
        contact_stiffness: kc,
        ref contacts,
        droppers,
        panto_force,
        panto_first,
        dof_place,
    } = *problem;
    let n = pat.n();
    let mut active = vec![true; contacts.len()];
    let mut slack = vec![false; droppers.len()];
    let mut values = k_full.to_vec();
    let mut factor: Option<Cholesky> = None;
    let mut rhs = Mat::<f64>::zeros(n, 1);
    let mut ent = [(0usize, 0.0f64); 5];
    let fail = |e: FactorError| e.in_build(BuiltMatrix::StaticStiffness, dof_place);
    for _ in 0..MAX_ITERATIONS {
        values.copy_from_slice(k_full);
        let b = rhs.col_as_slice_mut(0);
        b.fill(0.0);
        for (p, f) in panto_force.iter().enumerate() {
            for (s, fs) in f.iter().enumerate() {
                b[panto_first[p] + s] += fs;
            }
        }
        for (c, _) in contacts.iter().zip(&active).filter(|(_, a)| **a) {
            let m = c.entries(&mut ent);
            pat.add_rank_one(kc, &ent[..m], &mut values);
            c.axpy(-kc * c.offset, b);
        }
        for (d, _) in droppers.iter().zip(&slack).filter(|(_, s)| **s) {
            let (e, m) = d.entries();
            pat.add_rank_one(-d.stiffness, &e[..m], &mut values);
            d.axpy(d.pretension, b);
        }
        match factor.as_mut() {
            None => factor = Some(Cholesky::new(pat, &values).map_err(fail)?),
            Some(f) => {
                let mut buf = MemBuffer::new(f.refactor_scratch());
                f.refactor(pat, &values, MemStack::new(&mut buf))
                    .map_err(fail)?;
            }
        }
        let f = factor.as_ref().ok_or_else(|| fail(FactorError::Symbolic))?;
        let mut buf = MemBuffer::new(f.solve_scratch(1));
        f.solve_in_place(rhs.as_mut(), MemStack::new(&mut buf));
        let q = rhs.col_as_slice(0);
        let mut changed = false;
        for (c, a) in contacts.iter().zip(active.iter_mut()) {
            let now = c.penetration(q) > 0.0;
            changed |= now != *a;
            *a = now;
        }
        for (d, s) in droppers.iter().zip(slack.iter_mut()) {
            let now = d.pretension + d.stiffness * d.dot(q) <= 0.0;
            changed |= now != *s;
            *s = now;
        }
        if !changed {
            return Ok(q.to_vec());
        }
    }
    Err(BuildError::StaticsNotSettled {
        iterations: MAX_ITERATIONS,
    })
}
