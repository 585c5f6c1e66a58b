//! Position-indexed harmonic learning feedforward on top of the H∞ state feedback.
//!
//! The contact force of a periodic catenary repeats every span: its variance sits on the span
//! harmonics `n·v/L`. A static state feedback acts on them only through the actuator delay; a
//! feedforward indexed by the contact point's phase in its span, `φ = 2π·x/L`, learns what to
//! apply ahead of time:
//!
//! ```text
//! u = K [x̂; ξ] + v,     v = Σₙ Re(cₙ · e^{j n φ}),
//! cₙ ← cₙ − μ·T_c·2·e·e^{−j n φ} / T̂ₙ,   |cₙ| ≤ c_max      (e = F_m − F_r, arrived readings only,
//!                                                          frozen while |u| is at its bound)
//! ```
//!
//! `T̂ₙ` is the model of the loop path from `v` to the contact force at `ωₙ = 2π·n·v/L`
//! ([`loop_path`]): the delayed closed loop with `K` on the pantograph pressed against a point
//! impedance `Z(jω)` — `k + jω·c_w` for the spring+dashpot model, or the impedance identified from
//! the FEM (`dpcs::design::identify`). Averaged over a span, the harmonic error follows
//! `Eₙ' = −μ·(Tₙ/T̂ₙ)·Eₙ`: the learning converges iff the phase error `arg(Tₙ/T̂ₙ)` is below 90°.
//! The rate μ is the largest (up to [`FeedforwardSettings::learning_rate`]) whose learning loop,
//! the learner seen as a bank of resonators ([`learner_compensator`]), keeps
//! [`FeedforwardSettings::min_modulus_margin`] on the model path ([`LearningRate`]).
//! Anti-windup: no update while the command saturates, and `Σ|cₙ| ≤ budget·u_max` (so `|v|` stays
//! within the budget at every phase, whatever was learnt).
//! [`HarmonicLearner::new`] checks that margin against a reference impedance and drops the
//! harmonics that fail it; at run time a harmonic whose error grows past
//! [`FeedforwardSettings::divergence_factor`] times its first-span level is stopped, zeroed and
//! reported ([`HarmonicStatus::Diverged`]). Maths: `docs/learning-feedforward.md`.
//!
//! ```
//! use dpcs_core::control::feedforward::{loop_path, FeedforwardSettings, HarmonicLearner, PathModel};
//! use dpcs_core::pantograph::PantographParams;
//! use nalgebra::Complex;
//!
//! let p = PantographParams::sss400plus();
//! let model = PathModel::spring_dashpot(4000.0, 300.0);
//! let t = loop_path(&p, model.impedance(2.0 * std::f64::consts::PI * 4.0), &[0.0; 7], 0.031,
//!     2.0 * std::f64::consts::PI * 4.0).unwrap();
//! assert!(t.norm() > 0.0);
//! let settings = FeedforwardSettings::default();
//! let learner = HarmonicLearner::new(&settings, 100.0, &p, &[0.0; 7], 0.031, 100.0, 50.0, 1e-3, &model, None).unwrap();
//! assert!(!learner.harmonics().is_empty());
//! ```

use std::f64::consts::PI;

