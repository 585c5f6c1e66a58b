//! EN 50318 contact-force statistics, maximum uplift at the supports, and the SD reduction.

use std::ops::Range;

use serde::{Deserialize, Serialize};

use super::error::{require_samples, MetricsError};
use super::lowpass::LowPass;
use crate::error::ConfigError;

/// Statistics of a contact-force series over the analysed window [N, except `loss_pct` in %].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactForceStats {
    /// Mean F_m \[N\].
    pub mean: f64,
    /// Standard deviation σ with the N − 1 normaliser \[N\].
    pub std: f64,
    /// Statistical maximum F_m + 3σ \[N\].
    pub stat_max: f64,
    /// Statistical minimum F_m − 3σ \[N\].
    pub stat_min: f64,
    /// Actual maximum \[N\].
    pub max: f64,
    /// Actual minimum \[N\].
    pub min: f64,
    /// Share of samples with F ≤ 0 [%] (of the series given to [`ContactForceStats::loss_pct_of`]).
    pub loss_pct: f64,
}

impl ContactForceStats {
    /// Mean, σ (N − 1), mean ± 3σ, max, min and loss of contact of `force`, all from the same samples.
    ///
    /// Errors: fewer than 2 samples, or a non-finite one.
    pub fn compute(force: &[f64]) -> Result<Self, MetricsError> {
        Self::compute_with_loss_from(force, force)
    }

    /// As [`compute`](Self::compute), but the loss of contact is counted on `loss_source` (the
    /// unfiltered force over the same window) while the other statistics come from `force`.
    pub fn compute_with_loss_from(
        force: &[f64],
        loss_source: &[f64],
    ) -> Result<Self, MetricsError> {
        require_samples("force", force, 2)?;
        let (mean, std) = mean_std(force);
        let max = force.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = force.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(Self {
            mean,
            std,
            stat_max: mean + 3.0 * std,
            stat_min: mean - 3.0 * std,
            max,
            min,
            loss_pct: Self::loss_pct_of(loss_source)?,
        })
    }

    /// Percentage of samples with F ≤ 0. Errors: empty or non-finite `force`.
    pub fn loss_pct_of(force: &[f64]) -> Result<f64, MetricsError> {
        require_samples("loss_source", force, 1)?;
        let lost = force.iter().filter(|&&f| f <= 0.0).count();
        Ok(100.0 * lost as f64 / force.len() as f64)
    }
}

/// Mean and N − 1 standard deviation (two-pass, for accuracy on a large mean). Needs len ≥ 2.
fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let ss: f64 = x.iter().map(|v| (v - mean) * (v - mean)).sum();
    (mean, (ss / (n - 1.0)).sqrt())
}

/// The EN 50318 contact-force statistics of a raw record: the whole record is low-pass filtered
/// at 20 Hz ([`LowPass::en50318`], zero phase), then the statistics are taken over `window`
/// (sample indices into `force`); the loss of contact is counted on the unfiltered samples of the
/// window.
///
/// Errors: sample rate ≤ 0 or too low for a 20 Hz cutoff (≤ 40 Hz); `window` empty, reversed or
/// past the end; fewer than 2 samples in it; a non-finite sample in `force`.
pub fn en50318_contact_stats(
    force: &[f64],
    sample_rate_hz: f64,
    window: Range<usize>,
) -> Result<ContactForceStats, MetricsError> {
    contact_stats_filtered(force, &LowPass::en50318(sample_rate_hz)?, window)
}

/// [`en50318_contact_stats`] with another low-pass (cut-off, order) in place of the EN 50318
/// one: the whole record filtered by `filter` (zero phase), statistics over `window`, loss of
/// contact on the unfiltered samples. With [`LowPass::en50318`] it is `en50318_contact_stats`.
///
/// Errors: as [`en50318_contact_stats`] (`filter` is already designed and checked).
pub fn contact_stats_filtered(
    force: &[f64],
    filter: &LowPass,
    window: Range<usize>,
) -> Result<ContactForceStats, MetricsError> {
    require_samples("force", force, 2)?;
    if window.start >= window.end || window.end > force.len() {
        return Err(ConfigError::invalid(
            "window",
            format!(
                "{}..{} must be a non-empty range of sample indices within 0..{}",
                window.start,
                window.end,
                force.len()
            ),
        )
        .into());
    }
    let filtered = filter.filtfilt(force)?;
    ContactForceStats::compute_with_loss_from(&filtered[window.clone()], &force[window])
}

/// Maximum uplift over the supports: the largest upward displacement from the static position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaxUplift {
    /// Largest uplift over all supports and samples \[mm\].
    pub uplift_max_mm: f64,
    /// Index of the support (into the slice given) where it occurs.
    pub support: usize,
    /// Sample index where it occurs.
    pub sample: usize,
}

