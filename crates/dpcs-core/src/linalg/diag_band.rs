//! A symmetric band matrix stored by diagonals, for the step's one mass matvec.
//!
//! Stored row by row ([`crate::linalg::band::BandSym`]) a band matvec carries a window of past sources
//! and pending outputs from row to row, so it runs one row at a time in scalar registers (and
//! spills them: measured, the row form of the step's `M s` cost more than the banded solve
//! itself). Stored by diagonals, `d_k[i] = M[i, i − k]`, every diagonal adds
//! `y_i += d_k[i] s_{i−k} + d_k[i+k] s_{i+k}`: a contiguous loop over `i` with no dependence
//! between rows, which the compiler vectorises (4 or 8 rows per instruction with AVX2/AVX-512
//! and FMA, chosen at run time). Diagonals that vanish throughout are not stored (the consistent
//! mass is narrower than the effective matrix). Rows are taken in blocks of `BLOCK` so that a
//! block's sources `s` (formed from `(u, v, a)` once) and outputs stay in the L1 cache.
//!
//! ```
//! use dpcs_core::linalg::diag_band::DiagBand;
//! use dpcs_core::linalg::sparse_cholesky::SymPattern;
//! let n = 5;
//! let p = SymPattern::from_entries(n, (2..n).map(|i| (i, i - 2)));
//! let v: Vec<f64> = (0..p.nnz()).map(|k| 1.0 + k as f64).collect();
//! let m = DiagBand::from_pattern(&p, &v, n).unwrap();
//! assert_eq!(m.offsets(), &[2]);
//! let x = [1.0, -1.0, 2.0, 0.5, 3.0];
//! let (mut y, mut y_ref) = ([0.0; 5], [0.0; 5]);
//! m.matvec(&x, &mut y);
//! p.sym_matvec(&v, &x, &mut y_ref);
//! assert!(y.iter().zip(&y_ref).all(|(a, b)| (a - b).abs() < 1e-14));
//! ```

use crate::linalg::band::{BandError, MAX_HALF_BANDWIDTH};
use crate::linalg::sparse_cholesky::SymPattern;

/// Rows per block (the block's sources, outputs and diagonal slices stay in L1).
const BLOCK: usize = 512;

/// A sub-diagonal with non-zeros in fewer than `n / SPARSE_BELOW` rows is stored as a list.
const SPARSE_BELOW: usize = 8;

/// A symmetric band matrix held as its main diagonal and its non-zero sub-diagonals.
#[derive(Debug, Clone)]
pub struct DiagBand {
    n: usize,
    /// Offsets `k ≥ 1` of the sub-diagonals stored densely, ascending.
    offsets: Vec<usize>,
    /// Largest offset of any stored entry (0 if only the diagonal is stored).
    kmax: usize,
    /// Entries `(i, j, M[i, j])`, `i > j`, of the sparsely filled sub-diagonals, by row `i`.
    scattered: Vec<(u32, u32, f64)>,
    main: Vec<f64>,
    /// Sub-diagonal `j` at `sub[j·(n + kmax)..][..n + kmax]`, entry `i` = `M[i, i − offsets[j]]`
    /// (zero for `i < k` and `i ≥ n`, so both reads of a block stay in bounds without branches).
    sub: Vec<f64>,
}