use crate::error::{require_non_negative, require_positive, ConfigError};
use crate::pantograph::PantographParams;
use nalgebra::{Complex, DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Settings of the learning feedforward (the `[control.feedforward]` scenario section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeedforwardSettings {
    /// Highest adapted harmonic frequency `n·v/L` \[Hz\]; default 12; (0, 50].
    pub max_frequency_hz: f64,
    /// Largest learning rate μ [1/s] (about 1/μ seconds of travel per e-fold of a harmonic error
    /// at zero phase error); default 1; (0, 100]. The learner runs at the largest
    /// `learning_rate·2^(−k/2)` that keeps [`Self::min_modulus_margin`]: a fast learner's
    /// resonators interact through the delayed loop (on the linear-plant test — 2 Hz spans, six
    /// harmonics, 31 ms delay — the loop reaches −1 at μ = 3.4/s).
    pub learning_rate: f64,
    /// Cap on each |cₙ| \[N\]; default 40; > 0.
    pub coefficient_cap_n: f64,
    /// A harmonic is adapted only if the model's phase error against the reference impedance is
    /// below this \[deg\]; default 60; (0, 90].
    pub max_phase_error_deg: f64,
    /// A harmonic whose error amplitude over a span exceeds this factor times its first full
    /// span's is declared diverged, zeroed and stopped; default 3; > 1.
    pub divergence_factor: f64,
    /// Budget of the feedforward as a fraction of the actuator bound: Σ|cₙ| ≤ budget·u_max, so
    /// |v| ≤ budget·u_max at every phase and the rest is left to the feedback; default 0.8; (0, 1].
    pub budget_fraction: f64,
    /// Smallest modulus margin `min_ω |1 + T̂(jω)·C(jω)|` of the learning loop on the model path
    /// (`C` the learner as a linear compensator, [`learner_compensator`]); the learner runs at
    /// the largest `μ = learning_rate·2^(−k/2)`, k = 0…12, that keeps it; default 0.7 (a
    /// sensitivity peak of at most 1/0.7 ≈ 1.43, 3.1 dB; chosen by `examples/ff_rate_study.rs` on
    /// a calibration condition outside the seed's cases); [0, 1). 0 keeps `learning_rate`.
    pub min_modulus_margin: f64,
}

impl Default for FeedforwardSettings {
    fn default() -> Self {
        Self {
            max_frequency_hz: 12.0,
            learning_rate: 1.0,
            coefficient_cap_n: 40.0,
            max_phase_error_deg: 60.0,
            divergence_factor: 3.0,
            budget_fraction: 0.8,
            min_modulus_margin: 0.7,
        }
    }
}

impl FeedforwardSettings {
    /// Checks every field; errors name `control.feedforward.<key>` and the bound.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let within = |key: &str, v: f64, lo: f64, hi: f64, lo_open: bool| {
            let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                let bracket = if lo_open { "(" } else { "[" };
                Err(ConfigError::out_of_range(
                    format!("control.feedforward.{key}"),
                    v,
                    format!("in {bracket}{lo}, {hi}]"),
                ))
            }
        };
        within("max_frequency_hz", self.max_frequency_hz, 0.0, 50.0, true)?;
        within("learning_rate", self.learning_rate, 0.0, 100.0, true)?;
        require_positive(
            "control.feedforward.coefficient_cap_n",
            self.coefficient_cap_n,
        )?;
        within(
            "max_phase_error_deg",
            self.max_phase_error_deg,
            0.0,
            90.0,
            true,
        )?;
        within("budget_fraction", self.budget_fraction, 0.0, 1.0, true)?;
        if !(self.min_modulus_margin.is_finite() && (0.0..1.0).contains(&self.min_modulus_margin)) {
            return Err(ConfigError::out_of_range(
                "control.feedforward.min_modulus_margin",
                self.min_modulus_margin,
                "in [0, 1)",
            ));
        }
        if !(self.divergence_factor.is_finite() && self.divergence_factor > 1.0) {
            return Err(ConfigError::out_of_range(
                "control.feedforward.divergence_factor",
                self.divergence_factor,
                "finite and > 1",
            ));
        }
        Ok(())
    }
}

/// One point of a measured point impedance `Z(jω) = F/y` at the contact point [N/m].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImpedancePoint {
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// Real part [N/m].
    pub re: f64,
    /// Imaginary part [N/m].
    pub im: f64,
}

/// The catenary as the pantograph head sees it: a point impedance `Z(jω)` [N/m].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum PathModel {
    /// `Z = k + jω·c_w`: a spring `k` [N/m] and a dashpot `c_w` [N·s/m] (`c_w = 0`: spring only).
    SpringDashpot {
        /// Stiffness [N/m].
        k: f64,
        /// Damping [N·s/m].
        c_w: f64,
    },
    /// A measured impedance, linearly interpolated in frequency (held constant outside).
    Measured(Vec<ImpedancePoint>),
}

