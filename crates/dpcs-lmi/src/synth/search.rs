//! The γ and ε search behind [`super::synthesise`] and [`super::certify`].
//!
//! * **Compile once, solve many.** At a fixed ε, γ enters the LMIs only through the constant
//!   blocks `−γ² I`, so the compiled right-hand side is affine in g = γ²: `b(g) = b₀ + g·∂b`. One
//!   [`FixedGammaProblem`] per ε holds the compiled data and one Clarabel solver; every fixed-γ
//!   solve after the first is an in-place update of `b` (a fresh set-up when Clarabel refuses,
//!   e.g. under chordal decomposition).
//! * **Bisection path** ([`GammaMethod::Bisection`]): fixed-γ solves halve the bracket in
//!   log γ²; each solve's dual gives the slope of the concave margin t*(γ²), whose tangent root is
//!   a lower bound (Newton from below); once those steps are small the next trial sits just above
//!   the bound (see [`Search::bisect`]). The ε trials (grid, then refinement around the best ε)
//!   run on `SynthesisSettings::threads` threads without changing the result (see
//!   [`eps_parallel`]).
//! * **Direct path** ([`GammaMethod::Direct`]): γ is a decision variable and minimised in one SDP
//!   per ε, in the form where it enters linearly (blocks `−γ I` for w and z, every variable
//!   scaled by γ); the ε search ranks ε by that γ (grid in parallel on the available cores,
//!   then golden section in log ε); the best one is certified by one fixed-γ margin-maximisation solve at
//!   `γ(1 + rel_tol)` (margin > 0 and every LMI passing the eigenvalue check).
//! * **Fallback**: when that certification fails, the secant/bisection search below runs from the
//!   direct γ (a lower bound), and when nothing is certified at all the full bisection search over
//!   the ε grid runs; [`GammaPath`] says which path produced the result.
//! * **Auto** ([`GammaMethod::Auto`], default): the direct path for Controller I, the bisection
//!   path for II and III (see [`GammaMethod::resolved`]).

use super::assembly::{BuildSpec, Built, ForceBound, GammaSpec, Structure};
use super::lmis::build;
use super::spec::WIRTINGER_RETRY_TOL;
use super::{
    Controller, DelayBound, EpsSearch, Evaluation, ForceLimit, GammaMethod, GammaPath,
    PolytopicPlant, SearchStats, Synthesis, SynthesisSettings, SynthesisStatus,
};
use crate::compile::{ConicProblem, Margin};
use crate::error::{require_positive, LmiError};
use crate::problem::Problem;
use crate::session::SolverSession;
use crate::solve::{LmiCheck, Point, Solution, SolveSettings, SolveStatus};
use eps_parallel::{EpsTrials, Schedule};
use nalgebra::DMatrix;
use std::time::Instant;

mod eps_parallel;

/// Relative Newton step of the lower bound (in γ²) below which the next trial sits just above
/// it (see `Search::bisect`).
const NEWTON_CLOSE: f64 = 1e-2;

/// Longest run of trials just above the lower bound before a halving step.
const MAX_CLOSE_RUN: usize = 2;

/// Relative half-width of the first bracket around `SynthesisSettings::gamma_hint`, as a
/// fraction of the search's γ tolerance: just under half, so that the bracket's two ends, one
/// feasible and one not, already meet the tolerance (a hint within it costs two or three
/// solves, see `HINT_WIDE`).
const HINT_HALF_WIDTH: f64 = 0.49;

/// Relative step below the hint when the bracket's lower end was feasible too.
const HINT_WIDE: f64 = 1e-3;

/// A certified point of one fixed-γ problem.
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

/// The fixed-γ margin-maximisation problem of one ε and solver setting, compiled once.
struct FixedGammaProblem {
    eps: f64,
    solver: SolveSettings,
    /// The problem built at γ = 0 (its conic data; certificates are checked at their own γ).
    problem: Problem,
    conic: ConicProblem,
    /// `b(g) = b0 + g·db`, g = γ².
    b0: Vec<f64>,
    db: Vec<f64>,
    session: Option<SolverSession>,
    /// Clarabel refused an in-place update once: every γ is set up anew.
    refused: bool,
}

