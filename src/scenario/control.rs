//! The `[control]` section of a scenario: the controller design it asks for (`dpcs design`) and
//! the closed loop a controlled run uses ([`closed_loop_for`](crate::run::control_setup::closed_loop_for)): sensors, estimator, actuator
//! delay, force bound, control rate, design weights and the collector uncertainty box.
//!
//! ```toml
//! [control]
//! controller = "III"            # I (no delay), II (known delay), III (unknown delay in a range)
//! u_max_n = 100.0               # actuator force bound
//! control_period_ms = 1.0       # control and estimator rate
//! [control.delay]               # the actuator's delay in the run
//! kind = "time_varying"         # none | fixed (`ms`) | time_varying (`min_ms`..`max_ms`, the
//!                               # seed's u(t − τ(t))) | networked (same bounds, newest arrived)
//! min_ms = 0.0
//! max_ms = 30.0
//! [control.sensors]
//! arrival_probability = 0.9
//! [control.estimator]
//! kind = "robust"               # robust (λ = `lambda`) | kalman
//! [control.feedforward]         # position-indexed learning feedforward (absent: none)
//! max_frequency_hz = 12.0       # harmonics n·v/L up to this
//! learning_rate = 1.0           # largest μ [1/s]; lowered to keep min_modulus_margin (0.7)
//! ```
//!
//! Every key has a default: the library's ([`LoopSettings::default`],
//! [`DesignSettings::default`]), except where a default follows from the scenario (the design
//! delay from the actuator delay, the estimator's catenary stiffness from the control-oriented
//! model of the scenario's catenary) — each field's doc says which.

use dpcs_core::control::actuator::DelayModel;
use dpcs_core::control::plant::{OutputWeights, UncertaintyBox};
use dpcs_core::error::{require_non_negative, require_positive};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::ConfigError;
use dpcs_lmi::synth::{Controller, DelayBound};
use serde::{Deserialize, Serialize};

use crate::design::DesignSettings;
use crate::scenario::presets::pantograph_preset;
use dpcs_core::control::closed_loop::FeedforwardLoop;
use dpcs_core::control::closed_loop::{DelayPolicy, EstimatorKind, LoopSettings};
use dpcs_core::control::feedforward::{FeedforwardSettings, PathModel};

/// Controller kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControllerKind {
    /// Controller I: designed for no input delay.
    I,
    /// Controller II: designed for a known constant delay.
    II,
    /// Controller III: designed for an unknown delay in a range.
    III,
}

/// Kind of the actuator delay in a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DelayKind {
    /// No delay.
    None,
    /// A constant delay `ms`.
    Fixed,
    /// A time-varying delay `u(t − τ(t))`, `τ` drawn uniformly in `[min_ms, max_ms]` at every
    /// control step (seeded by the sensors' seed): the seed's and Controller III's model
    /// ([`DelayModel::TimeVarying`]).
    TimeVarying,
    /// Networked packets: a delay drawn uniformly in `[min_ms, max_ms]` for every command
    /// (seeded alike); the newest-issued command that has arrived acts, which is milder than
    /// `time_varying` with the same bounds ([`DelayModel::Networked`]).
    Networked,
}

impl DelayKind {
    /// The spellings a scenario file accepts, in the order of the variants.
    pub const NAMES: [&'static str; 4] = ["none", "fixed", "time_varying", "networked"];
}

impl<'de> Deserialize<'de> for DelayKind {
    /// By name; the old spelling `random` is refused with a message that names the new one
    /// (a reader of an old file may have meant the seed's `time_varying`).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let name = String::deserialize(d)?;
        match name.as_str() {
            "none" => Ok(DelayKind::None),
            "fixed" => Ok(DelayKind::Fixed),
            "time_varying" => Ok(DelayKind::TimeVarying),
            "networked" => Ok(DelayKind::Networked),
            "random" => Err(D::Error::custom(
                "kind \"random\" is now \"networked\" (newest-arrived packets); the seed's delay \
                 u(t − τ(t)), redrawn every control step, is \"time_varying\"",
            )),
            other => Err(D::Error::unknown_variant(other, &Self::NAMES)),
        }
    }
}

