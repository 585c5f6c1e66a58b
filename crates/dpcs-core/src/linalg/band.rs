//! Banded symmetric `A = L D Lᵀ` factorisation and solves for the per-step effective matrix.
//!
//! In natural x-ordering (nodes numbered along the track, the wires interleaved) the catenary's
//! effective matrix has a small half-bandwidth `k` (8 on the default model), measured here from
//! the pattern. `L` is unit lower triangular with the same band; it is stored row by row, `k`
//! values per row (zero-padded to a kernel width of 4, 8, 12 or 16), together with `1/dᵢ`.
//!
//! The solves sweep the rows once forwards (`L y = b`, dot form) and once backwards
//! (`Lᵀ x = D⁻¹ y`, axpy form), both with a register window of the last `k` values, so each row
//! costs `k` fused multiply-adds (`f64::mul_add`, compiled to FMA instructions where the CPU has
//! them) and one dependent operation on the critical path. Up to four right-hand sides run in the
//! same pass. A solve can be restricted to an index window `[lo, hi)` for a right-hand side that
//! vanishes outside it: the part of the solution outside the window, which decays
//! geometrically away from the load, is then dropped (see the private module `influence`).
//!
//! ```
//! use dpcs_core::linalg::band::BandLdl;
//! use dpcs_core::linalg::sparse_cholesky::SymPattern;
//! let n = 6;
//! let p = SymPattern::from_entries(n, (1..n).map(|i| (i, i - 1)));
//! let mut v = vec![0.0; p.nnz()];
//! for i in 0..n {
//!     v[p.find(i, i).unwrap()] = 4.0;
//!     if i > 0 {
//!         v[p.find(i, i - 1).unwrap()] = -1.0;
//!     }
//! }
//! let f = BandLdl::new(&p, &v).unwrap();
//! assert_eq!(f.half_bandwidth(), 1);
//! let mut x = vec![1.0; n];
//! f.solve_in_place(&mut x);
//! let mut ax = vec![0.0; n];
//! p.sym_matvec(&v, &x, &mut ax);
//! assert!(ax.iter().all(|b| (b - 1.0).abs() < 1e-14));
//! ```

#[cfg(target_arch = "x86_64")]
use crate::linalg::fma_kernel::Separate;
use crate::linalg::fma_kernel::{each_slot, Fused, MulAdd};
use crate::linalg::sparse_cholesky::SymPattern;

/// Widest half-bandwidth the banded kernels take; wider matrices go to the sparse Cholesky.
pub const MAX_HALF_BANDWIDTH: usize = 16;

/// Why a banded factorisation could not be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum BandError {
    /// The measured half-bandwidth exceeds [`MAX_HALF_BANDWIDTH`].
    #[error("half-bandwidth {half_bandwidth} exceeds the banded solver's {max}")]
    TooWide {
        /// Measured half-bandwidth.
        half_bandwidth: usize,
        /// The limit.
        max: usize,
    },
    /// Pivot `pivot` (row/DOF index) of the `L D Lᵀ` factorisation is zero, negative or not
    /// finite: the matrix is not positive definite.
    #[error("pivot {pivot} of the L D Lᵀ factorisation is {value}: not positive definite")]
    NotPositiveDefinite {
        /// Row (DOF) index of the pivot.
        pivot: usize,
        /// The pivot value `dᵢ`.
        value: f64,
    },
}

/// Half-bandwidth `max (row − col)` of a symmetric pattern.
pub fn half_bandwidth(pattern: &SymPattern) -> usize {
    let mut kd = 0;
    for c in 0..pattern.n() {
        for &r in pattern.col_rows(c) {
            kd = kd.max(r - c);
        }
    }
    kd
}

/// Kernel width used for half-bandwidth `kd` (the next multiple of 4, at least 4).
fn kernel_width(kd: usize) -> usize {
    kd.max(1).div_ceil(4) * 4
}

/// A symmetric band matrix stored as its strict lower band row by row (`w` values per row, row
/// `i` holding columns `i − w .. i`, zero where the column is negative) and its diagonal.
#[derive(Debug, Clone)]
pub struct BandSym {
    n: usize,
    w: usize,
    lower: Vec<f64>,
    diag: Vec<f64>,
}

