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
//! The delay LMIs bound the integral terms by Jensen's inequality (default) or, less
//! conservatively, by the Wirtinger-based one (`SynthesisSettings::delay_bound`); `synth::certify`
//! runs the same search for a given gain.
//!
//! ```
//! use dpcs_lmi::synth::{synthesise, Controller, EpsSearch, PolytopicPlant, SynthesisSettings, SynthesisStatus};
//! use nalgebra::dmatrix;
//! // Fridman's example: τ(t) ∈ [0, 0.3] s, ε = 0.7 ⇒ γ ≈ 1.06887.
//! let plant = PolytopicPlant::new(
//!     vec![dmatrix![1.0, 0.5; 0.1, -1.0]], // A_j, one per vertex
//!     vec![dmatrix![0.0; 1.0]],            // B1_j
//!     vec![dmatrix![0.0, 1.0]],            // C1_j
//!     dmatrix![1.3; -1.0],                 // B2
//!     dmatrix![0.0],                       // D11
//!     dmatrix![0.1],                       // D12
//! ).unwrap();
//! let settings = SynthesisSettings { eps: EpsSearch::Fixed(0.7), ..Default::default() };
//! let s = synthesise(&plant, Controller::IntervalDelay { h1: 0.0, h2: 0.3 }, None, &settings).unwrap();
//! assert_eq!(s.status, SynthesisStatus::Feasible);
//! assert!((s.gamma.unwrap() - 1.06887).abs() < 1e-3);
//! let k = s.gain.unwrap(); // 1 × 2, u = K x
//! # assert_eq!(k.shape(), (1, 2));
//! ```
#![warn(missing_docs)]

mod compile;
mod error;
mod expr;
mod problem;
mod session;
mod solve;
mod svec;

pub use compile::{smat, svec, svec_index, ConeBlock, ConicProblem, Margin, VarLayout};
pub use error::LmiError;
pub use expr::{Expr, SymBlocks};
pub use problem::{LmiConstraint, Problem, ScalarConstraint, Sense, Strictness, VarKind, Variable};
pub use session::SolverSession;
pub use solve::{
    max_eigenvalue, LmiCheck, Point, Solution, SolveSettings, SolveStats, SolveStatus,
};
pub mod synth;
