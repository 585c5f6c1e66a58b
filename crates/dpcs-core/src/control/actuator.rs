//! The actuator between a controller and the pantograph: saturation `|u| ≤ u_max` and an input
//! delay, fixed or random. Commands are issued on the control grid `t_j` (one per control step);
//! the two random models differ in what a delay is attached to:
//!
//! * [`DelayModel::TimeVarying`] — a **time-varying transport delay** `u(t − τ(t))`: at every
//!   control step `k` a `τ_k ~ U[min, max]` is drawn and, for `t ∈ [t_k, t_{k+1})`, the applied
//!   force is the command issued at the latest control time `≤ t − τ_k` (`initial` before any).
//!   Consecutive steps draw independently, so an older command may act again after a newer one.
//!   This is the seed's case 3/5 model ("the actuator time delay is time varying in each
//!   iteration step") and the one Controller III's LMIs assume (Fridman's input delay
//!   `u(t − τ(t))`, `τ(t) ∈ [h1, h2]`, not necessarily differentiable).
//! * [`DelayModel::Networked`] — **networked packets, newest arrived**: command `j` gets its own
//!   `τ_j ~ U[min, max]` and arrives at `t_j + τ_j`; the applied force is the newest-issued
//!   command that has arrived, `u(t) = u_j`, `j = max{ j : t_j + τ_j ≤ t }`, so an older command
//!   that arrives after a newer one is discarded. The applied command's age is then mostly near
//!   `min` (with 0–30 ms at 1 kHz it averages ≈ 6.5 ms), milder than the time-varying delay with
//!   the same bounds.
//!
//! With a constant delay the two coincide with [`DelayModel::Constant`]. Before the first command
//! acts the applied force is `initial`.
//!
//! ```
//! use dpcs_core::control::actuator::{Actuator, DelayModel};
//! let mut a = Actuator::new(DelayModel::Constant { tau: 0.03 }, 100.0, 1e-3, 0.0, 7).unwrap();
//! a.command(0.0, 250.0);            // saturates to 100 N, arrives at 30 ms
//! assert_eq!(a.applied(0.029), 0.0);
//! assert_eq!(a.applied(0.030), 100.0);
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;
use serde::{Deserialize, Serialize};

use crate::error::{require_non_negative, require_positive, ConfigError};

/// How long a command takes to act.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DelayModel {
    /// No delay.
    None,
    /// A constant delay `tau` \[s\], ≥ 0.
    Constant {
        /// Delay \[s\].
        tau: f64,
    },
    /// Networked packets, newest arrived: a delay drawn uniformly in `[min, max]` \[s\] for every
    /// command (seeded); the newest-issued command that has arrived acts (module doc).
    Networked {
        /// Smallest delay \[s\], ≥ 0.
        min: f64,
        /// Largest delay \[s\], ≥ `min`.
        max: f64,
    },
    /// Time-varying transport delay `u(t − τ(t))`: `τ` drawn uniformly in `[min, max]` \[s\] at
    /// every control step (seeded) and held until the next; the seed's and Controller III's
    /// model (module doc).
    TimeVarying {
        /// Smallest delay \[s\], ≥ 0.
        min: f64,
        /// Largest delay \[s\], ≥ `min`.
        max: f64,
    },
}

