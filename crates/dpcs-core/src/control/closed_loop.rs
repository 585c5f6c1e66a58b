//! The closed loop of each pantograph on the FEM plant, plugged into the simulator as an
//! [`Actuation`].
//!
//! Per pantograph, at every control instant `t_j = j·T_c` (default `T_c` = 1 ms, independent of the
//! plant step; the command is held in between):
//!
//! 1. the sensor reads the six mechanical states (deviations from the static start, noisy, lost
//!    with probability 1 − γ̄, seeded) and, separately, the contact force (noisy, lost alike);
//! 2. the estimator (robust §F.3 by default, or the intermittent Kalman filter) predicts with the
//!    force the controller **expects** to have acted over the last control period — its own
//!    saturated commands through the delay range its design assumes
//!    ([`crate::control::command_history`]: the command `h` ago for a known constant delay, the
//!    expectation over `[h1, h2]` for an unknown one), never the actuator's realisation — or,
//!    with an actuator force sensor ([`LoopSettings::actuator_force_noise_std`]), its arrived
//!    reading; then it updates with what arrived;
//! 3. `ξ += (F_meas − F_r) T_c` with the last force reading that arrived (§F.5: the controller
//!    integrates the measured force itself);
//! 4. `u = K [x̂; ξ] (+ v)` (the static part `u0` is 0 here, see below) — `v` the position-indexed learning feedforward if
//!    [`LoopSettings::feedforward`] is set ([`crate::control::feedforward`]; it adapts on arrived force
//!    readings and freezes while the command saturates) — is commanded to the [`Actuator`]: saturation `|u| ≤ u_max`, then the fixed
//!    delay, the per-step time-varying delay `u(t − τ(t))` ([`DelayModel::TimeVarying`], the
//!    seed's) or the per-command random delay with newest-arrived semantics
//!    ([`DelayModel::Networked`]); the design-range check uses the delay bounds of either.
//!
//! Deviation coordinates are taken about the FEM's static start (the pantograph at rest under
//! `F_l + F_aero` against the wire). The reference force is `F_r = F_l + F_aero(v)`: over a run the
//! stage accelerations average to zero, so the passive mean contact force is the sum of the
//! constant upward forces less the roof spring force (k3 = 0.1 N/m: < 0.01 N) — tracking this
//! `F_r` with the integral state keeps the passive mean, and the feedforward `u0` relative to the
//! passive pantograph is 0.
//!
//! ```no_run
//! # use dpcs_core::control::closed_loop::{ClosedLoop, LoopSettings, PantographLoopSpec};
//! # fn demo(model: &dpcs_core::Model, spec: Vec<PantographLoopSpec>) -> Result<(), Box<dyn std::error::Error>> {
//! let mut lp = ClosedLoop::new(model, spec, &LoopSettings::default())?;
//! let res = dpcs_core::simulate_with(model, &mut lp)?;
//! lp.check()?; // an estimator failure inside the loop surfaces here
//! println!("|u|max LP {} N", lp.u_max_abs()[0]);
//! # Ok(()) }
//! ```

use std::time::Instant;

use crate::control::actuator::{Actuator, ActuatorMemory, DelayModel};
use crate::control::command_history::CommandHistory;
use crate::control::estimation::{
    pantograph_model, Arrival, EstimationError, Estimator, EstimatorMemory, IntermittentKalman,
    PantographModelConfig, RobustEstimator, Sensor, SensorConfig, SensorMemory, Signal,
};
use crate::error::{require_positive, ConfigError};
use crate::model::state::State;
use crate::model::Model;
use crate::pantograph::PantographParams;
use crate::step::simulation::Actuation;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::control::feedforward::{
    FeedforwardReport, FeedforwardSettings, HarmonicLearner, LearnerMemory, PathModel,
};

/// Why a closed loop could not be built or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoopError {
    /// Bad input.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The estimator failed during the run.
    #[error("pantograph {pantograph} at t = {time:.4} s: {source}")]
    Estimation {
        /// Pantograph index.
        pantograph: usize,
        /// Simulation time \[s\].
        time: f64,
        /// The failure.
        source: EstimationError,
    },
    /// A measurement that reached the loop is not finite (a failed sensor, or a plant state
    /// that is no longer finite); the loop stops before using it.
    #[error(
        "pantograph {pantograph} at t = {time:.4} s: measured {channel} is not finite ({value})"
    )]
    NonFiniteMeasurement {
        /// Pantograph index.
        pantograph: usize,
        /// Simulation time \[s\].
        time: f64,
        /// Which channel (`y1`, `y1'`, …, `contact force`).
        channel: &'static str,
        /// The value read.
        value: f64,
    },
    /// The actuator's delay range is outside the range the controller was designed for (only
    /// with [`DelayPolicy::Reject`]).
    #[error("pantograph {pantograph}: actuator delay [{lo_ms}, {hi_ms}] ms is outside controller {controller}'s design range [{design_lo_ms}, {design_hi_ms}] ms")]
    DelayOutsideDesign {
        /// Pantograph index.
        pantograph: usize,
        /// Controller label.
        controller: &'static str,
        /// Actual delay range \[ms\].
        lo_ms: f64,
        /// Actual delay range \[ms\].
        hi_ms: f64,
        /// Design delay range \[ms\].
        design_lo_ms: f64,
        /// Design delay range \[ms\].
        design_hi_ms: f64,
    },
}