impl BandSym {
    /// The leading `n × n` block of the matrix `values` on `pattern` (rows and columns `< n`;
    /// entries coupling to indices `≥ n` are ignored). Fails if the block is wider than
    /// [`MAX_HALF_BANDWIDTH`].
    pub fn from_pattern(pattern: &SymPattern, values: &[f64], n: usize) -> Result<Self, BandError> {
        let mut kd = 0;
        for c in 0..n {
            for &r in pattern.col_rows(c) {
                if r < n {
                    kd = kd.max(r - c);
                }
            }
        }
        if kd > MAX_HALF_BANDWIDTH {
            return Err(BandError::TooWide {
                half_bandwidth: kd,
                max: MAX_HALF_BANDWIDTH,
            });
        }
        let w = kernel_width(kd);
        let mut lower = vec![0.0; n * w];
        let mut diag = vec![0.0; n];
        for c in 0..n {
            for (k, &r) in pattern.col_range(c).zip(pattern.col_rows(c)) {
                if r >= n {
                    continue;
                }
                if r == c {
                    diag[r] = values[k];
                } else {
                    lower[r * w + c + w - r] = values[k];
                }
            }
        }
        Ok(Self { n, w, lower, diag })
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Stored (kernel) half-bandwidth.
    pub fn width(&self) -> usize {
        self.w
    }

    /// Entry `(r, c)` with `r ≥ c` (0 outside the band).
    #[cfg(test)]
    fn get(&self, r: usize, c: usize) -> f64 {
        if r == c {
            self.diag[r]
        } else if r - c <= self.w {
            self.lower[r * self.w + c + self.w - r]
        } else {
            0.0
        }
    }

    /// Removes the entries coupling different blocks of `m` consecutive rows (row `r` and
    /// column `c` with `r / m ≠ c / m`) and returns them as `(r, c, value)`, `r > c`: what is
    /// left is the block diagonal part.
    pub(crate) fn split_coupling(&mut self, m: usize) -> Vec<(usize, usize, f64)> {
        let w = self.w;
        let mut out = Vec::new();
        for r in 0..self.n {
            for c in r.saturating_sub(w)..r {
                let at = r * w + c + w - r;
                if r / m != c / m && self.lower[at] != 0.0 {
                    out.push((r, c, self.lower[at]));
                    self.lower[at] = 0.0;
                }
            }
        }
        out
    }

    /// `y = A x` (allocation-free).
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        assert!(x.len() >= self.n && y.len() >= self.n);
        macro_rules! go {
            ($w:literal) => {
                matvec_dispatch::<$w>(&self.lower, &self.diag, x, y, self.n)
            };
        }
        match self.w {
            4 => go!(4),
            8 => go!(8),
            12 => go!(12),
            _ => go!(16),
        }
    }
}

/// Banded `L D Lᵀ` factor of a symmetric positive definite matrix.
#[derive(Debug, Clone)]
pub struct BandLdl {
    n: usize,
    /// Measured half-bandwidth.
    kd: usize,
    /// Kernel width (`kd` rounded up to 4, 8, 12, 16).
    w: usize,
    /// Row `i`: `L[i, i − w + k]` for `k = 0..w` (zero for negative columns).
    l: Vec<f64>,
    /// `1 / dᵢ`.
    dinv: Vec<f64>,
}

impl BandLdl {
    /// Factorises the symmetric matrix `values` on `pattern` (lower triangle).
    pub fn new(pattern: &SymPattern, values: &[f64]) -> Result<Self, BandError> {
        let n = pattern.n();
        let a = BandSym::from_pattern(pattern, values, n)?;
        Self::from_band(a, half_bandwidth(pattern))
    }

    /// Factorises the band matrix `a`, whose half-bandwidth is at most `kd`.
    pub(crate) fn from_band(a: BandSym, kd: usize) -> Result<Self, BandError> {
        let mut this = Self {
            n: a.n,
            kd,
            w: a.w,
            l: a.lower,
            dinv: a.diag,
        };
        this.factor_in_place()?;
        Ok(this)
    }

    /// The stored factor: `L` row by row (`w` values per row, `w` the kernel width; row `i`
    /// holds columns `i − w .. i`) and `1/dᵢ`.
    pub(crate) fn rows(&self) -> (&[f64], &[f64]) {
        (&self.l, &self.dinv)
    }

