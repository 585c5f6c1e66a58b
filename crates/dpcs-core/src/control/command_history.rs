//! What a controller knows of the force its actuator applied: the commands it issued (saturated,
//! as it saturates them itself) and the delay range its design assumes — not when each command
//! actually acted. The estimator's input is the force this model expects.
//!
//! With commands `c_j` issued at `t_j` (a hold: `c(s) = c_j` for `t_j ≤ s < t_{j+1}`, `initial`
//! before the first) and a delay `τ` the design knows only to lie in `[h1, h2]`, the expected
//! applied force at time `s` is
//!
//! ```text
//! E[c(s − τ)] = initial + Σ_j (c_j − c_{j−1}) · P(t_j + τ ≤ s),    τ ~ U[h1, h2],
//! ```
//!
//! `c_{−1} = initial`. For `h1 = h2 = h` (a known constant delay, Controller II) this is exactly
//! the command the actuator applies, `c(s − h)`, compared as the actuator compares (`t_j + h ≤ s`),
//! so a loop on a constant delay that matches its design sees the force that acted, to the bit.
//! For an unknown delay in `[h1, h2]` (Controller III) it is the command averaged over the
//! interval; the mismatch with the realisation is left to the estimator's robustness and its
//! disturbance model. No draw of the actuator's delay enters it.
//!
//! ```
//! use dpcs_core::control::command_history::CommandHistory;
//! let mut h = CommandHistory::new([0.01, 0.01], 1e-3, 0.0).unwrap();
//! h.issue(0.000, 5.0);
//! h.issue(0.001, 7.0);
//! assert_eq!(h.expected_at(0.0105), 5.0); // issued at 0 ms, acting from 10 ms
//! assert_eq!(h.expected_at(0.0115), 7.0);
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{require_non_negative, require_positive, ConfigError};

/// The commands a controller issued over the last `h2` seconds, and the delay range it assumes.
/// Allocation-free after [`CommandHistory::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandHistory {
    /// Delay range `[h1, h2]` the design assumes \[s\].
    delay_range: [f64; 2],
    /// Issue time and value of each command kept, oldest first in ring order.
    ring: Vec<(f64, f64)>,
    head: usize,
    len: usize,
    /// The value in force before the oldest kept command (`initial` until one is dropped).
    before: f64,
}

impl CommandHistory {
    /// A history for commands issued at least `control_period` \[s\] apart under a delay the
    /// design places in `delay_range = [h1, h2]` \[s\]; `initial` \[N\] acts before any command.
    pub fn new(
        delay_range: [f64; 2],
        control_period: f64,
        initial: f64,
    ) -> Result<Self, ConfigError> {
        let [h1, h2] = delay_range;
        require_non_negative("command_history.delay_range[0]", h1)?;
        require_non_negative("command_history.delay_range[1]", h2)?;
        if h2 < h1 {
            return Err(ConfigError::out_of_range(
                "command_history.delay_range[1]",
                h2,
                format!(">= delay_range[0] = {h1}"),
            ));
        }
        require_positive("command_history.control_period", control_period)?;
        // Every command issued within h2 of a query, plus the one in force before them.
        let capacity = (h2 / control_period).ceil() as usize + 3;
        Ok(Self {
            delay_range,
            ring: vec![(0.0, 0.0); capacity],
            head: 0,
            len: 0,
            before: initial,
        })
    }

    /// Records the (saturated) command `value` \[N\] issued at `t` \[s\], non-decreasing across calls.
    pub fn issue(&mut self, t: f64, value: f64) {
        let cap = self.ring.len();
        if self.len == cap {
            self.before = self.ring[self.head].1;
            self.head = (self.head + 1) % cap;
            self.len -= 1;
        }
        self.ring[(self.head + self.len) % cap] = (t, value);
        self.len += 1;
    }

    /// The expected applied force at `s` \[s\] (module doc), for `s` no earlier than `h2` before
    /// the newest command minus the history's span (any `s` from the loop's own clock).
    pub fn expected_at(&self, s: f64) -> f64 {
        let [h1, h2] = self.delay_range;
        let cap = self.ring.len();
        // P(t_j + τ ≤ s), τ ~ U[h1, h2]; a point mass at h1 = h2, compared as the actuator does.
        let acted = |t: f64| {
            if h2 > h1 {
                ((s - t - h1) / (h2 - h1)).clamp(0.0, 1.0)
            } else if t + h1 <= s {
                1.0
            } else {
                0.0
            }
        };
        // Σ_j c_j (P_j − P_{j+1}) with the value before the oldest weighted 1 − P_0: weights of
        // 0 and 1 (a constant delay) give the acting command exactly.
        let (mut value, mut previous, mut p_prev) = (0.0, self.before, 1.0);
        for i in 0..self.len {
            let (t, c) = self.ring[(self.head + i) % cap];
            let p = acted(t);
            value += previous * (p_prev - p);
            if p == 0.0 {
                return value; // later commands are issued later still
            }
            (previous, p_prev) = (c, p);
        }
        value + previous * p_prev
    }

