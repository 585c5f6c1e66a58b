//! Sparse storage of the assembled symmetric matrices and the Cholesky factor reused across
//! steps.
//!
//! Matrices are kept as the lower triangle in compressed columns (`row ≥ col`), the layout faer's
//! sparse Cholesky reads with `Side::Lower`. The symbolic analysis (ordering, elimination tree,
//! supernodes) is done once per pattern; numeric factorisations and solves then run on
//! caller-owned scratch memory, so the step loop allocates nothing.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{LltError, LltRegularization};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Lower-triangle compressed-column sparsity pattern of a symmetric `n × n` matrix.
#[derive(Debug, Clone)]
pub struct SymPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl SymPattern {
    /// Pattern holding every `(row, col)` given (either triangle; mapped to the lower one) and the
    /// whole diagonal.
    pub fn from_entries(n: usize, entries: impl IntoIterator<Item = (usize, usize)>) -> Self {
        let mut cols: Vec<Vec<usize>> = (0..n).map(|j| vec![j]).collect();
        for (r, c) in entries {
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            cols[c].push(r);
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for mut col in cols {
            col.sort_unstable();
            col.dedup();
            row_idx.extend_from_slice(&col);
            col_ptr.push(row_idx.len());
        }
        Self {
            n,
            col_ptr,
            row_idx,
        }
    }

    /// Matrix dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored entries (lower triangle with diagonal).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Row indices stored in column `c` (sorted, starting with the diagonal).
    pub fn col_rows(&self, c: usize) -> &[usize] {
        &self.row_idx[self.col_ptr[c]..self.col_ptr[c + 1]]
    }

    /// Storage indices of column `c`'s entries.
    pub fn col_range(&self, c: usize) -> std::ops::Range<usize> {
        self.col_ptr[c]..self.col_ptr[c + 1]
    }

    /// Storage index of entry `(r, c)` (either triangle), if it is in the pattern.
    pub fn find(&self, r: usize, c: usize) -> Option<usize> {
        let (r, c) = if r >= c { (r, c) } else { (c, r) };
        let (a, b) = (self.col_ptr[c], self.col_ptr[c + 1]);
        self.row_idx[a..b].binary_search(&r).ok().map(|k| a + k)
    }

    /// Adds `coef · v` of every lower-triangle triplet into `values` (upper-triangle triplets are
    /// skipped: the caller passes both triangles). Entries outside the pattern are a logic error.
    pub fn scatter(&self, triplets: &[(usize, usize, f64)], coef: f64, values: &mut [f64]) {
        for &(r, c, v) in triplets {
            if r >= c {
                if let Some(k) = self.find(r, c) {
                    values[k] += coef * v;
                } else {
                    debug_assert!(false, "entry ({r}, {c}) outside the pattern");
                }
            }
        }
    }

    /// Adds `coef · a aᵀ` for a sparse vector `a` given as `(index, value)` pairs.
    pub fn add_rank_one(&self, coef: f64, a: &[(usize, f64)], values: &mut [f64]) {
        for &(i, ai) in a {
            for &(j, aj) in a {
                if i >= j {
                    if let Some(k) = self.find(i, j) {
                        values[k] += coef * ai * aj;
                    } else {
                        debug_assert!(false, "entry ({i}, {j}) outside the pattern");
                    }
                }
            }
        }
    }

    /// `y = Σ_k A_k x_k` for up to three matrices sharing this pattern, in one pass over it.
    pub fn sym_matvec3(&self, mats: [(&[f64], &[f64]); 3], y: &mut [f64]) {
        y.fill(0.0);
        let [(a0, x0), (a1, x1), (a2, x2)] = mats;
        for j in 0..self.n {
            let (xj0, xj1, xj2) = (x0[j], x1[j], x2[j]);
            let mut acc = 0.0;
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[k];
                let (v0, v1, v2) = (a0[k], a1[k], a2[k]);
                y[i] += v0 * xj0 + v1 * xj1 + v2 * xj2;
                if i != j {
                    acc += v0 * x0[i] + v1 * x1[i] + v2 * x2[i];
                }
            }
            y[j] += acc;
        }
    }