impl FixedGammaProblem {
    fn new<'s>(
        plant: &PolytopicPlant,
        spec_at: impl Fn(f64) -> BuildSpec<'s>,
        eps: f64,
        margin: Margin,
        solver: &SolveSettings,
    ) -> Result<Self, LmiError> {
        let at0 = build(plant, &spec_at(0.0))?;
        let at1 = build(plant, &spec_at(1.0))?;
        let conic = at0.problem.compile(margin)?;
        let c1 = at1.problem.compile(margin)?;
        // γ only ever enters constants; anything else would make b(g) wrong.
        if c1.a_colptr != conic.a_colptr
            || c1.a_rowval != conic.a_rowval
            || c1.a_nzval != conic.a_nzval
            || c1.q != conic.q
        {
            return Err(LmiError::Shape {
                context: "fixed-γ problem".into(),
                detail: "γ changed the constraint matrix; the LMIs are not affine in γ² through \
                         constants only"
                    .into(),
            });
        }
        let db = c1.b.iter().zip(&conic.b).map(|(b1, b0)| b1 - b0).collect();
        Ok(Self {
            eps,
            solver: solver.clone(),
            problem: at0.problem,
            b0: conic.b.clone(),
            conic,
            db,
            session: None,
            refused: false,
        })
    }

    /// Solves at g = γ²; `true` when Clarabel was set up anew for it.
    fn solve(&mut self, g: f64) -> Result<(Solution, bool), LmiError> {
        let b: Vec<f64> = self
            .b0
            .iter()
            .zip(&self.db)
            .map(|(b0, d)| g.mul_add(*d, *b0))
            .collect();
        if !self.refused {
            if let Some(s) = self.session.as_mut() {
                match s.update_b(&b) {
                    Ok(()) => return Ok((s.solve(), false)),
                    Err(LmiError::UpdateRefused(_)) => self.refused = true,
                    Err(e) => return Err(e),
                }
            }
        }
        self.conic.b = b;
        let mut s = SolverSession::new(&self.problem, &self.conic, &self.solver)?;
        let sol = s.solve();
        self.session = Some(s);
        Ok((sol, true))
    }
}

/// One direct minimisation of γ² at one ε.
struct DirectOutcome {
    eps: f64,
    /// The minimised γ (scaled units) when Clarabel reported `Solved`.
    gamma_s: Option<f64>,
    iterations: u32,
    solve_time_s: f64,
}

/// Minimises γ at ε (`spec.gamma` must be [`GammaSpec::Variable`]); a free function so that
/// several ε can be solved on separate threads.
fn direct_solve(
    plant: &PolytopicPlant,
    spec: &BuildSpec,
    gamma_hi: f64,
    settings: &SynthesisSettings,
) -> Result<DirectOutcome, LmiError> {
    let mut built = build(plant, spec)?;
    let Some(g) = built.g.clone() else {
        return Err(LmiError::Shape {
            context: "direct γ minimisation".into(),
            detail: "the problem was built without the variable γ²".into(),
        });
    };
    built.problem.minimise(&g.expr())?;
    let upper = crate::Expr::scalar(-gamma_hi) + g.expr();
    built
        .problem
        .scalar_constraint("gamma <= gamma_max", &upper, crate::Sense::LessEqual)?;
    let sol = built
        .problem
        .solve(Margin::Fixed(settings.direct_margin), &settings.solver)?;
    let gamma_s = match &sol.point {
        Some(p) => {
            let g_val = p.scalar(&g)?;
            (g_val > 0.0).then_some(g_val)
        }
        None => None,
    };
    Ok(DirectOutcome {
        eps: spec.eps,
        gamma_s,
        iterations: sol.stats.iterations,
        solve_time_s: sol.stats.solve_time_s,
    })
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
    /// The compiled fixed-γ problem of the last ε evaluated.
    fixed: Option<FixedGammaProblem>,
    /// `(ε, direct γ in scaled units)` of every direct minimisation.
    direct_trace: Vec<(f64, Option<f64>)>,
    /// `(ε, root)`: the ε of the last fixed-γ solve and the root of the tangent of t*(g) there
    /// (g = γ², scaled), when the margin was solved, below its cap and increasing: a lower bound
    /// of the optimal g at that ε only (see `bisect` and [`Search::tangent_at`]).
    last_tangent: Option<(f64, f64)>,
    /// `SynthesisSettings::gamma_hint` in scaled units, until the first bracket has used it.
    hint: Option<f64>,
}