/// The actuator delay of a controlled run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DelaySection {
    /// `none`, `fixed` (default), `time_varying` or `networked`.
    pub kind: DelayKind,
    /// Fixed delay \[ms\]; default 30; ≥ 0; only with `kind = "fixed"`.
    pub ms: Option<f64>,
    /// Smallest delay \[ms\]; default 0; ≥ 0; only with `kind = "time_varying"` or
    /// `"networked"`.
    pub min_ms: Option<f64>,
    /// Largest delay \[ms\]; default 30; ≥ `min_ms`; only with `kind = "time_varying"` or
    /// `"networked"`.
    pub max_ms: Option<f64>,
}

impl Default for DelaySection {
    fn default() -> Self {
        Self {
            kind: DelayKind::Fixed,
            ms: None,
            min_ms: None,
            max_ms: None,
        }
    }
}

/// Longest delay a run accepts, in control periods (the capacity of the actuator's delay line).
pub const MAX_DELAY_PERIODS: f64 = 1.0e4;

/// Library default delay [ms] (the constant 30 ms of [`LoopSettings::default`]).
const DEFAULT_DELAY_MS: f64 = 30.0;

impl DelaySection {
    /// The delay model (SI) this section describes; errors name `control.delay.*`.
    pub fn model(&self) -> Result<DelayModel, ConfigError> {
        let only = |key: &str, given: Option<f64>, kind: &str| match given {
            Some(_) => Err(ConfigError::invalid(
                format!("control.delay.{key}"),
                format!("only used with kind = \"{kind}\""),
            )),
            None => Ok(()),
        };
        let random = "time_varying\" or \"networked";
        match self.kind {
            DelayKind::None => {
                only("ms", self.ms, "fixed")?;
                only("min_ms", self.min_ms, random)?;
                only("max_ms", self.max_ms, random)?;
                Ok(DelayModel::None)
            }
            DelayKind::Fixed => {
                only("min_ms", self.min_ms, random)?;
                only("max_ms", self.max_ms, random)?;
                let ms = self.ms.unwrap_or(DEFAULT_DELAY_MS);
                require_non_negative("control.delay.ms", ms)?;
                Ok(DelayModel::Constant { tau: ms * 1e-3 })
            }
            DelayKind::TimeVarying | DelayKind::Networked => {
                only("ms", self.ms, "fixed")?;
                let lo = self.min_ms.unwrap_or(0.0);
                let hi = self.max_ms.unwrap_or(DEFAULT_DELAY_MS);
                require_non_negative("control.delay.min_ms", lo)?;
                require_non_negative("control.delay.max_ms", hi)?;
                if hi < lo {
                    return Err(ConfigError::out_of_range(
                        "control.delay.max_ms",
                        hi,
                        format!("≥ control.delay.min_ms = {lo}"),
                    ));
                }
                let (min, max) = (lo * 1e-3, hi * 1e-3);
                Ok(match self.kind {
                    DelayKind::TimeVarying => DelayModel::TimeVarying { min, max },
                    _ => DelayModel::Networked { min, max },
                })
            }
        }
    }
}

/// The sensors of each pantograph: its six stage states (one packet) and its contact force
/// (another packet), both noisy and lost at random.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSection {
    /// Noise standard deviation of the stage displacements, head first \[m\]; default 0.5 mm
    /// each; > 0.
    pub displacement_noise_m: [f64; 3],
    /// Noise standard deviation of the stage velocities, head first [m/s]; default 0.02 each;
    /// > 0.
    pub velocity_noise_m_s: [f64; 3],
    /// Noise standard deviation of the contact-force reading \[N\]; default 2; > 0.
    pub force_noise_n: f64,
    /// Noise standard deviation of an actuator force sensor \[N\]; default none (no such
    /// sensor: the estimator's input is the force the controller's own commands imply through
    /// its design's delay range); > 0. Its packets are lost like the others'.
    pub actuator_force_noise_n: Option<f64>,
    /// Probability γ̄ that a packet reaches the estimator; default 0.9; in (0, 1].
    pub arrival_probability: f64,
    /// Seed of the noise, the packet losses and the random delays (pantograph `p` uses
    /// `seed + 10 p`); default 1.
    pub seed: u64,
}

