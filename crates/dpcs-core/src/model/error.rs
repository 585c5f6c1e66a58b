//! Errors of building a model: bad input, or a matrix or an equilibrium the input leads to that
//! cannot be had — said with the pivot, the DOF's place and the iteration counts.

use crate::error::ConfigError;
use crate::linalg::sparse_cholesky::FactorError;
use crate::model::place::Place;

/// Which matrix of the build failed to factorise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BuiltMatrix {
    /// The effective matrix `A = M/(β dt²) + … + K` of the time stepping.
    Effective,
    /// The static stiffness with the start's contact and dropper state (the static start).
    StaticStiffness,
}

impl std::fmt::Display for BuiltMatrix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BuiltMatrix::Effective => "effective matrix",
            BuiltMatrix::StaticStiffness => {
                "static stiffness with the start's contact/dropper state"
            }
        })
    }
}

/// Why [`Model::build`](crate::Model::build) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// Bad input (names the field and the bound).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A matrix is not positive definite: a DOF is unheld or a mass or stiffness is not positive.
    #[error("{matrix} not positive definite: pivot {pivot} at {place} (is every wire held, every mass positive?)")]
    NotPositiveDefinite {
        /// Which matrix.
        matrix: BuiltMatrix,
        /// Pivot (DOF) index.
        pivot: usize,
        /// The DOF's place in the model.
        place: Place,
    },
    /// The sparse factorisation's symbolic analysis failed (size).
    #[error("symbolic factorisation of the {matrix} failed (size)")]
    Symbolic {
        /// Which matrix.
        matrix: BuiltMatrix,
    },
    /// The static start's contact/dropper active set kept changing.
    #[error("static contact/dropper active set did not settle in {iterations} iterations")]
    StaticsNotSettled {
        /// Iterations made.
        iterations: usize,
    },
}

impl BuildError {
    /// The input the error is attributed to: the bad field of a [`BuildError::Config`], `mesh` for
    /// the effective matrix, `initial` for the static start.
    pub fn field(&self) -> &str {
        match self {
            BuildError::Config(c) => c.field(),
            BuildError::NotPositiveDefinite { matrix, .. } | BuildError::Symbolic { matrix } => {
                match matrix {
                    BuiltMatrix::Effective => "mesh",
                    BuiltMatrix::StaticStiffness => "initial",
                }
            }
            BuildError::StaticsNotSettled { .. } => "initial",
        }
    }
}

impl FactorError {
    /// The build error this factorisation failure of `matrix` is, with the pivot's place.
    pub(crate) fn in_build(self, matrix: BuiltMatrix, dof_place: &[Place]) -> BuildError {
        match self {
            FactorError::Symbolic => BuildError::Symbolic { matrix },
            FactorError::NotPositiveDefinite { index } => BuildError::NotPositiveDefinite {
                matrix,
                pivot: index,
                place: dof_place[index],
            },
        }
    }
}