/// Which estimator closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum EstimatorKind {
    /// Sensitivity-penalised robust estimator (§F.3) with penalty λ ≥ 0, desensitised to
    /// (m1, c1, k1) per unit of the ±5 % half-widths.
    Robust {
        /// Penalty λ.
        lambda: f64,
    },
    /// Kalman filter with intermittent observations (§F.1).
    Kalman,
}

/// What to do when the actuator delay lies outside a controller's design range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DelayPolicy {
    /// Build the loop and record a warning ([`ClosedLoop::warnings`]); the seed runs Controller I
    /// (designed for no delay) against delayed actuators, so this is the default.
    Warn,
    /// Refuse with [`LoopError::DelayOutsideDesign`].
    Reject,
}

/// Settings shared by every pantograph loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopSettings {
    /// Control (and estimator) period \[s\]; default 1e-3; > 0.
    pub control_period: f64,
    /// Actuator delay; default constant 30 ms.
    pub delay: DelayModel,
    /// Actuator force bound \[N\]; default 100; > 0.
    pub u_max: f64,
    /// Estimator; default robust, λ = 1.
    pub estimator: EstimatorKind,
    /// Noise of the six state channels [m, m/s, …]; default 0.5 mm and 0.02 m/s.
    pub state_noise_std: [f64; 6],
    /// Noise of the force channel \[N\]; default 2 N.
    pub force_noise_std: f64,
    /// Noise of an actuator force sensor \[N\], lost with the same probability as the other
    /// packets; default `None` = no such sensor (the estimator's input is then the force the
    /// controller's own commands imply, [`crate::control::command_history`]); > 0.
    pub actuator_force_noise_std: Option<f64>,
    /// Arrival probability γ̄ of each measurement packet; default 0.9; in (0, 1].
    pub arrival_probability: f64,
    /// Catenary stiffness the estimator assumes [N/m]; default 4000 (set it to the COM mean).
    pub model_stiffness: f64,
    /// Standard deviation of the unknown wire force d in the estimator's process model, white and
    /// held over each control period \[N\]; default 20 (the estimator library's). A slow
    /// disturbance of RMS σ_d and correlation time τ_c has the low-frequency power of a white
    /// one of σ_d·√(2τ_c/T_c) per sample: ≈ 160 N for σ_d ≈ 40 N and a 20 Hz band
    /// (`docs/learning-feedforward.md` §6); > 0.
    pub disturbance_std: f64,
    /// Behaviour for delays outside the design range; default warn.
    pub delay_policy: DelayPolicy,
    /// Seed of the sensor noise, arrivals and random delays (pantograph p uses seed + 10 p).
    pub seed: u64,
    /// Position-indexed learning feedforward added to the feedback; default none.
    pub feedforward: Option<FeedforwardLoop>,
}

/// The learning feedforward of a closed loop ([`crate::control::feedforward`]): `u = K [x̂; ξ] + v`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeedforwardLoop {
    /// Learning settings.
    pub settings: FeedforwardSettings,
    /// Span length L of the phase φ = 2π·x/L \[m\] (x the contact point's absolute position).
    pub span_length: f64,
    /// The catenary model the loop path T̂ₙ is computed on (spring+dashpot).
    pub model: PathModel,
    /// Per pantograph, the impedance the phase check runs against (the FEM's, identified at that
    /// pantograph); a pantograph without an entry is not checked.
    pub reference: Vec<PathModel>,
    /// Delay of the loop-path model \[s\]; default `None` = the middle of the delay range the
    /// gain was designed for ([`GainDesign::delay_range`]: what the controller knows, never the
    /// actuator's own delay model); one control period (the hold) is added either way.
    pub nominal_delay: Option<f64>,
    /// Coefficients to start from, per pantograph (learning across passages); empty = zeros.
    pub warm_start: Vec<Vec<[f64; 2]>>,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            control_period: 1e-3,
            delay: DelayModel::Constant { tau: 0.03 },
            u_max: 100.0,
            estimator: EstimatorKind::Robust { lambda: 1.0 },
            state_noise_std: [5e-4, 0.02, 5e-4, 0.02, 5e-4, 0.02],
            force_noise_std: 2.0,
            actuator_force_noise_std: None,
            arrival_probability: 0.9,
            model_stiffness: 4000.0,
            disturbance_std: 20.0,
            delay_policy: DelayPolicy::Warn,
            seed: 1,
            feedforward: None,
        }
    }
}

