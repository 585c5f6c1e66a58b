//! Time-varying collector parameters: the head mass m1, damping c1 and stiffness k1 of a
//! pantograph (its stage 0 and the spring–damper to stage 1) given anew for every step — the seed
//! paper's parametric-uncertainty "example I", in which (m1, c1, k1) change at every iteration.
//!
//! A [`CollectorSchedule`] maps a step index to the collector parameters in force at that step's
//! end time: step 0 is the initial state (its static equilibrium uses them), step `k` the state
//! at `t = k dt`. It is a pure function of the index — uniform draws come from a counter-based
//! generator keyed by the seed — so the [`crate::Model`] stays immutable, a cloned [`crate::State`]
//! replays exactly, and the step allocates nothing.
//!
//! The equation of motion with step-dependent parameters is the HHT one with each time level's
//! own matrices:
//! `M_{n+1} a_{n+1} + w (C_{n+1} v_{n+1} + K_{n+1} q_{n+1}) − α (C_n v_n + K_n q_n) = …`
//! (Newmark for α = 0: the equation holds at every time level with that level's parameters). In
//! the step the changes relative to the configured pantograph are two rank-one terms per
//! pantograph, `a₀ δm₁ e_h e_hᵀ` and `w (a₁ δc₁ + δk₁) d dᵀ` with `d = e_h − e_{h+1}`, solved
//! exactly with the contacts and slack droppers in the integrator's low-rank (Woodbury) system
//! (see [`crate::step`](mod@crate::step)).
//!
//! ```
//! use dpcs_core::model::collector::{CollectorBox, CollectorSchedule};
//! use dpcs_core::pantograph::PantographParams;
//! let b = CollectorBox::relative(&PantographParams::sss400plus(), 0.05).unwrap();
//! let s = CollectorSchedule::Uniform { bounds: b, seed: 7 };
//! let c = s.at(10).unwrap();
//! assert!((5.7..=6.3).contains(&c.mass) && (9500.0..=10500.0).contains(&c.stiffness));
//! assert_eq!(s.at(10), s.at(10)); // a pure function of the step
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{require_non_negative, require_positive, ConfigError};
use crate::pantograph::PantographParams;

/// The collector parameters of one pantograph at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollectorParams {
    /// Head mass m1 \[kg\]; > 0.
    pub mass: f64,
    /// Damping c1 between the head and stage 1 (the roof for a one-stage chain) [N·s/m]; ≥ 0.
    pub damping: f64,
    /// Stiffness k1 between the head and stage 1 (the roof for a one-stage chain) [N/m]; ≥ 0.
    pub stiffness: f64,
}

impl CollectorParams {
    /// The collector (stage 0) of `p`; `None` for a pantograph without stages.
    pub fn of(p: &PantographParams) -> Option<Self> {
        p.stages.first().map(|s| Self {
            mass: s.mass,
            damping: s.damping,
            stiffness: s.stiffness,
        })
    }

    /// `p` with its collector replaced by `self`.
    pub fn apply_to(&self, p: &PantographParams) -> PantographParams {
        let mut q = p.clone();
        if let Some(s) = q.stages.first_mut() {
            s.mass = self.mass;
            s.damping = self.damping;
            s.stiffness = self.stiffness;
        }
        q
    }

    /// Checks the bounds of a stage (mass > 0, damping and stiffness ≥ 0, all finite).
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        require_positive(&format!("{path}.mass"), self.mass)?;
        require_non_negative(&format!("{path}.damping"), self.damping)?;
        require_non_negative(&format!("{path}.stiffness"), self.stiffness)
    }
}

/// A box of collector parameters, `[lower, upper]` for each of m1, c1, k1 (absolute, SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollectorBox {
    /// Head mass bounds \[kg\]; 0 < lower ≤ upper.
    pub mass: [f64; 2],
    /// Damping bounds [N·s/m]; 0 ≤ lower ≤ upper.
    pub damping: [f64; 2],
    /// Stiffness bounds [N/m]; 0 ≤ lower ≤ upper.
    pub stiffness: [f64; 2],
}