impl DiagBand {
    /// The leading `n × n` block of the matrix `values` on `pattern` (entries coupling to
    /// indices `≥ n` are ignored). Fails if it is wider than [`MAX_HALF_BANDWIDTH`].
    pub fn from_pattern(pattern: &SymPattern, values: &[f64], n: usize) -> Result<Self, BandError> {
        assert!(
            n <= u32::MAX as usize,
            "DiagBand: n = {n} exceeds u32 indices"
        );
        // Non-zero entries per sub-diagonal offset.
        let mut count = [0usize; MAX_HALF_BANDWIDTH + 1];
        let mut kd = 0;
        for c in 0..n {
            for (k, &r) in pattern.col_range(c).zip(pattern.col_rows(c)) {
                if r < n && r > c {
                    kd = kd.max(r - c);
                    if kd <= MAX_HALF_BANDWIDTH && values[k] != 0.0 {
                        count[r - c] += 1;
                    }
                }
            }
        }
        if kd > MAX_HALF_BANDWIDTH {
            return Err(BandError::TooWide {
                half_bandwidth: kd,
                max: MAX_HALF_BANDWIDTH,
            });
        }
        // A sub-diagonal filled in fewer than one row in SPARSE_BELOW costs less as a list of
        // entries than as a vector sweep (the default mass matrix: offsets 2 and 8 hold 40 and
        // 19 of 9 509 rows).
        let dense = |k: usize| count[k] * SPARSE_BELOW >= n;
        let offsets: Vec<usize> = (1..=kd).filter(|&k| count[k] > 0 && dense(k)).collect();
        let kmax = (1..=kd).rev().find(|&k| count[k] > 0).unwrap_or(0);
        let stride = n + kmax;
        let mut slot = [usize::MAX; MAX_HALF_BANDWIDTH + 1];
        for (j, &k) in offsets.iter().enumerate() {
            slot[k] = j;
        }
        let mut main = vec![0.0; n];
        let mut sub = vec![0.0; offsets.len() * stride];
        let mut scattered = Vec::new();
        for c in 0..n {
            for (k, &r) in pattern.col_range(c).zip(pattern.col_rows(c)) {
                if r >= n || values[k] == 0.0 {
                    continue;
                }
                if r == c {
                    main[r] = values[k];
                } else if slot[r - c] != usize::MAX {
                    sub[slot[r - c] * stride + r] = values[k];
                } else if r > c {
                    // n ≤ u32::MAX (asserted above).
                    scattered.push((r as u32, c as u32, values[k]));
                }
            }
        }
        scattered.sort_by_key(|&(i, j, _)| (i, j));
        Ok(Self {
            n,
            offsets,
            kmax,
            main,
            sub,
            scattered,
        })
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Offsets of the densely stored sub-diagonals, ascending.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Number of entries stored as a list (the sparsely filled sub-diagonals).
    pub fn scattered_len(&self) -> usize {
        self.scattered.len()
    }

    /// `y = M x` (allocation-free).
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        self.combined_matvec([1.0, 0.0, 0.0], [x, x, x], y);
    }

    /// `y = M s` with `s_i = c₀ u_i + c₁ v_i + c₂ a_i` formed once per row (the step's folded
    /// Newmark predictor, see the private module `banded_step`); `src = [u, v, a]`.
    pub fn combined_matvec(&self, c: [f64; 3], src: [&[f64]; 3], y: &mut [f64]) {
        self.combined_matvec_rows(c, src, 0..self.n, &mut y[..self.n]);
    }

    /// Whether rows `..s` and `s..` of the product can be formed apart: no listed entry
    /// couples a row below `s` to one at or above it (the dense diagonals never do: each
    /// output row sums its own terms).
    pub fn is_seam(&self, s: usize) -> bool {
        s <= self.n
            && !self
                .scattered
                .iter()
                .any(|&(i, j, _)| (j as usize) < s && s <= i as usize)
    }

    /// The [seam](DiagBand::is_seam) nearest to `target` (`target` itself if it is one).
    pub fn seam_near(&self, target: usize) -> usize {
        let target = target.min(self.n);
        (0..=self.n)
            .flat_map(|d| [target.checked_sub(d), Some(target + d)])
            .flatten()
            .find(|&s| self.is_seam(s))
            .unwrap_or(self.n)
    }

    /// Rows `rows` of [`DiagBand::combined_matvec`] into `y` (`rows.len()` long), each to the
    /// bit as in the whole product; `rows` must start and end at [seams](DiagBand::is_seam).
    pub fn combined_matvec_rows(
        &self,
        c: [f64; 3],
        src: [&[f64]; 3],
        rows: std::ops::Range<usize>,
        y: &mut [f64],
    ) {
        let n = self.n;
        assert!(src.iter().all(|s| s.len() >= n) && rows.end <= n && y.len() == rows.len());
        assert!(
            self.is_seam(rows.start) && self.is_seam(rows.end),
            "rows {rows:?} do not start and end at seams"
        );
        let job = Product {
            m: self,
            c,
            src,
            rows,
        };
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX-512F and FMA (checked just above).
                return unsafe { matvec_avx512(job, y) };
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                return unsafe { matvec_avx2(job, y) };
            }
        }
        matvec_kernel(job, y, |a, b, c| a * b + c);
    }
}

