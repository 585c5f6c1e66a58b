//! Contact-force statistics per span of the analysed section (where along the line the force
//! fluctuates most).

use serde::{Deserialize, Serialize};

use super::error::{require_samples, MetricsError};
use super::stats::ContactForceStats;
use crate::error::{require_positive, ConfigError};

/// Mean, σ, maximum and minimum of the force while the pantograph is over one span.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpanStats {
    /// Span index within the section (0 = the first span of the section).
    pub span: usize,
    /// Span start \[m\].
    pub x_start_m: f64,
    /// Span end \[m\].
    pub x_end_m: f64,
    /// Samples over the span.
    pub samples: usize,
    /// Mean \[N\].
    pub mean: f64,
    /// σ with the N − 1 normaliser \[N\].
    pub std: f64,
    /// Maximum \[N\].
    pub max: f64,
    /// Minimum \[N\].
    pub min: f64,
}

/// Statistics of `force` \[N\] per span of `section = (x_a, x_b)` \[m\] cut into spans of
/// `span_length_m`, the samples assigned by the pantograph position `x_m` \[m\]: a sample at `x`
/// belongs to the span `[x_a + kL, x_a + (k+1)L)` (the last span also holds `x_b`); samples
/// outside the section (by more than 1e-9 m) are ignored.
///
/// Errors: `force` and `x_m` of different lengths or non-finite; `span_length_m` not > 0; a
/// section that is not a whole number of spans (to 1e-9 of a span); a span with fewer than
/// 2 samples (`spans[k]`).
pub fn span_stats(
    force: &[f64],
    x_m: &[f64],
    section: (f64, f64),
    span_length_m: f64,
) -> Result<Vec<SpanStats>, MetricsError> {
    require_samples("force", force, 2)?;
    require_samples("x_m", x_m, 2)?;
    if x_m.len() != force.len() {
        return Err(ConfigError::invalid(
            "x_m",
            format!("has {} samples, force has {}", x_m.len(), force.len()),
        )
        .into());
    }
    require_positive("span_length_m", span_length_m)?;
    let (a, b) = section;
    let spans_f = (b - a) / span_length_m;
    let n_spans = spans_f.round();
    if !(n_spans >= 1.0 && (spans_f - n_spans).abs() < 1e-9) {
        return Err(ConfigError::invalid(
            "section",
            format!("[{a}, {b}] m is not a whole number of {span_length_m} m spans"),
        )
        .into());
    }
    let n_spans = n_spans as usize;
    let mut groups: Vec<Vec<f64>> = vec![Vec::new(); n_spans];
    // Positions computed from sample times carry rounding: a sample within 1e-9 m of an end
    // of the section belongs to it.
    let tol = 1e-9;
    for (&f, &x) in force.iter().zip(x_m) {
        if !(a - tol..=b + tol).contains(&x) {
            continue;
        }
        let k = (((x - a) / span_length_m).floor() as usize).min(n_spans - 1);
        groups[k].push(f);
    }
    groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            require_samples(&format!("spans[{k}]"), g, 2)?;
            let stats = ContactForceStats::compute(g)?;
            Ok(SpanStats {
                span: k,
                x_start_m: a + k as f64 * span_length_m,
                x_end_m: a + (k + 1) as f64 * span_length_m,
                samples: g.len(),
                mean: stats.mean,
                std: stats.std,
                max: stats.max,
                min: stats.min,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_span_statistics_of_a_constructed_series() {
        // Three 50 m spans from 100 m, sampled every 0.5 m from 90 m to 260 m; span k carries the
        // alternating force 100 + 10 k ± (k + 1) so that its mean is 100 + 10 k and every sample
        // deviates by k + 1.
        let x: Vec<f64> = (0..=340).map(|i| 90.0 + 0.5 * i as f64).collect();
        let force: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let k = (((x - 100.0) / 50.0).floor()).clamp(0.0, 2.0);
                let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
                100.0 + 10.0 * k + sign * (k + 1.0)
            })
            .collect();
        let s = span_stats(&force, &x, (100.0, 250.0), 50.0).unwrap();
        assert_eq!(s.len(), 3);
        // Spans hold x in [100, 150), [150, 200), [200, 250]: 100, 100 and 101 samples.
        assert_eq!(
            s.iter().map(|s| s.samples).collect::<Vec<_>>(),
            [100, 100, 101]
        );
        for (k, st) in s.iter().enumerate() {
            let d = k as f64 + 1.0;
            let n = st.samples as f64;
            // Even counts: exactly half + and half −; the 101-sample span has one extra +.
            let plus = (st.samples as f64 / 2.0).ceil();
            let mean = 100.0 + 10.0 * k as f64 + d * (2.0 * plus - n) / n;
            let var = ((plus * (d - (mean - 100.0 - 10.0 * k as f64)).powi(2))
                + (n - plus) * (d + (mean - 100.0 - 10.0 * k as f64)).powi(2))
                / (n - 1.0);
            assert!((st.mean - mean).abs() < 1e-11, "{st:?}");
            assert!((st.std - var.sqrt()).abs() < 1e-11, "{st:?}");
            assert_eq!(
                (st.max, st.min),
                (100.0 + 10.0 * k as f64 + d, 100.0 + 10.0 * k as f64 - d)
            );
            assert_eq!(
                (st.x_start_m, st.x_end_m),
                (100.0 + 50.0 * k as f64, 150.0 + 50.0 * k as f64)
            );
        }
    }

    #[test]
    fn bad_input_gives_typed_errors() {
        let x: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let f = vec![100.0; 100];
        assert!(matches!(
            span_stats(&f, &x[..50], (0.0, 50.0), 25.0),
            Err(MetricsError::Config(ConfigError::Invalid { ref field, .. })) if field == "x_m"
        ));
        assert!(matches!(
            span_stats(&f, &x, (0.0, 60.0), 25.0),
            Err(MetricsError::Config(ConfigError::Invalid { ref field, .. })) if field == "section"
        ));
        assert!(matches!(
            span_stats(&f, &x, (0.0, 50.0), 0.0),
            Err(MetricsError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "span_length_m"
        ));
        // The samples end at 99 m: the span [100, 125] m has none.
        assert!(matches!(
            span_stats(&f, &x, (50.0, 125.0), 25.0),
            Err(MetricsError::TooShort { ref field, len: 0, .. }) if field == "spans[2]"
        ));
    }
}
