//! One compiled problem held in one Clarabel solver and solved many times after in-place updates
//! of its right-hand side `b` (compile once, solve many).
//!
//! Clarabel keeps its equilibration and the symbolic factorisation of the KKT matrix across
//! [`SolverSession::solve`] calls; an update of `b` only rescales the new values. Clarabel refuses
//! data updates when its chordal decomposition (or presolve) has changed the problem's structure;
//! [`SolverSession::update_b`] then returns [`LmiError::UpdateRefused`] and the caller rebuilds.
//!
//! ```
//! use dpcs_lmi::{Expr, Margin, Problem, Sense, SolveSettings, SolverSession};
//! // min x s.t. x ≥ c: the optimum follows c through updates of b.
//! let mut p = Problem::new();
//! let x = p.scalar("x");
//! p.scalar_constraint("x >= c", &(x.expr() - Expr::scalar(1.0)), Sense::GreaterEqual).unwrap();
//! p.minimise(&x.expr()).unwrap();
//! let conic = p.compile(Margin::Fixed(0.0)).unwrap();
//! let mut s = SolverSession::new(&p, &conic, &SolveSettings::default()).unwrap();
//! assert!((s.solve().point.unwrap().x[0] - 1.0).abs() < 1e-7);
//! // Clarabel's form of the row "x − c ≥ 0" is  −x + s = −c,  s ≥ 0:  b = [−c].
//! s.update_b(&[-3.0]).unwrap();
//! assert!((s.solve().point.unwrap().x[0] - 3.0).abs() < 1e-7);
//! ```

use crate::compile::ConicProblem;
use crate::error::LmiError;
use crate::problem::Problem;
use crate::solve::{Point, Solution, SolveSettings, SolveStats, SolveStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
};

extern "C" {
    /// OpenBLAS's thread count (the system OpenBLAS that `build.rs` links).
    fn openblas_set_num_threads(num_threads: std::os::raw::c_int);
}

static BLAS_THREADS: std::sync::Once = std::sync::Once::new();

/// Puts OpenBLAS on one thread once per process, unless `OPENBLAS_NUM_THREADS` says otherwise.
///
/// The PSD cones hand OpenBLAS eigendecompositions of matrices of order ≤ ~100, where its
/// threads only spin: on 2 shared cores (load ≈ 6) Controller II's design took 466 s with the
/// default thread pool and 13 s with one thread.
fn single_threaded_blas() {
    BLAS_THREADS.call_once(|| {
        if std::env::var_os("OPENBLAS_NUM_THREADS").is_none() {
            // SAFETY: a plain setter of OpenBLAS's global thread count; no memory is passed.
            unsafe { openblas_set_num_threads(1) }
        }
    });
}

/// Clarabel's settings from ours.
pub(crate) fn clarabel_settings(s: &SolveSettings) -> Result<DefaultSettings<f64>, LmiError> {
    DefaultSettingsBuilder::default()
        .verbose(s.verbose)
        .max_iter(s.max_iter)
        .tol_gap_abs(s.tol_gap_abs)
        .tol_gap_rel(s.tol_gap_rel)
        .tol_feas(s.tol_feas)
        .time_limit(s.time_limit)
        .chordal_decomposition_enable(s.chordal_decomposition)
        .max_threads(s.threads)
        .build()
        .map_err(|e| LmiError::Solver(e.to_string()))
}

/// A Clarabel solver set up once for one [`ConicProblem`] of one [`Problem`].
pub struct SolverSession {
    solver: DefaultSolver<f64>,
    owner: u64,
    n_dec: usize,
    margin_index: Option<usize>,
    m: usize,
}

impl std::fmt::Debug for SolverSession {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolverSession")
            .field("rows", &self.m)
            .field("decision_variables", &self.n_dec)
            .field("updatable", &self.can_update())
            .finish()
    }
}

impl SolverSession {
    /// Sets up Clarabel for `conic`, the compiled data of `problem`.
    pub fn new(
        problem: &Problem,
        conic: &ConicProblem,
        settings: &SolveSettings,
    ) -> Result<Self, LmiError> {
        single_threaded_blas();
        let p = CscMatrix::zeros((conic.n, conic.n));
        let solver = DefaultSolver::new(
            &p,
            &conic.q,
            &conic.a,
            &conic.b,
            &conic.clarabel_cones,
            clarabel_settings(settings)?,
        )
        .map_err(|e| LmiError::Solver(e.to_string()))?;
        Ok(Self {
            solver,
            owner: problem.id,
            n_dec: problem.n_dec,
            margin_index: conic.margin_index,
            m: conic.m,
        })
    }

    /// `true` when Clarabel accepts in-place data updates for this problem (no chordal
    /// decomposition or presolve changed its structure).
    pub fn can_update(&self) -> bool {
        self.solver.is_data_update_allowed()
    }

    /// Replaces the right-hand side `b` (same length, same row order as the compiled data).
    ///
    /// Errors: [`LmiError::Shape`] for a wrong length or a non-finite entry,
    /// [`LmiError::UpdateRefused`] when Clarabel does not allow updates of this problem.
    pub fn update_b(&mut self, b: &[f64]) -> Result<(), LmiError> {
        if b.len() != self.m {
            return Err(LmiError::Shape {
                context: "session.b".into(),
                detail: format!("has {} entries, the problem has {} rows", b.len(), self.m),
            });
        }
        if let Some(i) = b.iter().position(|v| !v.is_finite()) {
            return Err(LmiError::NonFinite {
                argument: "session.b".into(),
                row: i,
                col: 0,
                value: b[i],
            });
        }
        self.solver
            .update_b(&b.to_vec())
            .map_err(|e| LmiError::UpdateRefused(e.to_string()))
    }

    /// Solves the current data; a point only when Clarabel reports `Solved` (see [`Solution`]).
    pub fn solve(&mut self) -> Solution {
        self.solver.solve();
        let sol = &self.solver.solution;
        let status = SolveStatus::from_clarabel(sol.status);
        let stats = SolveStats {
            iterations: sol.iterations,
            solve_time_s: sol.solve_time,
            r_prim: sol.r_prim,
            r_dual: sol.r_dual,
            objective: sol.obj_val,
        };
        let solved = sol.status == SolverStatus::Solved;
        let (point, margin, dual) = if solved && sol.x.iter().all(|v| v.is_finite()) {
            let point = Point {
                owner: self.owner,
                x: sol.x[..self.n_dec].to_vec(),
            };
            let dual = sol.z.iter().all(|v| v.is_finite()).then(|| sol.z.clone());
            (Some(point), self.margin_index.map(|t| sol.x[t]), dual)
        } else {
            (None, None, None)
        };
        Solution {
            status,
            point,
            margin,
            dual,
            stats,
        }
    }
}
