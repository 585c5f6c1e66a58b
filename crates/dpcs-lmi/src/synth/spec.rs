//! What a synthesis is asked for: the controller (delay structure), the force limit, the ε and γ
//! searches and their settings.

use super::plant::Scaling;
use crate::error::{require_positive, LmiError};
use crate::solve::SolveSettings;

/// The controller to design; delays in seconds (physical time).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Controller {
    /// Controller I: no input delay (§B.2).
    NoDelay,
    /// Controller II: known constant input delay `h` \[s\] (§C.2); h > 0.
    ConstantDelay {
        /// Delay \[s\].
        h: f64,
    },
    /// Controller III: unknown, non-differentiable delay `τ(t) ∈ [h1, h2]` \[s\] (§D.3/§D.4).
    IntervalDelay {
        /// Lower bound \[s\]; ≥ 0 (0 uses Fridman's [0, h] form).
        h1: f64,
        /// Upper bound \[s\]; ≥ h1 and > 0.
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

    /// The delay range `[h1, h2]` covered by the design \[s\].
    pub fn delay_range(&self) -> [f64; 2] {
        match *self {
            Controller::NoDelay => [0.0, 0.0],
            Controller::ConstantDelay { h } => [h, h],
            Controller::IntervalDelay { h1, h2 } => [h1, h2],
        }
    }

    pub(crate) fn validate(&self) -> Result<(), LmiError> {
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
    /// The guaranteed disturbance energy is reported as [`Synthesis::energy_bound`](super::Synthesis::energy_bound).
    pub rho: f64,
}

/// How the descriptor tuning scalar ε of Controllers II and III is chosen.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum EpsSearch {
    /// One fixed value (> 0).
    Fixed(f64),
    /// Try every grid value (> 0, in the LMI's time unit), then refine around the best one by
    /// `refine` steps of a local search in log ε with halving step. On the bisection path the
    /// values are tried in the given order: the first with a full bracket, each later one first
    /// just below the best γ so far (one solve when it is not better, a bisection when it is),
    /// so the likely-best value first costs the fewest solves.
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
pub(crate) const WIRTINGER_RETRY_TOL: f64 = 1e-7;

/// How γ is minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GammaMethod {
    /// At every ε tried, margin-maximisation problems at fixed γ (errata 3), the bracket halved
    /// in log γ² until the Newton steps from each solve's dual (the slope of the concave margin
    /// t*(γ²)) are small, then closed from just above the Newton bound: 2–10 solves per ε.
    Bisection,
    /// γ as a decision variable, minimised in one SDP per ε in the form where it enters
    /// linearly (w and z blocks `−γ I`, every variable scaled by γ; docs/control-estimation.md
    /// §B.2); the ε search ranks ε by it, and the best γ is certified by one fixed-γ
    /// margin-maximisation solve at `γ(1 + rel_tol)`, with [`GammaMethod::Bisection`]'s search as
    /// the fallback when that certification fails ([`Synthesis::path`](super::Synthesis::path) says which ran). The
    /// reported γ always carries a fixed-γ certificate. On the pantograph plants of dpcs the
    /// direct solve of Controller I is `Solved` (2 solves in all), those of II and III end in
    /// `NumericalError` a few per cent below the optimum (their duals on `Q, R ⪰ δ I` grow
    /// past 10⁴), so there this path costs one extra solve per ε.
    Direct,
    /// [`GammaMethod::Direct`] for Controller I and [`GammaMethod::Bisection`] for II and III
    /// (see [`GammaMethod::resolved`]).
    Auto,
}

impl GammaMethod {
    /// The method that runs for `controller`: `Auto` is [`GammaMethod::Direct`] for
    /// [`Controller::NoDelay`] and [`GammaMethod::Bisection`] for the delay controllers, whose
    /// direct solve ended in `NumericalError` on every plant measured (the pantograph plants of
    /// dpcs, nominal and over the 16-vertex collector box): a direct attempt there is one
    /// wasted solve before the bisection. The others are themselves.
    pub fn resolved(self, controller: Controller) -> Self {
        match (self, controller) {
            (Self::Auto, Controller::NoDelay) => Self::Direct,
            (Self::Auto, _) => Self::Bisection,
            (m, _) => m,
        }
    }
}

/// Settings of [`synthesise`](super::synthesise).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SynthesisSettings {
    /// Scaling of the plant before the LMIs are built (§A.6); default identity.
    pub scaling: Scaling,
    /// ε choice for Controllers II and III; default grid {0.03, 0.1, 0.3, 1, 3, 10} + 4 refinements
    /// (with [`GammaMethod::Direct`] a refinement is one golden-section step in log ε).
    pub eps: EpsSearch,
    /// γ minimisation method; default [`GammaMethod::Auto`].
    pub method: GammaMethod,
    /// Threads for the ε trials: the direct solves of the ε grid ([`GammaMethod::Direct`]) and
    /// the ε trials of the bisection path, where the next trials of the sequential schedule run
    /// at once and those after the first improvement are discarded and tried again
    /// ([`SearchStats::discarded`](super::SearchStats::discarded)); 0 = the available cores; default 1. Results (γ, ε, gain,
    /// ε trace, evaluations) do not depend on it; with 1 the bisection path's trials run one
    /// after another. The default is 1 because the concurrent trials share the cores with
    /// anything else running: measured on 2 cores, 2 threads saved 6–10 % of a II or III
    /// design on a quiet machine and cost up to 1.6× with a build beside it.
    pub threads: usize,
    /// Integral inequality of the delay LMIs (II, III); default Jensen.
    pub delay_bound: DelayBound,
    /// Largest γ tried (physical units); default 1e4; > gamma_min.
    pub gamma_max: f64,
    /// Smallest γ considered (physical units); default 1e-4; > 0 (raised to σ_max(D11) if lower).
    pub gamma_min: f64,
    /// A γ expected near the optimum (physical units), e.g. Controller II's for Controller III
    /// at the same delay; default none; > 0. The bisection path then brackets the first ε from
    /// `hint·(1 ± 0.49·tol)` instead of the ×10 ladder from below (tol the search's γ accuracy
    /// at that ε), then one step 1e-3 down when both ends are feasible, so that a hint within
    /// the tolerance of the optimum ends the search in two or three solves. It only moves the
    /// trials: the result is still the certified γ of the search, and a wrong hint costs a few
    /// solves.
    pub gamma_hint: Option<f64>,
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
            method: GammaMethod::Auto,
            threads: 1,
            delay_bound: DelayBound::Jensen,
            gamma_max: 1e4,
            gamma_min: 1e-4,
            gamma_hint: None,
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
    /// These settings for Controller III on [0, h] after Controller II at the same h: II's ε
    /// fixed and II's γ as the first bracket (docs/control-estimation.md errata 8: the constant
    /// delay τ = h is III's binding case, so γ_III ≥ γ_II and the two lie close). Each is left as
    /// set here where II found none.
    pub fn seeded_by_constant_delay(&self, constant_delay: &super::Synthesis) -> Self {
        Self {
            eps: constant_delay
                .eps
                .map_or_else(|| self.eps.clone(), EpsSearch::Fixed),
            gamma_hint: constant_delay.gamma.or(self.gamma_hint),
            ..self.clone()
        }
    }

    /// The number of threads the ε trials use (`threads`, 0 = the available cores).
    pub(crate) fn thread_count(&self) -> usize {
        match self.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), LmiError> {
        require_positive("settings.gamma_min", self.gamma_min)?;
        if let Some(h) = self.gamma_hint {
            require_positive("settings.gamma_hint", h)?;
        }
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
