//! What a synthesis returns: the status, the gain and γ with the path that found them, and the
//! search's statistics and evaluations.

use super::spec::Controller;
use crate::solve::{LmiCheck, SolveStatus};
use nalgebra::DMatrix;

/// Which path of the γ search produced a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GammaPath {
    /// Direct minimisation, certified at `γ_direct·(1 + rel_tol)` by one fixed-γ solve.
    Direct,
    /// Direct minimisation whose γ failed certification at `1 + rel_tol` but passed at a wider
    /// margin; bisection between the two.
    DirectThenBisection,
    /// The bisection search ([`GammaMethod::Bisection`](super::GammaMethod::Bisection), or the fallback of the direct one).
    Bisection,
}

/// Overall outcome of a synthesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum SynthesisStatus {
    /// A certified gain was found (γ, K present).
    Feasible,
    /// Every evaluation at `gamma_max` was solved with a non-positive margin: no gain exists for
    /// these LMIs (at the ε values tried).
    Infeasible,
    /// No certificate, and at least one solve failed (numerical trouble): nothing is proven.
    Unknown,
}

/// Counters over every solve of a synthesis.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SearchStats {
    /// SDP solves.
    pub solves: usize,
    /// Of which direct γ² minimisations.
    pub direct: usize,
    /// Clarabel set-ups (problem data handed over, KKT analysed).
    pub setups: usize,
    /// Solves after an in-place update of `b` (no new set-up).
    pub updates: usize,
    /// Solves with a certified feasible point.
    pub feasible: usize,
    /// Solves proving infeasibility at their γ (Solved, t* ≤ 0).
    pub infeasible: usize,
    /// Solves that failed or whose point failed the eigenvalue check.
    pub unknown: usize,
    /// Of `solves`, those of bisection-path ε trials run concurrently (`threads` > 1) after a
    /// trial that improved on the best γ: the sequential search would not have made them, their
    /// outcome is not used and they are not in [`Synthesis::evaluations`]; 0 with one thread.
    pub discarded: usize,
    /// Interior-point iterations, summed.
    pub iterations: u64,
    /// Clarabel time, summed over every solve \[s\]; with ε trials on several threads it can
    /// exceed `wall_time_s`.
    pub solver_time_s: f64,
    /// Wall time of the whole synthesis (modelling + solves + checks) \[s\].
    pub wall_time_s: f64,
}

/// Result of [`synthesise`](super::synthesise). `gain` and `gamma` are present only when `status == Feasible`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Synthesis {
    /// Outcome.
    pub status: SynthesisStatus,
    /// Which controller.
    pub controller: Controller,
    /// Certified L2 gain in physical units (`γs / sw`).
    pub gamma: Option<f64>,
    /// Certified γ of the scaled LMI.
    pub gamma_scaled: Option<f64>,
    /// State-feedback gain `u = K x` in physical units (nu × n).
    pub gain: Option<DMatrix<f64>>,
    /// The ε of the certificate (Controllers II, III; LMI time unit).
    pub eps: Option<f64>,
    /// The margin t* of the certificate (bisection) or the fixed margin (direct).
    pub margin: Option<f64>,
    /// `λ_max` of every LMI (normal form `F ⪯ 0`) at the certificate.
    pub lmi_checks: Vec<LmiCheck>,
    /// Guaranteed disturbance energy `∫ w'w dt ≤ T0 sw² ρ / γs²` for the force bound (physical).
    pub energy_bound: Option<f64>,
    /// `(ε, γ(ε) or None)` for every ε evaluated, in order (γ physical). On the direct path the
    /// direct-minimisation γ (uncertified; None = the solve failed); on the bisection path the
    /// certified γ (None = not below the best).
    pub eps_trace: Vec<(f64, Option<f64>)>,
    /// Every fixed-γ solve, in the order of the sequential search (for diagnostics); the
    /// discarded concurrent ones ([`SearchStats::discarded`]) are counted in `stats` only.
    pub evaluations: Vec<Evaluation>,
    /// Counters.
    pub stats: SearchStats,
    /// Which path of the γ search produced the certificate (`None` without one).
    pub path: Option<GammaPath>,
}

/// One fixed-γ margin-maximisation solve of the search.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Evaluation {
    /// γ tried (physical units).
    pub gamma: f64,
    /// ε used.
    pub eps: f64,
    /// Clarabel's status.
    pub status: SolveStatus,
    /// Maximised margin t* (when solved).
    pub margin: Option<f64>,
    /// The verdict drawn from it.
    pub verdict: SynthesisStatus,
}
