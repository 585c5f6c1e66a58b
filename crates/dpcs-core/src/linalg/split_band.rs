//! The per-step band solve cut into four blocks solved side by side, one SIMD lane each, and
//! joined through a small interface system (a SPIKE-type partitioned solve).
//!
//! **Why.** A single `L D Lᵀ` band sweep is a chain: every row waits for the row before it (one
//! fused multiply-add latency per row forwards and again backwards), so it runs far below the
//! CPU's arithmetic throughput. Four independent chains of a quarter of the length, one per lane
//! of a 4-wide vector, cost about as much per row as one chain and finish in a quarter of the rows
//! (measured on the default model, 9 515 rows: 41.5 µs against 60 µs for one chain; the lanes are
//! then bound by the FMA throughput of a 128-bit-datapath CPU, and the gather, scatter and
//! interface corrections come on top).
//!
//! **Maths.** Cut the `n` rows into `P = LANES` consecutive blocks of `m` rows (the last padded
//! with identity rows) and write `A = D + R`, `D = diag(A₁, …, A_P)` the diagonal blocks and `R`
//! the coupling between neighbouring blocks. With half-bandwidth `k`, `R` is non-zero only on the
//! interface set `I`: the `k` rows on each side of each cut. From `(D + R) x = f`,
//! `x = g − D⁻¹ R x` with `g = D⁻¹ f`. Restricted to `I`, `(𝟙 + S R_II) x_I = g_I` with
//! `S = (D⁻¹)_II`; so `t = R_II x_I = H g_I` with the precomputed `H = R_II (𝟙 + S R_II)⁻¹`, and
//! `x = g − D⁻¹ E_I t`. The columns `D⁻¹ eᵢ` (`i ∈ I`) decay away from their cut like those of
//! `A⁻¹` (the private module `influence`) and are stored where they exceed `TRUNCATION` of their peak, so
//! the correction touches only a few hundred rows next to each cut.
//!
//! Per solve: gather `f` into the lane layout, the lane sweeps (`g`), `H g_I` (a `|I| × |I|`
//! product, `|I| = 2k(P − 1)`), scatter back, the corrections next to the cuts. `g` is the
//! single-chain solve of `D` to the bit (the lane of block `j` performs the same operations in the
//! same order).

#[cfg(target_arch = "x86_64")]
use crate::linalg::fma_kernel::Separate;
use crate::linalg::fma_kernel::{each_slot, Fused, MulAdd};

use crate::linalg::band::{half_bandwidth, BandError, BandLdl, BandSym, MAX_HALF_BANDWIDTH};
use crate::linalg::influence::TRUNCATION;
use crate::linalg::sparse_cholesky::SymPattern;
use std::ops::Range;

/// Blocks solved side by side (one 256-bit vector of `f64`).
pub const LANES: usize = 4;

/// One value per block, at the same row of each.
pub type Lanes = [f64; LANES];

/// Fewest rows per block worth the split (shorter systems keep the single chain).
const MIN_BLOCK_ROWS: usize = 256;

/// Most interface indices: `2k` per cut, `LANES − 1` cuts.
const MAX_INTERFACE: usize = 2 * MAX_HALF_BANDWIDTH * (LANES - 1);

/// The columns `D⁻¹ eᵢ` for the interface indices on one side of a cut.
#[derive(Debug, Clone)]
struct Side {
    /// Position of its first interface index in [`SplitLdl::interface`] (they are consecutive).
    first: usize,
    /// How many interface indices.
    count: usize,
    /// First row kept.
    lo: usize,
    /// `count` columns of `rows` values, column-major: row `lo + r` of column `c` at
    /// `c·rows + r`.
    vals: Vec<f64>,
}

impl Side {
    /// Rows kept.
    fn rows(&self) -> usize {
        self.vals.len() / self.count.max(1)
    }
}