impl SearchStats {
    /// Adds the counters of `other` (a fork's solves); wall time is the caller's own.
    fn absorb(&mut self, other: &SearchStats) {
        self.solves += other.solves;
        self.direct += other.direct;
        self.setups += other.setups;
        self.updates += other.updates;
        self.feasible += other.feasible;
        self.infeasible += other.infeasible;
        self.unknown += other.unknown;
        self.discarded += other.discarded;
        self.iterations += other.iterations;
        self.solver_time_s += other.solver_time_s;
    }
}

impl<'a> Search<'a> {
    /// A search over the same plant, LMIs and settings with nothing solved yet: no compiled
    /// problem, no tangent, no hint (used by `eps_parallel` for the concurrent ε trials, which
    /// never start from a state of the search they are forked from).
    fn fork(&self) -> Search<'a> {
        Search {
            plant_s: self.plant_s.clone(),
            structure: self.structure,
            bound: self.bound.clone(),
            settings: self.settings,
            fixed_gain: self.fixed_gain.clone(),
            gamma_lo: self.gamma_lo,
            gamma_hi: self.gamma_hi,
            stats: SearchStats::default(),
            evaluations: Vec::new(),
            tol: self.tol,
            fixed: None,
            direct_trace: Vec::new(),
            last_tangent: None,
            hint: None,
        }
    }
}

