//! LMI modelling on Clarabel and robust H∞ state-feedback synthesis (Controllers I, II, III).
//!
//! Railway-agnostic: plants arrive as (polytopic) state-space matrices.
//!
//! **Modelling layer.** Decision variables (scalar, symmetric, full) enter affine matrix
//! expressions [`Expr`] (sums, constant products, transposes, `He(·)`, [`SymBlocks`]); a
//! [`Problem`] collects `F ≺ 0`, `F ⪯ 0`, `G ≻ 0`, `G ⪰ 0` and scalar constraints and a linear
//! objective, compiles them to Clarabel's conic form
//! `min q'x s.t. Ax + s = b, s ∈ {0}ᵐ¹ × ℝ₊ᵐ² × S₊ × …` ([`ConicProblem`], exportable as JSON) and
//! solves it ([`Solution`], with a point only when Clarabel reports `Solved`).
//!
//! **Synthesis** ([`synth`]): for `ẋ = A_j x + B1_j w + B2 u(t − τ)`, `z = C1_j x + D11 w + D12 u(t − τ)`
//! over the vertices `j`, find `u = K x` with `‖z‖₂ < γ‖w‖₂` and `|u| ≤ u_max` for `‖w‖₂² ≤ ρ/γ²`.
#![warn(missing_docs)]
// Links the system OpenBLAS that Clarabel's SDP cone needs.
extern crate openblas_src;

mod compile;
mod error;
mod expr;
mod problem;
mod solve;

pub use compile::{smat, svec, svec_index, ConeBlock, ConicProblem, Margin, VarLayout};
pub use error::LmiError;
pub use expr::{Expr, SymBlocks};
pub use problem::{LmiConstraint, Problem, ScalarConstraint, Sense, Strictness, VarKind, Variable};
pub use solve::{
    max_eigenvalue, LmiCheck, Point, Solution, SolveSettings, SolveStats, SolveStatus,
};
pub mod synth;