/// What [`DiagBand::combined_matvec_rows`] multiplies: `M s` with `s = Σ c_k src_k`, on `rows`.
struct Product<'a> {
    m: &'a DiagBand,
    c: [f64; 3],
    src: [&'a [f64]; 3],
    rows: std::ops::Range<usize>,
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
fn matvec_avx512(job: Product, y: &mut [f64]) {
    matvec_kernel(job, y, f64::mul_add);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn matvec_avx2(job: Product, y: &mut [f64]) {
    matvec_kernel(job, y, f64::mul_add);
}

/// The blocked diagonal sweep over `rows` (output row `i` at `y[i − rows.start]`);
/// `fma(a, b, c) = a·b + c` (fused where the caller's target has it).
#[inline(always)]
fn matvec_kernel(job: Product, y: &mut [f64], fma: impl Fn(f64, f64, f64) -> f64 + Copy) {
    let Product {
        m,
        c,
        src: [u, v, a],
        rows,
    } = job;
    let (n, h) = (m.n, m.kmax);
    let stride = n + h;
    let r0 = rows.start;
    // s over [b − h, b + len + h), zero outside [0, n).
    let mut sbuf = [0.0f64; BLOCK + 2 * MAX_HALF_BANDWIDTH];
    let mut b = r0;
    let mut next = m.scattered.partition_point(|e| (e.0 as usize) < r0);
    while b < rows.end {
        let len = BLOCK.min(rows.end - b);
        let lo = b.saturating_sub(h);
        let hi = (b + len + h).min(n);
        let off = lo + h - b; // sbuf index of s_lo
        sbuf[..off].fill(0.0);
        {
            let sb = &mut sbuf[off..off + (hi - lo)];
            let (u, v, a) = (&u[lo..hi], &v[lo..hi], &a[lo..hi]);
            for t in 0..sb.len() {
                sb[t] = fma(c[2], a[t], fma(c[1], v[t], c[0] * u[t]));
            }
        }
        sbuf[off + (hi - lo)..len + 2 * h].fill(0.0);
        let yb = &mut y[b - r0..b - r0 + len];
        {
            let (d, s) = (&m.main[b..b + len], &sbuf[h..h + len]);
            for j in 0..len {
                yb[j] = d[j] * s[j];
            }
        }
        for (jj, &k) in m.offsets.iter().enumerate() {
            let d = &m.sub[jj * stride..(jj + 1) * stride];
            let (dl, du) = (&d[b..b + len], &d[b + k..b + k + len]);
            let (sl, su) = (&sbuf[h - k..h - k + len], &sbuf[h + k..h + k + len]);
            for j in 0..len {
                yb[j] = fma(dl[j], sl[j], fma(du[j], su[j], yb[j]));
            }
        }
        // The listed entries of rows in this block (their columns lie within the halo).
        while next < m.scattered.len() && (m.scattered[next].0 as usize) < b + len {
            let (i, j, v) = m.scattered[next];
            let (i, j) = (i as usize, j as usize);
            let (si, sj) = (sbuf[h + i - b], sbuf[h + j - b]);
            y[i - r0] = fma(v, sj, y[i - r0]);
            y[j - r0] = fma(v, si, y[j - r0]);
            next += 1;
        }
        b += len;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// Property: on random symmetric band matrices (n up to 1500 so that several blocks and
    /// their seams are crossed, half-bandwidth 0–16, random empty, sparse and dense diagonals) the diagonal
    /// matvec equals a dense product and the compressed-column one to rounding, and the
    /// combined source is the combination of the three.
    #[test]
    fn diagonal_matvec_matches_dense_and_sparse_on_random_bands() {
        let mut rng = StdRng::seed_from_u64(21);
        let mut listed = 0;
        for case in 0..60 {
            let n: usize = rng.random_range(1..1500);
            let kd: usize = rng.random_range(0..=MAX_HALF_BANDWIDTH);
            // Per offset: empty, sparsely filled (a list) or dense (a vector sweep).
            let fill: Vec<f64> = (0..=kd)
                .map(|_| [0.0, 0.03, 0.8][rng.random_range(0..3)])
                .collect();
            let mut entries = Vec::new();
            for i in 0..n {
                for j in i.saturating_sub(kd)..i {
                    if rng.random_bool(fill[i - j]) {
                        entries.push((i, j));
                    }
                }
            }
            let p = SymPattern::from_entries(n, entries.iter().copied());
            let v: Vec<f64> = (0..p.nnz()).map(|_| rng.random_range(-1.0..1.0)).collect();
            let m = DiagBand::from_pattern(&p, &v, n).unwrap();
            listed += m.scattered_len();
            let rand_vec = |rng: &mut StdRng| -> Vec<f64> {
                (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
            };
            let (u, w, a) = (rand_vec(&mut rng), rand_vec(&mut rng), rand_vec(&mut rng));
            let c = [4e6, -2e3, 0.25];
            let s: Vec<f64> = (0..n)
                .map(|i| c[0] * u[i] + c[1] * w[i] + c[2] * a[i])
                .collect();
            let mut y = vec![0.0; n];
            m.combined_matvec(c, [&u, &w, &a], &mut y);
            let mut y_ref = vec![0.0; n];
            p.sym_matvec(&v, &s, &mut y_ref);
            // Dense reference from the pattern.
            let mut dense = vec![0.0; n * n];
            for col in 0..n {
                for (k, &r) in p.col_range(col).zip(p.col_rows(col)) {
                    dense[r * n + col] = v[k];
                    dense[col * n + r] = v[k];
                }
            }
            let dense_row = |i: usize, x: &[f64]| -> (f64, f64) {
                let y = (0..n).map(|j| dense[i * n + j] * x[j]).sum();
                let scale = (0..n).map(|j| (dense[i * n + j] * x[j]).abs()).sum::<f64>();
                (y, scale)
            };
            let mut y1 = vec![0.0; n];
            m.matvec(&u, &mut y1);
            let mut y1_ref = vec![0.0; n];
            p.sym_matvec(&v, &u, &mut y1_ref);
            for i in 0..n {
                for (got, sparse, x) in [(y[i], y_ref[i], &s), (y1[i], y1_ref[i], &u)] {
                    let (yd, scale) = dense_row(i, x);
                    let tol = 1e-14 * scale;
                    assert!(
                        (got - yd).abs() <= tol && (got - sparse).abs() <= tol,
                        "case {case} (n {n}, kd {kd}) row {i}: {got} vs dense {yd}, sparse {sparse}"
                    );
                }
            }
        }
        assert!(
            listed > 100,
            "the sparse-diagonal list was exercised: {listed} entries"
        );
    }

    /// Rows formed in two parts split at a seam equal the whole product to the bit, and a row
    /// whose listed entry crosses a split is not a seam.
    #[test]
    fn rows_split_at_a_seam_reproduce_the_whole_product() {
        let mut rng = StdRng::seed_from_u64(5);
        let n = 3000;
        let mut entries: Vec<(usize, usize)> = (1..n).map(|i| (i, i - 1)).collect();
        entries.extend((3..n).map(|i| (i, i - 3)));
        // A sparsely filled offset 6: listed entries.
        entries.extend((6..n).step_by(97).map(|i| (i, i - 6)));
        let p = SymPattern::from_entries(n, entries.iter().copied());
        let v: Vec<f64> = (0..p.nnz()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let m = DiagBand::from_pattern(&p, &v, n).unwrap();
        assert!(m.scattered_len() > 10);
        assert!(!m.is_seam(1458) && !m.is_seam(1461), "(1461, 1455) crosses");
        let src: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let src = [&src[0][..], &src[1][..], &src[2][..]];
        let c = [3.0, -0.5, 1e-3];
        let mut whole = vec![0.0; n];
        m.combined_matvec(c, src, &mut whole);
        for target in [1, 700, 1458, 1500, 2999] {
            let s = m.seam_near(target);
            assert!(
                m.is_seam(s) && s.abs_diff(target) <= 6,
                "seam {s} near {target}"
            );
            let mut parts = vec![f64::NAN; n];
            let (lo, hi) = parts.split_at_mut(s);
            m.combined_matvec_rows(c, src, s..n, hi);
            m.combined_matvec_rows(c, src, 0..s, lo);
            for (i, (a, b)) in parts.iter().zip(&whole).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "split {s}, row {i}");
            }
        }
    }

    #[test]
    fn empty_diagonals_are_not_stored_and_wide_is_refused() {
        let n = 30;
        let p = SymPattern::from_entries(n, (3..n).map(|i| (i, i - 3)).chain([(10, 5)]));
        let mut v = vec![1.0; p.nnz()];
        // The (10, 5) entry is in the pattern but zero: offset 5 is not stored.
        v[p.find(10, 5).unwrap()] = 0.0;
        let m = DiagBand::from_pattern(&p, &v, n).unwrap();
        assert_eq!(m.offsets(), &[3]);
        let wide = SymPattern::from_entries(40, [(30, 2)]);
        assert!(matches!(
            DiagBand::from_pattern(&wide, &vec![1.0; wide.nnz()], 40),
            Err(BandError::TooWide {
                half_bandwidth: 28,
                ..
            })
        ));
    }
}