impl Search<'_> {
    /// The last solve's tangent root when that solve was at `eps` (a lower bound of the optimal
    /// g at `eps`; a root found at another ε is none).
    fn tangent_at(&self, eps: f64) -> Option<f64> {
        self.last_tangent.filter(|(e, _)| *e == eps).map(|(_, r)| r)
    }

    fn gain(&self, built: &Built, point: &Point) -> Option<DMatrix<f64>> {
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

    fn record(&mut self, sol: &Solution, set_up: bool) {
        self.stats.solves += 1;
        self.stats.iterations += u64::from(sol.stats.iterations);
        self.stats.solver_time_s += sol.stats.solve_time_s;
        if set_up {
            self.stats.setups += 1;
        } else {
            self.stats.updates += 1;
        }
    }

    fn record_direct(&mut self, d: &DirectOutcome) {
        self.stats.solves += 1;
        self.stats.setups += 1;
        self.stats.direct += 1;
        self.stats.iterations += u64::from(d.iterations);
        self.stats.solver_time_s += d.solve_time_s;
        if d.gamma_s.is_none() {
            self.stats.unknown += 1;
        }
        self.direct_trace.push((d.eps, d.gamma_s));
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

    /// The compiled fixed-γ problem for `(eps, solver)`, made on first use.
    fn fixed_problem(
        &mut self,
        eps: f64,
        solver: &SolveSettings,
    ) -> Result<&mut FixedGammaProblem, LmiError> {
        let current = self
            .fixed
            .as_ref()
            .is_some_and(|f| f.eps == eps && f.solver == *solver);
        if !current {
            let margin = Margin::Maximise {
                cap: self.settings.margin_cap,
            };
            let f = FixedGammaProblem::new(
                &self.plant_s,
                |g| self.spec(GammaSpec::Fixed(g), eps),
                eps,
                margin,
                solver,
            )?;
            self.fixed = Some(f);
        }
        self.fixed.as_mut().ok_or_else(|| LmiError::Shape {
            context: "fixed-γ problem".into(),
            detail: "missing after set-up".into(),
        })
    }

    fn evaluate_with(
        &mut self,
        gamma_s: f64,
        eps: f64,
        solver: &SolveSettings,
    ) -> Result<Verdict, LmiError> {
        let g = gamma_s * gamma_s;
        let cap = self.settings.margin_cap;
        let fixed = self.fixed_problem(eps, solver)?;
        let (sol, set_up) = fixed.solve(g)?;
        // dt*/dg = z·∂b/∂g (the optimal −t's sensitivity to b is −z). t*(g) is concave, so the
        // tangent's root lies at or below the optimal g.
        let slope = sol
            .dual
            .as_ref()
            .map(|z| z.iter().zip(&fixed.db).map(|(z, d)| z * d).sum::<f64>());
        self.last_tangent = match (sol.margin, slope) {
            (Some(t), Some(s)) if s > 0.0 && s.is_finite() && t < cap * (1.0 - 1e-5) => {
                Some(g - t / s).filter(|r| r.is_finite() && *r > 0.0)
            }
            _ => None,
        }
        .map(|r| (eps, r));
        self.record(&sol, set_up);
        let verdict = match (&sol.point, sol.margin) {
            (Some(point), Some(t)) if sol.status == SolveStatus::Solved => {
                if t <= 0.0 {
                    Verdict::Infeasible(Some(t))
                } else {
                    // The compiled problem was built at γ = 0: check the LMIs as built at this γ
                    // (same construction, so the same variable layout).
                    let at = build(&self.plant_s, &self.spec(GammaSpec::Fixed(gamma_s), eps))?;
                    let point = Point {
                        owner: at.problem.id,
                        x: point.x.clone(),
                    };
                    let checks = at.problem.check_lmis(&point)?;
                    let ok = checks.iter().all(|c| c.holds(self.settings.nonstrict_tol));
                    match (ok, self.gain(&at, &point)) {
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

    /// Direct minimisations at every ε of `eps`, on up to `threads` threads; results in order.
    fn direct_many(&mut self, eps: &[f64]) -> Result<Vec<Option<f64>>, LmiError> {
        if eps.is_empty() {
            return Ok(Vec::new());
        }
        let threads = self.settings.thread_count().min(eps.len()).max(1);
        let plant = &self.plant_s;
        let specs: Vec<BuildSpec> = eps
            .iter()
            .map(|&e| self.spec(GammaSpec::Variable, e))
            .collect();
        let (hi, settings) = (self.gamma_hi, self.settings);
        let outcomes: Vec<Result<DirectOutcome, LmiError>> = if threads == 1 {
            specs
                .iter()
                .map(|s| direct_solve(plant, s, hi, settings))
                .collect()
        } else {
            std::thread::scope(|scope| {
                let chunk = specs.len().div_ceil(threads);
                let handles: Vec<_> = specs
                    .chunks(chunk)
                    .map(|part| {
                        scope.spawn(move || {
                            part.iter()
                                .map(|s| direct_solve(plant, s, hi, settings))
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .flat_map(|h| {
                        h.join().unwrap_or_else(|_| {
                            vec![Err(LmiError::Solver(
                                "a direct-solve thread panicked".into(),
                            ))]
                        })
                    })
                    .collect()
            })
        };
        let mut out = Vec::with_capacity(eps.len());
        for o in outcomes {
            let o = o?;
            self.record_direct(&o);
            out.push(o.gamma_s);
        }
        Ok(out)
    }

    /// The ε with the smallest direct γ: the grid (in parallel), then golden section in log ε
    /// between the best grid value's neighbours (`refine` further solves). `None` when no direct
    /// solve succeeded.
    fn direct_eps_search(
        &mut self,
        values: &[f64],
        refine: usize,
    ) -> Result<Option<(f64, f64)>, LmiError> {
        let mut grid = values.to_vec();
        grid.sort_by(f64::total_cmp);
        grid.dedup();
        let gammas = self.direct_many(&grid)?;
        let mut best: Option<(f64, f64)> = None;
        let consider = |best: &mut Option<(f64, f64)>, e: f64, g: Option<f64>| {
            if let Some(g) = g {
                if best.is_none_or(|(_, bg)| g < bg) {
                    *best = Some((e, g));
                }
            }
        };
        for (&e, &g) in grid.iter().zip(&gammas) {
            consider(&mut best, e, g);
        }
        let Some((e_best, _)) = best else {
            return Ok(None);
        };
        if refine == 0 || grid.len() < 2 {
            return Ok(best);
        }
        let i = grid.iter().position(|&e| e == e_best).unwrap_or(0);
        let mut a = grid[i.saturating_sub(1)].ln();
        let mut b = grid[(i + 1).min(grid.len() - 1)].ln();
        // Golden section on f(ln ε) = direct γ (∞ where the solve failed).
        const INV_PHI: f64 = 0.618_033_988_749_894_9;
        let f = |g: Option<f64>| g.unwrap_or(f64::INFINITY);
        let mut x1 = b - INV_PHI * (b - a);
        let mut x2 = a + INV_PHI * (b - a);
        let first = self.direct_many(&[x1.exp(), x2.exp()])?;
        let (mut f1, mut f2) = (f(first[0]), f(first[1]));
        consider(&mut best, x1.exp(), first[0]);
        consider(&mut best, x2.exp(), first[1]);
        for _ in 2..refine {
            if f1 <= f2 {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - INV_PHI * (b - a);
                let g = self.direct_many(&[x1.exp()])?[0];
                f1 = f(g);
                consider(&mut best, x1.exp(), g);
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + INV_PHI * (b - a);
                let g = self.direct_many(&[x2.exp()])?[0];
                f2 = f(g);
                consider(&mut best, x2.exp(), g);
            }
        }
        Ok(best)
    }

    /// Certifies the direct γ at ε: one margin-maximisation solve at `γ(1 + rel_tol)`; if that
    /// fails, the bisection from the direct γ (a lower bound up to solver accuracy) or, failing
    /// that, the full bracket-and-bisect search at this ε.
    fn certify_direct(
        &mut self,
        eps: f64,
        gamma_direct: f64,
    ) -> Result<(Option<Certificate>, GammaPath), LmiError> {
        let tol = self.settings.rel_tol;
        if let Verdict::Feasible(c) = self.evaluate(gamma_direct * (1.0 + tol), eps)? {
            return Ok((Some(c), GammaPath::Direct));
        }
        let lo = (gamma_direct / (1.0 + tol)).max(self.gamma_lo);
        for widen in [10.0, 100.0] {
            let top = gamma_direct * (1.0 + widen * tol);
            if top >= self.gamma_hi {
                break;
            }
            if let Verdict::Feasible(c) = self.evaluate(top, eps)? {
                let c = self.bisect(eps, lo, None, c)?;
                return Ok((Some(c), GammaPath::DirectThenBisection));
            }
        }
        let (c, _) = self.gamma_for_eps(eps, None)?;
        Ok((c, GammaPath::Bisection))
    }

    /// Shrinks `[lo, best.γ]` around the optimal γ at this ε until the relative gap is below
    /// `rel_tol`.
    ///
    /// The maximised margin t*(g) is concave and non-decreasing in g = γ² (the feasible set is
    /// jointly convex in the decision variables, t and g), and on this kind of problem strongly
    /// so: steep below the optimum, nearly flat above it. Every solve's tangent (its slope from
    /// the dual, see `last_tangent`) crosses zero at or below the optimum, a lower bound; so does
    /// a chord through two points on the same side. Trials halve the bracket in log g until
    /// Newton's steps from below become small (quadratic regime), then sit just above the
    /// tangent's root, where the next solve is feasible or its tangent closes the gap. An unknown
    /// verdict moves the lower end (conservative for the result) and the next trial sits just
    /// above it.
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
        let root = |(g1, t1): (f64, f64), (g2, t2): (f64, f64)| -> Option<f64> {
            (t2 != t1 && g2 != g1)
                .then(|| g1 - t1 * (g2 - g1) / (t2 - t1))
                .filter(|r| r.is_finite())
        };
        // A tangent from another ε (the last trial of an ε search) bounds nothing here.
        let mut tangent = self.tangent_at(eps);
        // An unknown verdict comes from the numerical edge of the feasible set: the optimum is
        // just above it.
        let mut after_unknown = false;
        // Whether `lo_g` is a proven lower bound (from an infeasibility or a tangent) rather than
        // an unknown verdict's γ, which the optimum may lie below.
        let mut lo_proven = true;
        // Trials in a row just above the lower bound; a run of them that does not close the gap
        // (solver trouble, inaccurate slopes) falls back to halving.
        let mut close_run = 0;
        loop {
            let mut newton_close = std::mem::take(&mut after_unknown);
            // On a concave t*(g) a tangent's root and a same-side chord's lie at or below the
            // optimum, and the chord's from the highest infeasible to the lowest feasible sample
            // at or above it; a lower bound above that one comes from inaccurate slopes (a dual,
            // or two margins near the solver's tolerance) and bounds nothing.
            let upper = infs.last().and_then(|&i| root(i, feas[0]));
            let bounds = |r: f64| upper.is_none_or(|c| r <= c);
            if let Some(r) = tangent.take() {
                if bounds(r) && r > lo_g {
                    newton_close = (r - lo_g) / lo_g < NEWTON_CLOSE;
                    lo_g = r;
                    lo_proven = true;
                }
            }
            // Lower bounds from same-side chords (capped margins carry no slope information).
            if feas.len() >= 2 && feas[1].1 < cap * (1.0 - 1e-5) && feas[1].1 > feas[0].1 {
                if let Some(r) = root(feas[0], feas[1]).filter(|&r| bounds(r)) {
                    lo_g = lo_g.max(r);
                }
            }
            if infs.len() >= 2 && infs[1].1 > infs[0].1 {
                if let Some(r) = root(infs[0], infs[1]).filter(|&r| bounds(r)) {
                    lo_g = lo_g.max(r);
                }
            }
            if lo_g >= hi_g || (hi_g / lo_g).sqrt() - 1.0 <= tol {
                return Ok(best);
            }
            close_run = if newton_close { close_run + 1 } else { 0 };
            let trial = if newton_close && close_run <= MAX_CLOSE_RUN {
                (lo_g * (1.0 + tol)).min(hi_g / (1.0 + 0.5 * tol))
            } else {
                close_run = 0;
                // `upper`, the chord's root, is at or above the optimum: a feasible trial, taken
                // when it is closer than the bracket's midpoint.
                // Above an unknown lower end the chord's root (≥ the optimum) may lie below it:
                // the feasible set near `lo_g` cannot be certified, and trials just above it
                // would crawl up in steps of `tol`. Halve instead.
                let mid = (lo_g * hi_g).sqrt();
                match upper {
                    Some(r) if r < mid && (lo_proven || r > lo_g * (1.0 + tol)) => {
                        r.clamp(lo_g * (1.0 + tol), hi_g / (1.0 + 0.5 * tol))
                    }
                    _ => mid,
                }
            };
            let verdict = self.evaluate(trial.sqrt(), eps)?;
            tangent = self.tangent_at(eps);
            match verdict {
                Verdict::Feasible(c) => {
                    hi_g = trial;
                    feas.insert(0, (trial, c.margin));
                    feas.truncate(2);
                    best = c;
                }
                Verdict::Infeasible(t) => {
                    lo_g = trial;
                    lo_proven = true;
                    if let Some(t) = t {
                        infs.push((trial, t));
                        if infs.len() > 2 {
                            infs.remove(0);
                        }
                    }
                }
                Verdict::Unknown => {
                    lo_g = trial;
                    lo_proven = false;
                    tangent = None;
                    after_unknown = true;
                }
            }
        }
    }

    /// Evaluates `at` below the feasible `above`: when `at` is not feasible, the search of
    /// `[at, above]` (`Ok`); when it is, its certificate (`Err`), the new upper end.
    fn close_below(
        &mut self,
        eps: f64,
        at: f64,
        above: Certificate,
    ) -> Result<Result<Certificate, Certificate>, LmiError> {
        Ok(match self.evaluate(at, eps)? {
            Verdict::Feasible(c) => Err(c),
            Verdict::Infeasible(t) => Ok(self.bisect(eps, at, t.map(|t| (at, t)), above)?),
            Verdict::Unknown => Ok(self.bisect(eps, at, None, above)?),
        })
    }

    /// Best certified γ at this ε strictly below `below` (or below gamma_max).
    /// Returns the certificate and whether the top evaluation was a proven infeasibility.
    fn gamma_for_eps(
        &mut self,
        eps: f64,
        below: Option<f64>,
    ) -> Result<(Option<Certificate>, bool), LmiError> {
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
        let mut lo = self.gamma_lo;
        let mut last_infeasible = None;
        let mut all_proven = true;
        // A hint: try just above and just below it first (used once, for the first ε).
        if let Some(hint) = self.hint.take() {
            let width = HINT_HALF_WIDTH * self.tol;
            let hi = hint * (1.0 + width);
            if hi > self.gamma_lo && hi < self.gamma_hi {
                match self.evaluate(hi, eps)? {
                    Verdict::Feasible(c) => {
                        // Step down from the feasible end until a trial is not feasible: just
                        // below the hint, then (the optimum lower still) 1e-3 below it.
                        let mut above = c;
                        for at in [hint / (1.0 + width), hint / (1.0 + HINT_WIDE)] {
                            match self.close_below(eps, at.max(self.gamma_lo), above)? {
                                Ok(done) => return Ok((Some(done), false)),
                                Err(feasible) => above = feasible,
                            }
                        }
                        return Ok((Some(self.bisect(eps, lo, None, above)?), false));
                    }
                    Verdict::Infeasible(t) => {
                        lo = lo.max(hi);
                        last_infeasible = t.map(|t| (hi, t));
                    }
                    Verdict::Unknown => all_proven = false,
                }
            }
        }
        // Bracket from below: γ = max(10 γ_lo, 1), ×10 per step up to gamma_max. Very large γ make
        // the −γ² I block badly conditioned, so the smallest feasible rung is the best start.
        let mut rung = (10.0 * self.gamma_lo).max(1.0).min(self.gamma_hi);
        if lo > self.gamma_lo {
            // The hint was too low: go up from it (Newton from its tangent when there is one).
            rung = match self.tangent_at(eps) {
                Some(r) => (r.sqrt() * (1.0 + self.tol)).clamp(lo * (1.0 + self.tol), lo * 10.0),
                None => lo * 10.0,
            }
            .min(self.gamma_hi);
        }
        loop {
            let mut next = rung * 10.0;
            match self.evaluate(rung, eps)? {
                Verdict::Feasible(c) => {
                    return Ok((Some(self.bisect(eps, lo, last_infeasible, c)?), false))
                }
                Verdict::Infeasible(t) => {
                    lo = lo.max(rung);
                    last_infeasible = t.map(|t| (rung, t));
                    if let Some(r) = self.tangent_at(eps) {
                        // Newton from the infeasible side: the tangent's root is a lower bound.
                        let r = r.sqrt();
                        lo = lo.max(r);
                        next = (r * (1.0 + self.tol)).clamp(rung * (1.0 + self.tol), next);
                    }
                }
                Verdict::Unknown => all_proven = false,
            }
            if rung >= self.gamma_hi {
                return Ok((None, all_proven));
            }
            rung = next.min(self.gamma_hi);
        }
    }
}

pub(super) fn search(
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
        fixed: None,
        direct_trace: Vec::new(),
        last_tangent: None,
        hint: settings.gamma_hint.map(|h| h * sw),
    };

    let mut path = GammaPath::Bisection;
    let mut best: Option<Certificate> = None;
    if settings.method.resolved(controller) == GammaMethod::Direct {
        let (values, refine) = match (&structure, &settings.eps) {
            (Structure::NoDelay, _) => (vec![1.0], 0),
            (_, EpsSearch::Fixed(e)) => (vec![*e], 0),
            (_, EpsSearch::Grid { values, refine }) => (values.clone(), *refine),
        };
        if let Some((eps, gamma_direct)) = search.direct_eps_search(&values, refine)? {
            let (c, p) = search.certify_direct(eps, gamma_direct)?;
            if c.is_some() {
                best = c;
                path = p;
            }
        }
    }
    let mut trace: Vec<(f64, Option<f64>)> = search
        .direct_trace
        .iter()
        .map(|&(e, g)| (e, g.map(|g| g / sw)))
        .collect();
    let mut all_proven_infeasible = best.is_none();
    if best.is_none() {
        let (c, t, proven) = bisection_search(&mut search, structure, settings, sw)?;
        best = c;
        trace.extend(t);
        all_proven_infeasible = proven;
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
            path: None,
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
        path: Some(path),
    })
}

/// `(best certificate, ε trace, every evaluation proven infeasible)`.
type BisectionOutcome = (Option<Certificate>, Vec<(f64, Option<f64>)>, bool);

/// The bisection search of every ε of the settings (the [`GammaMethod::Bisection`] path and
/// the fallback of the direct one): `(best certificate, ε trace, all proven infeasible)`. The ε
/// trials run on `settings.threads` threads (see [`eps_parallel`]); the result does not depend
/// on it.
fn bisection_search(
    search: &mut Search,
    structure: Structure,
    settings: &SynthesisSettings,
    sw: f64,
) -> Result<BisectionOutcome, LmiError> {
    let mut trials = EpsTrials::new(sw);
    match (&structure, &settings.eps) {
        (Structure::NoDelay, _) => trials.run(search, Schedule::single(1.0))?,
        (_, EpsSearch::Fixed(e)) => trials.run(search, Schedule::single(*e))?,
        (_, EpsSearch::Grid { values, refine }) => {
            search.tol = settings.search_tol.max(settings.rel_tol);
            trials.run(search, Schedule::grid(values, *refine))?;
            search.tol = settings.rel_tol;
            if let Some(b) = trials.best.take() {
                // Refine the best ε to the final accuracy, starting from its coarse bracket.
                let lo = (b.gamma_s / (1.0 + 2.0 * settings.search_tol)).max(search.gamma_lo);
                let eps = b.eps;
                trials.best = Some(search.bisect(eps, lo, None, b)?);
            }
        }
    }
    Ok((trials.best, trials.trace, trials.all_proven_infeasible))
}
