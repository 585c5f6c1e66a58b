//! Solving a compiled problem with Clarabel: settings, typed status, solution and point.
//!
//! A decision vector ([`Point`]) is returned only when Clarabel reports `Solved`; every other
//! outcome (infeasible, almost solved, numerical trouble, iteration limit) is a status without a
//! point, so no gain can ever be read off an infeasible or inaccurate solve.

use crate::compile::{ConicProblem, Margin};
use crate::error::LmiError;
use crate::expr::Expr;
use crate::problem::{Problem, Strictness, VarKind, Variable};
use clarabel::solver::SolverStatus;
use nalgebra::{DMatrix, SymmetricEigen};

/// Clarabel settings exposed by dpcs-lmi (the rest keep Clarabel's defaults).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolveSettings {
    /// Maximum interior-point iterations; default 200; ≥ 1.
    pub max_iter: u32,
    /// Absolute duality-gap tolerance; default 1e-10; > 0.
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance; default 1e-10; > 0.
    pub tol_gap_rel: f64,
    /// Primal/dual feasibility tolerance; default 1e-10; > 0.
    pub tol_feas: f64,
    /// Wall-clock limit per solve \[s\]; default ∞.
    pub time_limit: f64,
    /// Print Clarabel's iteration log; default false.
    pub verbose: bool,
    /// Clarabel's chordal decomposition of PSD cones; default true.
    pub chordal_decomposition: bool,
    /// Threads of Clarabel's sparse LDL factorisation (faer); default 1; 0 = all cores.
    /// The KKT systems of the synthesis LMIs are small: threading them cost more than it saved
    /// (II at fixed ε: 7.8 s on the default thread pool, 5.6 s on one thread, 2 cores).
    pub threads: u32,
}

impl Default for SolveSettings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            tol_feas: 1e-8,
            time_limit: f64::INFINITY,
            verbose: false,
            chordal_decomposition: true,
            threads: 1,
        }
    }
}

/// Outcome of one solve (Clarabel's status, typed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum SolveStatus {
    /// Converged to the requested accuracy; a point is available.
    Solved,
    /// Converged to a reduced accuracy; no point is handed out.
    AlmostSolved,
    /// Certificate of primal infeasibility.
    PrimalInfeasible,
    /// Certificate of dual infeasibility (primal unbounded).
    DualInfeasible,
    /// Infeasibility certificate at reduced accuracy.
    AlmostPrimalInfeasible,
    /// Dual infeasibility certificate at reduced accuracy.
    AlmostDualInfeasible,
    /// Iteration limit reached.
    MaxIterations,
    /// Time limit reached.
    MaxTime,
    /// Numerical failure (e.g. a singular KKT system).
    NumericalError,
    /// No further progress possible.
    InsufficientProgress,
    /// Anything else (not started, stopped by a callback).
    Other,
}

impl SolveStatus {
    pub(crate) fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => Self::Solved,
            SolverStatus::AlmostSolved => Self::AlmostSolved,
            SolverStatus::PrimalInfeasible => Self::PrimalInfeasible,
            SolverStatus::DualInfeasible => Self::DualInfeasible,
            SolverStatus::AlmostPrimalInfeasible => Self::AlmostPrimalInfeasible,
            SolverStatus::AlmostDualInfeasible => Self::AlmostDualInfeasible,
            SolverStatus::MaxIterations => Self::MaxIterations,
            SolverStatus::MaxTime => Self::MaxTime,
            SolverStatus::NumericalError => Self::NumericalError,
            SolverStatus::InsufficientProgress => Self::InsufficientProgress,
            _ => Self::Other,
        }
    }

    /// `true` for a certified infeasibility (exact or almost).
    pub fn is_infeasible(&self) -> bool {
        matches!(self, Self::PrimalInfeasible | Self::AlmostPrimalInfeasible)
    }
}

/// Solver statistics of one solve.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SolveStats {
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's own solve time (setup included) \[s\].
    pub solve_time_s: f64,
    /// Primal residual at exit.
    pub r_prim: f64,
    /// Dual residual at exit.
    pub r_dual: f64,
    /// Primal objective at exit.
    pub objective: f64,
}

/// A decision vector at which a problem was solved.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub(crate) owner: u64,
    /// The decision vector (problem variables only; the margin is in [`Solution::margin`]).
    pub x: Vec<f64>,
}