impl LoopSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        require_positive("loop.control_period", self.control_period)?;
        require_positive("loop.u_max", self.u_max)?;
        self.delay.validate("loop.delay")?;
        require_positive("loop.force_noise_std", self.force_noise_std)?;
        if let Some(s) = self.actuator_force_noise_std {
            require_positive("loop.actuator_force_noise_std", s)?;
        }
        require_positive("loop.model_stiffness", self.model_stiffness)?;
        require_positive("loop.disturbance_std", self.disturbance_std)?;
        if let EstimatorKind::Robust { lambda } = self.estimator {
            crate::error::require_non_negative("loop.estimator.lambda", lambda)?;
        }
        if let Some(ff) = &self.feedforward {
            ff.settings.validate()?;
            require_positive("control.feedforward.span_length", ff.span_length)?;
            if let Some(d) = ff.nominal_delay {
                crate::error::require_non_negative("control.feedforward.nominal_delay", d)?;
            }
        }
        Ok(())
    }
}

/// What a gain was designed for, as far as the loop needs to know: a label for messages and the
/// actuator delay range `[h1, h2]` \[s\] the design certifies (`[0, 0]` for a delay-free design,
/// `[h, h]` for a known constant delay).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GainDesign {
    /// Controller label (`"I"`, `"II"`, `"III"`, or the user's own).
    pub label: &'static str,
    /// Delay range the design covers \[s\], `h1 ≤ h2`.
    pub delay_range: [f64; 2],
}

/// One pantograph's controller: the nominal parameters the estimator uses, the gain and what it
/// was designed for.
#[derive(Debug, Clone, PartialEq)]
pub struct PantographLoopSpec {
    /// Nominal pantograph (the estimator's model; the plant may differ).
    pub nominal: PantographParams,
    /// Gain `ũ = K [ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3', ξ]` (SI); all zeros = estimator only, no control.
    pub gain: [f64; 7],
    /// What the gain was designed for (for the delay-range check).
    pub design: GainDesign,
    /// Reference force `F_r` \[N\] (normally `F_l + F_aero(v)`).
    pub reference_force: f64,
}

/// Running squared-error sums of the estimate over a time window.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EstimationErrorStats {
    /// Σ (x̂ − x)² per mechanical state.
    pub sum_sq: [f64; 6],
    /// Samples summed.
    pub n: u64,
}

impl EstimationErrorStats {
    /// Root-mean-square error per state [m, m/s, …].
    pub fn rmse(&self) -> [f64; 6] {
        let n = self.n.max(1) as f64;
        self.sum_sq.map(|s| (s / n).sqrt())
    }
}

/// What one pantograph's loop measured, estimated and did at its latest control instant
/// ([`ClosedLoop::snapshot`]); deviation coordinates about the static start, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopSnapshot {
    /// The control instant \[s\] (NaN before the first).
    pub time: f64,
    /// Measured stage states `[y1, y1', y2, y2', y3, y3']`: `η·x + v` (a lost channel carries
    /// its noise only).
    pub y: [f64; 6],
    /// Whether each state channel reached the estimator.
    pub arrived: [bool; 6],
    /// Measured contact-force deviation `η·(F − F_r) + v` \[N\] (noise only when lost).
    pub force_y: f64,
    /// Whether the force reading reached the controller.
    pub force_arrived: bool,
    /// State estimate x̂ after this instant's update.
    pub estimate: [f64; 6],
    /// Integral state ξ [N·s].
    pub xi: f64,
    /// Controller output `K [x̂; ξ]` (+ the feedforward) before saturation \[N\].
    pub command: f64,
    /// The command after saturation `|u| ≤ u_max` \[N\].
    pub command_saturated: f64,
    /// Feedforward part of the command `v = Σ Re(cₙ e^{jnφ})` \[N\] (0 without feedforward).
    pub feedforward: f64,
    /// Delay drawn for this command \[s\].
    pub delay: f64,
    /// Actuator force acting over the latest plant step \[N\] (a delayed, saturated command).
    pub applied: f64,
}

/// Names of the six state channels, in measurement order.
const STATE_CHANNELS: [&str; 6] = ["y1", "y1'", "y2", "y2'", "y3", "y3'"];

