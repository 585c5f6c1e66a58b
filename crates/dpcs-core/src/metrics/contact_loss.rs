//! Contact-loss events of a sampled contact-force series: where and how long the pantograph is
//! out of contact (the arcing-relevant figures).
//!
//! Loss of contact uses the project's one definition (see [`super::ContactForceStats::loss_pct`]):
//! a sample is lost when the *unfiltered* force is ≤ 0. A sample stands for the interval up to
//! the next sample (the last one for one sample period more), so an event of `k` samples at a
//! uniform period `T` lasts `k·T` and the share of time without contact equals the share of
//! lost samples — the EN 50318 loss percentage — exactly.

use serde::{Deserialize, Serialize};

use super::error::{require_samples, MetricsError};
use crate::error::ConfigError;

/// One interval without contact: consecutive samples with F ≤ 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactLossEvent {
    /// Index of the first lost sample (into the series given).
    pub first_sample: usize,
    /// Number of lost samples.
    pub samples: usize,
    /// Start: time of the first lost sample \[s\].
    pub start_s: f64,
    /// End: time of the first sample back in contact (one sample period after the last lost
    /// sample if the series ends without contact) \[s\].
    pub end_s: f64,
    /// `end_s − start_s` \[s\].
    pub duration_s: f64,
    /// Position of the pantograph at `start_s` \[m\].
    pub start_x_m: f64,
    /// Position at `end_s` \[m\] (extrapolated by one sample step at the series' end).
    pub end_x_m: f64,
    /// `end_x_m − start_x_m` \[m\].
    pub length_m: f64,
}

/// The contact-loss events of one pantograph's series and their totals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactLoss {
    /// The events in time order.
    pub events: Vec<ContactLossEvent>,
    /// Number of events.
    pub count: usize,
    /// Summed duration of the events \[s\].
    pub total_duration_s: f64,
    /// Longest event \[s\] (0 without an event).
    pub longest_duration_s: f64,
    /// Share of the series' time without contact [%].
    pub time_share_pct: f64,
    /// Share of the distance covered by the series without contact [%].
    pub distance_share_pct: f64,
}