impl Default for SensorSection {
    fn default() -> Self {
        let d = LoopSettings::default();
        let n = d.state_noise_std;
        Self {
            displacement_noise_m: [n[0], n[2], n[4]],
            velocity_noise_m_s: [n[1], n[3], n[5]],
            force_noise_n: d.force_noise_std,
            actuator_force_noise_n: d.actuator_force_noise_std,
            arrival_probability: d.arrival_probability,
            seed: d.seed,
        }
    }
}

/// Estimator kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorChoice {
    /// Sensitivity-penalised robust estimator with penalty `lambda`.
    Robust,
    /// Kalman filter with intermittent observations.
    Kalman,
}

/// The state estimator of each pantograph.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSection {
    /// `robust` (default) or `kalman`.
    pub kind: EstimatorChoice,
    /// Penalty λ of the robust estimator; default 1; ≥ 0; only with `kind = "robust"`.
    pub lambda: Option<f64>,
    /// Catenary stiffness the estimator's model assumes [N/m]; default: the mean stiffness of
    /// the control-oriented model of the scenario's catenary (the value the seed's design uses;
    /// the library's bare default of 4000 N/m is only a placeholder for it); > 0.
    pub model_stiffness_n_m: Option<f64>,
    /// Standard deviation of the unknown wire force in the estimator's process model, white per
    /// control period \[N\]; default 20 (the library's; ≈ 160 is the white equivalent of the FEM's
    /// wire force, see `docs/learning-feedforward.md` §6); > 0.
    pub disturbance_std_n: Option<f64>,
}

impl Default for EstimatorSection {
    fn default() -> Self {
        Self {
            kind: EstimatorChoice::Robust,
            lambda: None,
            model_stiffness_n_m: None,
            disturbance_std_n: None,
        }
    }
}

impl EstimatorSection {
    /// The estimator this section asks for; errors name `control.estimator.*`.
    pub fn kind(&self) -> Result<EstimatorKind, ConfigError> {
        match self.kind {
            EstimatorChoice::Kalman => match self.lambda {
                Some(_) => Err(ConfigError::invalid(
                    "control.estimator.lambda",
                    "only used with kind = \"robust\"",
                )),
                None => Ok(EstimatorKind::Kalman),
            },
            EstimatorChoice::Robust => {
                let lambda = match (self.lambda, LoopSettings::default().estimator) {
                    (Some(l), _) => l,
                    (None, EstimatorKind::Robust { lambda }) => lambda,
                    (None, EstimatorKind::Kalman) => 1.0,
                };
                require_non_negative("control.estimator.lambda", lambda)?;
                Ok(EstimatorKind::Robust { lambda })
            }
        }
    }
}

/// What a run does when the actuator delay lies outside the controller's design range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DelayPolicySetting {
    /// Run and report a warning (the seed runs Controller I against delayed actuators).
    Warn,
    /// Refuse the run.
    Reject,
}

/// Relative half-widths of the collector (m1, c1, k1) box a design is robust to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UncertaintySection {
    /// Relative half-width on the head mass m1; default 0.05; in [0, 1).
    pub m1: f64,
    /// Relative half-width on the head damping c1; default 0.05; in [0, 1).
    pub c1: f64,
    /// Relative half-width on the head stiffness k1; default 0.05; in [0, 1).
    pub k1: f64,
}

impl Default for UncertaintySection {
    fn default() -> Self {
        Self {
            m1: 0.05,
            c1: 0.05,
            k1: 0.05,
        }
    }
}