struct PantographLoop {
    gain: [f64; 7],
    fr: f64,
    estimator: Box<dyn Estimator + Send>,
    sensor: Sensor,
    force_sensor: Sensor,
    /// The actuator force sensor, if fitted (a scalar channel; its reading is the applied force).
    actuator_force_sensor: Option<Sensor>,
    actuator: Actuator,
    /// The commands issued and the design's delay range: the estimator's input.
    commands: CommandHistory,
    learner: Option<HarmonicLearner>,
    vars: LoopVars,
    window: (f64, f64),
}

/// The loop's plain values carried from one control instant to the next: integral state,
/// latest readings and command, the sums of the expected applied force, |u|max and error sums
/// (a checkpoint holds them as they are).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct LoopVars {
    x_ref: [f64; 6],
    xi: f64,
    last_force: f64,
    /// Σ over the plant steps since the last control instant of the force the commands imply.
    expected_sum: f64,
    expected_n: u32,
    started: bool,
    y: [f64; 6],
    arrived: [bool; 6],
    force_y: f64,
    force_arrived: bool,
    command: f64,
    command_saturated: f64,
    feedforward_part: f64,
    applied: f64,
    // NaN before the first control instant.
    #[serde(with = "crate::portable_f64")]
    sampled_at: f64,
    u_max_abs: f64,
    errors: EstimationErrorStats,
}

/// What one pantograph's loop carries from one control instant to the next (estimator, sensors,
/// actuator, learner and the plain values), for a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PantographLoopMemory {
    estimator: EstimatorMemory,
    sensor: SensorMemory,
    force_sensor: SensorMemory,
    actuator_force_sensor: Option<SensorMemory>,
    actuator: ActuatorMemory,
    commands: CommandHistory,
    learner: Option<LearnerMemory>,
    vars: LoopVars,
}

/// What a [`ClosedLoop`] carries between plant steps ([`ClosedLoop::memory`]): serialisable, so
/// that a controlled run can be checkpointed and resumed bit-identically on a loop built from
/// the same scenario. The gains, models, settings and error windows are not part of it: they
/// come from the rebuilt loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopMemory {
    loops: Vec<PantographLoopMemory>,
    next_control: f64,
    busy_s: f64,
}

/// The closed loops of all pantographs, as one [`Actuation`].
pub struct ClosedLoop {
    loops: Vec<PantographLoop>,
    period: f64,
    next_control: f64,
    warnings: Vec<String>,
    error: Option<LoopError>,
    busy_s: f64,
}

impl std::fmt::Debug for ClosedLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("pantographs", &self.loops.len())
            .field("period", &self.period)
            .field("warnings", &self.warnings)
            .finish()
    }
}

/// Whether the actual delay range `[lo, hi]` lies in the design range of `d` (1 µs slack).
fn delay_within(d: &GainDesign, lo: f64, hi: f64) -> bool {
    let [a, b] = d.delay_range;
    lo >= a - 1e-6 && hi <= b + 1e-6
}

impl ClosedLoop {
    /// Builds one loop per pantograph of `model` (`specs.len()` must equal the pantograph count).
    ///
    /// Errors: bad settings (`loop.*`), `u_max` ≤ 0, negative delays, a spec count mismatch, a
    /// delay outside the design range with [`DelayPolicy::Reject`].
    pub fn new(
        model: &Model,
        specs: Vec<PantographLoopSpec>,
        settings: &LoopSettings,
    ) -> Result<Self, LoopError> {
        settings.validate()?;
        if specs.len() != model.n_pantographs() {
            return Err(ConfigError::invalid(
                "loop.specs",
                format!(
                    "needs one spec per pantograph ({}), got {}",
                    model.n_pantographs(),
                    specs.len()
                ),
            )
            .into());
        }
        let (lo, hi) = settings.delay.range();
        let mut warnings = Vec::new();
        let mut loops = Vec::with_capacity(specs.len());
        for (p, spec) in specs.into_iter().enumerate() {
            if spec.nominal.n_stages() != 3 {
                return Err(ConfigError::invalid(
                    format!("loop.specs[{p}].nominal"),
                    "the control-oriented model needs a three-stage pantograph",
                )
                .into());
            }
            if spec.gain.iter().any(|g| !g.is_finite()) {
                return Err(ConfigError::invalid(
                    format!("loop.specs[{p}].gain"),
                    "all entries must be finite",
                )
                .into());
            }
            let [h1, h2] = spec.design.delay_range;
            if !(h1.is_finite() && h2.is_finite() && 0.0 <= h1 && h1 <= h2) {
                return Err(ConfigError::invalid(
                    format!("loop.specs[{p}].design.delay_range"),
                    format!("needs finite 0 ≤ h1 ≤ h2 [s], got [{h1}, {h2}]"),
                )
                .into());
            }
            crate::error::require_finite(
                &format!("loop.specs[{p}].reference_force"),
                spec.reference_force,
            )?;
            if !delay_within(&spec.design, lo, hi) {
                let [a, b] = spec.design.delay_range;
                let e = LoopError::DelayOutsideDesign {
                    pantograph: p,
                    controller: spec.design.label,
                    lo_ms: lo * 1e3,
                    hi_ms: hi * 1e3,
                    design_lo_ms: a * 1e3,
                    design_hi_ms: b * 1e3,
                };
                match settings.delay_policy {
                    DelayPolicy::Reject => return Err(e),
                    DelayPolicy::Warn => warnings.push(e.to_string()),
                }
            }
            loops.push(build_loop(p, spec, settings, model.speed())?);
        }
        Ok(Self {
            loops,
            period: settings.control_period,
            next_control: 0.0,
            warnings,
            error: None,
            busy_s: 0.0,
        })
    }

