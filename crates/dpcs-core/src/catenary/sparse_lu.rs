//! One sparse linear solve for the Newton iterations of the statics (faer LU with pivoting).

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Col;

/// Solves `A x = b` with `A` given as `(row, col, value)` triplets (duplicates summed).
/// Returns `None` if the matrix is structurally or numerically singular.
pub(crate) fn solve(n: usize, a: &[(usize, usize, f64)], b: &[f64]) -> Option<Vec<f64>> {
    let trips: Vec<Triplet<usize, usize, f64>> =
        a.iter().map(|&(r, c, v)| Triplet::new(r, c, v)).collect();
    let m = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trips).ok()?;
    let lu = m.sp_lu().ok()?;
    let rhs = Col::<f64>::from_fn(n, |i| b[i]);
    let x = lu.solve(&rhs);
    let out: Vec<f64> = (0..n).map(|i| x[i]).collect();
    out.iter().all(|v| v.is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    #[test]
    fn solves_a_small_unsymmetric_system() {
        // [2 1 0; 0 3 1; 1 0 4] x = [3, 4, 5] → x = [1, 1, 1]; one entry split into duplicates.
        let a = [
            (0, 0, 1.5),
            (0, 0, 0.5),
            (0, 1, 1.0),
            (1, 1, 3.0),
            (1, 2, 1.0),
            (2, 0, 1.0),
            (2, 2, 4.0),
        ];
        let x = super::solve(3, &a, &[3.0, 4.0, 5.0]).expect("regular");
        for v in x {
            assert!((v - 1.0).abs() < 1e-14);
        }
    }
}