impl PathModel {
    /// The spring+dashpot model.
    pub fn spring_dashpot(k: f64, c_w: f64) -> Self {
        Self::SpringDashpot { k, c_w }
    }

    /// `Z(jω)` at `omega` [rad/s].
    pub fn impedance(&self, omega: f64) -> Complex<f64> {
        match self {
            Self::SpringDashpot { k, c_w } => Complex::new(*k, omega * c_w),
            Self::Measured(points) => {
                let f = omega / (2.0 * PI);
                let z = |p: &ImpedancePoint| Complex::new(p.re, p.im);
                match points.iter().position(|p| p.frequency_hz >= f) {
                    None => points.last().map_or(Complex::new(0.0, 0.0), z),
                    Some(0) => z(&points[0]),
                    Some(i) => {
                        let (a, b) = (&points[i - 1], &points[i]);
                        let t = (f - a.frequency_hz) / (b.frequency_hz - a.frequency_hz);
                        z(a) * (1.0 - t) + z(b) * t
                    }
                }
            }
        }
    }

    fn validate(&self, field: &str) -> Result<(), ConfigError> {
        match self {
            Self::SpringDashpot { k, c_w } => {
                require_positive(&format!("{field}.k"), *k)?;
                require_non_negative(&format!("{field}.c_w"), *c_w)
            }
            Self::Measured(points) => {
                if points.len() < 2 {
                    return Err(ConfigError::invalid(
                        field,
                        "a measured impedance needs at least 2 points",
                    ));
                }
                for (i, w) in points.windows(2).enumerate() {
                    if w[1].frequency_hz.partial_cmp(&w[0].frequency_hz)
                        != Some(std::cmp::Ordering::Greater)
                    {
                        return Err(ConfigError::invalid(
                            format!("{field}[{}].frequency_hz", i + 1),
                            "frequencies must increase strictly",
                        ));
                    }
                }
                if points
                    .iter()
                    .any(|p| !(p.re.is_finite() && p.im.is_finite()))
                {
                    return Err(ConfigError::invalid(field, "all entries must be finite"));
                }
                Ok(())
            }
        }
    }
}

/// Loop path `T(jω)` from the feedforward `v` to the contact force, for the three-stage
/// pantograph `p` on the point impedance `z` (= `Z(jω)`), state feedback `gain`
/// (`u = K [ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3', ξ] + v`, ξ' = F − F_r) and input delay `delay` \[s\]:
///
/// `T = C_F (jωI − A(Z) − e^{−jωτ} B_u K)⁻¹ B_u e^{−jωτ}`, `C_F = Z·e1'`.
///
/// Errors: a pantograph that is not three stages; a singular closed loop at ω (`omega`).
pub fn loop_path(
    p: &PantographParams,
    z: Complex<f64>,
    gain: &[f64; 7],
    delay: f64,
    omega: f64,
) -> Result<Complex<f64>, ConfigError> {
    // The chain part of §A.4 (stiffness 1 N/m, replaced by Z below).
    let plant = crate::control::plant::augmented_plant(
        p,
        1.0,
        &crate::control::plant::OutputWeights::default(),
    )?;
    let m1 = p.stages[0].mass;
    let n = 7;
    let mut a = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(plant.a[(i, j)], 0.0));
    a[(1, 0)] += (Complex::new(1.0, 0.0) - z) / m1;
    a[(6, 0)] = z;
    let delay_factor = Complex::new(0.0, -omega * delay).exp();
    let b: DVector<Complex<f64>> = DVector::from_fn(n, |i, _| Complex::new(plant.b2[(i, 0)], 0.0));
    let mut m = -a;
    for i in 0..n {
        m[(i, i)] += Complex::new(0.0, omega);
        for j in 0..n {
            m[(i, j)] -= delay_factor * b[i] * gain[j];
        }
    }
    let rhs = &b * delay_factor;
    let x = m.lu().solve(&rhs).ok_or_else(|| {
        ConfigError::out_of_range(
            "omega",
            omega,
            "a frequency where the closed loop is regular",
        )
    })?;
    Ok(z * x[0])
}