    /// `y = A x` for one matrix on this pattern.
    pub fn sym_matvec(&self, a: &[f64], x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for j in 0..self.n {
            let xj = x[j];
            let mut acc = 0.0;
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[k];
                y[i] += a[k] * xj;
                if i != j {
                    acc += a[k] * x[i];
                }
            }
            y[j] += acc;
        }
    }

    fn faer_ref(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }
}

/// Why a numeric factorisation failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorError {
    /// The matrix is not positive definite: the pivot of row/column `index` (in the matrix's
    /// own numbering, the fill-reducing permutation undone) was zero or negative, all pivots
    /// eliminated before it being positive.
    NotPositiveDefinite {
        /// Row/column of the failed pivot.
        index: usize,
    },
    /// The symbolic analysis failed (index overflow or out of memory).
    Symbolic,
}

/// A sparse Cholesky factor `A = L Lᵀ` whose symbolic analysis is done once.
#[derive(Debug)]
pub struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
}

impl Cholesky {
    /// Symbolic analysis of `pattern` and a first numeric factorisation of `values`.
    pub fn new(pattern: &SymPattern, values: &[f64]) -> Result<Self, FactorError> {
        let symbolic = factorize_symbolic_cholesky(
            pattern.faer_ref(),
            Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|_| FactorError::Symbolic)?;
        let mut this = Self {
            l_values: vec![0.0; symbolic.len_val()],
            symbolic,
        };
        let mut buf = MemBuffer::new(this.refactor_scratch());
        this.refactor(pattern, values, MemStack::new(&mut buf))?;
        Ok(this)
    }

    /// Scratch memory of [`Cholesky::refactor`].
    pub fn refactor_scratch(&self) -> StackReq {
        self.symbolic
            .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
    }

    /// Scratch memory of [`Cholesky::solve_in_place`] with `ncols` right-hand sides.
    pub fn solve_scratch(&self, ncols: usize) -> StackReq {
        self.symbolic.solve_in_place_scratch::<f64>(ncols, Par::Seq)
    }

    /// New numeric factorisation of `values` (same pattern), reusing the symbolic analysis and
    /// the factor's storage: allocation-free.
    pub fn refactor(
        &mut self,
        pattern: &SymPattern,
        values: &[f64],
        stack: &mut MemStack,
    ) -> Result<(), FactorError> {
        let a = SparseColMatRef::new(pattern.faer_ref(), values);
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.l_values,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map(|_| ())
            .map_err(|LltError::NonPositivePivot { index }| {
                // faer 0.24's simplicial factorisation reports the failed column one-based
                // (`k + 1`), its supernodal one zero-based.
                let permuted = match self.symbolic.raw() {
                    SymbolicCholeskyRaw::Simplicial(_) => index.saturating_sub(1),
                    SymbolicCholeskyRaw::Supernodal(_) => index,
                };
                // faer factors P A Pᵀ; its row i is row fwd[i] of A.
                let index = self
                    .symbolic
                    .perm()
                    .map_or(permuted, |perm| perm.arrays().0[permuted]);
                FactorError::NotPositiveDefinite { index }
            })
    }