impl ContactLoss {
    /// The events of `force` \[N\] sampled at `time_s` \[s\] (strictly increasing) with the
    /// pantograph at `x_m` \[m\] (non-decreasing: the train does not reverse), all of the same
    /// length.
    ///
    /// Errors: fewer than 2 samples, a non-finite sample, lengths that differ, time not strictly
    /// increasing, position decreasing.
    pub fn from_series(force: &[f64], time_s: &[f64], x_m: &[f64]) -> Result<Self, MetricsError> {
        require_samples("force", force, 2)?;
        require_samples("time_s", time_s, 2)?;
        require_samples("x_m", x_m, 2)?;
        for (field, len) in [("time_s", time_s.len()), ("x_m", x_m.len())] {
            if len != force.len() {
                return Err(ConfigError::invalid(
                    field,
                    format!("has {len} samples, force has {}", force.len()),
                )
                .into());
            }
        }
        if let Some(i) = (1..time_s.len()).find(|&i| time_s[i] <= time_s[i - 1]) {
            return Err(ConfigError::invalid(
                format!("time_s[{i}]"),
                format!(
                    "{} s must be later than time_s[{}] = {} s (strictly increasing)",
                    time_s[i],
                    i - 1,
                    time_s[i - 1]
                ),
            )
            .into());
        }
        if let Some(i) = (1..x_m.len()).find(|&i| x_m[i] < x_m[i - 1]) {
            return Err(ConfigError::invalid(
                format!("x_m[{i}]"),
                format!(
                    "{} m is behind x_m[{}] = {} m (positions must not decrease)",
                    x_m[i],
                    i - 1,
                    x_m[i - 1]
                ),
            )
            .into());
        }
        let n = force.len();
        // The series' end: one more sample step past the last sample, the interval the last
        // sample stands for.
        let t_end = 2.0 * time_s[n - 1] - time_s[n - 2];
        let x_end = 2.0 * x_m[n - 1] - x_m[n - 2];
        let boundary = |i: usize| {
            if i < n {
                (time_s[i], x_m[i])
            } else {
                (t_end, x_end)
            }
        };
        let mut events = Vec::new();
        let mut i = 0;
        while i < n {
            if force[i] > 0.0 {
                i += 1;
                continue;
            }
            let first = i;
            while i < n && force[i] <= 0.0 {
                i += 1;
            }
            let (start_s, start_x_m) = boundary(first);
            let (end_s, end_x_m) = boundary(i);
            events.push(ContactLossEvent {
                first_sample: first,
                samples: i - first,
                start_s,
                end_s,
                duration_s: end_s - start_s,
                start_x_m,
                end_x_m,
                length_m: end_x_m - start_x_m,
            });
        }
        // Folded from +0.0: an empty f64 `sum()` is −0.0, which would print as "-0".
        let total_duration_s = events.iter().fold(0.0, |a, e| a + e.duration_s);
        let lost_length = events.iter().fold(0.0, |a, e| a + e.length_m);
        let covered = x_end - x_m[0];
        Ok(Self {
            count: events.len(),
            longest_duration_s: events.iter().map(|e| e.duration_s).fold(0.0, f64::max),
            time_share_pct: 100.0 * total_duration_s / (t_end - time_s[0]),
            // A standing pantograph covers no distance: no share to speak of.
            distance_share_pct: if covered > 0.0 {
                100.0 * lost_length / covered
            } else {
                0.0
            },
            total_duration_s,
            events,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::ContactForceStats;

    /// Time and position of `n` samples at 1 kHz from t = 2 s, x = 100 m, at 80 m/s.
    fn clock(n: usize) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n).map(|i| 2.0 + i as f64 * 1e-3).collect();
        let x = t.iter().map(|t| 100.0 + 80.0 * (t - 2.0)).collect();
        (t, x)
    }

    #[test]
    fn events_of_a_hand_made_series() {
        // Lost: samples 0–1 (at the start), 4 (single), 7–9 (at the end, zero and negative).
        let f = [0.0, -3.0, 50.0, 20.0, 0.0, 1e-9, 80.0, 0.0, 0.0, -1.0];
        let (t, x) = clock(f.len());
        let l = ContactLoss::from_series(&f, &t, &x).unwrap();
        assert_eq!(l.count, 3);
        let spans: Vec<(usize, usize)> = l
            .events
            .iter()
            .map(|e| (e.first_sample, e.samples))
            .collect();
        assert_eq!(spans, [(0, 2), (4, 1), (7, 3)]);
        let dt = 1e-3;
        for (e, (first, k)) in l.events.iter().zip(spans) {
            assert!((e.start_s - (2.0 + first as f64 * dt)).abs() < 1e-12);
            assert!((e.duration_s - k as f64 * dt).abs() < 1e-12, "{e:?}");
            assert!((e.start_x_m - (100.0 + 80.0 * first as f64 * dt)).abs() < 1e-9);
            assert!((e.length_m - 80.0 * k as f64 * dt).abs() < 1e-9, "{e:?}");
        }
        // The last event runs one period past the last sample: 2.009 + 0.001 s, 100.8 m.
        assert!((l.events[2].end_s - 2.010).abs() < 1e-12);
        assert!((l.events[2].end_x_m - 100.8).abs() < 1e-9);
        assert!((l.total_duration_s - 6e-3).abs() < 1e-12);
        assert!((l.longest_duration_s - 3e-3).abs() < 1e-12);
        // 6 of 10 samples: the EN 50318 loss percentage, in time and (constant speed) distance.
        let pct = ContactForceStats::loss_pct_of(&f).unwrap();
        assert!((pct - 60.0).abs() < 1e-12);
        assert!((l.time_share_pct - pct).abs() < 1e-9, "{l:?}");
        assert!((l.distance_share_pct - pct).abs() < 1e-9, "{l:?}");
    }

    #[test]
    fn no_loss_and_all_loss() {
        let (t, x) = clock(500);
        let none = ContactLoss::from_series(&vec![120.0; 500], &t, &x).unwrap();
        assert_eq!((none.count, none.events.len()), (0, 0));
        // +0, not −0 (reports print the sign).
        assert!(none.total_duration_s.is_sign_positive());
        assert!(
            none.time_share_pct.is_sign_positive() && none.distance_share_pct.is_sign_positive()
        );
        assert_eq!(
            (
                none.total_duration_s,
                none.longest_duration_s,
                none.time_share_pct
            ),
            (0.0, 0.0, 0.0)
        );
        let all = ContactLoss::from_series(&vec![0.0; 500], &t, &x).unwrap();
        assert_eq!(all.count, 1);
        let e = all.events[0];
        assert_eq!((e.first_sample, e.samples), (0, 500));
        assert!((e.duration_s - 0.5).abs() < 1e-12 && (e.length_m - 40.0).abs() < 1e-9);
        assert!((all.time_share_pct - 100.0).abs() < 1e-9);
        assert!((all.distance_share_pct - 100.0).abs() < 1e-9);
    }

    #[test]
    fn distance_share_follows_the_positions_not_the_samples() {
        // The train doubles its speed half-way: the two lost samples at the fast end cover twice
        // the distance of their share of time. Steps 1 m for samples 0..5, 2 m after.
        let t: Vec<f64> = (0..10).map(|i| i as f64 * 0.01).collect();
        let x: Vec<f64> = (0..10)
            .map(|i| {
                if i <= 5 {
                    i as f64
                } else {
                    5.0 + 2.0 * (i - 5) as f64
                }
            })
            .collect();
        let mut f = vec![100.0; 10];
        f[8] = 0.0;
        f[9] = 0.0;
        let l = ContactLoss::from_series(&f, &t, &x).unwrap();
        // Lost from x = 11 m to the extrapolated end 15 m, of 0..15 m covered.
        assert!((l.events[0].length_m - 4.0).abs() < 1e-12);
        assert!((l.distance_share_pct - 100.0 * 4.0 / 15.0).abs() < 1e-12);
        assert!((l.time_share_pct - 20.0).abs() < 1e-12);
    }

    #[test]
    fn bad_input_gives_typed_errors() {
        let (t, x) = clock(4);
        let f = [1.0, 2.0, 3.0, 4.0];
        assert!(matches!(
            ContactLoss::from_series(&f[..1], &t[..1], &x[..1]),
            Err(MetricsError::TooShort { len: 1, min: 2, .. })
        ));
        assert!(matches!(
            ContactLoss::from_series(&[1.0, f64::NAN, 0.0, 0.0], &t, &x),
            Err(MetricsError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            ContactLoss::from_series(&f, &t[..3], &x),
            Err(MetricsError::Config(ConfigError::Invalid { ref field, .. })) if field == "time_s"
        ));
        let back = [2.0, 2.001, 2.001, 2.003];
        assert!(matches!(
            ContactLoss::from_series(&f, &back, &x),
            Err(MetricsError::Config(ConfigError::Invalid { ref field, .. })) if field == "time_s[2]"
        ));
        let reverse = [100.0, 101.0, 100.5, 102.0];
        assert!(matches!(
            ContactLoss::from_series(&f, &t, &reverse),
            Err(MetricsError::Config(ConfigError::Invalid { ref field, .. })) if field == "x_m[2]"
        ));
    }
}