    /// Continues from `memory` (a clone of a history built with the same delay range and
    /// control period, as a checkpoint holds it).
    ///
    /// Errors: another delay range or capacity, or inconsistent ring indices (`field`).
    pub fn restore(&mut self, field: &str, memory: &CommandHistory) -> Result<(), ConfigError> {
        let cap = self.ring.len();
        if memory.delay_range != self.delay_range
            || memory.ring.len() != cap
            || memory.head >= cap
            || memory.len > cap
        {
            return Err(ConfigError::invalid(
                field,
                format!(
                    "is a history of {} commands for delays {:?} s; this loop keeps {cap} for {:?} s",
                    memory.ring.len(),
                    memory.delay_range,
                    self.delay_range
                ),
            ));
        }
        self.clone_from(memory);
        Ok(())
    }

    /// The delay range `[h1, h2]` \[s\] this history assumes.
    pub fn delay_range(&self) -> [f64; 2] {
        self.delay_range
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::actuator::{Actuator, DelayModel};

    const TS: f64 = 1e-3;

    /// A known constant delay: the history's expectation is the force the actuator applies, to
    /// the bit, at every plant-step end (where the loop samples it).
    #[test]
    fn a_known_constant_delay_gives_the_applied_force_exactly() {
        for tau in [0.0, 0.0005, 0.003, 0.03] {
            let mut act = Actuator::new(DelayModel::Constant { tau }, 100.0, TS, 0.0, 1).unwrap();
            let mut hist = CommandHistory::new([tau, tau], TS, 0.0).unwrap();
            for k in 0..400 {
                let t = k as f64 * TS;
                let sat = act.command(t, 150.0 * (k as f64 * 0.07).sin());
                hist.issue(t, sat);
                let s = t + TS - 1e-12;
                assert_eq!(hist.expected_at(s), act.applied(s), "τ {tau}, step {k}");
            }
        }
    }

    /// An interval: the expectation over τ ~ U[h1, h2], against direct quadrature over τ, at
    /// query times after each command (as the loop asks).
    #[test]
    fn an_interval_gives_the_mean_over_the_delay_range() {
        let (h1, h2) = (0.002, 0.0125);
        let mut hist = CommandHistory::new([h1, h2], TS, 3.0).unwrap();
        let value = |k: usize| 10.0 * (k as f64 * 0.3).cos();
        for k in 0..40 {
            let t = k as f64 * TS;
            hist.issue(t, value(k));
            let hold = |s: f64| {
                if s < 0.0 {
                    3.0
                } else {
                    value(((s / TS).floor() as usize).min(k))
                }
            };
            for s in [t, t + 0.3 * TS, t + TS - 1e-12] {
                let m = 100_000;
                let quad = (0..m)
                    .map(|i| hold(s - (h1 + (i as f64 + 0.5) / m as f64 * (h2 - h1))))
                    .sum::<f64>()
                    / m as f64;
                let got = hist.expected_at(s);
                assert!((got - quad).abs() < 1e-3, "s {s}: {got} vs {quad}");
            }
        }
    }

    /// Under the seed's time-varying delay the realised applied force scatters about the
    /// history's expectation: its mean over many seeds converges to it.
    #[test]
    fn the_time_varying_realisations_average_to_the_expectation() {
        let (h1, h2) = (0.0, 0.03);
        let seeds = 4000;
        let steps = 60;
        let command = |k: usize| 50.0 * (k as f64 * 0.11).sin();
        let mut mean = vec![0.0; steps];
        for seed in 0..seeds {
            let delay = DelayModel::TimeVarying { min: h1, max: h2 };
            let mut act = Actuator::new(delay, 100.0, TS, 0.0, seed).unwrap();
            for (k, m) in mean.iter_mut().enumerate() {
                let t = k as f64 * TS;
                act.command(t, command(k));
                *m += act.applied(t + TS - 1e-12) / seeds as f64;
            }
        }
        let mut hist = CommandHistory::new([h1, h2], TS, 0.0).unwrap();
        for (k, m) in mean.iter().enumerate() {
            let t = k as f64 * TS;
            hist.issue(t, command(k));
            let e = hist.expected_at(t + TS - 1e-12);
            // 4000 draws of a force within ±50 N: standard error ≤ 50/√4000 ≈ 0.8 N.
            assert!((e - m).abs() < 3.2, "step {k}: expected {e}, mean {m}");
        }
    }

    #[test]
    fn a_long_run_keeps_only_what_can_still_act() {
        let mut hist = CommandHistory::new([0.0, 0.005], TS, 0.0).unwrap();
        for k in 0..10_000 {
            hist.issue(k as f64 * TS, k as f64);
        }
        assert!(hist.ring.len() <= 9, "{}", hist.ring.len());
        // At s = last issue + h2 every kept command has acted: the newest one's value.
        assert_eq!(hist.expected_at(9999.0 * TS + 0.005), 9999.0);
        assert!(CommandHistory::new([0.02, 0.01], TS, 0.0).is_err());
        assert!(CommandHistory::new([0.0, 0.01], 0.0, 0.0).is_err());
    }
}