    /// Warnings recorded at construction (delays outside a design range).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// `Err` with the first failure inside the loop, if any (the loop then held its last command).
    pub fn check(&self) -> Result<(), LoopError> {
        match &self.error {
            Some(e) => Err(e.clone()),
            None => Ok(()),
        }
    }

    /// Largest |commanded force after saturation| per pantograph \[N\].
    pub fn u_max_abs(&self) -> Vec<f64> {
        self.loops.iter().map(|l| l.vars.u_max_abs).collect()
    }

    /// Saturated commands and total commands per pantograph.
    pub fn saturation_counts(&self) -> Vec<(u64, u64)> {
        self.loops
            .iter()
            .map(|l| l.actuator.saturation_count())
            .collect()
    }

    /// Wall time spent in sensing, estimation and control \[s\].
    pub fn busy_s(&self) -> f64 {
        self.busy_s
    }

    /// Sets the window `[t_a, t_b]` \[s\] over which pantograph `p`'s estimation error is summed.
    pub fn set_error_window(&mut self, p: usize, window: (f64, f64)) {
        if let Some(l) = self.loops.get_mut(p) {
            l.window = window;
        }
    }

    /// What pantograph `p`'s loop measured, estimated and commanded at its latest control
    /// instant, and the force its actuator applied over the latest plant step (`None` for an
    /// unknown `p`).
    pub fn snapshot(&self, p: usize) -> Option<LoopSnapshot> {
        let l = self.loops.get(p)?;
        let mut estimate = [0.0; 6];
        for (e, x) in estimate.iter_mut().zip(l.estimator.estimate()) {
            *e = *x;
        }
        Some(LoopSnapshot {
            time: l.vars.sampled_at,
            y: l.vars.y,
            arrived: l.vars.arrived,
            force_y: l.vars.force_y,
            force_arrived: l.vars.force_arrived,
            estimate,
            xi: l.vars.xi,
            command: l.vars.command,
            command_saturated: l.vars.command_saturated,
            feedforward: l.vars.feedforward_part,
            delay: l.actuator.last_delay(),
            applied: l.vars.applied,
        })
    }

    /// The learning feedforward of each pantograph at this point of the run (`None` without).
    pub fn feedforward_reports(&self) -> Vec<Option<FeedforwardReport>> {
        self.loops
            .iter()
            .map(|l| l.learner.as_ref().map(FeedforwardReport::of))
            .collect()
    }

    /// The loop's memory between plant steps, for a checkpoint.
    ///
    /// Errors: the loop has failed ([`check`](Self::check)'s error): a run stops there and is
    /// not continued.
    pub fn memory(&self) -> Result<LoopMemory, LoopError> {
        self.check()?;
        let loops = self
            .loops
            .iter()
            .map(|l| PantographLoopMemory {
                estimator: l.estimator.memory(),
                sensor: l.sensor.memory(),
                force_sensor: l.force_sensor.memory(),
                actuator_force_sensor: l.actuator_force_sensor.as_ref().map(Sensor::memory),
                actuator: l.actuator.memory(),
                commands: l.commands.clone(),
                learner: l.learner.as_ref().map(HarmonicLearner::memory),
                vars: l.vars.clone(),
            })
            .collect();
        Ok(LoopMemory {
            loops,
            next_control: self.next_control,
            busy_s: self.busy_s,
        })
    }