/// The learning law as a linear time-invariant compensator from the force error to the
/// feedforward, `v = −C(s)·e`:
///
/// `C(s) = μ Σₙ [ (1/T̂ₙ)/(s − jωₙ) + (1/T̂ₙ)*/(s + jωₙ) ]`
///
/// (`harmonics` = the adapted `(ωₙ, T̂ₙ)`; `omega` [rad/s], not at a harmonic). At constant speed
/// the phase is `φ = ωₙ·t/n` and `ċₙ = −2μ·e·e^{−jωₙt}/T̂ₙ`, `v = Re(cₙ e^{jωₙt})` is exactly
/// this transfer (`docs/learning-feedforward.md` §5.1): the learner is a bank of resonators, so
/// the loop `L = T·C` can be checked like any feedback, cross terms between harmonics included.
pub fn learner_compensator(mu: f64, harmonics: &[(f64, Complex<f64>)], omega: f64) -> Complex<f64> {
    let s = Complex::new(0.0, omega);
    harmonics
        .iter()
        .map(|&(wn, t_hat)| {
            let inv = Complex::new(1.0, 0.0) / t_hat;
            inv / (s - Complex::new(0.0, wn)) + inv.conj() / (s + Complex::new(0.0, wn))
        })
        .sum::<Complex<f64>>()
        * mu
}

/// The modulus margin of a learning loop: `min_ω |1 + T(jω)·C(jω)|` and where it occurs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopMargin {
    /// Smallest distance of the Nyquist curve `T·C` from −1 (1/‖S‖∞).
    pub modulus_margin: f64,
    /// Frequency of that point \[Hz\].
    pub at_hz: f64,
}

/// Frequencies [Hz] the learning-loop margin is evaluated on: 0.005 Hz steps from 0.1 Hz to
/// `f_hi`, shifted by a quarter step so that no point falls on a span harmonic (where `C` has
/// its poles). Between the poles the curve moves on the scale μ/(2π) ≥ 0.01 Hz for the rates
/// the learner picks from, so this grid resolves it.
fn margin_grid(f_hi: f64) -> impl Iterator<Item = f64> {
    let step = 0.005;
    let n = ((f_hi - 0.1) / step).ceil().max(1.0) as usize;
    (0..=n).map(move |i| 0.1 + (i as f64 + 0.25) * step)
}

/// `T(jω)` of `model` on `margin_grid` up to `f_hi` \[Hz\]: `(f, T)` pairs for
/// [`learning_loop_margin`] (arguments as [`loop_path`]).
pub fn path_on_grid(
    p: &PantographParams,
    model: &PathModel,
    gain: &[f64; 7],
    delay: f64,
    f_hi: f64,
) -> Result<Vec<(f64, Complex<f64>)>, ConfigError> {
    margin_grid(f_hi)
        .map(|f| {
            let omega = 2.0 * PI * f;
            Ok((f, loop_path(p, model.impedance(omega), gain, delay, omega)?))
        })
        .collect()
}

/// The modulus margin of the loop `T·C` over `path` (`(f, T(j2πf))` pairs, [`path_on_grid`])
/// with the learner at rate `mu` over `harmonics` ([`learner_compensator`]).
pub fn learning_loop_margin(
    path: &[(f64, Complex<f64>)],
    mu: f64,
    harmonics: &[(f64, Complex<f64>)],
) -> LoopMargin {
    let mut best = LoopMargin {
        modulus_margin: f64::INFINITY,
        at_hz: f64::NAN,
    };
    for &(f, t) in path {
        let c = learner_compensator(mu, harmonics, 2.0 * PI * f);
        let d = (Complex::new(1.0, 0.0) + t * c).norm();
        if d < best.modulus_margin {
            best = LoopMargin {
                modulus_margin: d,
                at_hz: f,
            };
        }
    }
    best
}