/// The split factor of a symmetric positive definite band matrix (see the module docs).
#[derive(Debug, Clone)]
pub struct SplitLdl {
    n: usize,
    /// Rows per block (a multiple of `w`).
    m: usize,
    /// Kernel width of the rows of `L`.
    w: usize,
    /// Row `i`, slot `k` of every block: `L[jm + i, jm + i − w + k]` in lane `j` (`(m + w)·w`
    /// values: `w` zero rows at the end).
    l: Vec<Lanes>,
    /// `1/d` per row and lane (1 on the padding).
    dinv: Vec<Lanes>,
    /// Interface indices `I`, ascending.
    interface: Vec<usize>,
    /// `H`, `|I| × |I|` column-major.
    h: Vec<f64>,
    sides: Vec<Side>,
    /// `l` and `dinv` regrouped two lanes at a time for the two-thread step: group `g` holds
    /// blocks `2g` and `2g + 1`.
    pairs: [PairFactor; 2],
    /// Interface positions below this lie in blocks 0–1 (group 0), the others in blocks 2–3.
    interface_split: usize,
}

/// Two lanes of the split factor (see [`SplitLdl::pairs`]).
#[derive(Debug, Clone)]
struct PairFactor {
    l: Vec<Pair>,
    dinv: Vec<Pair>,
}

/// One value per block of a group, at the same row of each.
pub(crate) type Pair = [f64; 2];

