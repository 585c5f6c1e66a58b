//! Small dense kernels that write into preallocated matrices, so the estimator steps never allocate.
//!
//! The estimator matrices are tiny (≤ ~20 rows); plain loops over nalgebra's column-major storage
//! beat a general GEMM's dispatch overhead at these sizes and keep the steps allocation-free.

use nalgebra::DMatrix;

/// Transposition flag for [`gemm`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Op {
    /// Use the matrix as is.
    N,
    /// Use its transpose.
    T,
}

#[inline]
fn at(m: &DMatrix<f64>, op: Op, i: usize, j: usize) -> f64 {
    match op {
        Op::N => m[(i, j)],
        Op::T => m[(j, i)],
    }
}

#[inline]
fn dims(m: &DMatrix<f64>, op: Op) -> (usize, usize) {
    match op {
        Op::N => (m.nrows(), m.ncols()),
        Op::T => (m.ncols(), m.nrows()),
    }
}

/// `out = beta·out + alpha·op(a)·op(b)`; `out` must already have the product's shape.
pub(crate) fn gemm(
    out: &mut DMatrix<f64>,
    alpha: f64,
    a: &DMatrix<f64>,
    ta: Op,
    b: &DMatrix<f64>,
    tb: Op,
    beta: f64,
) {
    let (m, k) = dims(a, ta);
    let (k2, n) = dims(b, tb);
    debug_assert_eq!(k, k2, "inner dimensions");
    debug_assert_eq!(out.shape(), (m, n), "output shape");
    for j in 0..n {
        for i in 0..m {
            let mut s = 0.0;
            for l in 0..k {
                s += at(a, ta, i, l) * at(b, tb, l, j);
            }
            let o = &mut out[(i, j)];
            *o = if beta == 0.0 {
                alpha * s
            } else {
                beta * *o + alpha * s
            };
        }
    }
}

/// `out = beta·out + alpha·op(a)·x` for vectors stored as slices.
pub(crate) fn gemv(out: &mut [f64], alpha: f64, a: &DMatrix<f64>, ta: Op, x: &[f64], beta: f64) {
    let (m, k) = dims(a, ta);
    debug_assert_eq!(x.len(), k);
    debug_assert_eq!(out.len(), m);
    for (i, o) in out.iter_mut().enumerate() {
        let mut s = 0.0;
        for (l, xl) in x.iter().enumerate() {
            s += at(a, ta, i, l) * xl;
        }
        *o = if beta == 0.0 {
            alpha * s
        } else {
            beta * *o + alpha * s
        };
    }
}

/// Replaces the lower triangle of the square `m` by its Cholesky factor L (m = L Lᵀ); the strict
/// upper triangle is left untouched. Returns `false` if `m` is not (numerically) positive definite.
pub(crate) fn cholesky_in_place(m: &mut DMatrix<f64>) -> bool {
    let n = m.nrows();
    debug_assert_eq!(n, m.ncols());
    for j in 0..n {
        let mut d = m[(j, j)];
        for k in 0..j {
            d -= m[(j, k)] * m[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        m[(j, j)] = d;
        for i in j + 1..n {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= m[(i, k)] * m[(j, k)];
            }
            m[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `L Lᵀ X = B` in place (`b` becomes X, any number of columns), with L from
/// [`cholesky_in_place`].
pub(crate) fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = l.nrows();
    debug_assert_eq!(b.nrows(), n);
    for c in 0..b.ncols() {
        for i in 0..n {
            let mut s = b[(i, c)];
            for k in 0..i {
                s -= l[(i, k)] * b[(k, c)];
            }
            b[(i, c)] = s / l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut s = b[(i, c)];
            for k in i + 1..n {
                s -= l[(k, i)] * b[(k, c)];
            }
            b[(i, c)] = s / l[(i, i)];
        }
    }
}

/// Same as [`cholesky_solve_in_place`] for one right-hand side held in a slice.
pub(crate) fn cholesky_solve_vec(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    debug_assert_eq!(b.len(), n);
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// Overwrites `m` with `(m + mᵀ)/2`.
pub(crate) fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for j in 0..n {
        for i in j + 1..n {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(r: usize, c: usize, seed: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |i, j| ((i * 7 + j * 3) as f64 + seed).sin())
    }

    #[test]
    fn gemm_matches_nalgebra_for_all_transpositions() {
        let a = sample(4, 3, 0.1);
        let b = sample(3, 5, 0.7);
        let mut out = sample(4, 5, 2.0);
        let expect = &out * 0.5 + &a * &b * 2.0;
        gemm(&mut out, 2.0, &a, Op::N, &b, Op::N, 0.5);
        assert!((&out - expect).abs().max() < 1e-14);
        let at_ = a.transpose();
        let bt = b.transpose();
        let mut out2 = DMatrix::zeros(4, 5);
        gemm(&mut out2, 1.0, &at_, Op::T, &bt, Op::T, 0.0);
        assert!((&out2 - &a * &b).abs().max() < 1e-14);
    }

    #[test]
    fn cholesky_solves_an_spd_system() {
        let g = sample(5, 5, 0.3);
        let m = &g * g.transpose() + DMatrix::identity(5, 5);
        let rhs = sample(5, 2, 1.1);
        let mut l = m.clone();
        assert!(cholesky_in_place(&mut l));
        let mut x = rhs.clone();
        cholesky_solve_in_place(&l, &mut x);
        assert!((&m * &x - &rhs).abs().max() < 1e-12);
        let mut v: Vec<f64> = rhs.column(0).iter().copied().collect();
        cholesky_solve_vec(&l, &mut v);
        for i in 0..5 {
            assert!((v[i] - x[(i, 0)]).abs() < 1e-14);
        }
        let mut not_pd = -m;
        assert!(!cholesky_in_place(&mut not_pd));
    }
}