/// The position-indexed learning feedforward of every pantograph (`docs/learning-feedforward.md`):
/// `u = K [x̂; ξ] + Σₙ Re(cₙ e^{jnφ})`, φ = 2π·x/L with L the scenario's span length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeedforwardSection {
    /// Highest adapted harmonic n·v/L \[Hz\]; default 12; in (0, 50].
    pub max_frequency_hz: f64,
    /// Largest learning rate μ [1/s]; default 1; in (0, 100]. The learner runs at the largest
    /// `learning_rate·2^(−k/2)` (k = 0…12) that keeps `min_modulus_margin`.
    pub learning_rate: f64,
    /// Modulus margin the learning loop keeps on its model path; default 0.7; in [0, 1).
    pub min_modulus_margin: f64,
    /// Cap on each |cₙ| \[N\]; default 40; > 0.
    pub coefficient_cap_n: f64,
    /// Harmonics whose loop-path model is off by more than this in phase are not adapted \[deg\];
    /// default 60; in (0, 90]. Checked only against an identified reference (not in a scenario
    /// run, which has none: the model is then trusted).
    pub max_phase_error_deg: f64,
    /// A harmonic whose span error grows past this factor × its first spans' is stopped;
    /// default 3; > 1.
    pub divergence_factor: f64,
    /// Σ|cₙ| ≤ budget_fraction · u_max_n; default 0.8; in (0, 1].
    pub budget_fraction: f64,
    /// Catenary stiffness of the loop-path model [N/m]; default: the control-oriented model's
    /// mean static stiffness; > 0.
    pub contact_stiffness_n_m: Option<f64>,
    /// Wire damping of the loop-path model [N·s/m]; default 2√(T·ρ) of the contact wire (the
    /// tensioned-string value; the FEM identification at 360 km/h gives 356/401 N·s/m LP/TP on
    /// the Wuhan–Guangzhou preset against 402); ≥ 0.
    pub contact_damping_n_s_m: Option<f64>,
    /// Delay of the loop-path model \[ms\]; default the middle of the delay range the controller
    /// is designed for (what the controller knows; never the actuator's own delay); ≥ 0.
    pub nominal_delay_ms: Option<f64>,
}

impl Default for FeedforwardSection {
    fn default() -> Self {
        let d = FeedforwardSettings::default();
        Self {
            max_frequency_hz: d.max_frequency_hz,
            learning_rate: d.learning_rate,
            min_modulus_margin: d.min_modulus_margin,
            coefficient_cap_n: d.coefficient_cap_n,
            max_phase_error_deg: d.max_phase_error_deg,
            divergence_factor: d.divergence_factor,
            budget_fraction: d.budget_fraction,
            contact_stiffness_n_m: None,
            contact_damping_n_s_m: None,
            nominal_delay_ms: None,
        }
    }
}

impl FeedforwardSection {
    /// The learning settings (errors name `control.feedforward.*`).
    pub fn settings(&self) -> Result<FeedforwardSettings, ConfigError> {
        let s = FeedforwardSettings {
            max_frequency_hz: self.max_frequency_hz,
            learning_rate: self.learning_rate,
            min_modulus_margin: self.min_modulus_margin,
            coefficient_cap_n: self.coefficient_cap_n,
            max_phase_error_deg: self.max_phase_error_deg,
            divergence_factor: self.divergence_factor,
            budget_fraction: self.budget_fraction,
        };
        s.validate()?;
        if let Some(k) = self.contact_stiffness_n_m {
            require_positive("control.feedforward.contact_stiffness_n_m", k)?;
        }
        if let Some(c) = self.contact_damping_n_s_m {
            require_non_negative("control.feedforward.contact_damping_n_s_m", c)?;
        }
        if let Some(d) = self.nominal_delay_ms {
            require_non_negative("control.feedforward.nominal_delay_ms", d)?;
        }
        Ok(s)
    }

    /// The feedforward of a loop on a catenary of span `span_length` \[m\], contact-wire tension
    /// `tension` \[N\] and density `density` [kg/m], COM mean stiffness `k_mean` [N/m].
    pub fn feedforward_loop(
        &self,
        span_length: f64,
        tension: f64,
        density: f64,
        k_mean: f64,
    ) -> Result<FeedforwardLoop, ConfigError> {
        let settings = self.settings()?;
        let c_w = self
            .contact_damping_n_s_m
            .unwrap_or(2.0 * (tension * density).sqrt());
        Ok(FeedforwardLoop {
            settings,
            span_length,
            model: PathModel::spring_dashpot(self.contact_stiffness_n_m.unwrap_or(k_mean), c_w),
            reference: Vec::new(),
            nominal_delay: self.nominal_delay_ms.map(|ms| ms * 1e-3),
            warm_start: Vec::new(),
        })
    }
}