    /// Overwrites `rhs` (one column per right-hand side) with `A⁻¹ rhs`; allocation-free.
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>, stack: &mut MemStack) {
        LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            stack,
        );
    }

    /// Number of stored values of `L`.
    pub fn factor_nnz(&self) -> usize {
        self.l_values.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn laplacian(n: usize) -> (SymPattern, Vec<f64>) {
        let p = SymPattern::from_entries(n, (1..n).map(|i| (i, i - 1)));
        let mut v = vec![0.0; p.nnz()];
        for i in 0..n {
            v[p.find(i, i).unwrap()] = 2.0 + 0.1;
            if i > 0 {
                v[p.find(i, i - 1).unwrap()] = -1.0;
            }
        }
        (p, v)
    }

    #[test]
    fn solve_inverts_matvec() {
        let n = 50;
        let (p, v) = laplacian(n);
        let f = Cholesky::new(&p, &v).unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; n];
        p.sym_matvec(&v, &x, &mut b);
        let mut rhs = Mat::<f64>::zeros(n, 1);
        rhs.col_as_slice_mut(0).copy_from_slice(&b);
        let mut buf = MemBuffer::new(f.solve_scratch(1));
        f.solve_in_place(rhs.as_mut(), MemStack::new(&mut buf));
        for i in 0..n {
            assert!((rhs[(i, 0)] - x[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn matvec3_is_sum_of_matvecs() {
        let (p, v) = laplacian(10);
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let mut y1 = vec![0.0; 10];
        let mut y3 = vec![0.0; 10];
        p.sym_matvec(&v, &x, &mut y1);
        let z = vec![0.0; 10];
        p.sym_matvec3([(&v, &x), (&v, &x), (&v, &z)], &mut y3);
        for i in 0..10 {
            assert!((y3[i] - 2.0 * y1[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn indefinite_matrix_is_reported() {
        let (p, mut v) = laplacian(5);
        v[p.find(2, 2).unwrap()] = -3.0;
        assert_eq!(
            Cholesky::new(&p, &v).unwrap_err(),
            FactorError::NotPositiveDefinite { index: 2 }
        );
    }

    /// An arrow matrix (row 0 coupled to every other): the fill-reducing ordering eliminates
    /// the hub last. A negative leaf fails at its own pivot, a negative hub after all leaves;
    /// either way the error names the row in the matrix's numbering, not the permuted one.
    #[test]
    fn failed_pivot_is_named_in_the_original_numbering() {
        let n = 12;
        let p = SymPattern::from_entries(n, (1..n).map(|i| (i, 0)));
        let arrow = |bad: usize| {
            let mut v = vec![0.0; p.nnz()];
            for i in 0..n {
                v[p.find(i, i).unwrap()] = if i == bad { -1.0 } else { n as f64 + 1.0 };
                if i > 0 {
                    v[p.find(i, 0).unwrap()] = 1.0;
                }
            }
            v
        };
        assert!(Cholesky::new(&p, &arrow(usize::MAX)).is_ok());
        for bad in [0, 1, 7, n - 1] {
            assert_eq!(
                Cholesky::new(&p, &arrow(bad)).unwrap_err(),
                FactorError::NotPositiveDefinite { index: bad },
                "bad row {bad}"
            );
        }
    }

    /// The same on a dense pattern, which faer factors supernodally (it reports the column
    /// zero-based there, one-based in the simplicial factorisation above).
    #[test]
    fn failed_pivot_is_named_in_the_supernodal_factorisation_too() {
        let n = 120;
        let p = SymPattern::from_entries(n, (0..n).flat_map(|i| (0..i).map(move |j| (i, j))));
        let dense = |bad: usize| {
            let mut v = vec![0.0; p.nnz()];
            for i in 0..n {
                v[p.find(i, i).unwrap()] = if i == bad { -1.0 } else { 2.0 };
                for j in 0..i {
                    v[p.find(i, j).unwrap()] = 1.0 / n as f64;
                }
            }
            v
        };
        let ok = Cholesky::new(&p, &dense(usize::MAX)).unwrap();
        assert!(matches!(
            ok.symbolic.raw(),
            SymbolicCholeskyRaw::Supernodal(_)
        ));
        for bad in [0, 5, 64, n - 1] {
            assert_eq!(
                Cholesky::new(&p, &dense(bad)).unwrap_err(),
                FactorError::NotPositiveDefinite { index: bad },
                "bad row {bad}"
            );
        }
    }
}
