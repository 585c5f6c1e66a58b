//! MATLAB-style quantiles (Hyndman–Fan type 5) and boxplot statistics as in the seed's figures.
//!
//! Type 5 puts the k-th smallest of N samples (1-based) at probability (k − 0.5)/N and interpolates
//! linearly between those points; below 0.5/N it returns the minimum and above (N − 0.5)/N the
//! maximum. This is what MATLAB's `quantile`, `prctile` and `boxplot` use.

use serde::{Deserialize, Serialize};

use super::error::{require_samples, MetricsError};
use crate::error::ConfigError;

/// Type-5 quantile of an already ascending-sorted, finite, non-empty slice (not checked; use
/// [`quantile_type5`] on raw data). `p` is clamped to [0, 1].
pub fn quantile_sorted_type5(sorted: &[f64], p: f64) -> f64 {
    debug_assert!(!sorted.is_empty());
    let n = sorted.len();
    // 1-based fractional rank h: sample k sits at p = (k − 0.5)/N.
    let h = n as f64 * p.clamp(0.0, 1.0) + 0.5;
    if h <= 1.0 {
        return sorted[0];
    }
    if h >= n as f64 {
        return sorted[n - 1];
    }
    let lo = h.floor();
    let i = lo as usize - 1;
    sorted[i] + (h - lo) * (sorted[i + 1] - sorted[i])
}

/// Checks `p` is a probability in [0, 1].
fn require_probability(field: &str, p: f64) -> Result<(), MetricsError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, p, "in [0, 1]").into())
    }
}

/// Sorted finite copy of `data`.
fn sorted_copy(data: &[f64]) -> Result<Vec<f64>, MetricsError> {
    require_samples("data", data, 1)?;
    let mut v = data.to_vec();
    v.sort_by(f64::total_cmp);
    Ok(v)
}

/// Type-5 quantile of `data` at probability `p`.
///
/// Errors: `data` empty or non-finite; `p` outside [0, 1].
pub fn quantile_type5(data: &[f64], p: f64) -> Result<f64, MetricsError> {
    require_probability("p", p)?;
    Ok(quantile_sorted_type5(&sorted_copy(data)?, p))
}

/// Type-5 quantiles of `data` at each of `ps` (one sort).
///
/// Errors: `data` empty or non-finite; any `ps[i]` outside [0, 1].
pub fn quantiles_type5(data: &[f64], ps: &[f64]) -> Result<Vec<f64>, MetricsError> {
    for (i, &p) in ps.iter().enumerate() {
        require_probability(&format!("ps[{i}]"), p)?;
    }
    let sorted = sorted_copy(data)?;
    Ok(ps
        .iter()
        .map(|&p| quantile_sorted_type5(&sorted, p))
        .collect())
}

/// Boxplot statistics of one series (MATLAB `boxplot` conventions, type-5 quartiles).
///
/// The seed paper's figures draw the box from q1 to q3 with the median line and the mean marked,
/// whiskers to the adjacent values, and call the samples beyond q3 + w·IQR or below q1 − w·IQR
/// (w = 1.5) "extreme outliers": those are the counts here.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoxplotStats {
    /// Number of samples.
    pub n: usize,
    /// Mean (the asterisk in the seed's boxplots).
    pub mean: f64,
    /// First quartile (type 5, p = 0.25).
    pub q1: f64,
    /// Median (type 5, p = 0.5).
    pub median: f64,
    /// Third quartile (type 5, p = 0.75).
    pub q3: f64,
    /// Interquartile range q3 − q1.
    pub iqr: f64,
    /// Whisker length in IQRs (1.5 unless set).
    pub whisker: f64,
    /// Lower fence q1 − whisker·IQR.
    pub lower_fence: f64,
    /// Upper fence q3 + whisker·IQR.
    pub upper_fence: f64,
    /// Lower adjacent value: the smallest sample ≥ the lower fence (end of the lower whisker).
    pub lower_adjacent: f64,
    /// Upper adjacent value: the largest sample ≤ the upper fence (end of the upper whisker).
    pub upper_adjacent: f64,
    /// Samples strictly below the lower fence.
    pub outliers_below: usize,
    /// Samples strictly above the upper fence.
    pub outliers_above: usize,
}