    /// Row-oriented (Crout) `L D Lᵀ` on the band held in `self.l` / `self.dinv` (which hold `A`
    /// on entry): `L_ij = (A_ij − Σ_k L_ik d_k L_jk) / d_j`, `d_i = A_ii − Σ_k L_ik² d_k`.
    fn factor_in_place(&mut self) -> Result<(), BandError> {
        let (n, w) = (self.n, self.w);
        // d_k (not yet inverted) for the rows above; t_k = L_ik d_k of the current row.
        let mut d = vec![0.0; n];
        let mut t = vec![0.0; w];
        for i in 0..n {
            let first = i.saturating_sub(w);
            for j in first..i {
                let kj = j + w - i; // position of column j in row i
                let mut s = self.l[i * w + kj];
                // Σ over k in [max(first, j − w), j): L_ik d_k L_jk.
                let k0 = first.max(j.saturating_sub(w));
                for k in k0..j {
                    s -= t[k + w - i] * self.l[j * w + k + w - j];
                }
                t[kj] = s;
                self.l[i * w + kj] = s / d[j];
            }
            let mut di = self.dinv[i];
            for j in first..i {
                di -= self.l[i * w + j + w - i] * t[j + w - i];
            }
            if !(di > 0.0 && di.is_finite()) {
                return Err(BandError::NotPositiveDefinite {
                    pivot: i,
                    value: di,
                });
            }
            d[i] = di;
            self.dinv[i] = 1.0 / di;
            t.fill(0.0);
        }
        Ok(())
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Half-bandwidth measured from the pattern.
    pub fn half_bandwidth(&self) -> usize {
        self.kd
    }

    /// Stored values of `L` (including the zero padding).
    pub fn factor_len(&self) -> usize {
        self.l.len()
    }

    /// Overwrites `x` (length `n`) with `A⁻¹ x`; allocation-free.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        self.solve_window_in_place::<1>(x, self.n, 0, self.n);
    }

    /// Overwrites the `R ≤ 4` right-hand sides in `x` (column-major, column `r` at
    /// `x[r·ld ..][..n]`) with `A⁻¹ x`, all in one pass over the factor.
    pub fn solve_multi_in_place<const R: usize>(&self, x: &mut [f64], ld: usize) {
        self.solve_window_in_place::<R>(x, ld, 0, self.n);
    }

    /// Solve restricted to rows `[lo, hi)`: exact where the right-hand sides vanish outside the
    /// window and the solution has decayed to nothing at its ends; entries outside the window
    /// are neither read nor written. `x` is indexed globally (column `r` at `x[r·ld + i]`).
    pub fn solve_window_in_place<const R: usize>(
        &self,
        x: &mut [f64],
        ld: usize,
        lo: usize,
        hi: usize,
    ) {
        const { assert!(R >= 1 && R <= 4) };
        assert!(lo <= hi && hi <= self.n && (R == 1 || ld >= self.n));
        assert!(x.len() >= (R - 1) * ld + hi);
        self.solve_local::<R>(&mut x[lo..], ld, lo, hi);
    }

    /// One right-hand side held locally: `x[k]` is row `lo + k`, `k < x.len()`; the solve is
    /// restricted to those rows as in [`BandLdl::solve_window_in_place`].
    pub fn solve_local_in_place(&self, x: &mut [f64], lo: usize) {
        let hi = lo + x.len();
        assert!(hi <= self.n);
        self.solve_local::<1>(x, x.len(), lo, hi);
    }

