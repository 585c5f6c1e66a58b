//! LMI modelling on Clarabel and robust H∞ state-feedback synthesis (Controllers I, II, III).
//!
//! Railway-agnostic: plants arrive as (polytopic) state-space matrices.
#![warn(missing_docs)]
// Links the system OpenBLAS that Clarabel's SDP cone needs.
extern crate openblas_src;