/// Why a harmonic is (not) adapted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum HarmonicStatus {
    /// Adapting.
    Learning,
    /// Not adapted: the model's phase error against the reference impedance is too large.
    Dropped {
        /// Phase error \[deg\].
        phase_error_deg: f64,
    },
    /// Stopped during the run: its error grew past the divergence threshold; coefficient zeroed.
    Diverged {
        /// When \[s\].
        time: f64,
        /// Error amplitude over the last span \[N\].
        amplitude: f64,
        /// Error amplitude over the first full span \[N\].
        reference: f64,
    },
}

/// One span harmonic of the feedforward and what the learner knows about it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HarmonicReport {
    /// Harmonic number n (frequency n·v/L).
    pub n: usize,
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// Model loop path |T̂ₙ| [N/N].
    pub model_gain: f64,
    /// Model loop path phase arg T̂ₙ \[deg\].
    pub model_phase_deg: f64,
    /// Phase error arg(Tₙ/T̂ₙ) against the reference impedance \[deg\] (0 without a reference).
    pub phase_error_deg: f64,
    /// Margin to the convergence bound, 90° − |phase error| \[deg\].
    pub phase_margin_deg: f64,
    /// Current coefficient cₙ (re, im) \[N\].
    pub coefficient: [f64; 2],
    /// Error amplitude over the latest full span \[N\] (NaN before one).
    pub last_amplitude: f64,
    /// Status.
    pub status: HarmonicStatus,
}

#[derive(Debug, Clone)]
struct Harmonic {
    report: HarmonicReport,
    inv_t_hat: Complex<f64>,
    c: Complex<f64>,
    acc: Complex<f64>,
    reference: f64,
}

/// The learner of one pantograph: its coefficients, the loop-path model and the divergence
/// watch. Step it with [`HarmonicLearner::update`] at every control instant.
#[derive(Debug, Clone)]
pub struct HarmonicLearner {
    harmonics: Vec<Harmonic>,
    span_length: f64,
    rate: LearningRate,
    mu_ts: f64,
    cap: f64,
    budget: f64,
    divergence_factor: f64,
    span_index: Option<i64>,
    spans_closed: usize,
    acc_n: u32,
    frozen_steps: u64,
    updates: u64,
}

/// What one harmonic remembers: coefficient, open span sum, reference level, status.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct HarmonicMemory {
    c: [f64; 2],
    // The reported coefficient (equal to c except between a warm start and the first update).
    coefficient: [f64; 2],
    acc: [f64; 2],
    // NaN until the first span closes.
    #[serde(with = "crate::portable_f64")]
    reference: f64,
    #[serde(with = "crate::portable_f64")]
    last_amplitude: f64,
    status: HarmonicStatus,
}

/// What a [`HarmonicLearner`] carries from one control instant to the next, for a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerMemory {
    harmonics: Vec<HarmonicMemory>,
    span_index: Option<i64>,
    spans_closed: usize,
    acc_n: u32,
    frozen_steps: u64,
    updates: u64,
}

impl HarmonicLearner {
    /// The coefficients, span sums, divergence watch and counters:
    /// [`restore`](Self::restore) on a learner built the same way continues identically.
    pub fn memory(&self) -> LearnerMemory {
        LearnerMemory {
            harmonics: self
                .harmonics
                .iter()
                .map(|h| HarmonicMemory {
                    c: [h.c.re, h.c.im],
                    coefficient: h.report.coefficient,
                    acc: [h.acc.re, h.acc.im],
                    reference: h.reference,
                    last_amplitude: h.report.last_amplitude,
                    status: h.report.status,
                })
                .collect(),
            span_index: self.span_index,
            spans_closed: self.spans_closed,
            acc_n: self.acc_n,
            frozen_steps: self.frozen_steps,
            updates: self.updates,
        }
    }

