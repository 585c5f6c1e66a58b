//! The error type of the metrics module.

use crate::error::ConfigError;

/// Bad input to a metric: too few samples, a non-finite sample, or an out-of-range setting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The series (or the analysed window) holds fewer samples than the statistic needs.
    #[error("{field} has {len} samples: need at least {min}")]
    TooShort {
        /// Name of the series, e.g. `force` or `force[window]`.
        field: String,
        /// Number of samples given.
        len: usize,
        /// Minimum number of samples.
        min: usize,
    },
    /// A NaN or infinite sample.
    #[error("{field}[{index}] = {value} is not finite")]
    NonFinite {
        /// Name of the series.
        field: String,
        /// Index of the first offending sample.
        index: usize,
        /// The sample.
        value: f64,
    },
    /// A setting (sample rate, cutoff, probability, window, speed, …) out of its range.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// `Ok(())` if `x` has at least `min` samples, all finite.
pub(crate) fn require_samples(field: &str, x: &[f64], min: usize) -> Result<(), MetricsError> {
    if x.len() < min {
        return Err(MetricsError::TooShort {
            field: field.to_string(),
            len: x.len(),
            min,
        });
    }
    if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(MetricsError::NonFinite {
            field: field.to_string(),
            index,
            value,
        });
    }
    Ok(())
}
