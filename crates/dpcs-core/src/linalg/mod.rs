//! The linear-algebra kernels under the model and the step: the banded `L D Lᵀ` factor and its
//! four-block split, the mass matrix by diagonals and the multiply-add kernels they share, the
//! reused sparse Cholesky factor, the small dense solve of the low-rank correction, the
//! truncated influence columns `A⁻¹ v`, and the step's helper thread.

pub mod band;
pub mod dense_solve;
pub mod diag_band;
pub(crate) mod fma_kernel;
pub(crate) mod fork_join;
pub(crate) mod influence;
pub mod sparse_cholesky;
pub mod split_band;
