//! Robust H∞ state-feedback synthesis for polytopic plants with an input delay and |u| ≤ u_max.
//!
//! ```no_run
//! use dpcs_lmi::synth::{synthesise, Controller, ForceLimit, PolytopicPlant, SynthesisSettings};
//! # fn plant() -> PolytopicPlant { unimplemented!() }
//! let plant: PolytopicPlant = plant();
//! let force = ForceLimit { u_max: vec![100.0], rho: 1e3 };
//! let s = synthesise(&plant, Controller::IntervalDelay { h1: 0.0, h2: 0.03 }, Some(&force),
//!                    &SynthesisSettings::default()).unwrap();
//! if let (Some(k), Some(gamma)) = (&s.gain, s.gamma) { println!("K = {k}, γ = {gamma}"); }
//! ```
//!
//! * Controller I ([`Controller::NoDelay`]): §B.2, X symmetric, `K = Y X⁻¹`.
//! * Controller II ([`Controller::ConstantDelay`]): §C.2, descriptor + Jensen, `P3 = ε P2`.
//! * Controller III ([`Controller::IntervalDelay`]): §D.4 for `h1 = 0`, §D.3 for `h1 > 0`, with the
//!   reciprocally convex coupling and the force bound.
//! * [`DelayBound::Wirtinger`] replaces Jensen's inequality in II and III by the Wirtinger-based
//!   one with a state-integral-augmented functional (derivation in the `wirtinger` module source):
//!   less conservative, never worse at a fixed ε, larger LMIs.
//! * [`certify`] runs the same γ search for a given gain (analysis: `Y = K X`).
//!
//! γ is minimised by geometric bisection over margin-maximisation problems at fixed γ (errata 3):
//! a γ is *feasible* only when Clarabel reports `Solved`, the margin `t*` is positive and every
//! LMI passes an eigenvalue check at the returned point; a failed solve counts as unknown, never
//! as a proof of infeasibility. The reported γ is always one with such a certificate.

mod lmis;
mod plant;
mod verify;
mod wirtinger;

pub use plant::{PolytopicPlant, Scaling};
pub use verify::{verify, FrequencyPeak, Verification, VerifySettings};

use crate::error::{require_positive, LmiError};
use crate::solve::{LmiCheck, SolveSettings, SolveStatus};
use crate::Margin;
use lmis::{build, BuildSpec, Built, ForceBound, GammaSpec, Structure};
use nalgebra::DMatrix;
use std::time::Instant;

/// The controller to design; delays in seconds (physical time).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Controller {
    /// Controller I: no input delay (§B.2).
    NoDelay,
    /// Controller II: known constant input delay `h` [s] (§C.2); h > 0.
    ConstantDelay {
        /// Delay [s].
        h: f64,
    },
    /// Controller III: unknown, non-differentiable delay `τ(t) ∈ [h1, h2]` [s] (§D.3/§D.4).
    IntervalDelay {
        /// Lower bound [s]; ≥ 0 (0 uses Fridman's [0, h] form).
        h1: f64,
        /// Upper bound [s]; ≥ h1 and > 0.
        h2: f64,
    },
}

impl Controller {
    /// `"I"`, `"II"` or `"III"`.
    pub fn label(&self) -> &'static str {
        match self {
            Controller::NoDelay => "I",
            Controller::ConstantDelay { .. } => "II",
            Controller::IntervalDelay { .. } => "III",
        }
    }

    /// The delay range `[h1, h2]` covered by the design [s].
    pub fn delay_range(&self) -> [f64; 2] {
        match *self {
            Controller::NoDelay => [0.0, 0.0],
            Controller::ConstantDelay { h } => [h, h],
            Controller::IntervalDelay { h1, h2 } => [h1, h2],
        }
    }

    fn validate(&self) -> Result<(), LmiError> {
        match *self {
            Controller::NoDelay => Ok(()),
            Controller::ConstantDelay { h } => require_positive("delay.h", h),
            Controller::IntervalDelay { h1, h2 } => {
                if !(h1.is_finite() && h1 >= 0.0) {
                    return Err(LmiError::OutOfRange {
                        argument: "delay.h1".into(),
                        value: h1,
                        expected: "finite and ≥ 0".into(),
                    });
                }
                require_positive("delay.h2", h2)?;
                if h2 < h1 {
                    return Err(LmiError::OutOfRange {
                        argument: "delay.h2".into(),
                        value: h2,
                        expected: format!("≥ delay.h1 = {h1}"),
                    });
                }
                Ok(())
            }
        }
    }
}