impl Point {
    /// The value of a variable as a matrix (symmetric ones filled on both triangles).
    pub fn value(&self, v: &Variable) -> Result<DMatrix<f64>, LmiError> {
        if v.owner != self.owner {
            return Err(LmiError::ForeignVariable {
                name: v.name.clone(),
            });
        }
        let x = &self.x[v.offset..v.offset + v.kind.len()];
        Ok(match v.kind {
            VarKind::Scalar => DMatrix::from_element(1, 1, x[0]),
            VarKind::Symmetric { n } => {
                let mut m = DMatrix::zeros(n, n);
                for j in 0..n {
                    for i in 0..=j {
                        let e = x[crate::svec::svec_index(i, j)];
                        m[(i, j)] = e;
                        m[(j, i)] = e;
                    }
                }
                m
            }
            VarKind::Full { rows, cols } => DMatrix::from_column_slice(rows, cols, x),
        })
    }

    /// The value of a scalar variable.
    pub fn scalar(&self, v: &Variable) -> Result<f64, LmiError> {
        Ok(self.value(v)?[(0, 0)])
    }

    /// Evaluates an expression of the same problem at this point.
    pub fn eval(&self, e: &Expr) -> Result<DMatrix<f64>, LmiError> {
        if e.owner.is_some_and(|o| o != self.owner) {
            return Err(LmiError::ForeignVariable {
                name: "expression".into(),
            });
        }
        Ok(e.eval_raw(&self.x))
    }
}

/// Result of [`Problem::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// What Clarabel reported.
    pub status: SolveStatus,
    /// The decision vector, present only when `status == Solved`.
    pub point: Option<Point>,
    /// The maximised margin `t*` (only with [`Margin::Maximise`] and a point).
    pub margin: Option<f64>,
    /// Clarabel's dual vector `z` of `A x + s = b` (present with the point): the optimal
    /// objective's sensitivity to the right-hand side is `∂(q'x*)/∂b = −z`.
    pub dual: Option<Vec<f64>>,
    /// Solver statistics.
    pub stats: SolveStats,
}

/// The largest eigenvalue of one LMI matrix `F` (normal form `F ⪯ 0`) at a point.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LmiCheck {
    /// Constraint name.
    pub name: String,
    /// Strict or not.
    pub strictness: Strictness,
    /// `λ_max(F)`; must be < 0 for strict and ≤ tolerance for non-strict constraints.
    pub max_eig: f64,
}

impl LmiCheck {
    /// `true` if the constraint holds: `λ_max < 0` (strict) or `λ_max ≤ nonstrict_tol`.
    pub fn holds(&self, nonstrict_tol: f64) -> bool {
        match self.strictness {
            Strictness::Strict => self.max_eig < 0.0,
            Strictness::NonStrict => self.max_eig <= nonstrict_tol,
        }
    }
}

/// Largest eigenvalue of a symmetric matrix (its symmetric part).
pub fn max_eigenvalue(m: &DMatrix<f64>) -> f64 {
    let s = (m + m.transpose()) * 0.5;
    SymmetricEigen::new(s)
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
}

impl Problem {
    /// Compiles and solves the problem.
    pub fn solve(&self, margin: Margin, settings: &SolveSettings) -> Result<Solution, LmiError> {
        let conic = self.compile(margin)?;
        self.solve_compiled(&conic, settings)
    }

    /// Solves already compiled data of this problem (one fresh Clarabel solver; see
    /// [`crate::SolverSession`] to solve the same data repeatedly after updates).
    pub fn solve_compiled(
        &self,
        conic: &ConicProblem,
        settings: &SolveSettings,
    ) -> Result<Solution, LmiError> {
        Ok(crate::SolverSession::new(self, conic, settings)?.solve())
    }

    /// `λ_max` of every LMI (in the normal form `F ⪯ 0`) at `point`.
    pub fn check_lmis(&self, point: &Point) -> Result<Vec<LmiCheck>, LmiError> {
        self.lmis
            .iter()
            .map(|l| {
                Ok(LmiCheck {
                    name: l.name.clone(),
                    strictness: l.strictness,
                    max_eig: max_eigenvalue(&point.eval(&l.f)?),
                })
            })
            .collect()
    }
}
