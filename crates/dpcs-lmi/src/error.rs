//! Typed errors of the modelling layer and of the synthesis front-end.
//!
//! Every variant names the argument or constraint at fault and what was expected, so the message
//! says what to change. What a solve *produces* (solved, infeasible, inaccurate) is not an error:
//! it is a status inside the result (see [`crate::SolveStatus`]).

/// A fault in the input of the modelling layer or of a synthesis call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LmiError {
    /// Two operands or blocks whose sizes do not fit together.
    #[error("shape mismatch in {context}: {detail}")]
    Shape {
        /// Where it happened: constraint name, argument name or operation.
        context: String,
        /// The sizes that clash.
        detail: String,
    },
    /// An LMI whose matrix is not symmetric.
    #[error(
        "constraint `{constraint}` is not symmetric at entry ({row}, {col}): {upper} vs {lower}"
    )]
    NotSymmetric {
        /// Constraint name.
        constraint: String,
        /// Row of the offending upper-triangle entry.
        row: usize,
        /// Column of the offending upper-triangle entry.
        col: usize,
        /// Coefficient found in the upper triangle.
        upper: f64,
        /// Coefficient found at the mirrored lower-triangle position.
        lower: f64,
    },
    /// A NaN or infinite number in the data.
    #[error("{argument} has a non-finite entry at ({row}, {col}): {value}")]
    NonFinite {
        /// Argument name, e.g. `plant.A[1]`.
        argument: String,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The value found.
        value: f64,
    },
    /// A scalar argument outside its admissible range.
    #[error("{argument} = {value:?} is out of range: expected {expected}")]
    OutOfRange {
        /// Argument name, e.g. `u_max` or `delay.h2`.
        argument: String,
        /// The value given.
        value: f64,
        /// The bound, in words.
        expected: String,
    },
    /// A variable handle used with a problem or point it does not belong to.
    #[error("variable `{name}` does not belong to this problem")]
    ForeignVariable {
        /// Variable name.
        name: String,
    },
    /// Clarabel refused the problem data (before iterating).
    #[error("Clarabel rejected the problem: {0}")]
    Solver(String),
    /// Clarabel refused an in-place data update (e.g. its chordal decomposition changed the
    /// problem's structure); the problem has to be set up anew.
    #[error("Clarabel refused the data update: {0}")]
    UpdateRefused(String),
}

/// Checks that every entry of `m` is finite; names `argument` otherwise.
pub(crate) fn require_finite_matrix(
    argument: &str,
    m: &nalgebra::DMatrix<f64>,
) -> Result<(), LmiError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(LmiError::NonFinite {
                    argument: argument.to_string(),
                    row: i,
                    col: j,
                    value: v,
                });
            }
        }
    }
    Ok(())
}

/// Checks that `value` is finite and strictly positive; names `argument` otherwise.
pub(crate) fn require_positive(argument: &str, value: f64) -> Result<(), LmiError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(LmiError::OutOfRange {
            argument: argument.to_string(),
            value,
            expected: "finite and > 0".to_string(),
        })
    }
}