/// The control-force bound `|u_i(t)| ≤ u_max[i]` for `‖w‖₂² ≤ ρ/γ²` (energy-to-peak, §B.2).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ForceLimit {
    /// Bound per input, physical units (e.g. N); each > 0; one entry per input.
    pub u_max: Vec<f64>,
    /// ρ, the bound on the Lyapunov function `V ≤ ρ` in the LMI's (scaled) units; > 0.
    /// The guaranteed disturbance energy is reported as [`Synthesis::energy_bound`].
    pub rho: f64,
}

/// How the descriptor tuning scalar ε of Controllers II and III is chosen.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum EpsSearch {
    /// One fixed value (> 0).
    Fixed(f64),
    /// Try every grid value (> 0, in the LMI's time unit), then refine around the best one by
    /// `refine` steps of a local search in log ε with halving step.
    Grid {
        /// Grid values.
        values: Vec<f64>,
        /// Refinement steps.
        refine: usize,
    },
}

/// The integral inequality that bounds `−h ∫ ẋ'Rẋ` in the delay LMIs of Controllers II and III.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DelayBound {
    /// Jensen's inequality with `V = x'Px + …` (§C.2, §D.3, §D.4).
    #[default]
    Jensen,
    /// The Wirtinger-based inequality (Seuret & Gouaisbaut 2013) with the functional augmented by
    /// the integrals of the state: contains Jensen as a special case, about 1.2–1.4× more LMI rows,
    /// two LMIs per vertex for III (τ at both ends of its interval). These larger SDPs end
    /// `AlmostSolved` more often at Clarabel's 1e-8 tolerances, so a fixed-γ solve without a
    /// verdict is retried once with the gap and feasibility tolerances relaxed to 1e-7; a
    /// certificate still needs a positive margin and every LMI passing the eigenvalue check.
    Wirtinger,
}

/// Solver tolerance of the one retry of an undecided Wirtinger solve.
const WIRTINGER_RETRY_TOL: f64 = 1e-7;

/// How γ is minimised at a fixed ε.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GammaMethod {
    /// Bisection over margin-maximisation problems at fixed γ (robust; errata 3).
    Bisection,
    /// Minimise γ² directly; accept the point only when Clarabel reports `Solved` and every LMI
    /// passes the eigenvalue check; otherwise fall back to bisection.
    DirectThenBisection,
}

/// Settings of [`synthesise`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SynthesisSettings {
    /// Scaling of the plant before the LMIs are built (§A.6); default identity.
    pub scaling: Scaling,
    /// ε choice for Controllers II and III; default grid {0.03, 0.1, 0.3, 1, 3, 10} + 4 refinements.
    pub eps: EpsSearch,
    /// γ minimisation method; default bisection.
    pub method: GammaMethod,
    /// Integral inequality of the delay LMIs (II, III); default Jensen.
    pub delay_bound: DelayBound,
    /// Largest γ tried (physical units); default 1e4; > gamma_min.
    pub gamma_max: f64,
    /// Smallest γ considered (physical units); default 1e-4; > 0 (raised to σ_max(D11) if lower).
    pub gamma_min: f64,
    /// Relative γ accuracy of the bisection; default 1e-5; (0, 1).
    pub rel_tol: f64,
    /// Relative γ accuracy while scanning ε (the best ε is then refined to `rel_tol`);
    /// default 1e-4; (0, 1).
    pub search_tol: f64,
    /// Cap on the maximised margin t; default 1e-2; > 0.
    pub margin_cap: f64,
    /// Positivity margin δ of P̄, Q̄, R̄, … (`⪰ δ I`, LMI units); default 1e-7; ≥ 0.
    pub delta_pos: f64,
    /// Tolerance for non-strict LMIs in the eigenvalue check; default 1e-8; ≥ 0.
    pub nonstrict_tol: f64,
    /// Fixed strictness margin used by direct minimisation; default 1e-8; ≥ 0.
    pub direct_margin: f64,
    /// Clarabel settings.
    pub solver: SolveSettings,
}

