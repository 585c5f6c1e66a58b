//! EN 50318:2002 acceptance ranges for the reference case and the check of a result against them.
//!
//! Ranges as reproduced in the SWJTU paper's Table III (provenance tag [C], confirmed in a
//! published table). Bounds are inclusive. A match is plausibility for the model, not proof.

use serde::{Deserialize, Serialize};

use super::error::MetricsError;
use super::stats::En50318Metrics;
use crate::error::ConfigError;

/// Inclusive `[lo, hi]` range for each EN 50318 statistic (units as in [`En50318Metrics`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AcceptanceRanges {
    /// Mean contact force \[N\].
    pub mean: [f64; 2],
    /// Standard deviation \[N\].
    pub std: [f64; 2],
    /// Statistical maximum F_m + 3σ \[N\].
    pub stat_max: [f64; 2],
    /// Statistical minimum F_m − 3σ \[N\].
    pub stat_min: [f64; 2],
    /// Actual maximum \[N\].
    pub max: [f64; 2],
    /// Actual minimum \[N\].
    pub min: [f64; 2],
    /// Maximum uplift at the supports \[mm\].
    pub uplift_max_mm: [f64; 2],
    /// Loss of contact [%].
    pub loss_pct: [f64; 2],
}

/// Pass (true) or fail per statistic; `uplift_max_mm` is `None` when no uplift was recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AcceptancePass {
    /// Mean within its range.
    pub mean: bool,
    /// σ within its range.
    pub std: bool,
    /// Statistical maximum within its range.
    pub stat_max: bool,
    /// Statistical minimum within its range.
    pub stat_min: bool,
    /// Actual maximum within its range.
    pub max: bool,
    /// Actual minimum within its range.
    pub min: bool,
    /// Maximum uplift within its range; `None` if the result has no uplift.
    pub uplift_max_mm: Option<bool>,
    /// Loss of contact within its range (i.e. zero).
    pub loss_pct: bool,
}

impl AcceptancePass {
    /// True only if every statistic passed; a missing uplift counts as not passed.
    pub fn all(&self) -> bool {
        self.mean
            && self.std
            && self.stat_max
            && self.stat_min
            && self.max
            && self.min
            && self.uplift_max_mm == Some(true)
            && self.loss_pct
    }
}

impl AcceptanceRanges {
    /// The EN 50318:2002 ranges at `speed_kmh` = 250 or 300 (the two published cases).
    ///
    /// Errors: any other speed (field `speed_kmh`).
    pub fn en50318_2002(speed_kmh: f64) -> Result<Self, MetricsError> {
        if speed_kmh == 250.0 {
            Ok(Self {
                mean: [110.0, 120.0],
                std: [26.0, 31.0],
                stat_max: [190.0, 210.0],
                stat_min: [20.0, 40.0],
                max: [175.0, 210.0],
                min: [50.0, 75.0],
                uplift_max_mm: [48.0, 55.0],
                loss_pct: [0.0, 0.0],
            })
        } else if speed_kmh == 300.0 {
            Ok(Self {
                mean: [110.0, 120.0],
                std: [32.0, 40.0],
                stat_max: [210.0, 230.0],
                stat_min: [-5.0, 20.0],
                max: [190.0, 225.0],
                min: [30.0, 55.0],
                uplift_max_mm: [55.0, 65.0],
                loss_pct: [0.0, 0.0],
            })
        } else {
            Err(ConfigError::out_of_range(
                "speed_kmh",
                speed_kmh,
                "250 or 300 (the EN 50318:2002 reference speeds)",
            )
            .into())
        }
    }

    /// Checks each statistic of `m` against its inclusive range.
    pub fn check(&self, m: &En50318Metrics) -> AcceptancePass {
        let within = |r: [f64; 2], v: f64| r[0] <= v && v <= r[1];
        AcceptancePass {
            mean: within(self.mean, m.mean),
            std: within(self.std, m.std),
            stat_max: within(self.stat_max, m.stat_max),
            stat_min: within(self.stat_min, m.stat_min),
            max: within(self.max, m.max),
            min: within(self.min, m.min),
            uplift_max_mm: m.uplift_max_mm.map(|u| within(self.uplift_max_mm, u)),
            loss_pct: within(self.loss_pct, m.loss_pct),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inside_250() -> En50318Metrics {
        En50318Metrics {
            mean: 115.0,
            std: 28.0,
            stat_max: 199.0,
            stat_min: 31.0,
            max: 190.0,
            min: 60.0,
            uplift_max_mm: Some(50.0),
            loss_pct: 0.0,
        }
    }

    #[test]
    fn a_result_inside_every_range_passes_and_each_field_fails_alone() {
        let r = AcceptanceRanges::en50318_2002(250.0).unwrap();
        assert!(r.check(&inside_250()).all());
        // Bounds are inclusive.
        let edge = En50318Metrics {
            mean: 110.0,
            std: 31.0,
            ..inside_250()
        };
        assert!(r.check(&edge).all());
        let p = r.check(&En50318Metrics {
            std: 31.5,
            ..inside_250()
        });
        assert!(!p.std && p.mean && p.stat_max && !p.all());
        let p = r.check(&En50318Metrics {
            loss_pct: 0.1,
            ..inside_250()
        });
        assert!(!p.loss_pct && p.std);
        let p = r.check(&En50318Metrics {
            uplift_max_mm: None,
            ..inside_250()
        });
        assert_eq!(p.uplift_max_mm, None);
        assert!(!p.all());
        // The 250 km/h result fails the 300 km/h σ range (32–40 N).
        let p300 = AcceptanceRanges::en50318_2002(300.0)
            .unwrap()
            .check(&inside_250());
        assert!(!p300.std && p300.mean);
    }

    #[test]
    fn ranges_are_the_published_table() {
        let r = AcceptanceRanges::en50318_2002(300.0).unwrap();
        assert_eq!(r.stat_min, [-5.0, 20.0]);
        assert_eq!(r.uplift_max_mm, [55.0, 65.0]);
        let j = serde_json::to_value(r).unwrap();
        assert_eq!(j["mean"], serde_json::json!([110.0, 120.0]));
    }

    #[test]
    fn other_speeds_are_rejected_by_name() {
        assert!(matches!(
            AcceptanceRanges::en50318_2002(275.0),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "speed_kmh"
        ));
    }
}