    /// Continues from `memory` (taken with [`memory`](Self::memory) on a loop built from the
    /// same scenario); `field` prefixes the error keys (e.g. `checkpoint.control`).
    ///
    /// Errors: another pantograph count, estimator size, delay line or harmonic count, a
    /// learner present in one and not the other (`field.loops[p].*`). Nothing is changed then.
    pub fn restore(&mut self, field: &str, memory: &LoopMemory) -> Result<(), ConfigError> {
        if memory.loops.len() != self.loops.len() {
            return Err(ConfigError::invalid(
                format!("{field}.loops"),
                format!(
                    "has {} pantograph loops, this closed loop has {}",
                    memory.loops.len(),
                    self.loops.len()
                ),
            ));
        }
        // Check every part on copies first (the estimators in place, undone on a refusal): a
        // refusal half-way must leave this loop as it was.
        let mut restored = Vec::with_capacity(self.loops.len());
        for (p, (l, m)) in self.loops.iter().zip(&memory.loops).enumerate() {
            let at = format!("{field}.loops[{p}]");
            let mut actuator = l.actuator.clone();
            actuator.restore(&format!("{at}.actuator"), &m.actuator)?;
            let mut commands = l.commands.clone();
            commands.restore(&format!("{at}.commands"), &m.commands)?;
            if l.actuator_force_sensor.is_some() != m.actuator_force_sensor.is_some() {
                return Err(ConfigError::invalid(
                    format!("{at}.actuator_force_sensor"),
                    if l.actuator_force_sensor.is_some() {
                        "is missing; this loop has an actuator force sensor"
                    } else {
                        "is present; this loop has no actuator force sensor"
                    },
                ));
            }
            let learner = match (&l.learner, &m.learner) {
                (None, None) => None,
                (Some(h), Some(hm)) => {
                    let mut h = h.clone();
                    h.restore(&format!("{at}.learner"), hm)?;
                    Some(h)
                }
                (have, _) => {
                    return Err(ConfigError::invalid(
                        format!("{at}.learner"),
                        if have.is_some() {
                            "is missing; this loop has a learning feedforward"
                        } else {
                            "is present; this loop has no learning feedforward"
                        },
                    ))
                }
            };
            restored.push((actuator, learner, commands));
        }
        let before: Vec<EstimatorMemory> =
            self.loops.iter().map(|l| l.estimator.memory()).collect();
        for p in 0..self.loops.len() {
            let at = format!("{field}.loops[{p}].estimator");
            if let Err(e) = self.loops[p]
                .estimator
                .restore(&at, &memory.loops[p].estimator)
            {
                for (l, b) in self.loops.iter_mut().zip(&before).take(p) {
                    l.estimator.restore(field, b)?;
                }
                return Err(e);
            }
        }
        for ((l, m), (actuator, learner, commands)) in
            self.loops.iter_mut().zip(&memory.loops).zip(restored)
        {
            l.actuator = actuator;
            l.learner = learner;
            l.commands = commands;
            l.sensor.restore(&m.sensor);
            l.force_sensor.restore(&m.force_sensor);
            if let (Some(s), Some(sm)) = (&mut l.actuator_force_sensor, &m.actuator_force_sensor) {
                s.restore(sm);
            }
            l.vars = m.vars.clone();
        }
        self.next_control = memory.next_control;
        self.busy_s = memory.busy_s;
        Ok(())
    }

    /// Number of pantograph loops.
    pub fn n_pantographs(&self) -> usize {
        self.loops.len()
    }

    /// Estimation-error sums per pantograph over its window.
    pub fn estimation_errors(&self) -> Vec<EstimationErrorStats> {
        self.loops.iter().map(|l| l.vars.errors).collect()
    }