impl CollectorBox {
    /// `p`'s collector ± `fraction` (e.g. 0.05 for the seed's ±5 % box) on each parameter;
    /// `fraction` in [0, 1).
    pub fn relative(p: &PantographParams, fraction: f64) -> Result<Self, ConfigError> {
        if !(fraction.is_finite() && (0.0..1.0).contains(&fraction)) {
            return Err(ConfigError::out_of_range(
                "collector_box.fraction",
                fraction,
                "in [0, 1)",
            ));
        }
        let c = CollectorParams::of(p)
            .ok_or_else(|| ConfigError::invalid("pantograph.stages", "no stages"))?;
        let around = |v: f64| [v * (1.0 - fraction), v * (1.0 + fraction)];
        Ok(Self {
            mass: around(c.mass),
            damping: around(c.damping),
            stiffness: around(c.stiffness),
        })
    }

    /// The box holding a single point (every draw returns `c`).
    pub fn point(c: CollectorParams) -> Self {
        Self {
            mass: [c.mass; 2],
            damping: [c.damping; 2],
            stiffness: [c.stiffness; 2],
        }
    }

    /// Whether `c` lies in the box (bounds included).
    pub fn contains(&self, c: &CollectorParams) -> bool {
        let within = |b: [f64; 2], v: f64| b[0] <= v && v <= b[1];
        within(self.mass, c.mass)
            && within(self.damping, c.damping)
            && within(self.stiffness, c.stiffness)
    }

    /// Checks every bound (finite, in the admissible range, lower ≤ upper); `path` prefixes the
    /// field names.
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        for (name, b, positive) in [
            ("mass", self.mass, true),
            ("damping", self.damping, false),
            ("stiffness", self.stiffness, false),
        ] {
            for (i, v) in b.iter().enumerate() {
                let field = format!("{path}.{name}[{i}]");
                if positive {
                    require_positive(&field, *v)?;
                } else {
                    require_non_negative(&field, *v)?;
                }
            }
            if b[1] < b[0] {
                return Err(ConfigError::out_of_range(
                    format!("{path}.{name}[1]"),
                    b[1],
                    format!(">= {path}.{name}[0] = {}", b[0]),
                ));
            }
        }
        Ok(())
    }
}

/// How the collector parameters of one pantograph change over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CollectorSchedule {
    /// Each of m1, c1, k1 drawn uniformly and independently in `bounds` at every step (and for
    /// the initial state), from a generator keyed by `seed`.
    Uniform {
        /// The box.
        bounds: CollectorBox,
        /// Seed of the draws (give each pantograph its own).
        seed: u64,
    },
    /// Given values: entry `k` for step `k` (entry 0 for the initial state). Needs at least
    /// `n_steps + 1` entries for the configured duration; stepping past the end is an error.
    Sequence {
        /// One entry per step, from step 0.
        values: Vec<CollectorParams>,
    },
}