/// [`BoxplotStats`] with the standard 1.5·IQR whiskers.
///
/// Errors: `data` empty or non-finite.
pub fn boxplot_stats(data: &[f64]) -> Result<BoxplotStats, MetricsError> {
    boxplot_stats_with_whisker(data, 1.5)
}

/// [`BoxplotStats`] with whiskers of `whisker` IQRs.
///
/// Errors: `data` empty or non-finite; `whisker` not finite and ≥ 0.
pub fn boxplot_stats_with_whisker(
    data: &[f64],
    whisker: f64,
) -> Result<BoxplotStats, MetricsError> {
    crate::error::require_non_negative("whisker", whisker)?;
    let sorted = sorted_copy(data)?;
    let q1 = quantile_sorted_type5(&sorted, 0.25);
    let median = quantile_sorted_type5(&sorted, 0.5);
    let q3 = quantile_sorted_type5(&sorted, 0.75);
    let iqr = q3 - q1;
    let lower_fence = q1 - whisker * iqr;
    let upper_fence = q3 + whisker * iqr;
    let outliers_below = sorted.partition_point(|&v| v < lower_fence);
    let outliers_above = sorted.len() - sorted.partition_point(|&v| v <= upper_fence);
    // q1 ≥ min and q3 ≤ max, so the range between the fences always holds a sample.
    let lower_adjacent = sorted[outliers_below];
    let upper_adjacent = sorted[sorted.len() - 1 - outliers_above];
    Ok(BoxplotStats {
        n: sorted.len(),
        mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
        q1,
        median,
        q3,
        iqr,
        whisker,
        lower_fence,
        upper_fence,
        lower_adjacent,
        upper_adjacent,
        outliers_below,
        outliers_above,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12 * (1.0 + b.abs())
    }

    #[test]
    fn hand_computed_type5_quantiles() {
        let one_to_nine: Vec<f64> = (1..=9).map(f64::from).collect();
        let q = quantiles_type5(&one_to_nine, &[0.25, 0.5, 0.75]).unwrap();
        assert!(
            close(q[0], 2.75) && close(q[1], 5.0) && close(q[2], 7.25),
            "{q:?}"
        );
        // N = 4: sample k at (k − 0.5)/4, so p = 0.25, 0.5, 0.75 fall half-way between samples.
        let q = quantiles_type5(&[4.0, 1.0, 3.0, 2.0], &[0.25, 0.5, 0.75]).unwrap();
        assert!(
            close(q[0], 1.5) && close(q[1], 2.5) && close(q[2], 3.5),
            "{q:?}"
        );
        // N = 5 (MATLAB: quantile(1:5, 0.25) = 1.75).
        assert!(close(
            quantile_type5(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.25).unwrap(),
            1.75
        ));
        // Clamping below 0.5/N and above (N − 0.5)/N; interpolation in between.
        let two = [20.0, 10.0];
        assert!(close(quantile_type5(&two, 0.1).unwrap(), 10.0));
        assert!(close(quantile_type5(&two, 0.5).unwrap(), 15.0));
        assert!(close(quantile_type5(&two, 0.9).unwrap(), 20.0));
        assert!(close(quantile_type5(&[7.0], 0.3).unwrap(), 7.0));
        assert!(close(quantile_type5(&[3.0, 1.0, 2.0], 0.25).unwrap(), 1.25));
    }

    /// Independent type-5 reference: walk the piecewise-linear curve through ((k − 0.5)/N, x_k).
    fn type5_by_segments(sorted: &[f64], p: f64) -> f64 {
        let n = sorted.len() as f64;
        let at = |k: usize| (k as f64 + 0.5) / n; // 0-based sample k
        if p <= at(0) {
            return sorted[0];
        }
        for k in 0..sorted.len() - 1 {
            if p <= at(k + 1) {
                let t = (p - at(k)) / (at(k + 1) - at(k));
                return sorted[k] * (1.0 - t) + sorted[k + 1] * t;
            }
        }
        sorted[sorted.len() - 1]
    }

    #[test]
    fn type5_matches_a_second_implementation_on_random_data() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for n in [1, 2, 3, 10, 101, 1000] {
            let data: Vec<f64> = (0..n).map(|_| rng.random_range(-50.0..150.0)).collect();
            let mut sorted = data.clone();
            sorted.sort_by(f64::total_cmp);
            for i in 0..=200 {
                let p = i as f64 / 200.0;
                let got = quantile_type5(&data, p).unwrap();
                let want = type5_by_segments(&sorted, p);
                assert!((got - want).abs() < 1e-9, "n {n} p {p}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn boxplot_of_hand_computed_samples() {
        // Sorted: −50, 1..9, 100 (N = 11). q1: h = 3.25 → 2.25; median h = 6 → 5; q3: h = 8.75 → 7.75.
        let mut data: Vec<f64> = (1..=9).map(f64::from).collect();
        data.extend([100.0, -50.0]);
        let b = boxplot_stats(&data).unwrap();
        assert_eq!(b.n, 11);
        assert!(
            close(b.q1, 2.25) && close(b.median, 5.0) && close(b.q3, 7.75),
            "{b:?}"
        );
        assert!(close(b.iqr, 5.5));
        assert!(close(b.lower_fence, -6.0) && close(b.upper_fence, 16.0));
        assert!(close(b.lower_adjacent, 1.0) && close(b.upper_adjacent, 9.0));
        assert_eq!((b.outliers_below, b.outliers_above), (1, 1));
        assert!(close(b.mean, 95.0 / 11.0));
        // With whiskers long enough to reach both extremes there are no outliers.
        let wide = boxplot_stats_with_whisker(&data, 20.0).unwrap();
        assert_eq!((wide.outliers_below, wide.outliers_above), (0, 0));
        assert!(close(wide.lower_adjacent, -50.0) && close(wide.upper_adjacent, 100.0));
    }

    #[test]
    fn boxplot_outlier_counts_match_a_direct_count() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let data: Vec<f64> = (0..5000)
            .map(|_| {
                let u: f64 = rng.random_range(0.0..1.0);
                // Heavy right tail so there are outliers above, a few below.
                100.0 + 20.0 * (u / (1.0 - u)).ln() + if u > 0.99 { 80.0 } else { 0.0 }
            })
            .collect();
        let b = boxplot_stats(&data).unwrap();
        let below = data.iter().filter(|&&v| v < b.q1 - 1.5 * b.iqr).count();
        let above = data.iter().filter(|&&v| v > b.q3 + 1.5 * b.iqr).count();
        assert!(above > 0 && below > 0);
        assert_eq!((b.outliers_below, b.outliers_above), (below, above));
        let inside = data
            .iter()
            .copied()
            .filter(|&v| v >= b.lower_fence && v <= b.upper_fence);
        assert_eq!(
            b.upper_adjacent,
            inside.clone().fold(f64::NEG_INFINITY, f64::max)
        );
        assert_eq!(b.lower_adjacent, inside.fold(f64::INFINITY, f64::min));
    }

    #[test]
    fn bad_input_gives_typed_errors() {
        assert!(matches!(
            quantile_type5(&[], 0.5),
            Err(MetricsError::TooShort { len: 0, min: 1, .. })
        ));
        assert!(matches!(
            quantile_type5(&[1.0, f64::INFINITY], 0.5),
            Err(MetricsError::NonFinite { index: 1, .. })
        ));
        for p in [-0.1, 1.5, f64::NAN] {
            assert!(matches!(
                quantile_type5(&[1.0], p),
                Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "p"
            ));
        }
        assert!(matches!(
            quantiles_type5(&[1.0], &[0.5, 2.0]),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "ps[1]"
        ));
        assert!(matches!(
            boxplot_stats(&[]),
            Err(MetricsError::TooShort { .. })
        ));
        assert!(matches!(
            boxplot_stats_with_whisker(&[1.0], -1.0),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "whisker"
        ));
    }
}