    /// Continues from `memory` (taken with [`memory`](Self::memory)).
    ///
    /// Errors: another harmonic count (`field.harmonics`: a learner of another speed, span or
    /// frequency limit).
    pub fn restore(&mut self, field: &str, memory: &LearnerMemory) -> Result<(), ConfigError> {
        if memory.harmonics.len() != self.harmonics.len() {
            return Err(ConfigError::invalid(
                format!("{field}.harmonics"),
                format!(
                    "has {} harmonics, this learner has {}",
                    memory.harmonics.len(),
                    self.harmonics.len()
                ),
            ));
        }
        for (h, m) in self.harmonics.iter_mut().zip(&memory.harmonics) {
            h.c = Complex::new(m.c[0], m.c[1]);
            h.acc = Complex::new(m.acc[0], m.acc[1]);
            h.reference = m.reference;
            h.report.coefficient = m.coefficient;
            h.report.last_amplitude = m.last_amplitude;
            h.report.status = m.status;
        }
        self.span_index = memory.span_index;
        self.spans_closed = memory.spans_closed;
        self.acc_n = memory.acc_n;
        self.frozen_steps = memory.frozen_steps;
        self.updates = memory.updates;
        Ok(())
    }
}

impl HarmonicLearner {
    /// Harmonics `n = 1, 2, …` with `n·speed/span_length ≤ settings.max_frequency_hz`, their loop
    /// paths on `model` with `gain` at `delay` \[s\] (the nominal delay plus one control period),
    /// `control_period` \[s\]; `reference` (if given) is the impedance the phase check runs against
    /// (the FEM's, identified): harmonics whose phase error exceeds
    /// `settings.max_phase_error_deg` are [`HarmonicStatus::Dropped`]. `u_max` \[N\] is the actuator
    /// bound the budget is a fraction of.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        settings: &FeedforwardSettings,
        u_max: f64,
        pantograph: &PantographParams,
        gain: &[f64; 7],
        delay: f64,
        speed: f64,
        span_length: f64,
        control_period: f64,
        model: &PathModel,
        reference: Option<&PathModel>,
    ) -> Result<Self, ConfigError> {
        settings.validate()?;
        require_positive("control.u_max", u_max)?;
        require_non_negative("control.feedforward.delay", delay)?;
        require_positive("control.feedforward.speed", speed)?;
        require_positive("control.feedforward.span_length", span_length)?;
        require_positive("control.period", control_period)?;
        model.validate("control.feedforward.model")?;
        if let Some(r) = reference {
            r.validate("control.feedforward.reference")?;
        }
        let f1 = speed / span_length;
        let count = (settings.max_frequency_hz / f1 + 1e-9).floor() as usize;
        let mut harmonics = Vec::with_capacity(count);
        for n in 1..=count {
            let omega = 2.0 * PI * n as f64 * f1;
            let t_hat = loop_path(pantograph, model.impedance(omega), gain, delay, omega)?;
            let phase_error = match reference {
                Some(r) => {
                    let t = loop_path(pantograph, r.impedance(omega), gain, delay, omega)?;
                    (t / t_hat).arg().to_degrees()
                }
                None => 0.0,
            };
            let status = if phase_error.abs() < settings.max_phase_error_deg && t_hat.norm() > 0.0 {
                HarmonicStatus::Learning
            } else {
                HarmonicStatus::Dropped {
                    phase_error_deg: phase_error,
                }
            };
            harmonics.push(Harmonic {
                report: HarmonicReport {
                    n,
                    frequency_hz: n as f64 * f1,
                    model_gain: t_hat.norm(),
                    model_phase_deg: t_hat.arg().to_degrees(),
                    phase_error_deg: phase_error,
                    phase_margin_deg: 90.0 - phase_error.abs(),
                    coefficient: [0.0; 2],
                    last_amplitude: f64::NAN,
                    status,
                },
                inv_t_hat: Complex::new(1.0, 0.0) / t_hat,
                c: Complex::new(0.0, 0.0),
                acc: Complex::new(0.0, 0.0),
                reference: f64::NAN,
            });
        }
        let rate = choose_rate(
            settings, pantograph, gain, delay, &harmonics, model, reference,
        )?;
        Ok(Self {
            harmonics,
            span_length,
            mu_ts: rate.mu * control_period,
            rate,
            cap: settings.coefficient_cap_n,
            budget: settings.budget_fraction * u_max,
            divergence_factor: settings.divergence_factor,
            span_index: None,
            spans_closed: 0,
            acc_n: 0,
            frozen_steps: 0,
            updates: 0,
        })
    }

    /// Starts from the coefficients `c` (re, im per harmonic, in harmonic order; e.g. the end of a
    /// previous passage: learning across passages). Extra entries are ignored; each is capped.
    pub fn warm_start(&mut self, c: &[[f64; 2]]) {
        for (h, v) in self.harmonics.iter_mut().zip(c) {
            if h.report.status == HarmonicStatus::Learning {
                h.c = cap(Complex::new(v[0], v[1]), self.cap);
            }
        }
        self.enforce_budget();
    }

    /// The phase `φ = 2π·x/L` of position `x` \[m\] (reduced to [0, 2π)).
    pub fn phase(&self, x: f64) -> f64 {
        (2.0 * PI * x / self.span_length).rem_euclid(2.0 * PI)
    }

    /// The feedforward `v = Σ Re(cₙ e^{jnφ})` \[N\] at contact position `x` \[m\].
    pub fn output(&self, x: f64) -> f64 {
        let phi = self.phase(x);
        self.harmonics
            .iter()
            .map(|h| (h.c * Complex::new(0.0, h.report.n as f64 * phi).exp()).re)
            .sum()
    }

    /// One control instant at contact position `x` \[m\], time `time` \[s\]: `error` is the force
    /// error `F_m − F_r` \[N\] of a reading that arrived (`None`: nothing arrived, no update);
    /// `saturated`: the command is at its bound (no update: anti-windup).
    pub fn update(&mut self, x: f64, time: f64, error: Option<f64>, saturated: bool) {
        let span = (x / self.span_length).floor() as i64;
        if self.span_index != Some(span) {
            if self.span_index.is_some() && self.acc_n > 0 {
                self.close_span(time);
            }
            for h in &mut self.harmonics {
                h.acc = Complex::new(0.0, 0.0);
            }
            self.acc_n = 0;
            self.span_index = Some(span);
        }
        let Some(e) = error else { return };
        let phi = self.phase(x);
        for h in &mut self.harmonics {
            let rot = Complex::new(0.0, -(h.report.n as f64) * phi).exp();
            h.acc += rot * (2.0 * e);
        }
        self.acc_n += 1;
        if saturated {
            self.frozen_steps += 1;
            return;
        }
        self.updates += 1;
        for h in &mut self.harmonics {
            if h.report.status != HarmonicStatus::Learning {
                continue;
            }
            let rot = Complex::new(0.0, -(h.report.n as f64) * phi).exp();
            h.c = cap(h.c - rot * h.inv_t_hat * (self.mu_ts * 2.0 * e), self.cap);
        }
        self.enforce_budget();
    }

    /// Scales all coefficients down so that Σ|cₙ| ≤ budget (then |v| ≤ budget at every phase).
    fn enforce_budget(&mut self) {
        let total: f64 = self.harmonics.iter().map(|h| h.c.norm()).sum();
        let scale = if total > self.budget {
            self.budget / total
        } else {
            1.0
        };
        for h in &mut self.harmonics {
            h.c *= scale;
            h.report.coefficient = [h.c.re, h.c.im];
        }
    }

    /// A span was completed: harmonic error amplitudes and the divergence watch. The reference
    /// level of each harmonic is the larger of its amplitudes over the first two spans closed (the
    /// first may be partial: the run starts inside a span); the watch starts with the third.
    fn close_span(&mut self, time: f64) {
        self.spans_closed += 1;
        let n = f64::from(self.acc_n);
        for h in &mut self.harmonics {
            let amp = h.acc.norm() / n;
            h.report.last_amplitude = amp;
            if self.spans_closed <= 2 {
                h.reference = if h.reference.is_nan() {
                    amp
                } else {
                    h.reference.max(amp)
                };
            } else if h.report.status == HarmonicStatus::Learning
                && amp > self.divergence_factor * h.reference
            {
                h.report.status = HarmonicStatus::Diverged {
                    time,
                    amplitude: amp,
                    reference: h.reference,
                };
                h.c = Complex::new(0.0, 0.0);
                h.report.coefficient = [0.0; 2];
            }
        }
    }

    /// Every harmonic with its model, margin, coefficient and status.
    pub fn harmonics(&self) -> Vec<HarmonicReport> {
        self.harmonics.iter().map(|h| h.report).collect()
    }

    /// Coefficients (re, im) per harmonic, for a warm start.
    pub fn coefficients(&self) -> Vec<[f64; 2]> {
        self.harmonics.iter().map(|h| [h.c.re, h.c.im]).collect()
    }

    /// The learning rate in use and the margins of the learning loop.
    pub fn rate(&self) -> LearningRate {
        self.rate
    }

    /// Control instants skipped by the anti-windup (command at its bound).
    pub fn frozen_steps(&self) -> u64 {
        self.frozen_steps
    }

    /// Whether any harmonic diverged.
    pub fn diverged(&self) -> bool {
        self.harmonics
            .iter()
            .any(|h| matches!(h.report.status, HarmonicStatus::Diverged { .. }))
    }
}