    fn solve_local<const R: usize>(&self, x: &mut [f64], ld: usize, lo: usize, hi: usize) {
        debug_assert!(x.len() >= (R - 1) * ld + (hi - lo));
        macro_rules! go {
            ($w:literal) => {
                solve_dispatch::<$w, R>(&self.l, &self.dinv, x, ld, lo, hi)
            };
        }
        match self.w {
            4 => go!(4),
            8 => go!(8),
            12 => go!(12),
            _ => go!(16),
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn solve_dispatch<const W: usize, const R: usize>(
    l: &[f64],
    dinv: &[f64],
    x: &mut [f64],
    ld: usize,
    lo: usize,
    hi: usize,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports FMA (checked just above).
            unsafe { solve_fma::<W, R>(l, dinv, x, ld, lo, hi) };
        } else {
            solve_kernel::<Separate, W, R>(l, dinv, x, ld, lo, hi);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    solve_kernel::<Fused, W, R>(l, dinv, x, ld, lo, hi);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
#[allow(clippy::too_many_arguments)]
fn solve_fma<const W: usize, const R: usize>(
    l: &[f64],
    dinv: &[f64],
    x: &mut [f64],
    ld: usize,
    lo: usize,
    hi: usize,
) {
    solve_kernel::<Fused, W, R>(l, dinv, x, ld, lo, hi);
}

/// Forward `L y = b` (dot form) then backward `Lᵀ x = D⁻¹ y` (axpy form) on rows `[lo, hi)`,
/// both reading the rows of `L` with a register window of `W` values per right-hand side kept
/// in rotating slots, so about one FMA per row lies on the critical path; `x` is indexed from `lo` (row `i` of column `r` at
/// `x[r·ld + i − lo]`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn solve_kernel<M: MulAdd, const W: usize, const R: usize>(
    l: &[f64],
    dinv: &[f64],
    x: &mut [f64],
    ld: usize,
    lo: usize,
    hi: usize,
) {
    if lo == hi {
        return;
    }
    let n = hi - lo;
    let (rows, _) = l.as_chunks::<W>();
    let rows = &rows[lo..hi];
    let dinv = &dinv[lo..hi];
    // Forward (dot form on the rows of L): y_m sits in slot m mod W; rows are taken in aligned
    // blocks of W so that every slot index is a constant of the unrolled block and the window
    // stays in registers without shifting. One accumulator per row, oldest term first: only the
    // last FMA waits for y_{i−1}, and unchecked indexing keeps bounds checks out of the chain
    // (measured: 3.8 → 2.9 ns per row against two interleaved accumulators, checked indexing).
    assert!(rows.len() == n && x.len() >= (R - 1) * ld + n);
    let mut win = [[0.0f64; R]; W];
    macro_rules! forward_row {
        ($i:expr, $t:expr) => {{
            let (i, t) = ($i, $t);
            // SAFETY: i < n = rows.len() and r·ld + i < (R − 1)·ld + n ≤ x.len() (asserted
            // above); every caller passes i < n.
            let row = unsafe { rows.get_unchecked(i) };
            for r in 0..R {
                let at = r * ld + i;
                let mut y = unsafe { *x.get_unchecked(at) };
                for k in 0..W {
                    y = M::mul_add(-row[k], win[(t + k) % W][r], y);
                }
                unsafe { *x.get_unchecked_mut(at) = y };
                win[t][r] = y;
            }
        }};
    }
    let mut base = 0;
    while base + W <= n {
        each_slot!(forward_row, base);
        base += W;
    }
    for t in 0..n - base {
        forward_row!(base + t, t);
    }
    // Backward: x_m = y_m/d_m − Σ_{j>m} L[j, m] x_j; the running sum of index m sits in slot
    // m mod W, seeded with y_m/d_m when m enters the window (W below the row being done).
    let seed = |x: &[f64], m: usize, r: usize| x[r * ld + m] * dinv[m];
    let mut acc = [[0.0f64; R]; W];
    for m in n.saturating_sub(W)..n {
        for r in 0..R {
            acc[m % W][r] = seed(x, m, r);
        }
    }
    macro_rules! backward_row {
        ($i:expr, $t:expr) => {{
            let (i, t) = ($i, $t);
            let row = &rows[i];
            for r in 0..R {
                let xi = acc[t][r];
                x[r * ld + i] = xi;
                for k in 1..W {
                    let slot = (t + k) % W;
                    acc[slot][r] = M::mul_add(-row[k], xi, acc[slot][r]);
                }
                // Slot t now holds index i − W.
                let entering = if i >= W { seed(x, i - W, r) } else { 0.0 };
                acc[t][r] = M::mul_add(-row[0], xi, entering);
            }
        }};
    }
    // The top (possibly partial) block, then full blocks downwards.
    let top = (n - 1) / W * W;
    for t in (0..n - top).rev() {
        backward_row!(top + t, t);
    }
    let mut base = top;
    while base >= W {
        base -= W;
        each_slot!(rev backward_row, base);
    }
}

fn matvec_dispatch<const W: usize>(
    lower: &[f64],
    diag: &[f64],
    x: &[f64],
    y: &mut [f64],
    n: usize,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports FMA (checked just above).
            unsafe { matvec_fma::<W>(lower, diag, x, y, n) };
        } else {
            matvec_kernel::<Separate, W>(lower, diag, y, n, |i| x[i]);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    matvec_kernel::<Fused, W>(lower, diag, y, n, |i| x[i]);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn matvec_fma<const W: usize>(lower: &[f64], diag: &[f64], x: &[f64], y: &mut [f64], n: usize) {
    matvec_kernel::<Fused, W>(lower, diag, y, n, |i| x[i]);
}

/// `y = A s` for the band matrix `(lower, diag)` with `s_i = source(i)` evaluated once per row,
/// in one row sweep: the lower part as a dot with a window of past `s`, the upper part as an
/// axpy into a window of pending outputs (`y_{i−W}` is final after row `i`).
#[inline(always)]
fn matvec_kernel<M: MulAdd, const W: usize>(
    lower: &[f64],
    diag: &[f64],
    y: &mut [f64],
    n: usize,
    mut source: impl FnMut(usize) -> f64,
) {
    let (rows, _) = lower.as_chunks::<W>();
    // Slot m mod W holds s_m and the partial y_m of the last W rows (aligned blocks of W rows,
    // so the slots are constants of the unrolled block).
    let mut win = [0.0f64; W];
    let mut pend = [0.0f64; W];
    macro_rules! matvec_row {
        ($i:expr, $t:expr) => {{
            let (i, t) = ($i, $t);
            let row = &rows[i];
            let s = source(i);
            let (mut d0, mut d1) = (diag[i] * s, 0.0);
            for k in 0..W {
                // Column i − W + k: its s and its pending output are in slot (t + k) mod W.
                let slot = (t + k) % W;
                if k % 2 == 0 {
                    d0 = M::mul_add(row[k], win[slot], d0);
                } else {
                    d1 = M::mul_add(row[k], win[slot], d1);
                }
                if k > 0 {
                    pend[slot] = M::mul_add(row[k], s, pend[slot]);
                }
            }
            // y_{i−W} is complete with row i's entry; slot t then starts y_i.
            let done = M::mul_add(row[0], s, pend[t]);
            if i >= W {
                y[i - W] = done;
            }
            pend[t] = d0 + d1;
            win[t] = s;
        }};
    }
    let mut base = 0;
    while base + W <= n {
        each_slot!(matvec_row, base);
        base += W;
    }
    for t in 0..n - base {
        matvec_row!(base + t, t);
    }
    // Slot m mod W holds y_m for the last W indices.
    for m in n.saturating_sub(W)..n {
        y[m] = pend[m % W];
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Dense copy of a band matrix.
    fn dense(a: &BandSym) -> Vec<Vec<f64>> {
        let n = a.n;
        let mut d = vec![vec![0.0; n]; n];
        for r in 0..n {
            for c in 0..=r {
                d[r][c] = a.get(r, c);
                d[c][r] = a.get(r, c);
            }
        }
        d
    }

    #[test]
    fn band_matvec_matches_dense() {
        let n = 23;
        let kd = 5;
        let p = SymPattern::from_entries(
            n,
            (0..n).flat_map(|i| (i.saturating_sub(kd)..i).map(move |j| (i, j))),
        );
        let v: Vec<f64> = (0..p.nnz()).map(|k| ((k * 37 % 11) as f64) - 5.0).collect();
        let a = BandSym::from_pattern(&p, &v, n).unwrap();
        assert_eq!(a.width(), 8);
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
        let mut y = vec![0.0; n];
        a.matvec(&x, &mut y);
        let mut y_ref = vec![0.0; n];
        p.sym_matvec(&v, &x, &mut y_ref);
        let d = dense(&a);
        for i in 0..n {
            let yd: f64 = (0..n).map(|j| d[i][j] * x[j]).sum();
            assert!((y[i] - yd).abs() < 1e-12, "row {i}: {} vs {yd}", y[i]);
            assert!((y[i] - y_ref[i]).abs() < 1e-12);
        }
    }

    use crate::linalg::sparse_cholesky::Cholesky;
    use faer::dyn_stack::{MemBuffer, MemStack};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// A random SPD matrix with half-bandwidth `kd` (entries in the band present with
    /// probability 0.6, the last band diagonal always), made definite by a diagonal that exceeds
    /// the row's absolute sum by a random 0.1 %–100 %.
    pub(crate) fn random_spd(rng: &mut StdRng, n: usize, kd: usize) -> (SymPattern, Vec<f64>) {
        let mut entries = Vec::new();
        for i in 0..n {
            for j in i.saturating_sub(kd)..i {
                if i - j == kd || rng.random_bool(0.6) {
                    entries.push((i, j));
                }
            }
        }
        let p = SymPattern::from_entries(n, entries.iter().copied());
        let mut v = vec![0.0; p.nnz()];
        let mut row_sum = vec![0.0; n];
        for &(i, j) in &entries {
            let a: f64 = rng.random_range(-1.0..1.0);
            v[p.find(i, j).unwrap()] = a;
            row_sum[i] += a.abs();
            row_sum[j] += a.abs();
        }
        for i in 0..n {
            let margin = 10f64.powf(rng.random_range(-3.0..0.0));
            v[p.find(i, i).unwrap()] = row_sum[i] * (1.0 + margin) + 1e-3;
        }
        (p, v)
    }

    pub(crate) fn dense_solve(p: &SymPattern, v: &[f64], b: &[f64]) -> Vec<f64> {
        let n = p.n();
        let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
        for c in 0..n {
            for (k, &r) in p.col_range(c).zip(p.col_rows(c)) {
                a[(r, c)] = v[k];
                a[(c, r)] = v[k];
            }
        }
        let x = a
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(b))
            .unwrap();
        x.as_slice().to_vec()
    }

    pub(crate) fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            / scale
    }

    /// Property: on random banded SPD matrices (n ≤ 300, half-bandwidth 0–16, 1–4 right-hand
    /// sides) the banded solve agrees with faer's sparse Cholesky and with a dense LU solve to
    /// rounding, and R columns in one pass equal R one-column solves exactly.
    #[test]
    fn banded_solve_matches_faer_and_dense_on_random_spd() {
        let mut rng = StdRng::seed_from_u64(13);
        let mut worst: f64 = 0.0;
        for case in 0..120 {
            let n = rng.random_range(1..300);
            let kd = rng.random_range(0..=MAX_HALF_BANDWIDTH);
            let (p, v) = random_spd(&mut rng, n, kd);
            let f = BandLdl::new(&p, &v).unwrap();
            assert!(f.half_bandwidth() <= kd);
            let nr = 1 + case % 4;
            let b: Vec<f64> = (0..n * nr).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut x = b.clone();
            match nr {
                1 => f.solve_multi_in_place::<1>(&mut x, n),
                2 => f.solve_multi_in_place::<2>(&mut x, n),
                3 => f.solve_multi_in_place::<3>(&mut x, n),
                _ => f.solve_multi_in_place::<4>(&mut x, n),
            }
            let chol = Cholesky::new(&p, &v).unwrap();
            let mut xf = faer::Mat::<f64>::zeros(n, nr);
            for r in 0..nr {
                xf.col_as_slice_mut(r)
                    .copy_from_slice(&b[r * n..(r + 1) * n]);
            }
            let mut buf = MemBuffer::new(chol.solve_scratch(nr));
            chol.solve_in_place(xf.as_mut(), MemStack::new(&mut buf));
            for r in 0..nr {
                let col = &x[r * n..(r + 1) * n];
                let d_faer = rel_diff(col, xf.col_as_slice(r));
                let d_dense = rel_diff(col, &dense_solve(&p, &v, &b[r * n..(r + 1) * n]));
                worst = worst.max(d_faer).max(d_dense);
                assert!(
                    d_faer < 1e-11 && d_dense < 1e-11,
                    "case {case} (n {n}, kd {kd}, col {r}): faer {d_faer:e}, dense {d_dense:e}"
                );
                let mut single = b[r * n..(r + 1) * n].to_vec();
                f.solve_in_place(&mut single);
                assert_eq!(&single[..], col, "case {case}: one pass vs column {r}");
            }
        }
        println!("worst relative difference {worst:e}");
    }

    /// A window solve around a local load reproduces the full solve where the solution has not
    /// decayed below rounding, and leaves everything outside the window alone.
    #[test]
    fn window_solve_matches_full_solve_inside() {
        let mut rng = StdRng::seed_from_u64(5);
        let n = 400;
        let (p, mut v) = random_spd(&mut rng, n, 8);
        // A strongly dominant diagonal (like a₀M in the step matrix): fast decay.
        for i in 0..n {
            v[p.find(i, i).unwrap()] *= 10.0;
        }
        let f = BandLdl::new(&p, &v).unwrap();
        let mut full = vec![0.0; n];
        full[200] = 1.0;
        full[203] = -0.5;
        f.solve_in_place(&mut full);
        let (lo, hi) = (120, 290);
        let mut win = vec![0.0; hi - lo];
        win[200 - lo] = 1.0;
        win[203 - lo] = -0.5;
        f.solve_local_in_place(&mut win, lo);
        let tail = full[..lo]
            .iter()
            .chain(&full[hi..])
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let peak = full.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            tail < 1e-20 * peak,
            "test matrix decays too slowly: {tail:e}"
        );
        let d = rel_diff(&win, &full[lo..hi]);
        assert!(d < 1e-15, "window vs full {d:e}");
        // Global form: rows outside [lo, hi) untouched.
        let mut g = vec![7.0; n];
        g[lo..hi].fill(0.0);
        g[200] = 1.0;
        g[203] = -0.5;
        f.solve_window_in_place::<1>(&mut g, n, lo, hi);
        assert!(g[..lo].iter().chain(&g[hi..]).all(|&x| x == 7.0));
        assert_eq!(&g[lo..hi], &win[..]);
    }

    #[test]
    fn combined_mass_matvec_is_matvec_of_the_combination() {
        let mut rng = StdRng::seed_from_u64(9);
        let n = 57;
        let (p, v) = random_spd(&mut rng, n, 6);
        let m = crate::linalg::diag_band::DiagBand::from_pattern(&p, &v, n).unwrap();
        let (u, w, a): (Vec<f64>, Vec<f64>, Vec<f64>) = (0..n)
            .map(|_| {
                (
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
            })
            .fold(
                (vec![], vec![], vec![]),
                |(mut x, mut y, mut z), (p, q, r)| {
                    x.push(p);
                    y.push(q);
                    z.push(r);
                    (x, y, z)
                },
            );
        let c = [4e6, 2e3, 0.5];
        let s: Vec<f64> = (0..n)
            .map(|i| c[0] * u[i] + c[1] * w[i] + c[2] * a[i])
            .collect();
        let mut y = vec![0.0; n];
        m.combined_matvec(c, [&u, &w, &a], &mut y);
        let mut y_ref = vec![0.0; n];
        p.sym_matvec(&v, &s, &mut y_ref);
        assert!(rel_diff(&y, &y_ref) < 1e-14);
    }

    #[test]
    fn indefinite_pivot_is_named() {
        let n = 5;
        let p = SymPattern::from_entries(n, (1..n).map(|i| (i, i - 1)));
        let mut v = vec![0.0; p.nnz()];
        for i in 0..n {
            v[p.find(i, i).unwrap()] = if i == 3 { -1.0 } else { 2.0 };
        }
        match BandLdl::new(&p, &v) {
            Err(BandError::NotPositiveDefinite { pivot, value }) => {
                assert_eq!(pivot, 3);
                assert!(value < 0.0);
            }
            other => panic!("expected a named pivot, got {other:?}"),
        }
    }

    #[test]
    fn too_wide_is_refused() {
        let n = 40;
        let p = SymPattern::from_entries(n, [(30, 2)]);
        let v = vec![1.0; p.nnz()];
        assert_eq!(
            BandLdl::new(&p, &v).unwrap_err(),
            BandError::TooWide {
                half_bandwidth: 28,
                max: MAX_HALF_BANDWIDTH
            }
        );
    }
}