/// SplitMix64's output function: a bijective mixer of 64-bit words, enough for independent
/// uniform draws from a counter.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from (seed, counter).
#[inline]
fn unit(seed: u64, counter: u64) -> f64 {
    let z = mix64(mix64(seed) ^ counter);
    (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl CollectorSchedule {
    /// The parameters at step `step` (0 = initial state); `None` past the end of a sequence.
    pub fn at(&self, step: u64) -> Option<CollectorParams> {
        match self {
            CollectorSchedule::Uniform { bounds, seed } => {
                let draw = |b: [f64; 2], i: u64| {
                    b[0] + (b[1] - b[0]) * unit(*seed, step.wrapping_mul(3).wrapping_add(i))
                };
                Some(CollectorParams {
                    mass: draw(bounds.mass, 0),
                    damping: draw(bounds.damping, 1),
                    stiffness: draw(bounds.stiffness, 2),
                })
            }
            CollectorSchedule::Sequence { values } => usize::try_from(step)
                .ok()
                .and_then(|k| values.get(k))
                .copied(),
        }
    }

    /// Checks the schedule for a run of `n_steps` steps; `path` prefixes the field names.
    pub fn validate(&self, path: &str, n_steps: u64) -> Result<(), ConfigError> {
        match self {
            CollectorSchedule::Uniform { bounds, .. } => bounds.validate(&format!("{path}.bounds")),
            CollectorSchedule::Sequence { values } => {
                if (values.len() as u64) < n_steps + 1 {
                    return Err(ConfigError::out_of_range(
                        format!("{path}.values"),
                        values.len() as f64,
                        format!(">= {} entries (steps 0..={n_steps})", n_steps + 1),
                    ));
                }
                for (k, v) in values.iter().enumerate() {
                    v.validate(&format!("{path}.values[{k}]"))?;
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_draws_fill_the_box_evenly() {
        let b = CollectorBox {
            mass: [5.7, 6.3],
            damping: [9.5, 10.5],
            stiffness: [9500.0, 10500.0],
        };
        let s = CollectorSchedule::Uniform { bounds: b, seed: 3 };
        let n = 20_000u64;
        let mut mean = [0.0; 3];
        let mut var = [0.0; 3];
        let mut corr = 0.0;
        for k in 0..n {
            let c = s.at(k).unwrap();
            assert!(b.contains(&c));
            // Standardised to [-1/2, 1/2).
            let x = [
                (c.mass - 6.0) / 0.6,
                (c.damping - 10.0) / 1.0,
                (c.stiffness - 1e4) / 1e3,
            ];
            for i in 0..3 {
                mean[i] += x[i] / n as f64;
                var[i] += x[i] * x[i] / n as f64;
            }
            corr += x[0] * x[2] / n as f64;
        }
        // U(-1/2, 1/2): mean 0 (σ of the sample mean √(1/12/n) = 0.002), variance 1/12 = 0.0833
        // (σ of the sample variance √(1/180/n) = 0.0005); independent coordinates.
        for i in 0..3 {
            assert!(mean[i].abs() < 0.01, "mean {i} = {}", mean[i]);
            assert!((var[i] - 1.0 / 12.0).abs() < 0.003, "var {i} = {}", var[i]);
        }
        assert!(corr.abs() < 0.003, "correlation {corr}");
        // Different seeds give different streams.
        let t = CollectorSchedule::Uniform { bounds: b, seed: 4 };
        assert_ne!(s.at(5), t.at(5));
    }

    #[test]
    fn bad_boxes_name_the_field() {
        let p = PantographParams::sss400plus();
        let mut b = CollectorBox::relative(&p, 0.05).unwrap();
        b.mass[0] = 0.0;
        let e = b.validate("collector_variation[1].bounds").unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "collector_variation[1].bounds.mass[0]"),
            "{e}"
        );
        let mut b = CollectorBox::relative(&p, 0.05).unwrap();
        b.stiffness[1] = f64::NAN;
        let e = b.validate("v").unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "v.stiffness[1]")
        );
        let mut b = CollectorBox::relative(&p, 0.05).unwrap();
        b.damping = [11.0, 9.0];
        let e = b.validate("v").unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "v.damping[1]"));
        assert!(CollectorBox::relative(&p, 1.0).is_err());
        assert!(CollectorBox::relative(&p, f64::NAN).is_err());
    }

    #[test]
    fn short_or_bad_sequences_are_rejected() {
        let c = CollectorParams::of(&PantographParams::sss400plus()).unwrap();
        let s = CollectorSchedule::Sequence {
            values: vec![c; 10],
        };
        assert!(s.validate("v", 9).is_ok());
        let e = s.validate("v", 10).unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "v.values"));
        assert_eq!(s.at(9), Some(c));
        assert_eq!(s.at(10), None);
        let mut values = vec![c; 10];
        values[4].damping = -1.0;
        let e = CollectorSchedule::Sequence { values }
            .validate("v", 9)
            .unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "v.values[4].damping")
        );
    }
}