/// The learning rate a learner runs at and the margins of its loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LearningRate {
    /// μ in use [1/s].
    pub mu: f64,
    /// Modulus margin of the learning loop on the model path at `mu`.
    pub margin: LoopMargin,
    /// The same on the reference (identified) path, if one was given.
    pub reference_margin: Option<LoopMargin>,
    /// Whether `margin` meets [`FeedforwardSettings::min_modulus_margin`] (if no rate down to
    /// `learning_rate/64` does, the learner runs at that smallest rate and says so here).
    pub margin_met: bool,
}

/// The largest `μ = learning_rate·2^(−k/2)`, k = 0…12, whose learning loop keeps
/// `settings.min_modulus_margin` on the model path, over the harmonics being adapted.
fn choose_rate(
    settings: &FeedforwardSettings,
    pantograph: &PantographParams,
    gain: &[f64; 7],
    delay: f64,
    harmonics: &[Harmonic],
    model: &PathModel,
    reference: Option<&PathModel>,
) -> Result<LearningRate, ConfigError> {
    let adapted: Vec<(f64, Complex<f64>)> = harmonics
        .iter()
        .filter(|h| h.report.status == HarmonicStatus::Learning)
        .map(|h| {
            (
                2.0 * PI * h.report.frequency_hz,
                Complex::new(1.0, 0.0) / h.inv_t_hat,
            )
        })
        .collect();
    let f_hi = 2.0 * settings.max_frequency_hz + 10.0;
    let model_path = path_on_grid(pantograph, model, gain, delay, f_hi)?;
    let mut k = 0;
    let (mu, margin, margin_met) = loop {
        let mu = settings.learning_rate * 2f64.powf(-0.5 * f64::from(k));
        let margin = learning_loop_margin(&model_path, mu, &adapted);
        let met = margin.modulus_margin >= settings.min_modulus_margin;
        if met || k == 12 {
            break (mu, margin, met);
        }
        k += 1;
    };
    let reference_margin = match reference {
        Some(r) => Some(learning_loop_margin(
            &path_on_grid(pantograph, r, gain, delay, f_hi)?,
            mu,
            &adapted,
        )),
        None => None,
    };
    Ok(LearningRate {
        mu,
        margin,
        reference_margin,
        margin_met,
    })
}

fn cap(c: Complex<f64>, max: f64) -> Complex<f64> {
    let r = c.norm();
    if r > max {
        c * (max / r)
    } else {
        c
    }
}

/// The learner's state at the end of a run, for reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeedforwardReport {
    /// Every harmonic.
    pub harmonics: Vec<HarmonicReport>,
    /// Control instants frozen by the anti-windup.
    pub frozen_steps: u64,
    /// Whether any harmonic diverged (and was stopped).
    pub diverged: bool,
    /// The learning rate in use and the learning loop's margins.
    pub rate: LearningRate,
}

impl FeedforwardReport {
    /// The report of `learner`.
    pub fn of(learner: &HarmonicLearner) -> Self {
        Self {
            harmonics: learner.harmonics(),
            frozen_steps: learner.frozen_steps(),
            diverged: learner.diverged(),
            rate: learner.rate(),
        }
    }
}