impl Default for SynthesisSettings {
    fn default() -> Self {
        Self {
            scaling: Scaling::default(),
            eps: EpsSearch::Grid {
                values: vec![0.03, 0.1, 0.3, 1.0, 3.0, 10.0],
                refine: 4,
            },
            method: GammaMethod::Bisection,
            delay_bound: DelayBound::Jensen,
            gamma_max: 1e4,
            gamma_min: 1e-4,
            rel_tol: 1e-5,
            search_tol: 1e-4,
            margin_cap: 1e-2,
            delta_pos: 1e-7,
            nonstrict_tol: 1e-8,
            direct_margin: 1e-8,
            solver: SolveSettings::default(),
        }
    }
}

impl SynthesisSettings {
    fn validate(&self) -> Result<(), LmiError> {
        require_positive("settings.gamma_min", self.gamma_min)?;
        require_positive("settings.gamma_max", self.gamma_max)?;
        if self.gamma_max <= self.gamma_min {
            return Err(LmiError::OutOfRange {
                argument: "settings.gamma_max".into(),
                value: self.gamma_max,
                expected: format!("> settings.gamma_min = {}", self.gamma_min),
            });
        }
        for (name, v) in [
            ("settings.rel_tol", self.rel_tol),
            ("settings.search_tol", self.search_tol),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return Err(LmiError::OutOfRange {
                    argument: name.into(),
                    value: v,
                    expected: "in (0, 1)".into(),
                });
            }
        }
        require_positive("settings.margin_cap", self.margin_cap)?;
        for (name, v) in [
            ("settings.delta_pos", self.delta_pos),
            ("settings.nonstrict_tol", self.nonstrict_tol),
            ("settings.direct_margin", self.direct_margin),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(LmiError::OutOfRange {
                    argument: name.into(),
                    value: v,
                    expected: "finite and ≥ 0".into(),
                });
            }
        }
        match &self.eps {
            EpsSearch::Fixed(e) => require_positive("settings.eps", *e)?,
            EpsSearch::Grid { values, .. } => {
                if values.is_empty() {
                    return Err(LmiError::Shape {
                        context: "settings.eps.values".into(),
                        detail: "is empty".into(),
                    });
                }
                for (i, e) in values.iter().enumerate() {
                    require_positive(&format!("settings.eps.values[{i}]"), *e)?;
                }
            }
        }
        Ok(())
    }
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
    /// Solves with a certified feasible point.
    pub feasible: usize,
    /// Solves proving infeasibility at their γ (Solved, t* ≤ 0).
    pub infeasible: usize,
    /// Solves that failed or whose point failed the eigenvalue check.
    pub unknown: usize,
    /// Interior-point iterations, summed.
    pub iterations: u64,
    /// Clarabel time, summed [s].
    pub solver_time_s: f64,
    /// Wall time of the whole synthesis (modelling + solves + checks) [s].
    pub wall_time_s: f64,
}

/// Result of [`synthesise`]. `gain` and `gamma` are present only when `status == Feasible`.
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
    /// `(ε, γ(ε) or None)` for every ε evaluated, in order (γ physical; None = not below the best).
    pub eps_trace: Vec<(f64, Option<f64>)>,
    /// Every fixed-γ solve, in order (for diagnostics).
    pub evaluations: Vec<Evaluation>,
    /// Counters.
    pub stats: SearchStats,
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

/// A certified point of one fixed-γ (or direct) problem.
#[derive(Debug, Clone)]
struct Certificate {
    gamma_s: f64,
    eps: f64,
    k_s: DMatrix<f64>,
    checks: Vec<LmiCheck>,
    margin: f64,
}

enum Verdict {
    Feasible(Certificate),
    /// Proven infeasible at this γ; the (non-positive) margin when one was computed.
    Infeasible(Option<f64>),
    Unknown,
}

