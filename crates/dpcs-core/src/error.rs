//! Input errors shared by every constructor in dpcs-core.
//!
//! Each variant names the offending field with its full path (e.g. `pantographs[1].stages[0].mass`)
//! and the bound it broke, so the message says what to change.

/// A parameter that fails validation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A number outside its admissible range.
    #[error("{field} = {} is out of range: expected {expected}", Readable(*value))]
    OutOfRange {
        /// Full path of the field, e.g. `catenary.contact_wire.tension`.
        field: String,
        /// The value given (SI units).
        value: f64,
        /// The bound, in words, e.g. `> 0` or `in (0, 1]`.
        expected: String,
    },
    /// A structurally inconsistent input (wrong length, unsorted positions, unknown name, …).
    #[error("{field} is invalid: {reason}")]
    Invalid {
        /// Full path of the field.
        field: String,
        /// What is wrong and what to change.
        reason: String,
    },
}

/// A number as a message prints it: the shortest form that reads back to the same `f64`, with
/// an exponent outside [1e-5, 1e16) (`1e308`, not 309 digits; `2.5e-7`, not `0.00000025`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readable(pub f64);

impl std::fmt::Display for Readable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v.is_finite() && v != 0.0 && !(1e-5..1e16).contains(&v.abs()) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

impl ConfigError {
    /// The field path the error names.
    pub fn field(&self) -> &str {
        match self {
            Self::OutOfRange { field, .. } | Self::Invalid { field, .. } => field,
        }
    }

    /// The same error naming `rename(field)` instead: a layer above renames a library field to
    /// the key its user wrote (`mesh.element_length` → `catenary.element_length_m`).
    pub fn map_field(self, rename: impl FnOnce(&str) -> String) -> Self {
        match self {
            Self::OutOfRange {
                field,
                value,
                expected,
            } => Self::OutOfRange {
                field: rename(&field),
                value,
                expected,
            },
            Self::Invalid { field, reason } => Self::Invalid {
                field: rename(&field),
                reason,
            },
        }
    }

    /// Shorthand for [`ConfigError::OutOfRange`].
    pub fn out_of_range(field: impl Into<String>, value: f64, expected: impl Into<String>) -> Self {
        Self::OutOfRange {
            field: field.into(),
            value,
            expected: expected.into(),
        }
    }

    /// Shorthand for [`ConfigError::Invalid`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// `Ok(())` if `value` is finite and strictly positive, else an [`ConfigError::OutOfRange`] for `field`.
pub fn require_positive(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, value, "finite and > 0"))
    }
}

/// `Ok(())` if `value` is finite and non-negative, else an [`ConfigError::OutOfRange`] for `field`.
pub fn require_non_negative(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, value, "finite and >= 0"))
    }
}

/// `Ok(())` if `value` is finite, else an [`ConfigError::OutOfRange`] for `field`.
pub fn require_finite(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, value, "finite"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_print_numbers_readably() {
        let e = ConfigError::out_of_range("speed_kmh", 1e308, "< 536.7");
        assert_eq!(
            e.to_string(),
            "speed_kmh = 1e308 is out of range: expected < 536.7"
        );
        for (v, text) in [
            (360.0, "360"),
            (-5.0, "-5"),
            (0.0, "0"),
            (2.5e-7, "2.5e-7"),
            (1e-5, "0.00001"),
            (1.5e16, "1.5e16"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(Readable(v).to_string(), text);
            if v.is_finite() {
                // Still the shortest form that reads back to the same number.
                assert_eq!(Readable(v).to_string().parse::<f64>().unwrap(), v);
            }
        }
    }
}