impl SplitLdl {
    /// Splits and factorises the symmetric matrix `values` on `pattern` (lower triangle).
    /// `Ok(None)` if the system is too short for the split to pay (fewer than
    /// `LANES · 256` rows) or its interface system is singular to working precision; the single
    /// chain ([`BandLdl`]) is then the solve.
    pub fn new(pattern: &SymPattern, values: &[f64]) -> Result<Option<Self>, BandError> {
        let n = pattern.n();
        if n < LANES * MIN_BLOCK_ROWS {
            return Ok(None);
        }
        let mut a = BandSym::from_pattern(pattern, values, n)?;
        let w = a.width();
        let kd = half_bandwidth(pattern);
        let m = n.div_ceil(LANES).div_ceil(w) * w;
        if m < MIN_BLOCK_ROWS || (LANES - 1) * m >= n {
            return Ok(None);
        }
        let coupling = a.split_coupling(m);
        let blocks = BandLdl::from_band(a, kd)?;
        let (bl, bd) = blocks.rows();
        // W zero rows past the end: the forward sweep's pushes below the last row land there.
        let mut l = vec![[0.0; LANES]; (m + w) * w];
        let mut dinv = vec![[1.0; LANES]; m];
        for j in 0..LANES {
            for i in 0..m.min(n - j * m) {
                let r = j * m + i;
                dinv[i][j] = bd[r];
                for k in 0..w {
                    l[i * w + k][j] = bl[r * w + k];
                }
            }
        }

        let mut interface = Vec::with_capacity(MAX_INTERFACE);
        let mut spans = Vec::new();
        for cut in (1..LANES).map(|j| j * m) {
            for range in [cut - kd..cut, cut..(cut + kd).min(n)] {
                spans.push((interface.len(), range.len()));
                interface.extend(range);
            }
        }
        let ni = interface.len();
        let mut s = nalgebra::DMatrix::<f64>::zeros(ni, ni);
        let mut col = vec![0.0; n];
        let mut sides = Vec::with_capacity(spans.len());
        for &(first, count) in &spans {
            let mut cols = Vec::with_capacity(count);
            let (mut lo, mut hi) = (n, 0);
            for b in first..first + count {
                col.fill(0.0);
                col[interface[b]] = 1.0;
                blocks.solve_in_place(&mut col);
                for (a, &i) in interface.iter().enumerate() {
                    s[(a, b)] = col[i];
                }
                let peak = col.iter().fold(0.0f64, |p, v| p.max(v.abs()));
                let keep = |v: &f64| v.abs() > TRUNCATION * peak;
                if let (Some(a), Some(b)) = (col.iter().position(keep), col.iter().rposition(keep))
                {
                    lo = lo.min(a);
                    hi = hi.max(b + 1);
                }
                cols.push(col.clone());
            }
            let (lo, rows) = if lo < hi { (lo, hi - lo) } else { (0, 0) };
            let mut vals = Vec::with_capacity(rows * count);
            for full in &cols {
                vals.extend_from_slice(&full[lo..lo + rows]);
            }
            sides.push(Side {
                first,
                count,
                lo,
                vals,
            });
        }

        // R_II from the coupling entries (each within k of a cut, so both indices are in I).
        let mut r_ii = nalgebra::DMatrix::<f64>::zeros(ni, ni);
        for &(r, c, v) in &coupling {
            let (Ok(a), Ok(b)) = (interface.binary_search(&r), interface.binary_search(&c)) else {
                unreachable!("coupling entry ({r}, {c}) lies within the half-bandwidth of a cut")
            };
            r_ii[(a, b)] = v;
            r_ii[(b, a)] = v;
        }
        let z = nalgebra::DMatrix::<f64>::identity(ni, ni) + &s * &r_ii;
        let Some(z_inv) = z.try_inverse() else {
            return Ok(None);
        };
        let h_mat = r_ii * z_inv;
        let h = h_mat.as_slice().to_vec(); // nalgebra stores column-major
        let pairs = [0, 1].map(|g| PairFactor {
            l: l.iter().map(|r| [r[2 * g], r[2 * g + 1]]).collect(),
            dinv: dinv.iter().map(|r| [r[2 * g], r[2 * g + 1]]).collect(),
        });
        let interface_split = interface.partition_point(|&i| i < 2 * m);
        // Every side's columns live in one block (D is block diagonal), so in one group.
        for side in &sides {
            let group = usize::from(side.first >= interface_split);
            let (lo, hi) = (side.lo, side.lo + side.rows());
            assert!(
                side.rows() == 0 || (lo >= 2 * m * group && hi <= (2 * m * (group + 1)).min(n)),
                "interface columns {lo}..{hi} cross the group boundary {}",
                2 * m
            );
        }
        Ok(Some(Self {
            n,
            m,
            w,
            l,
            dinv,
            interface,
            h,
            sides,
            pairs,
            interface_split,
        }))
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Rows per block: the length of the lane buffer [`SplitLdl::solve_in_place`] takes.
    pub fn block_rows(&self) -> usize {
        self.m
    }

    /// Rows the interface corrections touch (all cuts, both sides).
    pub fn correction_rows(&self) -> usize {
        self.sides.iter().map(Side::rows).sum()
    }

    /// First row of group 1 in the two-thread solve (blocks 2–3 start here).
    pub(crate) fn group_start(&self) -> usize {
        2 * self.m
    }

    /// Interface values per group: `(group 0, group 1)`.
    pub(crate) fn interface_counts(&self) -> (usize, usize) {
        (self.group_interface(0).len(), self.group_interface(1).len())
    }

    /// Positions in the interface list of group `g`'s interface indices.
    fn group_interface(&self, g: usize) -> Range<usize> {
        if g == 0 {
            0..self.interface_split
        } else {
            self.interface_split..self.interface.len()
        }
    }

    /// First half of the two-thread solve, for group `g` on its rows `x` (`x[..2m]` for group 0,
    /// `x[2m..]` for group 1): the block solves `g = D⁻¹ f` of its two blocks in place (the same
    /// operations as [`SplitLdl::solve_in_place`]), and its interface values `g_I` into `g_i`
    /// ([`SplitLdl::interface_counts`] long). `buf` is [`SplitLdl::block_rows`] long.
    pub(crate) fn pair_solve(&self, g: usize, x: &mut [f64], buf: &mut [Pair], g_i: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                unsafe { self.pair_solve_avx2_fma(g, x, buf, g_i) };
            } else {
                self.pair_solve_with::<Separate>(g, x, buf, g_i);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.pair_solve_with::<Fused>(g, x, buf, g_i);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn pair_solve_avx2_fma(&self, g: usize, x: &mut [f64], buf: &mut [Pair], g_i: &mut [f64]) {
        self.pair_solve_with::<Fused>(g, x, buf, g_i);
    }

    #[inline(always)]
    fn pair_solve_with<M: MulAdd>(
        &self,
        g: usize,
        x: &mut [f64],
        buf: &mut [Pair],
        g_i: &mut [f64],
    ) {
        let m = self.m;
        let base = 2 * m * g;
        assert!(g < 2 && x.len() == (self.n - base).min(2 * m) && buf.len() == m);
        let (xa, xb) = x.split_at_mut(m);
        let tail = xb.len();
        for (i, b) in buf.iter_mut().enumerate() {
            *b = [xa[i], if i < tail { xb[i] } else { 0.0 }];
        }
        let pf = &self.pairs[g];
        sweep_width::<M, 2>(self.w, &pf.l, &pf.dinv, buf);
        let range = self.group_interface(g);
        assert!(g_i.len() == range.len());
        for (gv, &i) in g_i.iter_mut().zip(&self.interface[range]) {
            let r = i - base;
            *gv = buf[r % m][r / m];
        }
        for (i, b) in buf.iter().enumerate() {
            xa[i] = b[0];
            if i < tail {
                xb[i] = b[1];
            }
        }
    }

    /// Second half of the two-thread solve, for group `g` on its rows `x`: `t = H g_I` on the
    /// group's interface rows (`g_i` all of `g_I`, group 0's values first) and the corrections
    /// `x −= D⁻¹ E_I t` of its blocks, in the order of [`SplitLdl::solve_in_place`].
    pub(crate) fn pair_correct(&self, g: usize, x: &mut [f64], g_i: &[f64]) {
        let base = 2 * self.m * g;
        assert!(g < 2 && x.len() == (self.n - base).min(2 * self.m));
        assert!(g_i.len() == self.interface.len());
        self.correct(x, base, self.group_interface(g), g_i);
    }

    /// Overwrites `x` (length `n`) with `A⁻¹ x`, using `buf` ([`SplitLdl::block_rows`] long) for
    /// the lane layout; allocation-free.
    pub fn solve_in_place(&self, x: &mut [f64], buf: &mut [Lanes]) {
        assert!(x.len() == self.n && buf.len() == self.m);
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                unsafe { self.solve_avx2_fma(x, buf) };
            } else {
                self.solve::<Separate>(x, buf);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.solve::<Fused>(x, buf);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn solve_avx2_fma(&self, x: &mut [f64], buf: &mut [Lanes]) {
        self.solve::<Fused>(x, buf);
    }

    /// The solve; outside the sweeps the arithmetic is written out (no `mul_add`), so the
    /// vectorised and plain builds round alike there.
    #[inline(always)]
    fn solve<M: MulAdd>(&self, x: &mut [f64], buf: &mut [Lanes]) {
        // The gather and scatter below are written out for four blocks.
        const { assert!(LANES == 4) };
        let (n, m) = (self.n, self.m);
        let tail = n - (LANES - 1) * m; // real rows of the last block
        {
            let (x0, r) = x.split_at(m);
            let (x1, r) = r.split_at(m);
            let (x2, x3) = r.split_at(m);
            let (head, pad) = buf.split_at_mut(tail);
            for ((((b, &a0), &a1), &a2), &a3) in head.iter_mut().zip(x0).zip(x1).zip(x2).zip(x3) {
                *b = [a0, a1, a2, a3];
            }
            for (((b, &a0), &a1), &a2) in pad
                .iter_mut()
                .zip(&x0[tail..])
                .zip(&x1[tail..])
                .zip(&x2[tail..])
            {
                *b = [a0, a1, a2, 0.0];
            }
        }
        sweep_width::<M, LANES>(self.w, &self.l, &self.dinv, buf);
        let ni = self.interface.len();
        let mut g_i = [0.0; MAX_INTERFACE];
        for (gv, &i) in g_i.iter_mut().zip(&self.interface) {
            *gv = buf[i % m][i / m];
        }
        {
            let (x0, r) = x.split_at_mut(m);
            let (x1, r) = r.split_at_mut(m);
            let (x2, x3) = r.split_at_mut(m);
            let (head, pad) = buf.split_at(tail);
            let (x0h, x0p) = x0.split_at_mut(tail);
            let (x1h, x1p) = x1.split_at_mut(tail);
            let (x2h, x2p) = x2.split_at_mut(tail);
            for (((b, a0), a1), (a2, a3)) in head
                .iter()
                .zip(x0h)
                .zip(x1h)
                .zip(x2h.iter_mut().zip(x3.iter_mut()))
            {
                [*a0, *a1, *a2, *a3] = *b;
            }
            for (((b, a0), a1), a2) in pad.iter().zip(x0p).zip(x1p).zip(x2p) {
                [*a0, *a1, *a2] = [b[0], b[1], b[2]];
            }
        }
        self.correct(x, 0, 0..ni, &g_i[..ni]);
    }

    /// `t = H g_I` on the interface rows `range` and the corrections `x −= D⁻¹ E_I t` of the
    /// sides whose interface indices lie in `range`; `x` holds rows `base..` of the system.
    fn correct(&self, x: &mut [f64], base: usize, range: Range<usize>, g_i: &[f64]) {
        let ni = self.interface.len();
        // By columns of H (independent lanes of t, no reduction chain).
        let mut t = [0.0; MAX_INTERFACE];
        let t = &mut t[range.clone()];
        for (&gv, h_col) in g_i.iter().zip(self.h.chunks_exact(ni)) {
            for (ta, &h) in t.iter_mut().zip(&h_col[range.clone()]) {
                *ta += h * gv;
            }
        }
        // On the kept windows, column by column (contiguous axpys).
        for side in self.sides.iter().filter(|s| range.contains(&s.first)) {
            let rows = side.rows();
            if rows == 0 {
                continue;
            }
            let window = &mut x[side.lo - base..side.lo - base + rows];
            let tc = &t[side.first - range.start..];
            for (col, &tc) in side.vals.chunks_exact(rows).zip(tc) {
                for (xi, &v) in window.iter_mut().zip(col) {
                    *xi -= v * tc;
                }
            }
        }
    }
}

/// [`sweep`] with the kernel width `w` of the factor (4, 8, 12 or 16).
#[inline(always)]
fn sweep_width<M: MulAdd, const G: usize>(
    w: usize,
    l: &[[f64; G]],
    dinv: &[[f64; G]],
    x: &mut [[f64; G]],
) {
    match w {
        4 => sweep::<M, 4, G>(l, dinv, x),
        8 => sweep::<M, 8, G>(l, dinv, x),
        12 => sweep::<M, 12, G>(l, dinv, x),
        _ => sweep::<M, 16, G>(l, dinv, x),
    }
}

/// `c − a·b` per lane.
#[inline(always)]
fn fnma<M: MulAdd, const G: usize>(a: [f64; G], b: [f64; G], c: [f64; G]) -> [f64; G] {
    std::array::from_fn(|j| M::mul_add(-a[j], b[j], c[j]))
}

/// Forward `L y = b` then backward `Lᵀ x = D⁻¹ y` on every lane at once, with the register
/// windows of [`crate::linalg::band`]'s single-chain kernel (same operations in the same order per lane).
/// `x.len()` is a multiple of `W`. `G` lanes: all four blocks, or two of them (one thread's half
/// of the two-thread step); each lane's operations are the same either way.
#[inline(always)]
fn sweep<M: MulAdd, const W: usize, const G: usize>(
    l: &[[f64; G]],
    dinv: &[[f64; G]],
    x: &mut [[f64; G]],
) {
    let m = x.len();
    let (rows, _) = l.as_chunks::<W>();
    assert!(rows.len() == m + W && dinv.len() == m && m.is_multiple_of(W) && m >= W);
    // Forward in axpy form: y_j is final once the W rows above have been pushed into its slot,
    // and is then pushed into the W rows below it (row j + k holds column j at slot W − k), so
    // only one FMA per row lies on the chain. (The dot form's W-long chain per row was 2× slower
    // with four lanes.) Each row still receives its terms oldest first, as in the dot form of
    // the single chain, so the results are the same to the bit.
    let mut acc: [[f64; G]; W] = std::array::from_fn(|s| x[s]);
    macro_rules! forward_row {
        ($j:expr, $t:expr) => {{
            let (j, t) = ($j, $t);
            let yj = acc[t];
            // SAFETY: j < m = x.len() and j + W < rows.len() = m + W (asserted above).
            unsafe { *x.get_unchecked_mut(j) = yj };
            for k in 1..W {
                let slot = (t + k) % W;
                let below = unsafe { rows.get_unchecked(j + k) };
                acc[slot] = fnma::<M, G>(below[W - k], yj, acc[slot]);
            }
            // Slot t now takes row j + W (zero rows past the end).
            let entering = if j + W < m {
                unsafe { *x.get_unchecked(j + W) }
            } else {
                [0.0; G]
            };
            let below = unsafe { rows.get_unchecked(j + W) };
            acc[t] = fnma::<M, G>(below[0], yj, entering);
        }};
    }
    let mut base = 0;
    while base < m {
        each_slot!(forward_row, base);
        base += W;
    }
    let seed =
        |x: &[[f64; G]], i: usize| -> [f64; G] { std::array::from_fn(|j| x[i][j] * dinv[i][j]) };
    // Slot s of the last block is row m − W + s (m is a multiple of W); built with constant
    // slot indices so that the window stays in registers (a runtime-indexed store here put the
    // whole window on the stack: measured 2× slower).
    let mut acc: [[f64; G]; W] = std::array::from_fn(|s| seed(x, m - W + s));
    macro_rules! backward_row {
        ($i:expr, $t:expr) => {{
            let (i, t) = ($i, $t);
            // SAFETY: as in the forward sweep.
            let row = unsafe { rows.get_unchecked(i) };
            let xi = acc[t];
            unsafe { *x.get_unchecked_mut(i) = xi };
            for k in 1..W {
                let slot = (t + k) % W;
                acc[slot] = fnma::<M, G>(row[k], xi, acc[slot]);
            }
            // Slot t now holds index i − W.
            let entering = if i >= W { seed(x, i - W) } else { [0.0; G] };
            acc[t] = fnma::<M, G>(row[0], xi, entering);
        }};
    }
    let mut base = m;
    while base >= W {
        base -= W;
        each_slot!(rev backward_row, base);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::band::tests::{dense_solve, random_spd, rel_diff};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// Property: on random banded SPD matrices long enough to split (n 1 024–6 000, half-bandwidth
    /// 1–16), the split solve agrees with the single-chain band solve and a dense LU solve to
    /// rounding; shorter ones are not split.
    #[test]
    fn split_solve_matches_single_chain_and_dense_on_random_spd() {
        let mut rng = StdRng::seed_from_u64(21);
        let mut worst: f64 = 0.0;
        for case in 0..24 {
            let n = rng.random_range(4 * MIN_BLOCK_ROWS..6000);
            let kd = rng.random_range(1..=MAX_HALF_BANDWIDTH);
            let (p, v) = random_spd(&mut rng, n, kd);
            let Some(split) = SplitLdl::new(&p, &v).unwrap() else {
                panic!("case {case}: n {n} was not split")
            };
            let chain = BandLdl::new(&p, &v).unwrap();
            let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut x = b.clone();
            let mut buf = vec![[0.0; LANES]; split.block_rows()];
            split.solve_in_place(&mut x, &mut buf);
            let mut xc = b.clone();
            chain.solve_in_place(&mut xc);
            let d_chain = rel_diff(&x, &xc);
            worst = worst.max(d_chain);
            assert!(d_chain < 1e-12, "case {case} (n {n}, kd {kd}): {d_chain:e}");
            if n < 1600 {
                let d_dense = rel_diff(&x, &dense_solve(&p, &v, &b));
                assert!(
                    d_dense < 1e-11,
                    "case {case} (n {n}, kd {kd}): dense {d_dense:e}"
                );
            }
        }
        println!("worst relative difference to the single chain {worst:e}");
        let (p, v) = random_spd(&mut rng, 4 * MIN_BLOCK_ROWS - 1, 8);
        assert!(SplitLdl::new(&p, &v).unwrap().is_none());
    }

    /// The two-thread halves (each group's block solves, then its corrections) give the
    /// four-lane solve to the bit, half-bandwidths 1–16, lengths not a multiple of the blocks.
    #[test]
    fn pair_halves_reproduce_the_four_lane_solve_bit_for_bit() {
        let mut rng = StdRng::seed_from_u64(8);
        for case in 0..12 {
            let n = rng.random_range(4 * MIN_BLOCK_ROWS..7000);
            let kd = rng.random_range(1..=MAX_HALF_BANDWIDTH);
            let (p, v) = random_spd(&mut rng, n, kd);
            let split = SplitLdl::new(&p, &v).unwrap().unwrap();
            let m = split.block_rows();
            let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut whole = b.clone();
            split.solve_in_place(&mut whole, &mut vec![[0.0; LANES]; m]);
            let mut x = b.clone();
            let (n0, n1) = split.interface_counts();
            let mut g_i = vec![f64::NAN; n0 + n1];
            let (x0, x1) = x.split_at_mut(split.group_start());
            let (g0, g1) = g_i.split_at_mut(n0);
            split.pair_solve(1, x1, &mut vec![[0.0; 2]; m], g1);
            split.pair_solve(0, x0, &mut vec![[0.0; 2]; m], g0);
            split.pair_correct(1, x1, &g_i);
            split.pair_correct(0, x0, &g_i);
            for (r, (a, b)) in x.iter().zip(&whole).enumerate() {
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "case {case} (n {n}, kd {kd}) row {r}"
                );
            }
        }
    }

    /// The lanes reproduce the single-chain solve of the block diagonal part to the bit, and the
    /// interface corrections touch only rows next to the cuts when the inverse decays.
    #[test]
    fn lanes_are_the_block_solves_and_corrections_stay_near_the_cuts() {
        let mut rng = StdRng::seed_from_u64(3);
        let n = 9000;
        let (p, v) = random_spd(&mut rng, n, 8);
        let split = SplitLdl::new(&p, &v).unwrap().unwrap();
        let m = split.block_rows();
        let mut a = BandSym::from_pattern(&p, &v, n).unwrap();
        a.split_coupling(m);
        let blocks = BandLdl::from_band(a, 8).unwrap();
        let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut g = b.clone();
        blocks.solve_in_place(&mut g);
        let mut buf: Vec<Lanes> = (0..m)
            .map(|i| std::array::from_fn(|j| b.get(j * m + i).copied().unwrap_or(0.0)))
            .collect();
        // Fused is the exact fma on every target (a library call without FMA instructions), as
        // the single chain uses on FMA CPUs.
        sweep::<Fused, 8, LANES>(&split.l, &split.dinv, &mut buf);
        for (r, &gr) in g.iter().enumerate() {
            assert_eq!(buf[r % m][r / m].to_bits(), gr.to_bits(), "row {r}");
        }
        let touched = split.correction_rows();
        assert!(
            touched > 0 && touched < n / 4,
            "corrections touch {touched} of {n} rows"
        );
    }
}