    fn control(&mut self, model: &Model, state: &State) -> Result<(), LoopError> {
        let ts = self.period;
        for (p, l) in self.loops.iter_mut().enumerate() {
            let mut truth = [0.0; 6];
            for s in 0..3 {
                truth[2 * s] = state.stage_displacement(model, p, s);
                truth[2 * s + 1] = state.stage_velocity(model, p, s);
            }
            if !l.vars.started {
                l.vars.x_ref = truth;
                l.vars.started = true;
            }
            for (t, r) in truth.iter_mut().zip(&l.vars.x_ref) {
                *t -= r;
            }
            let force_dev = state.contacts[p].force - l.fr;
            let mut yf = [0.0];
            let mut af = [false];
            let failed = |e: EstimationError| LoopError::Estimation {
                pantograph: p,
                time: state.time,
                source: e,
            };
            l.sensor
                .measure(&truth, force_dev, &mut l.vars.y, &mut l.vars.arrived)
                .map_err(|e| failed(e.into()))?;
            l.force_sensor
                .measure(&truth, force_dev, &mut yf, &mut af)
                .map_err(|e| failed(e.into()))?;
            let readings = l.vars.y.iter().zip(&l.vars.arrived).zip(STATE_CHANNELS);
            let force_reading = (&yf[0], &af[0]);
            for ((value, _), channel) in readings
                .chain(std::iter::once((force_reading, "contact force")))
                .filter(|((_, arrived), _)| **arrived)
            {
                if !value.is_finite() {
                    return Err(LoopError::NonFiniteMeasurement {
                        pantograph: p,
                        time: state.time,
                        channel,
                        value: *value,
                    });
                }
            }
            if state.step > 0 {
                // The estimator's input: the force the commands imply over the last period, or
                // the actuator force sensor's reading when one arrived.
                let mut input = if l.vars.expected_n > 0 {
                    l.vars.expected_sum / l.vars.expected_n as f64
                } else {
                    0.0
                };
                if let Some(s) = &mut l.actuator_force_sensor {
                    let (mut ya, mut aa) = ([0.0], [false]);
                    s.measure(&truth, l.vars.applied, &mut ya, &mut aa)
                        .map_err(|e| failed(e.into()))?;
                    if aa[0] {
                        if !ya[0].is_finite() {
                            return Err(LoopError::NonFiniteMeasurement {
                                pantograph: p,
                                time: state.time,
                                channel: "actuator force",
                                value: ya[0],
                            });
                        }
                        input = ya[0];
                    }
                }
                l.estimator
                    .step(&[input], &l.vars.y, Arrival::Channels(&l.vars.arrived))
                    .map_err(failed)?;
                if af[0] {
                    l.vars.last_force = yf[0];
                }
                l.vars.xi += l.vars.last_force * ts;
            } else if af[0] {
                l.vars.last_force = yf[0];
            }
            l.vars.expected_sum = 0.0;
            l.vars.expected_n = 0;
            let xh = l.estimator.estimate();
            if state.time >= l.window.0 && state.time <= l.window.1 {
                for (i, s) in l.vars.errors.sum_sq.iter_mut().enumerate() {
                    let e = xh[i] - truth[i];
                    *s += e * e;
                }
                l.vars.errors.n += 1;
            }
            let mut u = l.gain[6] * l.vars.xi;
            for (g, x) in l.gain.iter().zip(xh) {
                u += g * x;
            }
            let x_contact = state.contacts[p].x;
            if let Some(learner) = &l.learner {
                l.vars.feedforward_part = learner.output(x_contact);
                u += l.vars.feedforward_part;
            }
            let sat = l.actuator.command(state.time, u);
            l.commands.issue(state.time, sat);
            if let Some(learner) = &mut l.learner {
                // Anti-windup: no learning while the command is at its bound.
                let saturated = sat != u;
                let reading = (state.step > 0 && af[0]).then_some(yf[0]);
                learner.update(x_contact, state.time, reading, saturated);
            }
            l.vars.u_max_abs = l.vars.u_max_abs.max(sat.abs());
            l.vars.force_y = yf[0];
            l.vars.force_arrived = af[0];
            l.vars.command = u;
            l.vars.command_saturated = sat;
            l.vars.sampled_at = state.time;
        }
        Ok(())
    }
}