/// Active control of every pantograph: design and closed loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSection {
    /// `"I"`, `"II"` or `"III"`; default `"III"`.
    pub controller: ControllerKind,
    /// Design delay \[ms\]: the delay of II, the upper bound of III (ignored by I); default: the
    /// actuator delay (`fixed`: `ms`; `random`: `max_ms`; `none`: 0); > 0 for II and III.
    pub design_delay_ms: Option<f64>,
    /// Lower design-delay bound of III \[ms\]; default: `random`'s `min_ms`, else 0; in
    /// [0, design_delay_ms]; only with `controller = "III"`.
    pub design_delay_min_ms: Option<f64>,
    /// Actuator force bound \[N\] (design and run); default 100; > 0.
    pub u_max_n: f64,
    /// Control and estimator period \[ms\]; default 1; > 0. The command is held in between.
    pub control_period_ms: f64,
    /// A delay outside the design range: `warn` (default) or `reject`.
    pub delay_policy: DelayPolicySetting,
    /// Weight of the contact-force deviation; default 1; ≥ 0.
    pub q_force: f64,
    /// Weight of the integral state ξ; default 30; ≥ 0.
    pub q_integral: f64,
    /// Weight of the actuator force; default 0.1; > 0.
    pub q_input: f64,
    /// ρ of the energy-to-peak force bound (scaled units); default: the library's
    /// ([`DesignSettings::default`]); > 0.
    pub rho: f64,
    /// Integral inequality of the delay LMIs: `jensen` (default, the seed's) or `wirtinger`
    /// (less conservative, lower γ, slower syntheses).
    pub delay_bound: DelayBound,
    /// Central spans sampled for the control-oriented stiffness model; default 2; in
    /// [1, n_spans].
    pub com_spans: usize,
    /// Relative widening of the stiffness polytope on each side; default 0.05; in [0, 0.5).
    pub com_margin: f64,
    /// An explicit gain `K` (7 entries, SI, `u = K [y1, y1', y2, y2', y3, y3', ξ]`) for every
    /// pantograph instead of the LMI design; default none (designed). `controller` and the
    /// design delay then only state what it was designed for (the delay-range check).
    pub gain: Option<[f64; 7]>,
    /// The actuator delay in the run; default fixed 30 ms.
    pub delay: DelaySection,
    /// Sensors (noise, packet loss, seed).
    pub sensors: SensorSection,
    /// State estimator.
    pub estimator: EstimatorSection,
    /// Collector uncertainty box of the design; default none (nominal collector).
    pub uncertainty: Option<UncertaintySection>,
    /// Preset name of the pantograph the design and the estimator assume (`sss400plus`,
    /// `dsa380`, `en50318`); default: each pantograph as simulated. With `[[pantographs]]
    /// params = …` describing a perturbed plant this runs a model mismatch (the seed's
    /// uncertainty cases). At most one of `nominal_preset` and `nominal_params`.
    pub nominal_preset: Option<String>,
    /// Explicit parameters of the assumed pantograph (as `[[pantographs]] params`); default none.
    pub nominal_params: Option<PantographParams>,
    /// Learning feedforward added to the feedback; default none.
    pub feedforward: Option<FeedforwardSection>,
}

impl Default for ControlSection {
    fn default() -> Self {
        let d = DesignSettings::default();
        let l = LoopSettings::default();
        Self {
            controller: ControllerKind::III,
            design_delay_ms: None,
            design_delay_min_ms: None,
            u_max_n: d.u_max,
            control_period_ms: l.control_period * 1e3,
            delay_policy: DelayPolicySetting::Warn,
            q_force: d.weights.q_force,
            q_integral: d.weights.q_integral,
            q_input: d.weights.q_input,
            rho: d.rho,
            delay_bound: d.delay_bound,
            com_spans: 2,
            com_margin: 0.05,
            gain: None,
            delay: DelaySection::default(),
            sensors: SensorSection::default(),
            estimator: EstimatorSection::default(),
            uncertainty: None,
            nominal_preset: None,
            nominal_params: None,
            feedforward: None,
        }
    }
}