impl MaxUplift {
    /// The maximum of `supports[i][k]` (uplift of support i at sample k, in metres, positive
    /// upwards from the static equilibrium) converted to millimetres. Ties go to the first.
    ///
    /// Errors: no support, a support with no sample, or a non-finite sample.
    pub fn from_supports(supports: &[&[f64]]) -> Result<Self, MetricsError> {
        if supports.is_empty() {
            return Err(MetricsError::TooShort {
                field: "supports".into(),
                len: 0,
                min: 1,
            });
        }
        let mut best = Self {
            uplift_max_mm: f64::NEG_INFINITY,
            support: 0,
            sample: 0,
        };
        for (support, series) in supports.iter().enumerate() {
            require_samples(&format!("supports[{support}]"), series, 1)?;
            for (sample, &u) in series.iter().enumerate() {
                if 1e3 * u > best.uplift_max_mm {
                    best = Self {
                        uplift_max_mm: 1e3 * u,
                        support,
                        sample,
                    };
                }
            }
        }
        Ok(best)
    }
}

/// The EN 50318 result for one pantograph, with the JSON names the examples print.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct En50318Metrics {
    /// Mean contact force F_m \[N\].
    pub mean: f64,
    /// Standard deviation σ (N − 1) \[N\].
    pub std: f64,
    /// Statistical maximum F_m + 3σ \[N\].
    pub stat_max: f64,
    /// Statistical minimum F_m − 3σ \[N\].
    pub stat_min: f64,
    /// Actual maximum \[N\].
    pub max: f64,
    /// Actual minimum \[N\].
    pub min: f64,
    /// Maximum uplift at the supports \[mm\]; `None` (JSON `null`) when no uplift was recorded.
    pub uplift_max_mm: Option<f64>,
    /// Loss of contact [% of samples with F ≤ 0].
    pub loss_pct: f64,
}

impl En50318Metrics {
    /// Joins the contact-force statistics and (if recorded) the maximum uplift.
    pub fn new(force: &ContactForceStats, uplift: Option<&MaxUplift>) -> Self {
        Self {
            mean: force.mean,
            std: force.std,
            stat_max: force.stat_max,
            stat_min: force.stat_min,
            max: force.max,
            min: force.min,
            uplift_max_mm: uplift.map(|u| u.uplift_max_mm),
            loss_pct: force.loss_pct,
        }
    }
}

/// SD reduction of active control, η = (σ_passive − σ_active) / σ_passive × 100 [%] (positive when
/// control reduces the fluctuation).
///
/// Errors: `sigma_passive` not finite and > 0; `sigma_active` not finite and ≥ 0.
pub fn sd_reduction_pct(sigma_passive: f64, sigma_active: f64) -> Result<f64, MetricsError> {
    crate::error::require_positive("sigma_passive", sigma_passive)?;
    crate::error::require_non_negative("sigma_active", sigma_active)?;
    Ok((sigma_passive - sigma_active) / sigma_passive * 100.0)
}

