//! Dropper-force figures of a run: the smallest and largest force of each dropper, how often it
//! went slack, and its rainflow cycles (count, largest range, a histogram of ranges in
//! [`RANGE_BIN_N`] bins) for fatigue.
//!
//! A dropper carries no compression: its force is exactly 0 while slack, so a sample is slack
//! when the force is ≤ 0, and a slack event is a run of consecutive slack samples.

use serde::{Deserialize, Serialize};

use super::error::{require_samples, MetricsError};
use super::rainflow::{rainflow, RangeHistogram};
use crate::error::ConfigError;

/// Width of the range bins of [`DropperForceStats::range_histogram`] \[N\].
pub const RANGE_BIN_N: f64 = 10.0;

/// One dropper's extremes, slack counts and rainflow cycles over the samples given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DropperForceStats {
    /// Index of the dropper (into the mesh's droppers, sorted by `x`).
    pub dropper: usize,
    /// Its position along the track \[m\].
    pub x_m: f64,
    /// Smallest force \[N\] (0 if it went slack).
    pub min_n: f64,
    /// Largest force \[N\].
    pub max_n: f64,
    /// Samples with the force ≤ 0.
    pub slack_samples: usize,
    /// Runs of consecutive slack samples.
    pub slack_events: usize,
    /// Rainflow cycles of the force (ASTM E1049; full cycles 1, half cycles ½).
    pub rainflow_cycles: f64,
    /// Largest rainflow range \[N\] (0 without a cycle).
    pub max_range_n: f64,
    /// Rainflow counts per force range, [`RANGE_BIN_N`]-wide bins from 0 N.
    pub range_histogram: RangeHistogram,
}

/// The figures of every dropper: `force[d]` is dropper `d`'s force series \[N\], `x_m[d]` its
/// position \[m\].
///
/// Errors: `x_m` not one position per series; a series empty or non-finite (`force[d]`).
pub fn dropper_force_stats(
    force: &[Vec<f64>],
    x_m: &[f64],
) -> Result<Vec<DropperForceStats>, MetricsError> {
    if x_m.len() != force.len() {
        return Err(ConfigError::invalid(
            "x_m",
            format!(
                "has {} positions for {} dropper series",
                x_m.len(),
                force.len()
            ),
        )
        .into());
    }
    force
        .iter()
        .zip(x_m)
        .enumerate()
        .map(|(d, (f, &x))| {
            require_samples(&format!("force[{d}]"), f, 1)?;
            let cycles = rainflow(f)?;
            let mut stats = DropperForceStats {
                dropper: d,
                x_m: x,
                min_n: f64::INFINITY,
                max_n: f64::NEG_INFINITY,
                slack_samples: 0,
                slack_events: 0,
                rainflow_cycles: cycles.iter().map(|c| c.count).sum(),
                max_range_n: cycles.iter().map(|c| c.range).fold(0.0, f64::max),
                range_histogram: RangeHistogram::of(&cycles, RANGE_BIN_N)?,
            };
            let mut was_slack = false;
            for &v in f {
                stats.min_n = stats.min_n.min(v);
                stats.max_n = stats.max_n.max(v);
                let slack = v <= 0.0;
                if slack {
                    stats.slack_samples += 1;
                    if !was_slack {
                        stats.slack_events += 1;
                    }
                }
                was_slack = slack;
            }
            Ok(stats)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_made_series_give_their_extremes_and_slack_runs() {
        let force = vec![
            vec![10.0, 5.0, 0.0, 0.0, 3.0, 0.0, 8.0],
            vec![0.0, 0.0, 1.0],
            vec![40.0, 42.5, 39.0],
            vec![0.0],
        ];
        let s = dropper_force_stats(&force, &[1.0, 2.0, 3.0, 4.0]).unwrap();
        let got: Vec<(f64, f64, usize, usize)> = s
            .iter()
            .map(|d| (d.min_n, d.max_n, d.slack_samples, d.slack_events))
            .collect();
        assert_eq!(
            got,
            vec![
                (0.0, 10.0, 3, 2),
                (0.0, 1.0, 2, 1),
                (39.0, 42.5, 0, 0),
                (0.0, 0.0, 1, 1)
            ]
        );
        assert_eq!((s[2].dropper, s[2].x_m), (2, 3.0));
        // Rainflow of 10, 5, 0, 0, 3, 0, 8 (reversals 10, 0, 3, 0, 8): the inner 0→3→0 closes a
        // full cycle of 3 N, the residue 10 → 0 → 8 gives halves of 10 and 8 N.
        assert_eq!(s[0].rainflow_cycles, 2.0);
        assert_eq!(s[0].max_range_n, 10.0);
        assert_eq!(s[0].range_histogram.counts, vec![1.5, 0.5]);
        assert_eq!((s[3].rainflow_cycles, s[3].max_range_n), (0.0, 0.0));
        assert!(s[3].range_histogram.counts.is_empty());
    }

    #[test]
    fn bad_input_is_named() {
        let e = dropper_force_stats(&[vec![1.0]], &[]).unwrap_err();
        assert!(e.to_string().contains("x_m"), "{e}");
        let e = dropper_force_stats(&[vec![1.0], vec![]], &[0.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("force[1]"), "{e}");
        let e = dropper_force_stats(&[vec![1.0, f64::NAN]], &[0.0]).unwrap_err();
        assert!(e.to_string().contains("force[0]"), "{e}");
    }
}
