//! The uplift along the line: at each support of a section, the largest and smallest vertical
//! displacement of the contact wire over a record (upwards positive, from the static position).

use serde::{Deserialize, Serialize};

use super::error::MetricsError;
use crate::error::ConfigError;

fn invalid(field: String, reason: String) -> MetricsError {
    MetricsError::Config(ConfigError::invalid(field, reason))
}

/// Extremes of the contact-wire uplift at each support of a section, support order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UpliftEnvelope {
    /// Support positions along the track \[m\].
    pub x_m: Vec<f64>,
    /// Largest uplift at each support \[mm\].
    pub max_mm: Vec<f64>,
    /// Smallest uplift (largest downward displacement when negative) at each support \[mm\].
    pub min_mm: Vec<f64>,
}

impl UpliftEnvelope {
    /// The envelope of `uplift[s][k]` (support `s` at `x[s]` \[m\], sample `k`, in metres) over the
    /// supports with `x` in `[section.0, section.1]` (to 1 nm) and the samples in `samples`.
    ///
    /// Errors: `x` and `uplift` of different lengths, no support in the section, a sample range
    /// outside a support's record or empty, or a non-finite sample (named by support and sample).
    pub fn over_section(
        x: &[f64],
        uplift: &[Vec<f64>],
        section: (f64, f64),
        samples: std::ops::Range<usize>,
    ) -> Result<Self, MetricsError> {
        if x.len() != uplift.len() {
            return Err(invalid(
                "uplift".into(),
                format!("{} series for {} supports", uplift.len(), x.len()),
            ));
        }
        let mut env = Self {
            x_m: Vec::new(),
            max_mm: Vec::new(),
            min_mm: Vec::new(),
        };
        for (s, (&xs, series)) in x.iter().zip(uplift).enumerate() {
            if xs < section.0 - 1e-9 || xs > section.1 + 1e-9 {
                continue;
            }
            let Some(window) = series.get(samples.clone()).filter(|w| !w.is_empty()) else {
                return Err(invalid(
                    format!("uplift[{s}]"),
                    format!(
                        "samples {}..{} are not a non-empty range of its {} samples",
                        samples.start,
                        samples.end,
                        series.len()
                    ),
                ));
            };
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (k, &u) in window.iter().enumerate() {
                if !u.is_finite() {
                    return Err(MetricsError::NonFinite {
                        field: format!("uplift[{s}]"),
                        index: samples.start + k,
                        value: u,
                    });
                }
                lo = lo.min(u);
                hi = hi.max(u);
            }
            env.x_m.push(xs);
            env.max_mm.push(1e3 * hi);
            env.min_mm.push(1e3 * lo);
        }
        if env.x_m.is_empty() {
            return Err(invalid(
                "section".into(),
                format!(
                    "[{}, {}] m holds none of the {} supports",
                    section.0,
                    section.1,
                    x.len()
                ),
            ));
        }
        Ok(env)
    }

    /// The largest uplift of the envelope and the position of its support `(mm, x_m)` (the first
    /// on a tie).
    pub fn peak(&self) -> (f64, f64) {
        let mut best = (f64::NEG_INFINITY, f64::NAN);
        for (&u, &x) in self.max_mm.iter().zip(&self.x_m) {
            if u > best.0 {
                best = (u, x);
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_the_section_and_the_sample_window() {
        let x = [0.0, 50.0, 100.0, 150.0];
        let uplift = vec![
            vec![0.9, 0.9, 0.9, 0.9],
            vec![0.001, 0.030, -0.004, 0.090],
            vec![0.002, -0.010, 0.052, 0.020],
            vec![0.5, 0.5, 0.5, 0.5],
        ];
        // Supports at 50 and 100 m; samples 0..3 (the 0.090 at sample 3 is outside).
        let e = UpliftEnvelope::over_section(&x, &uplift, (50.0, 100.0), 0..3).unwrap();
        assert_eq!(e.x_m, vec![50.0, 100.0]);
        assert!((e.max_mm[0] - 30.0).abs() < 1e-12 && (e.min_mm[0] + 4.0).abs() < 1e-12);
        assert!((e.max_mm[1] - 52.0).abs() < 1e-12 && (e.min_mm[1] + 10.0).abs() < 1e-12);
        assert_eq!(e.peak(), (52.0, 100.0));
    }

    #[test]
    fn envelope_refuses_bad_records() {
        let x = [0.0, 50.0];
        let ok = vec![vec![0.0; 3], vec![0.0; 3]];
        let err = UpliftEnvelope::over_section(&x, &ok, (10.0, 40.0), 0..3).unwrap_err();
        assert!(err.to_string().contains("section"), "{err}");
        let err = UpliftEnvelope::over_section(&x, &ok, (0.0, 50.0), 2..5).unwrap_err();
        assert!(err.to_string().contains("uplift[0]"), "{err}");
        let err = UpliftEnvelope::over_section(&x, &ok[..1], (0.0, 50.0), 0..3).unwrap_err();
        assert!(err.to_string().contains("uplift"), "{err}");
        let nan = vec![vec![0.0; 3], vec![0.0, f64::NAN, 0.0]];
        let err = UpliftEnvelope::over_section(&x, &nan, (0.0, 50.0), 0..3).unwrap_err();
        assert!(
            matches!(err, MetricsError::NonFinite { index: 1, .. }),
            "{err}"
        );
    }
}