struct Search<'a> {
    plant_s: PolytopicPlant,
    structure: Structure,
    bound: Option<ForceBound>,
    settings: &'a SynthesisSettings,
    /// The gain being certified (LMI units), or `None` to design one.
    fixed_gain: Option<DMatrix<f64>>,
    gamma_lo: f64,
    gamma_hi: f64,
    stats: SearchStats,
    evaluations: Vec<Evaluation>,
    /// Relative γ accuracy of the current phase (coarse during the ε search).
    tol: f64,
}

impl Search<'_> {
    fn gain(&self, built: &Built, point: &crate::Point) -> Option<DMatrix<f64>> {
        let Some(yv) = &built.y else {
            return self.fixed_gain.clone();
        };
        let x = point.value(&built.x).ok()?;
        let y = point.value(yv).ok()?;
        // K = Y X⁻¹  ⇔  X' K' = Y'
        let kt = x.transpose().lu().solve(&y.transpose())?;
        let k = kt.transpose();
        k.iter().all(|v| v.is_finite()).then_some(k)
    }

    fn spec(&self, gamma: GammaSpec, eps: f64) -> BuildSpec<'_> {
        BuildSpec {
            structure: self.structure,
            gamma,
            eps,
            bound: &self.bound,
            delta_pos: self.settings.delta_pos,
            delay_bound: self.settings.delay_bound,
            gain: self.fixed_gain.as_ref(),
        }
    }

    fn record(&mut self, sol: &crate::Solution) {
        self.stats.solves += 1;
        self.stats.iterations += u64::from(sol.stats.iterations);
        self.stats.solver_time_s += sol.stats.solve_time_s;
    }

    /// Margin maximisation at fixed γ. With the Wirtinger LMIs a solve without a verdict is
    /// retried once at relaxed solver tolerances (see [`DelayBound::Wirtinger`]).
    fn evaluate(&mut self, gamma_s: f64, eps: f64) -> Result<Verdict, LmiError> {
        let verdict = self.evaluate_with(gamma_s, eps, &self.settings.solver)?;
        let wirtinger = self.settings.delay_bound == DelayBound::Wirtinger
            && self.structure != Structure::NoDelay;
        if !(wirtinger && matches!(verdict, Verdict::Unknown)) {
            return Ok(verdict);
        }
        let s = &self.settings.solver;
        let relaxed = SolveSettings {
            tol_gap_abs: s.tol_gap_abs.max(WIRTINGER_RETRY_TOL),
            tol_gap_rel: s.tol_gap_rel.max(WIRTINGER_RETRY_TOL),
            tol_feas: s.tol_feas.max(WIRTINGER_RETRY_TOL),
            ..s.clone()
        };
        if relaxed == *s {
            return Ok(verdict);
        }
        self.evaluate_with(gamma_s, eps, &relaxed)
    }

    fn evaluate_with(
        &mut self,
        gamma_s: f64,
        eps: f64,
        solver: &SolveSettings,
    ) -> Result<Verdict, LmiError> {
        let built = build(&self.plant_s, &self.spec(GammaSpec::Fixed(gamma_s), eps))?;
        let sol = built.problem.solve(
            Margin::Maximise {
                cap: self.settings.margin_cap,
            },
            solver,
        )?;
        self.record(&sol);
        let verdict = match (&sol.point, sol.margin) {
            (Some(point), Some(t)) if sol.status == SolveStatus::Solved => {
                if t <= 0.0 {
                    Verdict::Infeasible(Some(t))
                } else {
                    let checks = built.problem.check_lmis(point)?;
                    let ok = checks.iter().all(|c| c.holds(self.settings.nonstrict_tol));
                    match (ok, self.gain(&built, point)) {
                        (true, Some(k_s)) => Verdict::Feasible(Certificate {
                            gamma_s,
                            eps,
                            k_s,
                            checks,
                            margin: t,
                        }),
                        _ => Verdict::Unknown,
                    }
                }
            }
            _ if sol.status.is_infeasible() => Verdict::Infeasible(None),
            _ => Verdict::Unknown,
        };
        self.evaluations.push(Evaluation {
            gamma: gamma_s / self.settings.scaling.disturbance,
            eps,
            status: sol.status,
            margin: sol.margin,
            verdict: match &verdict {
                Verdict::Feasible(_) => SynthesisStatus::Feasible,
                Verdict::Infeasible(_) => SynthesisStatus::Infeasible,
                Verdict::Unknown => SynthesisStatus::Unknown,
            },
        });
        match verdict {
            Verdict::Feasible(_) => self.stats.feasible += 1,
            Verdict::Infeasible(_) => self.stats.infeasible += 1,
            Verdict::Unknown => self.stats.unknown += 1,
        }
        Ok(verdict)
    }

    /// Direct minimisation of γ² at fixed ε; `None` unless solved and certified.
    fn direct(&mut self, eps: f64) -> Result<Option<Certificate>, LmiError> {
        let mut built = build(&self.plant_s, &self.spec(GammaSpec::Variable, eps))?;
        let Some(g) = built.g.clone() else {
            return Ok(None);
        };
        built.problem.minimise(&g.expr())?;
        let upper = crate::Expr::scalar(-self.gamma_hi * self.gamma_hi) + g.expr();
        built.problem.scalar_constraint(
            "gamma^2 <= gamma_max^2",
            &upper,
            crate::Sense::LessEqual,
        )?;
        let sol = built.problem.solve(
            Margin::Fixed(self.settings.direct_margin),
            &self.settings.solver,
        )?;
        self.record(&sol);
        let Some(point) = &sol.point else {
            self.stats.unknown += 1;
            return Ok(None);
        };
        let checks = built.problem.check_lmis(point)?;
        let g_val = point.scalar(&g)?;
        let ok = checks.iter().all(|c| c.holds(self.settings.nonstrict_tol)) && g_val > 0.0;
        match (ok, self.gain(&built, point)) {
            (true, Some(k_s)) => {
                self.stats.feasible += 1;
                Ok(Some(Certificate {
                    gamma_s: g_val.sqrt(),
                    eps,
                    k_s,
                    checks,
                    margin: self.settings.direct_margin,
                }))
            }
            _ => {
                self.stats.unknown += 1;
                Ok(None)
            }
        }
    }

    /// Shrinks `[lo, best.γ]` around the optimal γ at this ε until the relative gap is below
    /// `rel_tol`.
    ///
    /// The maximised margin t*(g) is concave and non-decreasing in g = γ² (the feasible set is
    /// jointly convex in the decision variables, t and g). Hence the secant through an infeasible
    /// and a feasible point crosses zero where t* ≥ 0 (a good next trial), and a chord through two
    /// points on the same side, extended towards the root, crosses zero at or below it (a lower
    /// bound). Trials fall back to geometric bisection when no secant is available or after an
    /// unknown verdict; an unknown verdict moves the lower end (conservative for the result).
    fn bisect(
        &mut self,
        eps: f64,
        lo: f64,
        infeasible: Option<(f64, f64)>,
        mut best: Certificate,
    ) -> Result<Certificate, LmiError> {
        let tol = self.tol;
        let cap = self.settings.margin_cap;
        let mut lo_g = lo * lo;
        let mut hi_g = best.gamma_s * best.gamma_s;
        // (g, t) samples: the two smallest feasible ones and the two largest infeasible ones.
        let mut feas: Vec<(f64, f64)> = vec![(hi_g, best.margin)];
        let mut infs: Vec<(f64, f64)> = infeasible
            .map(|(g, t)| vec![(g * g, t)])
            .unwrap_or_default();
        let mut last_unknown = false;
        // Consecutive trials on the same side (+ feasible, − infeasible), for the Illinois
        // down-weighting that keeps the secant from creeping in from one side only.
        let mut streak: i32 = 0;
        let root = |(g1, t1): (f64, f64), (g2, t2): (f64, f64)| -> Option<f64> {
            (t2 != t1 && g2 != g1)
                .then(|| g1 - t1 * (g2 - g1) / (t2 - t1))
                .filter(|r| r.is_finite())
        };
        loop {
            // Lower bounds from same-side chords (capped margins carry no slope information).
            if feas.len() >= 2 && feas[1].1 < cap * (1.0 - 1e-5) && feas[1].1 > feas[0].1 {
                if let Some(r) = root(feas[0], feas[1]) {
                    lo_g = lo_g.max(r);
                }
            }
            if infs.len() >= 2 && infs[1].1 > infs[0].1 {
                if let Some(r) = root(infs[0], infs[1]) {
                    lo_g = lo_g.max(r);
                }
            }
            if lo_g >= hi_g || (hi_g / lo_g).sqrt() - 1.0 <= tol {
                return Ok(best);
            }
            let mid = (lo_g * hi_g).sqrt();
            let uncapped =
                feas.len() >= 2 && feas[1].1 < cap * (1.0 - 1e-5) && feas[1].1 > feas[0].1;
            // A capped margin says nothing about the distance to the root: bisect until uncapped.
            let capped = feas.first().is_some_and(|f| f.1 >= cap * (1.0 - 1e-5));
            let estimate = if capped || last_unknown {
                None
            } else if streak > 0 && uncapped {
                // After a feasible trial: the feasible chord's root is a lower bound that is
                // close to the optimum when t* is nearly linear there; step just above it.
                root(feas[0], feas[1])
            } else {
                match (infs.last(), feas.first()) {
                    (Some(&(gi, ti)), Some(&(gf, tf))) => {
                        let wi = if streak > 1 {
                            0.5f64.powi(streak - 1)
                        } else {
                            1.0
                        };
                        let wf = if streak < -1 {
                            0.5f64.powi(-streak - 1)
                        } else {
                            1.0
                        };
                        root((gi, ti * wi), (gf, tf * wf))
                    }
                    _ => None,
                }
            };
            let trial = match estimate.map(|r| r * (1.0 + tol)) {
                Some(r) if r.is_finite() => {
                    r.clamp(lo_g * (1.0 + 0.5 * tol), hi_g / (1.0 + 0.5 * tol))
                }
                _ => mid,
            };
            match self.evaluate(trial.sqrt(), eps)? {
                Verdict::Feasible(c) => {
                    hi_g = trial;
                    feas.insert(0, (trial, c.margin));
                    feas.truncate(2);
                    best = c;
                    last_unknown = false;
                    streak = streak.max(0) + 1;
                }
                Verdict::Infeasible(t) => {
                    lo_g = trial;
                    if let Some(t) = t {
                        infs.push((trial, t));
                        if infs.len() > 2 {
                            infs.remove(0);
                        }
                    }
                    last_unknown = false;
                    streak = streak.min(0) - 1;
                }
                Verdict::Unknown => {
                    lo_g = trial;
                    last_unknown = true;
                    streak = 0;
                }
            }
        }
    }

    /// Best certified γ at this ε strictly below `below` (or below gamma_max).
    /// Returns the certificate and whether the top evaluation was a proven infeasibility.
    fn gamma_for_eps(
        &mut self,
        eps: f64,
        below: Option<f64>,
    ) -> Result<(Option<Certificate>, bool), LmiError> {
        if self.settings.method == GammaMethod::DirectThenBisection {
            if let Some(c) = self.direct(eps)? {
                let better = below.is_none_or(|b| c.gamma_s < b);
                return Ok((better.then_some(c), false));
            }
        }
        if let Some(b) = below {
            let top = b / (1.0 + 2.0 * self.tol);
            if top <= self.gamma_lo {
                return Ok((None, false));
            }
            return match self.evaluate(top, eps)? {
                Verdict::Feasible(c) => {
                    Ok((Some(self.bisect(eps, self.gamma_lo, None, c)?), false))
                }
                Verdict::Infeasible(_) => Ok((None, true)),
                Verdict::Unknown => Ok((None, false)),
            };
        }
        // Bracket from below: γ = max(10 γ_lo, 1), ×10 per step up to gamma_max. Very large γ make
        // the −γ² I block badly conditioned, so the smallest feasible rung is the best start.
        let mut lo = self.gamma_lo;
        let mut last_infeasible = None;
        let mut all_proven = true;
        let mut rung = (10.0 * self.gamma_lo).max(1.0).min(self.gamma_hi);
        loop {
            match self.evaluate(rung, eps)? {
                Verdict::Feasible(c) => {
                    return Ok((Some(self.bisect(eps, lo, last_infeasible, c)?), false))
                }
                Verdict::Infeasible(t) => {
                    lo = lo.max(rung);
                    last_infeasible = t.map(|t| (rung, t));
                }
                Verdict::Unknown => all_proven = false,
            }
            if rung >= self.gamma_hi {
                return Ok((None, all_proven));
            }
            rung = (rung * 10.0).min(self.gamma_hi);
        }
    }
}

