//! Packing of symmetric matrices into the svec layout Clarabel's PSD cone reads (upper
//! triangle, column-major, off-diagonals × √2), and the symmetry check an LMI matrix must pass.

use std::collections::HashMap;
use std::f64::consts::SQRT_2;

use nalgebra::DMatrix;

use crate::error::LmiError;
use crate::expr::Expr;

/// Row of entry `(i, j)`, `i ≤ j`, in the svec of a symmetric matrix.
pub fn svec_index(i: usize, j: usize) -> usize {
    debug_assert!(i <= j);
    j * (j + 1) / 2 + i
}

/// The svec of a symmetric matrix (upper triangle, column-major, off-diagonals × √2).
///
/// The symmetric part `(M + M')/2` is packed, so a slightly asymmetric input is symmetrised.
pub fn svec(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut v = vec![0.0; n * (n + 1) / 2];
    for j in 0..n {
        for i in 0..=j {
            v[svec_index(i, j)] = if i == j {
                m[(i, i)]
            } else {
                SQRT_2 * 0.5 * (m[(i, j)] + m[(j, i)])
            };
        }
    }
    v
}

/// The symmetric matrix whose svec is `v` (inverse of [`svec`]).
pub fn smat(v: &[f64]) -> DMatrix<f64> {
    // n(n+1)/2 = len → n = (√(8 len + 1) − 1) / 2
    let n = ((((8 * v.len() + 1) as f64).sqrt() - 1.0) / 2.0).round() as usize;
    let mut m = DMatrix::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            let x = v[svec_index(i, j)];
            if i == j {
                m[(i, i)] = x;
            } else {
                m[(i, j)] = x / SQRT_2;
                m[(j, i)] = x / SQRT_2;
            }
        }
    }
    m
}

/// Rejects an LMI matrix whose constant part or variable coefficients are not symmetric.
pub(crate) fn check_symmetric(name: &str, f: &Expr) -> Result<(), LmiError> {
    let n = f.nrows();
    let c = &f.constant;
    let scale = 1.0 + c.amax();
    for j in 0..n {
        for i in 0..j {
            if (c[(i, j)] - c[(j, i)]).abs() > 1e-10 * scale {
                return Err(LmiError::NotSymmetric {
                    constraint: name.to_string(),
                    row: i,
                    col: j,
                    upper: c[(i, j)],
                    lower: c[(j, i)],
                });
            }
        }
    }
    // (var, i, j) with i < j → (sum over the upper entry, sum over the mirrored lower entry)
    let mut pairs: HashMap<(usize, usize, usize), (f64, f64)> = HashMap::new();
    let mut cmax: f64 = 0.0;
    for t in &f.terms {
        cmax = cmax.max(t.coef.abs());
        if t.row < t.col {
            pairs.entry((t.var, t.row, t.col)).or_default().0 += t.coef;
        } else if t.row > t.col {
            pairs.entry((t.var, t.col, t.row)).or_default().1 += t.coef;
        }
    }
    let tol = 1e-10 * (1.0 + cmax);
    // Report the asymmetric entry with the smallest (var, i, j) so the message is deterministic.
    let worst = pairs
        .iter()
        .filter(|(_, v)| (v.0 - v.1).abs() > tol)
        .min_by_key(|(k, _)| **k);
    if let Some((&(_, i, j), &(u, l))) = worst {
        return Err(LmiError::NotSymmetric {
            constraint: name.to_string(),
            row: i,
            col: j,
            upper: u,
            lower: l,
        });
    }
    Ok(())
}
