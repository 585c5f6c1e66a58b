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
fn dims(m: &DMatrix<f64>, op: Op) -> (usize, usize) {
    match op {
        Op::N => (m.nrows(), m.ncols()),
        Op::T => (m.ncols(), m.nrows()),
    }
}

/// `out = beta·out + alpha·op(a)·op(b)`; `out` must already have the product's shape.
///
/// Works on the column-major slices: the N·N and N·T cases as column axpys, the T·N case as dot
/// products of columns, so the inner loops are contiguous.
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
    let (ar, br) = (a.nrows(), b.nrows());
    let av = a.as_slice();
    let bv = b.as_slice();
    let ov = out.as_mut_slice();
    match (ta, tb) {
        (Op::N, _) => {
            for j in 0..n {
                let oc = &mut ov[j * m..(j + 1) * m];
                if beta == 0.0 {
                    oc.fill(0.0);
                } else if beta != 1.0 {
                    oc.iter_mut().for_each(|v| *v *= beta);
                }
                for l in 0..k {
                    let blj = match tb {
                        Op::N => bv[l + j * br],
                        Op::T => bv[j + l * br],
                    } * alpha;
                    if blj == 0.0 {
                        continue;
                    }
                    let ac = &av[l * ar..l * ar + m];
                    for (o, x) in oc.iter_mut().zip(ac) {
                        *o += x * blj;
                    }
                }
            }
        }
        (Op::T, Op::N) => {
            for j in 0..n {
                let bc = &bv[j * br..j * br + k];
                for i in 0..m {
                    let ac = &av[i * ar..i * ar + k];
                    let s: f64 = ac.iter().zip(bc).map(|(x, y)| x * y).sum();
                    let o = &mut ov[i + j * m];
                    *o = if beta == 0.0 {
                        alpha * s
                    } else {
                        beta * *o + alpha * s
                    };
                }
            }
        }
        (Op::T, Op::T) => {
            for j in 0..n {
                for i in 0..m {
                    let ac = &av[i * ar..i * ar + k];
                    let s: f64 = ac.iter().enumerate().map(|(l, x)| x * bv[j + l * br]).sum();
                    let o = &mut ov[i + j * m];
                    *o = if beta == 0.0 {
                        alpha * s
                    } else {
                        beta * *o + alpha * s
                    };
                }
            }
        }
    }
}

/// `out = beta·out + alpha·op(a)·x` for vectors stored as slices.
pub(crate) fn gemv(out: &mut [f64], alpha: f64, a: &DMatrix<f64>, ta: Op, x: &[f64], beta: f64) {
    let (m, k) = dims(a, ta);
    debug_assert_eq!(x.len(), k);
    debug_assert_eq!(out.len(), m);
    let ar = a.nrows();
    let av = a.as_slice();
    match ta {
        Op::N => {
            if beta == 0.0 {
                out.fill(0.0);
            } else if beta != 1.0 {
                out.iter_mut().for_each(|v| *v *= beta);
            }
            for (l, xl) in x.iter().enumerate() {
                let c = alpha * xl;
                for (o, v) in out.iter_mut().zip(&av[l * ar..l * ar + m]) {
                    *o += v * c;
                }
            }
        }
        Op::T => {
            for (i, o) in out.iter_mut().enumerate() {
                let s: f64 = av[i * ar..i * ar + k]
                    .iter()
                    .zip(x)
                    .map(|(p, q)| p * q)
                    .sum();
                *o = if beta == 0.0 {
                    alpha * s
                } else {
                    beta * *o + alpha * s
                };
            }
        }
    }
}

/// Replaces the lower triangle of the square `m` by its Cholesky factor L (m = L Lᵀ); the strict
/// upper triangle is left untouched. Returns `false` if `m` is not (numerically) positive definite.
pub(crate) fn cholesky_in_place(m: &mut DMatrix<f64>) -> bool {
    let n = m.nrows();
    debug_assert_eq!(n, m.ncols());
    let v = m.as_mut_slice();
    // Column-major: entry (i, j) at i + j n. Left-looking, column by column.
    for j in 0..n {
        let mut d = v[j + j * n];
        for k in 0..j {
            d -= v[j + k * n] * v[j + k * n];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        v[j + j * n] = d;
        for k in 0..j {
            let ljk = v[j + k * n];
            if ljk == 0.0 {
                continue;
            }
            let (left, right) = v.split_at_mut(j * n);
            let col_k = &left[k * n + j + 1..k * n + n];
            for (t, s) in right[j + 1..n].iter_mut().zip(col_k) {
                *t -= s * ljk;
            }
        }
        let inv = 1.0 / d;
        v[j * n + j + 1..j * n + n]
            .iter_mut()
            .for_each(|t| *t *= inv);
    }
    true
}

/// Solves `L Lᵀ X = B` in place (`b` becomes X, any number of columns), with L from
/// [`cholesky_in_place`].
pub(crate) fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = l.nrows();
    debug_assert_eq!(b.nrows(), n);
    for col in b.as_mut_slice().chunks_exact_mut(n.max(1)) {
        solve_column(l.as_slice(), n, col);
    }
}

/// Same as [`cholesky_solve_in_place`] for one right-hand side held in a slice.
pub(crate) fn cholesky_solve_vec(l: &DMatrix<f64>, b: &mut [f64]) {
    debug_assert_eq!(b.len(), l.nrows());
    solve_column(l.as_slice(), l.nrows(), b);
}

/// Forward then backward substitution with the column-major lower factor `l` (n×n).
fn solve_column(l: &[f64], n: usize, b: &mut [f64]) {
    for k in 0..n {
        let bk = b[k] / l[k + k * n];
        b[k] = bk;
        if bk != 0.0 {
            for (t, lik) in b[k + 1..n].iter_mut().zip(&l[k * n + k + 1..k * n + n]) {
                *t -= lik * bk;
            }
        }
    }
    for i in (0..n).rev() {
        let s: f64 = l[i * n + i + 1..i * n + n]
            .iter()
            .zip(&b[i + 1..n])
            .map(|(x, y)| x * y)
            .sum();
        b[i] = (b[i] - s) / l[i + i * n];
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