fn build_loop(
    p: usize,
    spec: PantographLoopSpec,
    settings: &LoopSettings,
    speed: f64,
) -> Result<PantographLoop, LoopError> {
    let seed = settings.seed.wrapping_add(10 * p as u64);
    let n = &spec.nominal;
    let channels: Vec<Signal> = (0..3)
        .flat_map(|s| [Signal::Displacement(s), Signal::Velocity(s)])
        .collect();
    let sensor_cfg = SensorConfig {
        channels,
        noise_std: settings.state_noise_std.to_vec(),
        arrival_probability: settings.arrival_probability,
        seed,
        ..Default::default()
    };
    let force_cfg = SensorConfig {
        channels: vec![Signal::ContactForce],
        noise_std: vec![settings.force_noise_std],
        arrival_probability: settings.arrival_probability,
        seed: seed.wrapping_add(1),
        ..Default::default()
    };
    let em = pantograph_model(
        n,
        &sensor_cfg,
        &PantographModelConfig {
            sample_time: settings.control_period,
            stiffness: settings.model_stiffness,
            disturbance_std: settings.disturbance_std,
            ..Default::default()
        },
    )?;
    let x0 = [0.0; 6];
    // Start covariance: the static start is known to about the sensor noise.
    let p0 = DMatrix::from_fn(6, 6, |i, j| {
        if i == j {
            settings.state_noise_std[i].powi(2)
        } else {
            0.0
        }
    });
    let estimator: Box<dyn Estimator + Send> = match settings.estimator {
        EstimatorKind::Kalman => Box::new(IntermittentKalman::new(em.model, &x0, &p0)?),
        EstimatorKind::Robust { lambda } => Box::new(RobustEstimator::new(
            em.model,
            &em.sensitivity,
            lambda,
            &x0,
            &p0,
        )?),
    };
    let [h1, h2] = spec.design.delay_range;
    let learner = match &settings.feedforward {
        None => None,
        Some(ff) => {
            let delay = ff.nominal_delay.unwrap_or(0.5 * (h1 + h2)) + settings.control_period;
            let mut learner = HarmonicLearner::new(
                &ff.settings,
                settings.u_max,
                n,
                &spec.gain,
                delay,
                speed,
                ff.span_length,
                settings.control_period,
                &ff.model,
                ff.reference.get(p),
            )?;
            if let Some(c) = ff.warm_start.get(p) {
                learner.warm_start(c);
            }
            Some(learner)
        }
    };
    let actuator_force_sensor = match settings.actuator_force_noise_std {
        None => None,
        Some(noise) => Some(Sensor::new(
            SensorConfig {
                // A scalar channel: its `force` argument carries the applied actuator force.
                channels: vec![Signal::ContactForce],
                noise_std: vec![noise],
                arrival_probability: settings.arrival_probability,
                seed: seed.wrapping_add(3),
                ..Default::default()
            },
            3,
        )?),
    };
    Ok(PantographLoop {
        gain: spec.gain,
        fr: spec.reference_force,
        estimator,
        sensor: Sensor::new(sensor_cfg, 3)?,
        force_sensor: Sensor::new(force_cfg, 3)?,
        actuator_force_sensor,
        commands: CommandHistory::new(spec.design.delay_range, settings.control_period, 0.0)?,
        actuator: Actuator::new(
            settings.delay,
            settings.u_max,
            settings.control_period,
            0.0,
            seed.wrapping_add(2),
        )?,
        learner,
        vars: LoopVars {
            x_ref: [0.0; 6],
            xi: 0.0,
            last_force: 0.0,
            expected_sum: 0.0,
            expected_n: 0,
            started: false,
            y: [0.0; 6],
            arrived: [false; 6],
            force_y: 0.0,
            force_arrived: false,
            command: 0.0,
            command_saturated: 0.0,
            feedforward_part: 0.0,
            applied: 0.0,
            sampled_at: f64::NAN,
            u_max_abs: 0.0,
            errors: EstimationErrorStats::default(),
        },
        window: (f64::NEG_INFINITY, f64::INFINITY),
    })
}

impl ClosedLoop {
    /// The loop's part of one plant step: at a control instant, sense, estimate and command
    /// (every pantograph); then the force each actuator applies over the step from `state.time`
    /// into `forces`. An estimator failure stops here with the pantograph and time, before the
    /// step (`dpcs::run::Run` ends the run there).
    pub fn try_actuate(
        &mut self,
        model: &Model,
        state: &State,
        forces: &mut [f64],
    ) -> Result<(), LoopError> {
        let t0 = Instant::now();
        let outcome = self.actuate_timed(model, state, forces);
        self.busy_s += t0.elapsed().as_secs_f64();
        outcome
    }

    fn actuate_timed(
        &mut self,
        model: &Model,
        state: &State,
        forces: &mut [f64],
    ) -> Result<(), LoopError> {
        if let Some(e) = &self.error {
            return Err(e.clone());
        }
        if state.time >= self.next_control - 1e-9 {
            if let Err(e) = self.control(model, state) {
                self.error = Some(e.clone());
                return Err(e);
            }
            // Next instant on the grid j·T_c (no drift from repeated addition).
            let j = ((state.time + 1e-9) / self.period).floor() + 1.0;
            self.next_control = j * self.period;
        }
        self.apply(model, state, forces);
        Ok(())
    }

    /// Writes into `forces` what each actuator applies over the plant step from `state.time`
    /// (the commands that have arrived by its end), and sums for the estimator's input what
    /// the controller's commands imply at the same instant (not what acted).
    fn apply(&mut self, model: &Model, state: &State, forces: &mut [f64]) {
        let at = state.time + model.dt() - 1e-12;
        for (l, f) in self.loops.iter_mut().zip(forces.iter_mut()) {
            let u = l.actuator.applied(at);
            l.vars.expected_sum += l.commands.expected_at(at);
            l.vars.expected_n += 1;
            l.vars.applied = u;
            *f = u;
        }
    }
}

/// For the library's infallible runners ([`crate::simulate_with`]): a failure is latched,
/// the actuators keep their last commands, and [`ClosedLoop::check`] reports it after the run.
impl Actuation for ClosedLoop {
    fn actuate(&mut self, model: &Model, state: &State, forces: &mut [f64]) {
        // A failure is kept in `self.error` for `check`; from then on the commands are held.
        if self.error.is_none() && self.try_actuate(model, state, forces).is_ok() {
            return;
        }
        self.apply(model, state, forces);
    }
}
