//! A place in the model (a catenary DOF or a pantograph stage), named in build and step errors.

use crate::catenary::WireKind;

/// A place in the model, for error messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// A catenary DOF.
    Catenary {
        /// Global DOF index.
        dof: usize,
        /// Node position along the track \[m\].
        x: f64,
        /// Which wire.
        wire: WireKind,
        /// `true` for a rotation DOF, `false` for a vertical displacement.
        rotation: bool,
    },
    /// A pantograph stage.
    Pantograph {
        /// Pantograph index (as configured).
        index: usize,
        /// Stage index (0 = head).
        stage: usize,
    },
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::Catenary {
                dof,
                x,
                wire,
                rotation,
            } => write!(
                f,
                "{:?} wire {} at x = {x:.3} m (DOF {dof})",
                wire,
                if *rotation {
                    "rotation"
                } else {
                    "displacement"
                }
            ),
            Place::Pantograph { index, stage } => {
                write!(f, "pantograph {index}, stage {stage}")
            }
        }
    }
}