/// Designs a robust H∞ state-feedback gain `u = K x` for `plant` (physical units).
///
/// Errors (typed, naming the argument) for bad delays (`delay.h`, `delay.h1`, `delay.h2`), force
/// limits (`force.u_max[i]`, `force.rho`), settings and scaling; the plant was validated by
/// [`PolytopicPlant::new`]. Infeasibility and solver failures are a [`SynthesisStatus`], not errors.
pub fn synthesise(
    plant: &PolytopicPlant,
    controller: Controller,
    force: Option<&ForceLimit>,
    settings: &SynthesisSettings,
) -> Result<Synthesis, LmiError> {
    search(plant, controller, force, settings, None)
}

/// Certifies a given gain `u = K x` (physical units, nu × n): the same LMIs and γ search as
/// [`synthesise`] with `Y = K X` fixed, so the result is the smallest γ (over the ε tried) for which
/// the LMIs prove `‖z‖₂ < γ‖w‖₂` (and, with `force`, `|u| ≤ u_max`) for this K. `gain` in the
/// result is `K` itself. With `B1 = 0`, `C1 = 0` it is a pure delay-dependent stability test.
///
/// Errors as [`synthesise`], plus `gain` of the wrong shape or with non-finite entries.
pub fn certify(
    plant: &PolytopicPlant,
    controller: Controller,
    gain: &DMatrix<f64>,
    force: Option<&ForceLimit>,
    settings: &SynthesisSettings,
) -> Result<Synthesis, LmiError> {
    let shape = (plant.n_inputs(), plant.n_states());
    if gain.shape() != shape {
        return Err(LmiError::Shape {
            context: "gain".into(),
            detail: format!(
                "is {:?}, expected {shape:?} (inputs × states)",
                gain.shape()
            ),
        });
    }
    if gain.iter().any(|v| !v.is_finite()) {
        return Err(LmiError::Shape {
            context: "gain".into(),
            detail: "has non-finite entries".into(),
        });
    }
    search(plant, controller, force, settings, Some(gain))
}

