//! The actuator between a controller and the pantograph: saturation `|u| ≤ u_max` and an input
//! delay, fixed or redrawn at every control step.
//!
//! A command issued at control time `t_j` with delay `τ_j` arrives at `t_j + τ_j`. The force
//! applied at time `t` is the **newest-issued** command that has arrived,
//! `u(t) = u_j`, `j = max{ j : t_j + τ_j ≤ t }` — the input-delay model `u(t − τ(t))` of the
//! controllers, in which an older command that arrives after a newer one is discarded. Before the
//! first command arrives the applied force is `initial`.
//!
//! ```
//! use dpcs_core::actuator::{Actuator, DelayModel};
//! let mut a = Actuator::new(DelayModel::Constant { tau: 0.03 }, 100.0, 1e-3, 0.0, 7).unwrap();
//! a.command(0.0, 250.0);            // saturates to 100 N, arrives at 30 ms
//! assert_eq!(a.applied(0.029), 0.0);
//! assert_eq!(a.applied(0.030), 100.0);
//! ```

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{require_non_negative, require_positive, ConfigError};

/// How long a command takes to act.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DelayModel {
    /// No delay.
    None,
    /// A constant delay `tau` [s], ≥ 0.
    Constant {
        /// Delay [s].
        tau: f64,
    },
    /// A delay drawn uniformly in `[min, max]` [s] for every command (seeded).
    Interval {
        /// Smallest delay [s], ≥ 0.
        min: f64,
        /// Largest delay [s], ≥ `min`.
        max: f64,
    },
}

impl DelayModel {
    /// Checks the bounds; `path` prefixes field names.
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        match *self {
            DelayModel::None => Ok(()),
            DelayModel::Constant { tau } => require_non_negative(&format!("{path}.tau"), tau),
            DelayModel::Interval { min, max } => {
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

    /// The delay range `[lo, hi]` [s].
    pub fn range(&self) -> (f64, f64) {
        match *self {
            DelayModel::None => (0.0, 0.0),
            DelayModel::Constant { tau } => (tau, tau),
            DelayModel::Interval { min, max } => (min, max),
        }
    }
}

#[derive(Debug, Clone, Copy)]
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
    rng: StdRng,
    /// Commands in flight, in issue order (a ring of fixed capacity).
    pending: Vec<Pending>,
    head: usize,
    len: usize,
    /// Issue time of the command currently applied (−∞ before any).
    applied_issued: f64,
    applied_value: f64,
    last_delay: f64,
    saturated: u64,
    commands: u64,
}

impl Actuator {
    /// A new actuator with `|u| ≤ u_max` [N] (> 0), commands at intervals of at least
    /// `control_period` [s] (> 0, sizes the delay line), applied force `initial` [N] until the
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
            rng: StdRng::seed_from_u64(seed),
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
            saturated: 0,
            commands: 0,
        })
    }

    /// Issues a command `u` [N] at time `t` [s]; it is saturated to `±u_max` and queued with its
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
            DelayModel::Interval { min, max } => {
                if max > min {
                    self.rng.random_range(min..=max)
                } else {
                    min
                }
            }
        };
        self.last_delay = tau;
        if self.len == self.pending.len() {
            // The oldest command in flight can never win any more once the ring is full: a newer
            // one has certainly arrived by the time this one would (capacity > max delay / period).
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

    /// The force applied at time `t` [s] (non-decreasing `t` across calls).
    pub fn applied(&mut self, t: f64) -> f64 {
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

    /// Delay drawn for the latest command [s].
    pub fn last_delay(&self) -> f64 {
        self.last_delay
    }

    /// Issue time of the command being applied [s] (−∞ before the first arrives).
    pub fn applied_issue_time(&self) -> f64 {
        self.applied_issued
    }

    /// How many commands were saturated, out of how many.
    pub fn saturation_count(&self) -> (u64, u64) {
        (self.saturated, self.commands)
    }

    /// The force limit [N].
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
            DelayModel::Interval { min: lo, max: hi },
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
            DelayModel::Interval {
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
}