impl ControlSection {
    /// `nominal_preset` or `nominal_params`, checked: the pantograph the controller and the
    /// estimator assume instead of the simulated one (none: each pantograph as simulated).
    pub fn nominal_override(&self) -> Result<Option<PantographParams>, ConfigError> {
        match (&self.nominal_preset, &self.nominal_params) {
            (Some(_), Some(_)) => Err(ConfigError::invalid(
                "control.nominal_params",
                "give either nominal_preset or nominal_params, not both",
            )),
            (Some(name), None) => pantograph_preset(name)
                .map(Some)
                .map_err(|e| e.map_field(|_| "control.nominal_preset".to_string())),
            (None, Some(p)) => {
                p.validate("control.nominal_params")?;
                Ok(Some(p.clone()))
            }
            (None, None) => Ok(None),
        }
    }

    /// The controller this section designs (or says its explicit gain was designed as).
    pub fn controller(&self) -> Result<Controller, ConfigError> {
        let (lo, hi) = self.delay.model()?.range();
        let h2 = self.design_delay_ms.map_or(hi, |ms| ms * 1e-3);
        let h1 = match (self.design_delay_min_ms, self.delay.kind) {
            (Some(ms), _) => ms * 1e-3,
            (None, DelayKind::TimeVarying | DelayKind::Networked) => lo,
            (None, _) => 0.0,
        };
        match self.controller {
            ControllerKind::I => Ok(Controller::NoDelay),
            ControllerKind::II => {
                if self.design_delay_min_ms.is_some() {
                    return Err(ConfigError::invalid(
                        "control.design_delay_min_ms",
                        "only used with controller = \"III\"",
                    ));
                }
                require_positive("control.design_delay_ms", h2 * 1e3)?;
                Ok(Controller::ConstantDelay { h: h2 })
            }
            ControllerKind::III => {
                require_positive("control.design_delay_ms", h2 * 1e3)?;
                if !(h1.is_finite() && (0.0..=h2).contains(&h1)) {
                    return Err(ConfigError::out_of_range(
                        "control.design_delay_min_ms",
                        h1 * 1e3,
                        format!("in [0, control.design_delay_ms = {}]", h2 * 1e3),
                    ));
                }
                Ok(Controller::IntervalDelay { h1, h2 })
            }
        }
    }