impl DelayModel {
    /// Checks the bounds; `path` prefixes field names.
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        match *self {
            DelayModel::None => Ok(()),
            DelayModel::Constant { tau } => require_non_negative(&format!("{path}.tau"), tau),
            DelayModel::Networked { min, max } | DelayModel::TimeVarying { min, max } => {
                require_non_negative(&format!("{path}.min"), min)?;
                require_non_negative(&format!("{path}.max"), max)?;
                if max < min {
                    return Err(ConfigError::out_of_range(
                        format!("{path}.max"),
                        max,
                        format!(">= {path}.min = {min}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Mean age \[s\] of the command that acts, for commands issued every `period` \[s\]: `τ` for a
    /// constant delay, the middle of `[min, max]` for the time-varying one, and for newest-arrived
    /// packets `E[A] = period · Σ_{k≥0} Π_{i=0..k} (1 − F(i·period))` (F the uniform delay CDF:
    /// the command issued `k` periods ago acts only if none of the `k` newer ones has arrived),
    /// which sits near `min` (6.55 ms for 0–30 ms and 7.61 ms for 0–40 ms at 1 kHz).
    pub fn mean_age(&self, period: f64) -> f64 {
        match *self {
            DelayModel::None => 0.0,
            DelayModel::Constant { tau } => tau,
            DelayModel::TimeVarying { min, max } => 0.5 * (min + max),
            DelayModel::Networked { min, max } => {
                if period.is_nan() || period <= 0.0 || max <= min {
                    return min;
                }
                let cdf = |t: f64| ((t - min) / (max - min)).clamp(0.0, 1.0);
                let mut survive = 1.0;
                let mut sum = 0.0;
                let mut k = 0.0;
                // Past k·period ≥ max every command has arrived: the product is 0 from there.
                while survive > 0.0 {
                    survive *= 1.0 - cdf(k * period);
                    sum += survive;
                    k += 1.0;
                }
                period * sum
            }
        }
    }

    /// The delay range `[lo, hi]` \[s\].
    pub fn range(&self) -> (f64, f64) {
        match *self {
            DelayModel::None => (0.0, 0.0),
            DelayModel::Constant { tau } => (tau, tau),
            DelayModel::Networked { min, max } | DelayModel::TimeVarying { min, max } => (min, max),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Pending {
    issued: f64,
    arrives: f64,
    value: f64,
}

/// Saturation plus delay line. Allocation-free after [`Actuator::new`].
#[derive(Debug, Clone)]
pub struct Actuator {
    delay: DelayModel,
    u_max: f64,
    // rand's StdRng is this generator; named here so that its state serialises.
    rng: ChaCha12Rng,
    /// Commands in flight (newest arrived) or the recent command history (time-varying), in
    /// issue order (a ring of fixed capacity).
    pending: Vec<Pending>,
    head: usize,
    len: usize,
    /// Issue time of the command currently applied (−∞ before any).
    applied_issued: f64,
    applied_value: f64,
    last_delay: f64,
    /// Time-varying delay: the newest command pushed out of the full history ring (issue time,
    /// value); `(−∞, initial)` until one is. It never acts once the ring holds more than
    /// `max / control_period + 1` periods of commands, which its capacity guarantees.
    dropped: (f64, f64),
    saturated: u64,
    commands: u64,
}

/// What an [`Actuator`] remembers between calls (the delay line, the applied command, the
/// counters and the generator's state), for a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuatorMemory {
    rng: ChaCha12Rng,
    pending: Vec<Pending>,
    head: usize,
    len: usize,
    #[serde(with = "crate::portable_f64")]
    applied_issued: f64,
    applied_value: f64,
    last_delay: f64,
    #[serde(with = "crate::portable_f64::pair")]
    dropped: (f64, f64),
    saturated: u64,
    commands: u64,
}

impl Actuator {
    /// The delay line, applied command, counters and generator state:
    /// [`restore`](Self::restore) on an actuator of the same settings continues identically.
    pub fn memory(&self) -> ActuatorMemory {
        ActuatorMemory {
            rng: self.rng.clone(),
            pending: self.pending.clone(),
            head: self.head,
            len: self.len,
            applied_issued: self.applied_issued,
            applied_value: self.applied_value,
            last_delay: self.last_delay,
            dropped: self.dropped,
            saturated: self.saturated,
            commands: self.commands,
        }
    }

    /// Continues from `memory` (taken with [`memory`](Self::memory)).
    ///
    /// Errors: a delay line of another capacity or inconsistent ring indices (`field`), i.e. a
    /// memory of an actuator with another delay range or control period.
    pub fn restore(&mut self, field: &str, memory: &ActuatorMemory) -> Result<(), ConfigError> {
        let cap = self.pending.len();
        if memory.pending.len() != cap || memory.head >= cap || memory.len > cap {
            return Err(ConfigError::invalid(
                format!("{field}.pending"),
                format!(
                    "holds {} commands (head {}, length {}); this actuator's delay line holds {cap}",
                    memory.pending.len(),
                    memory.head,
                    memory.len
                ),
            ));
        }
        self.rng = memory.rng.clone();
        self.pending.copy_from_slice(&memory.pending);
        self.head = memory.head;
        self.len = memory.len;
        self.applied_issued = memory.applied_issued;
        self.applied_value = memory.applied_value;
        self.last_delay = memory.last_delay;
        self.dropped = memory.dropped;
        self.saturated = memory.saturated;
        self.commands = memory.commands;
        Ok(())
    }

    /// A new actuator with `|u| ≤ u_max` \[N\] (> 0), commands at intervals of at least
    /// `control_period` \[s\] (> 0, sizes the delay line), applied force `initial` \[N\] until the
    /// first command arrives, and the random delays seeded by `seed`.
    pub fn new(
        delay: DelayModel,
        u_max: f64,
        control_period: f64,
        initial: f64,
        seed: u64,
    ) -> Result<Self, ConfigError> {
        delay.validate("actuator.delay")?;
        require_positive("actuator.u_max", u_max)?;
        require_positive("actuator.control_period", control_period)?;
        let (_, hi) = delay.range();
        let capacity = (hi / control_period).ceil() as usize + 2;
        Ok(Self {
            delay,
            u_max,
            rng: ChaCha12Rng::seed_from_u64(seed),
            pending: vec![
                Pending {
                    issued: 0.0,
                    arrives: 0.0,
                    value: 0.0
                };
                capacity
            ],
            head: 0,
            len: 0,
            applied_issued: f64::NEG_INFINITY,
            applied_value: initial,
            last_delay: 0.0,
            dropped: (f64::NEG_INFINITY, initial),
            saturated: 0,
            commands: 0,
        })
    }

    /// Issues a command `u` \[N\] at time `t` \[s\]; it is saturated to `±u_max` and queued with its
    /// delay. Returns the saturated value.
    pub fn command(&mut self, t: f64, u: f64) -> f64 {
        let sat = u.clamp(-self.u_max, self.u_max);
        if sat != u {
            self.saturated += 1;
        }
        self.commands += 1;
        let tau = match self.delay {
            DelayModel::None => 0.0,
            DelayModel::Constant { tau } => tau,
            DelayModel::Networked { min, max } | DelayModel::TimeVarying { min, max } => {
                if max > min {
                    self.rng.random_range(min..=max)
                } else {
                    min
                }
            }
        };
        self.last_delay = tau;
        if self.len == self.pending.len() {
            // The oldest command can never act any more once the ring is full: with newest-arrived
            // semantics a newer one has certainly arrived by the time this one would; with the
            // time-varying delay a newer one is at least `max` old by the next query (capacity ≥
            // max / period + 2, commands at least a period apart).
            let old = self.pending[self.head];
            self.dropped = (old.issued, old.value);
            self.head = (self.head + 1) % self.pending.len();
            self.len -= 1;
        }
        let cap = self.pending.len();
        self.pending[(self.head + self.len) % cap] = Pending {
            issued: t,
            arrives: t + tau,
            value: sat,
        };
        self.len += 1;
        sat
    }

    /// The force applied at time `t` \[s\] (non-decreasing `t` across calls, not before the latest
    /// command).
    pub fn applied(&mut self, t: f64) -> f64 {
        if let DelayModel::TimeVarying { .. } = self.delay {
            return self.applied_time_varying(t);
        }
        let cap = self.pending.len();
        let mut i = 0;
        while i < self.len {
            let p = self.pending[(self.head + i) % cap];
            if p.arrives <= t && p.issued > self.applied_issued {
                self.applied_issued = p.issued;
                self.applied_value = p.value;
            }
            i += 1;
        }
        // Drop everything issued no later than the applied command: it can never be applied.
        while self.len > 0 && self.pending[self.head].issued <= self.applied_issued {
            self.head = (self.head + 1) % cap;
            self.len -= 1;
        }
        self.applied_value
    }

    /// `u(t − τ_k)`: the command issued at the latest control time `t_j` with `t_j + τ_k ≤ t`,
    /// `τ_k` the delay drawn at the latest command (the same comparison as the constant delay, so
    /// a constant `τ` reproduces it exactly).
    fn applied_time_varying(&mut self, t: f64) -> f64 {
        let cap = self.pending.len();
        let tau = self.last_delay;
        // Newest first; nothing acted yet (or before the first command) → the dropped/initial.
        let (mut issued, mut value) = self.dropped;
        for i in (0..self.len).rev() {
            let p = self.pending[(self.head + i) % cap];
            if p.issued + tau <= t {
                issued = p.issued;
                value = p.value;
                break;
            }
        }
        self.applied_issued = issued;
        self.applied_value = value;
        value
    }

    /// Delay drawn for the latest command \[s\].
    pub fn last_delay(&self) -> f64 {
        self.last_delay
    }

    /// Issue time of the command being applied \[s\] (−∞ before the first arrives). With the
    /// time-varying delay it may move back in time between calls.
    pub fn applied_issue_time(&self) -> f64 {
        self.applied_issued
    }

    /// How many commands were saturated, out of how many.
    pub fn saturation_count(&self) -> (u64, u64) {
        (self.saturated, self.commands)
    }

    /// The force limit \[N\].
    pub fn u_max(&self) -> f64 {
        self.u_max
    }

    /// The delay model.
    pub fn delay(&self) -> DelayModel {
        self.delay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_delay_shifts_by_tau() {
        let dt = 1e-3;
        let mut a = Actuator::new(DelayModel::Constant { tau: 0.0105 }, 1e9, dt, -1.0, 0).unwrap();
        for k in 0..200 {
            let t = k as f64 * dt;
            a.command(t, k as f64);
            let applied = a.applied(t);
            // Command j arrives at j·dt + 10.5 ms: at step k the newest arrived is k − 11.
            let expect = if k >= 11 { (k - 11) as f64 } else { -1.0 };
            assert_eq!(applied, expect, "step {k}");
        }
    }

    #[test]
    fn random_delay_stays_in_its_interval_and_never_goes_back_in_time() {
        let dt = 1e-3;
        let (lo, hi) = (0.0, 0.03);
        let mut a = Actuator::new(
            DelayModel::Networked { min: lo, max: hi },
            1e9,
            dt,
            f64::NAN,
            42,
        )
        .unwrap();
        let mut last_issue = f64::NEG_INFINITY;
        let mut delays = Vec::new();
        for k in 0..5000 {
            let t = k as f64 * dt;
            a.command(t, t);
            delays.push(a.last_delay());
            let u = a.applied(t + 1e-12);
            if u.is_finite() {
                // The applied command was issued at u (value = issue time), within the delay bound.
                assert!(
                    t - u <= hi + 1e-12 && t - u >= -1e-12,
                    "age {} at {t}",
                    t - u
                );
                assert!(a.applied_issue_time() >= last_issue);
                last_issue = a.applied_issue_time();
            }
        }
        let mean = delays.iter().sum::<f64>() / delays.len() as f64;
        assert!(delays.iter().all(|d| (lo..=hi).contains(d)));
        // Uniform on [0, 30 ms]: mean 15 ms, σ of the mean ≈ 0.12 ms.
        assert!((mean - 0.015).abs() < 0.0006, "mean delay {mean}");
    }

    #[test]
    fn saturation_is_counted_and_bad_bounds_are_named() {
        let mut a = Actuator::new(DelayModel::None, 100.0, 1e-3, 0.0, 1).unwrap();
        assert_eq!(a.command(0.0, -150.0), -100.0);
        assert_eq!(a.command(1e-3, 50.0), 50.0);
        assert_eq!(a.saturation_count(), (1, 2));
        let e = Actuator::new(DelayModel::None, 0.0, 1e-3, 0.0, 1).unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "actuator.u_max")
        );
        let e = Actuator::new(
            DelayModel::Networked {
                min: 0.02,
                max: 0.01,
            },
            1.0,
            1e-3,
            0.0,
            1,
        )
        .unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "actuator.delay.max")
        );
        let e = Actuator::new(DelayModel::Constant { tau: -0.01 }, 1.0, 1e-3, 0.0, 1).unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "actuator.delay.tau")
        );
    }

    fn time_varying(min: f64, max: f64, dt: f64, seed: u64) -> Actuator {
        Actuator::new(DelayModel::TimeVarying { min, max }, 1e9, dt, -1.0, seed).unwrap()
    }

    #[test]
    fn time_varying_with_a_constant_delay_shifts_by_tau() {
        let dt = 1e-3;
        let mut a = time_varying(0.0105, 0.0105, dt, 0);
        for k in 0..200 {
            let t = k as f64 * dt;
            a.command(t, k as f64);
            // u(t − 10.5 ms) with commands on the 1 ms grid: command k − 11 at t_k, and k − 10
            // from t_k + 0.5 ms on.
            let at = |k: i64| if k >= 0 { k as f64 } else { -1.0 };
            assert_eq!(a.applied(t), at(k - 11), "step {k}");
            assert_eq!(a.applied(t + 0.4 * dt), at(k - 11), "step {k} + 0.4");
            assert_eq!(a.applied(t + 0.6 * dt), at(k - 10), "step {k} + 0.6");
        }
    }

    #[test]
    fn time_varying_with_min_equal_max_equals_the_constant_delay() {
        // Irregular command values and query instants inside each control period (the plant
        // step need not divide the control period).
        let dt = 1e-3;
        for tau in [0.0, 0.0137, 0.03] {
            let mut c = Actuator::new(DelayModel::Constant { tau }, 50.0, dt, 3.0, 0).unwrap();
            let mut v = Actuator::new(
                DelayModel::TimeVarying { min: tau, max: tau },
                50.0,
                dt,
                3.0,
                0,
            )
            .unwrap();
            for k in 0..400 {
                let t = k as f64 * dt;
                let u = 80.0 * (0.37 * k as f64).sin();
                assert_eq!(c.command(t, u), v.command(t, u));
                for q in [0.0, 0.3, 0.7, 0.999] {
                    let tq = t + q * dt;
                    assert_eq!(c.applied(tq), v.applied(tq), "τ {tau} step {k} + {q}");
                }
            }
        }
    }

    #[test]
    fn time_varying_applies_commands_issued_within_the_delay_bounds() {
        let dt = 1e-3;
        let (lo, hi) = (0.005, 0.03);
        let mut a = time_varying(lo, hi, dt, 7);
        let mut went_back = 0;
        let mut last_issue = f64::NEG_INFINITY;
        for k in 0..5000 {
            let t = k as f64 * dt;
            a.command(t, t);
            assert!((lo..=hi).contains(&a.last_delay()));
            for q in [0.0, 0.5, 0.999] {
                let tq = t + q * dt;
                let u = a.applied(tq);
                if tq < hi + dt {
                    continue; // may still be the initial force
                }
                // The value is the issue time of the command acting.
                assert_eq!(u, a.applied_issue_time());
                let age = tq - u;
                assert!(
                    age >= lo - 1e-12 && age <= hi + dt + 1e-12,
                    "age {age} at {tq}"
                );
                if u < last_issue {
                    went_back += 1;
                }
                last_issue = u;
            }
        }
        // Unlike newest-arrived, an older command acts again after a newer one: with τ redrawn
        // over a 25-period range this happens at roughly every other control step.
        assert!(
            went_back > 1000,
            "older command re-applied {went_back} times"
        );
    }

    #[test]
    fn time_varying_age_is_uniform_over_the_control_grid() {
        // τ ~ U[0, 30 ms], commands every 1 ms. Queried at t_k the acting command is
        // a = ceil(τ / T) periods old: uniform on {1, …, 30}. Queried at t_k + T/2 it is
        // a = ceil(τ / T − 1/2): probability 1/60 for 0 and 30, 1/30 for 1, …, 29.
        let dt = 1e-3;
        let n_per = 30usize;
        let mut a = time_varying(0.0, 0.03, dt, 11);
        let mut at_grid = vec![0u64; n_per + 1];
        let mut at_half = vec![0u64; n_per + 1];
        let (mut sum, mut sum_sq, mut n) = (0.0, 0.0, 0.0);
        for k in 0..60_040usize {
            let t = k as f64 * dt;
            a.command(t, k as f64);
            let g = a.applied(t);
            let h = a.applied(t + 0.5 * dt);
            if k < 40 {
                continue;
            }
            let age_g = k - g as usize;
            let age_h = k - h as usize;
            at_grid[age_g] += 1;
            at_half[age_h] += 1;
            let age = age_g as f64;
            sum += age;
            sum_sq += age * age;
            n += 1.0;
        }
        let chi2 = |counts: &[u64], p: &dyn Fn(usize) -> f64| {
            let total: u64 = counts.iter().sum();
            (0..counts.len())
                .filter(|&i| p(i) > 0.0)
                .map(|i| {
                    let e = p(i) * total as f64;
                    (counts[i] as f64 - e).powi(2) / e
                })
                .sum::<f64>()
        };
        assert_eq!(at_grid[0], 0);
        let grid = chi2(&at_grid, &|i| if i >= 1 { 1.0 / 30.0 } else { 0.0 });
        let half = chi2(&at_half, &|i| match i {
            0 | 30 => 1.0 / 60.0,
            _ => 1.0 / 30.0,
        });
        // χ² 99.9 % quantiles: 58.3 (29 dof), 59.7 (30 dof).
        assert!(grid < 58.3, "χ² at the grid {grid}: {at_grid:?}");
        assert!(half < 59.7, "χ² at half period {half}: {at_half:?}");
        // Discrete uniform on {1, …, 30}: mean 15.5, variance (30² − 1) / 12 = 74.92; σ of the
        // mean over 60 000 samples ≈ 0.035 periods.
        let mean = sum / n;
        let var = sum_sq / n - mean * mean;
        assert!((mean - 15.5).abs() < 0.15, "mean age {mean}");
        assert!((var - 74.92).abs() < 1.5, "age variance {var}");
    }

    #[test]
    fn time_varying_bad_bounds_are_named() {
        let bad = |min, max| {
            Actuator::new(DelayModel::TimeVarying { min, max }, 1.0, 1e-3, 0.0, 1).unwrap_err()
        };
        let field = |e: ConfigError| match e {
            ConfigError::OutOfRange { field, .. } => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(bad(0.02, 0.01)), "actuator.delay.max");
        assert_eq!(field(bad(-0.001, 0.01)), "actuator.delay.min");
        assert_eq!(field(bad(0.0, f64::NAN)), "actuator.delay.max");
        let json = r#"{"kind":"time_varying","min":0.0,"max":0.03}"#;
        let m: DelayModel = serde_json::from_str(json).unwrap();
        assert_eq!(
            m,
            DelayModel::TimeVarying {
                min: 0.0,
                max: 0.03
            }
        );
    }

    #[test]
    fn mean_age_of_newest_arrived_packets_matches_the_actuator() {
        // The command's value is its issue time, so what acts tells its age. 20 s at 1 kHz,
        // sampled at the control instants (just after each command is issued).
        for (min, max) in [(0.0, 0.03), (0.0, 0.04), (0.01, 0.03)] {
            let model = DelayModel::Networked { min, max };
            let mut a = Actuator::new(model, 1e9, 1e-3, -1.0, 11).unwrap();
            let (mut sum, mut n) = (0.0, 0);
            for j in 0..20_000 {
                let t = j as f64 * 1e-3;
                a.command(t, t);
                let issued = a.applied(t);
                if j > 100 {
                    sum += t - issued;
                    n += 1;
                }
            }
            let measured = sum / n as f64;
            let formula = model.mean_age(1e-3);
            assert!(
                (measured - formula).abs() < 0.02 * formula,
                "[{min}, {max}]: measured {measured}, formula {formula}"
            );
        }
        assert_eq!(DelayModel::Constant { tau: 0.03 }.mean_age(1e-3), 0.03);
        let tv = DelayModel::TimeVarying {
            min: 0.0,
            max: 0.04,
        };
        assert!((tv.mean_age(1e-3) - 0.02).abs() < 1e-15);
    }
}