/// [`sd_reduction_pct`] of two force series (σ with N − 1 each; the series may differ in length).
///
/// Errors: either series shorter than 2 samples or non-finite; a constant passive series (σ = 0).
pub fn sd_reduction_pct_of_series(passive: &[f64], active: &[f64]) -> Result<f64, MetricsError> {
    require_samples("passive", passive, 2)?;
    require_samples("active", active, 2)?;
    sd_reduction_pct(mean_std(passive).1, mean_std(active).1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    #[test]
    fn statistics_match_direct_formulas() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let f: Vec<f64> = (0..4001).map(|_| rng.random_range(-20.0..250.0)).collect();
        let s = ContactForceStats::compute(&f).unwrap();
        // Reference: one-pass sums (a different algorithm from the two-pass one under test).
        let n = f.len() as f64;
        let (sum, sum2) = f.iter().fold((0.0, 0.0), |(a, b), v| (a + v, b + v * v));
        let mean = sum / n;
        let std = ((sum2 - n * mean * mean) / (n - 1.0)).sqrt();
        assert!((s.mean - mean).abs() < 1e-9 * mean.abs());
        assert!((s.std - std).abs() < 1e-9 * std);
        assert!((s.stat_max - (mean + 3.0 * std)).abs() < 1e-8);
        assert!((s.stat_min - (mean - 3.0 * std)).abs() < 1e-8);
        let mut sorted = f.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!((s.min, s.max), (sorted[0], sorted[f.len() - 1]));
        let lost = f.iter().filter(|&&v| v <= 0.0).count() as f64;
        assert!((s.loss_pct - 100.0 * lost / n).abs() < 1e-12);
        // Hand-computed small case: mean 2, σ² = (1+1+1+1)/3.
        let s = ContactForceStats::compute(&[1.0, 3.0, 1.0, 3.0]).unwrap();
        assert!((s.mean - 2.0).abs() < 1e-15 && (s.std - (4.0f64 / 3.0).sqrt()).abs() < 1e-15);
        let loss = ContactForceStats::loss_pct_of(&[0.0, -1.0, 5.0, 3.0, 0.0, 2.0]).unwrap();
        assert!((loss - 50.0).abs() < 1e-12);
    }

    #[test]
    fn en50318_stats_of_a_slow_ripple_and_loss_on_the_raw_force() {
        let fs = 1000.0;
        let force: Vec<f64> = (0..10_000)
            .map(|i| 115.0 + 40.0 * (2.0 * PI * 2.0 * i as f64 / fs).sin())
            .collect();
        // Window 2..8 s holds 12 whole periods of the 2 Hz ripple.
        let s = en50318_contact_stats(&force, fs, 2000..8000).unwrap();
        let n: f64 = 6000.0;
        let std = 40.0 / 2f64.sqrt() * (n / (n - 1.0)).sqrt();
        assert!((s.mean - 115.0).abs() < 1e-3, "{s:?}");
        assert!((s.std - std).abs() < 1e-3 * std, "{s:?}");
        assert!(
            (s.max - 155.0).abs() < 1e-2 && (s.min - 75.0).abs() < 1e-2,
            "{s:?}"
        );
        assert_eq!(s.loss_pct, 0.0);

        // 10 % of the window in free flight (exactly zero force): counted on the raw samples,
        // although the filtered force is not zero there.
        let mut gappy = vec![120.0; 10_000];
        gappy[5000..5600].fill(0.0);
        let s = en50318_contact_stats(&gappy, fs, 2000..8000).unwrap();
        assert!((s.loss_pct - 10.0).abs() < 1e-12, "{s:?}");
        assert!(s.min < 10.0);
    }

    #[test]
    fn max_uplift_over_supports_in_mm() {
        let a = [0.001, 0.030, 0.012];
        let b = [0.0, 0.0521, -0.004, 0.05];
        let u = MaxUplift::from_supports(&[&a, &b]).unwrap();
        assert!((u.uplift_max_mm - 52.1).abs() < 1e-9);
        assert_eq!((u.support, u.sample), (1, 1));
        assert!(matches!(
            MaxUplift::from_supports(&[]),
            Err(MetricsError::TooShort { .. })
        ));
        assert!(matches!(
            MaxUplift::from_supports(&[&a, &[]]),
            Err(MetricsError::TooShort { ref field, .. }) if field == "supports[1]"
        ));
        assert!(matches!(
            MaxUplift::from_supports(&[&[0.0, f64::NAN]]),
            Err(MetricsError::NonFinite { index: 1, .. })
        ));
    }

    #[test]
    fn sd_reduction_is_relative_to_the_passive_sigma() {
        assert!((sd_reduction_pct(40.0, 30.0).unwrap() - 25.0).abs() < 1e-12);
        assert!((sd_reduction_pct(40.0, 44.0).unwrap() + 10.0).abs() < 1e-12);
        let passive: Vec<f64> = (0..500)
            .map(|i| 100.0 + (i as f64 * 0.37).sin() * 30.0)
            .collect();
        // Scaling the fluctuation by 0.8 about any mean reduces σ by exactly 20 %.
        let active: Vec<f64> = passive.iter().map(|f| 90.0 + 0.8 * (f - 100.0)).collect();
        assert!((sd_reduction_pct_of_series(&passive, &active).unwrap() - 20.0).abs() < 1e-9);
        assert!(matches!(
            sd_reduction_pct(0.0, 1.0),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "sigma_passive"
        ));
        assert!(matches!(
            sd_reduction_pct(1.0, -1.0),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "sigma_active"
        ));
        assert!(sd_reduction_pct_of_series(&[5.0; 10], &passive).is_err());
    }

    #[test]
    fn bad_input_gives_typed_errors() {
        let f = vec![100.0; 100];
        assert!(matches!(
            ContactForceStats::compute(&[1.0]),
            Err(MetricsError::TooShort { len: 1, min: 2, .. })
        ));
        assert!(matches!(
            ContactForceStats::compute(&[1.0, f64::NAN]),
            Err(MetricsError::NonFinite { index: 1, .. })
        ));
        #[allow(clippy::reversed_empty_ranges)] // a reversed window is the bad input under test
        for w in [10..10, 20..10, 50..101] {
            assert!(matches!(
                en50318_contact_stats(&f, 1000.0, w),
                Err(MetricsError::Config(ConfigError::Invalid { ref field, .. })) if field == "window"
            ));
        }
        assert!(matches!(
            en50318_contact_stats(&f, 1000.0, 10..11),
            Err(MetricsError::TooShort { len: 1, .. })
        ));
        assert!(matches!(
            en50318_contact_stats(&f, 0.0, 0..100),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "sample_rate_hz"
        ));
        assert!(matches!(
            en50318_contact_stats(&f, 30.0, 0..100),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "cutoff_hz"
        ));
    }

    #[test]
    fn metrics_serialise_with_the_published_names() {
        let s = ContactForceStats::compute(&[100.0, 120.0, 110.0]).unwrap();
        let u = MaxUplift::from_supports(&[&[0.05]]).unwrap();
        let v = serde_json::to_value(En50318Metrics::new(&s, Some(&u))).unwrap();
        let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "loss_pct",
                "max",
                "mean",
                "min",
                "stat_max",
                "stat_min",
                "std",
                "uplift_max_mm"
            ]
        );
        assert_eq!(v["uplift_max_mm"].as_f64(), Some(50.0));
        let none = serde_json::to_value(En50318Metrics::new(&s, None)).unwrap();
        assert!(none["uplift_max_mm"].is_null());
    }
}