    /// Checks every key of the section (errors name `control.*` keys).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.controller()?;
        require_non_negative("control.q_force", self.q_force)?;
        require_non_negative("control.q_integral", self.q_integral)?;
        require_positive("control.q_input", self.q_input)?;
        require_positive("control.rho", self.rho)?;
        if let Some(gain) = self.gain {
            if gain.iter().any(|g| !g.is_finite()) {
                return Err(ConfigError::invalid(
                    "control.gain",
                    "all entries must be finite",
                ));
            }
        }
        self.uncertainty_box()?;
        self.nominal_override()?;
        if let Some(ff) = &self.feedforward {
            ff.settings()?;
        }
        // Any positive stiffness stands in for the catenary's here.
        self.loop_settings(1.0).map(|_| ())
    }

    /// Checks the section against the run it controls (`docs/input-bounds.md` §5): the plant
    /// step `dt` \[s\] no longer than the control period (the loop acts at most once per plant
    /// step, and its estimator's model assumes one period between updates), and the run's and
    /// the design's largest delay shorter than the run `duration` \[s\] (a command delayed past
    /// the end never acts) and at most [`MAX_DELAY_PERIODS`] control periods (the actuator's
    /// delay line holds that many commands). Errors name the `control.*` key.
    pub fn check_against_run(&self, dt: f64, duration: f64) -> Result<(), ConfigError> {
        require_positive("control.control_period_ms", self.control_period_ms)?;
        let period = self.control_period_ms * 1e-3;
        if dt > period * (1.0 + 1e-9) {
            return Err(ConfigError::out_of_range(
                "integrator.dt_s",
                dt,
                format!(
                    "<= control.control_period_ms = {} ms: the loop acts at most once per plant step, so a longer step skips control instants that its estimator assumes one period apart",
                    self.control_period_ms
                ),
            ));
        }
        let run_key = match self.delay.kind {
            DelayKind::Fixed => "control.delay.ms",
            _ => "control.delay.max_ms",
        };
        let (_, run_max) = self.delay.model()?.range();
        let design_max = self.controller()?.delay_range()[1];
        let line = MAX_DELAY_PERIODS * period;
        for (key, d) in [(run_key, run_max), ("control.design_delay_ms", design_max)] {
            if d >= duration || d > line {
                return Err(ConfigError::out_of_range(
                    key,
                    d * 1e3,
                    format!(
                        "< {:.4} ms: shorter than the run ({duration} s) and at most {MAX_DELAY_PERIODS:e} control periods ({:.4} ms, the actuator's delay line)",
                        duration.min(line) * 1e3,
                        line * 1e3
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The design settings this section asks for.
    pub fn settings(&self) -> DesignSettings {
        DesignSettings {
            weights: OutputWeights {
                q_force: self.q_force,
                q_integral: self.q_integral,
                q_input: self.q_input,
            },
            u_max: self.u_max_n,
            rho: self.rho,
            delay_bound: self.delay_bound,
            ..DesignSettings::default()
        }
    }

    /// The loop settings of a run, with the estimator's stiffness `k_mean` [N/m] unless
    /// `estimator.model_stiffness_n_m` overrides it. Errors name `control.*` keys.
    pub fn loop_settings(&self, k_mean: f64) -> Result<LoopSettings, ConfigError> {
        require_positive("control.u_max_n", self.u_max_n)?;
        require_positive("control.control_period_ms", self.control_period_ms)?;
        let s = &self.sensors;
        for (i, v) in s.displacement_noise_m.iter().enumerate() {
            require_positive(&format!("control.sensors.displacement_noise_m[{i}]"), *v)?;
        }
        for (i, v) in s.velocity_noise_m_s.iter().enumerate() {
            require_positive(&format!("control.sensors.velocity_noise_m_s[{i}]"), *v)?;
        }
        require_positive("control.sensors.force_noise_n", s.force_noise_n)?;
        if let Some(n) = s.actuator_force_noise_n {
            require_positive("control.sensors.actuator_force_noise_n", n)?;
        }
        let p = s.arrival_probability;
        if !(p.is_finite() && p > 0.0 && p <= 1.0) {
            return Err(ConfigError::out_of_range(
                "control.sensors.arrival_probability",
                p,
                "in (0, 1]",
            ));
        }
        let k = self.estimator.model_stiffness_n_m.unwrap_or(k_mean);
        require_positive("control.estimator.model_stiffness_n_m", k)?;
        let disturbance_std = self
            .estimator
            .disturbance_std_n
            .unwrap_or(LoopSettings::default().disturbance_std);
        require_positive("control.estimator.disturbance_std_n", disturbance_std)?;
        let (d, v) = (s.displacement_noise_m, s.velocity_noise_m_s);
        Ok(LoopSettings {
            control_period: self.control_period_ms * 1e-3,
            delay: self.delay.model()?,
            u_max: self.u_max_n,
            estimator: self.estimator.kind()?,
            state_noise_std: [d[0], v[0], d[1], v[1], d[2], v[2]],
            force_noise_std: s.force_noise_n,
            actuator_force_noise_std: s.actuator_force_noise_n,
            arrival_probability: p,
            model_stiffness: k,
            disturbance_std,
            delay_policy: match self.delay_policy {
                DelayPolicySetting::Warn => DelayPolicy::Warn,
                DelayPolicySetting::Reject => DelayPolicy::Reject,
            },
            seed: s.seed,
            feedforward: None,
        })
    }

    /// The collector uncertainty box of the design, checked (none: the nominal collector).
    pub fn uncertainty_box(&self) -> Result<Option<UncertaintyBox>, ConfigError> {
        let Some(u) = self.uncertainty else {
            return Ok(None);
        };
        let b = UncertaintyBox {
            m1: u.m1,
            c1: u.c1,
            k1: u.k1,
        };
        b.validate()
            .map_err(|e| e.map_field(|f| f.replace("uncertainty.", "control.uncertainty.")))?;
        Ok(Some(b))
    }
}
