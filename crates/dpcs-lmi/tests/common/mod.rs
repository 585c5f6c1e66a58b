//! Plants shared by the synthesis tests.
#![allow(dead_code)]

use dpcs_lmi::synth::PolytopicPlant;
use nalgebra::{dmatrix, DMatrix};

/// Fridman's example (the crate doc's, Fridman 2014 p. 211): one vertex; with τ(t) ∈ [0, 0.3] s
/// and ε = 0.7 the published γ is ≈ 1.06887.
pub fn fridman_plant() -> PolytopicPlant {
    PolytopicPlant::new(
        vec![dmatrix![1.0, 0.5; 0.1, -1.0]],
        vec![dmatrix![0.0; 1.0]],
        vec![dmatrix![0.0, 1.0]],
        dmatrix![1.3; -1.0],
        dmatrix![0.0],
        dmatrix![0.1],
    )
    .unwrap()
}

/// Unstable with B2 = 0: no state feedback stabilises it, whatever γ.
pub fn unstabilisable_plant() -> PolytopicPlant {
    PolytopicPlant::new(
        vec![dmatrix![1.0, 0.0; 0.0, -1.0]],
        vec![dmatrix![1.0; 1.0]],
        vec![dmatrix![1.0, 0.0; 0.0, 1.0; 0.0, 0.0]],
        dmatrix![0.0; 0.0],
        DMatrix::zeros(3, 1),
        dmatrix![0.0; 0.0; 1.0],
    )
    .unwrap()
}