fn search(
    plant: &PolytopicPlant,
    controller: Controller,
    force: Option<&ForceLimit>,
    settings: &SynthesisSettings,
    gain: Option<&DMatrix<f64>>,
) -> Result<Synthesis, LmiError> {
    let started = Instant::now();
    controller.validate()?;
    settings.validate()?;
    let nu = plant.n_inputs();
    let sc = &settings.scaling;
    let plant_s = plant.scaled(sc)?;
    let bound = match force {
        None => None,
        Some(f) => {
            if f.u_max.len() != nu {
                return Err(LmiError::Shape {
                    context: "force.u_max".into(),
                    detail: format!("has {} entries, the plant has {nu} inputs", f.u_max.len()),
                });
            }
            for (i, u) in f.u_max.iter().enumerate() {
                require_positive(&format!("force.u_max[{i}]"), *u)?;
            }
            require_positive("force.rho", f.rho)?;
            Some(ForceBound {
                u_max: f.u_max.iter().map(|u| u / sc.input).collect(),
                rho: f.rho,
            })
        }
    };
    let t0 = sc.time;
    let structure = match controller {
        Controller::NoDelay => Structure::NoDelay,
        Controller::ConstantDelay { h } => Structure::Constant { h: h / t0 },
        Controller::IntervalDelay { h1, h2 } => Structure::Interval {
            h1: h1 / t0,
            h2: h2 / t0,
        },
    };
    // γ > σ_max(D11) is necessary (the (w, z) corner of every LMI).
    let d11_norm = plant_s.d11().clone().singular_values().max();
    let sw = sc.disturbance;
    let st = sc.state_or_ones(plant.n_states());
    // K_s = K diag(state scales) / input scale, the inverse of the unscaling below.
    let fixed_gain = gain.map(|k| {
        let mut ks = k / sc.input;
        for (j, tj) in st.iter().enumerate() {
            ks.column_mut(j).scale_mut(*tj);
        }
        ks
    });
    let mut search = Search {
        plant_s,
        structure,
        bound,
        settings,
        fixed_gain,
        gamma_lo: (settings.gamma_min * sw).max(d11_norm),
        gamma_hi: settings.gamma_max * sw,
        stats: SearchStats::default(),
        evaluations: Vec::new(),
        tol: settings.rel_tol,
    };

    let mut trace = Vec::new();
    let mut best: Option<Certificate> = None;
    let mut all_proven_infeasible = true;
    let mut try_eps =
        |search: &mut Search, eps: f64, best: &mut Option<Certificate>| -> Result<bool, LmiError> {
            let (c, proven) = search.gamma_for_eps(eps, best.as_ref().map(|b| b.gamma_s))?;
            trace.push((eps, c.as_ref().map(|c| c.gamma_s / sw)));
            if best.is_none() && !proven {
                all_proven_infeasible = false;
            }
            let improved = c.is_some();
            if let Some(c) = c {
                *best = Some(c);
            }
            Ok(improved)
        };
    match (&structure, &settings.eps) {
        (Structure::NoDelay, _) => {
            try_eps(&mut search, 1.0, &mut best)?;
        }
        (_, EpsSearch::Fixed(e)) => {
            try_eps(&mut search, *e, &mut best)?;
        }
        (_, EpsSearch::Grid { values, refine }) => {
            search.tol = settings.search_tol.max(settings.rel_tol);
            for &e in values {
                try_eps(&mut search, e, &mut best)?;
            }
            if let Some(b) = &best {
                let mut centre = b.eps;
                let mut sorted = values.clone();
                sorted.sort_by(f64::total_cmp);
                let ratio = sorted
                    .windows(2)
                    .map(|w| (w[1] / w[0]).ln())
                    .fold(f64::INFINITY, f64::min);
                let mut step = if ratio.is_finite() { ratio / 2.0 } else { 0.5 };
                for _ in 0..*refine {
                    for e in [centre * step.exp(), centre / step.exp()] {
                        if try_eps(&mut search, e, &mut best)? {
                            centre = e;
                            break;
                        }
                    }
                    step /= 2.0;
                }
            }
            search.tol = settings.rel_tol;
            if let Some(b) = best.take() {
                // Refine the best ε to the final accuracy, starting from its coarse bracket.
                let lo = (b.gamma_s / (1.0 + 2.0 * settings.search_tol)).max(search.gamma_lo);
                let eps = b.eps;
                best = Some(search.bisect(eps, lo, None, b)?);
            }
        }
    }
    if matches!(structure, Structure::NoDelay) {
        // ε plays no role in Controller I.
        trace.clear();
    }
    search.stats.wall_time_s = started.elapsed().as_secs_f64();
    let stats = search.stats;
    let evaluations = std::mem::take(&mut search.evaluations);

    let Some(c) = best else {
        return Ok(Synthesis {
            status: if all_proven_infeasible {
                SynthesisStatus::Infeasible
            } else {
                SynthesisStatus::Unknown
            },
            controller,
            gamma: None,
            gamma_scaled: None,
            gain: None,
            eps: None,
            margin: None,
            lmi_checks: Vec::new(),
            energy_bound: None,
            eps_trace: trace,
            evaluations,
            stats,
        });
    };
    let mut k = c.k_s.clone() * sc.input;
    for (j, tj) in st.iter().enumerate() {
        k.column_mut(j).unscale_mut(*tj);
    }
    let energy_bound = force.map(|f| t0 * sw * sw * f.rho / (c.gamma_s * c.gamma_s));
    Ok(Synthesis {
        status: SynthesisStatus::Feasible,
        controller,
        gamma: Some(c.gamma_s / sw),
        gamma_scaled: Some(c.gamma_s),
        gain: Some(k),
        eps: (!matches!(structure, Structure::NoDelay)).then_some(c.eps),
        margin: Some(c.margin),
        lmi_checks: c.checks,
        energy_bound,
        eps_trace: trace,
        evaluations,
        stats,
    })
}
