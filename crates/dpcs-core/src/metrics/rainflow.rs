//! Rainflow cycle counting (ASTM E1049-85, §5.4.4) of a load history, for fatigue: the cycles'
//! ranges and means, full cycles counted 1 and the residue's half cycles ½.
//!
//! The history is first reduced to its reversals (turning points; plateaus and the points
//! between reversals carry no cycle). Reversals go on a stack; whenever the last range `X`
//! (between the two newest points) is at least the previous one `Y`, `Y` is a cycle: a half
//! cycle when it contains the starting point `S` (the stack's bottom, first the history's
//! first point; `S` is dropped and the next point becomes `S`), else a full cycle (its two
//! points removed). What stays on the stack at the end counts as half cycles.
//!
//! ```
//! use dpcs_core::metrics::rainflow;
//! // ASTM E1049-85 Fig. 6: ranges 3 (½), 4 (1½), 6 (½), 8 (1), 9 (½).
//! let cycles = rainflow(&[-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]).unwrap();
//! let total: f64 = cycles.iter().map(|c| c.count).sum();
//! assert_eq!(total, 4.0);
//! ```

use serde::{Deserialize, Serialize};

use super::error::{require_samples, MetricsError};
use crate::error::ConfigError;

/// One counted cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cycle {
    /// Range: peak minus valley (unit of the history).
    pub range: f64,
    /// Mean of peak and valley.
    pub mean: f64,
    /// 1 for a full cycle, ½ for a half cycle.
    pub count: f64,
}

/// The reversals of `x`: its first and last samples and every sample where the direction
/// changes (a plateau counts once).
fn reversals(x: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(x.len().min(1024));
    for &v in x {
        match out.len() {
            0 => out.push(v),
            1 => {
                if v != out[0] {
                    out.push(v);
                }
            }
            n => {
                let (a, b) = (out[n - 2], out[n - 1]);
                if v == b {
                    continue;
                }
                // Still going the same way: the last point was not a reversal.
                if (b - a) * (v - b) > 0.0 {
                    out[n - 1] = v;
                } else {
                    out.push(v);
                }
            }
        }
    }
    out
}

/// The rainflow cycles of the load history `x`, in the order they close (the residue's half
/// cycles last, oldest first).
///
/// Errors: `x` empty or non-finite (`x[i]`).
pub fn rainflow(x: &[f64]) -> Result<Vec<Cycle>, MetricsError> {
    require_samples("x", x, 1)?;
    let cycle = |a: f64, b: f64, count: f64| Cycle {
        range: (a - b).abs(),
        mean: 0.5 * (a + b),
        count,
    };
    let mut cycles = Vec::new();
    // The stack's bottom is always the current starting point S (step 5 moves S up).
    let mut stack: Vec<f64> = Vec::new();
    for r in reversals(x) {
        stack.push(r);
        while stack.len() >= 3 {
            let n = stack.len();
            let x_range = (stack[n - 1] - stack[n - 2]).abs();
            let y_range = (stack[n - 2] - stack[n - 3]).abs();
            if x_range < y_range {
                break;
            }
            if n == 3 {
                // Y contains S: half a cycle, and S moves to Y's second point.
                cycles.push(cycle(stack[0], stack[1], 0.5));
                stack.remove(0);
            } else {
                cycles.push(cycle(stack[n - 3], stack[n - 2], 1.0));
                stack.drain(n - 3..n - 1);
            }
        }
    }
    for w in stack.windows(2) {
        cycles.push(cycle(w[0], w[1], 0.5));
    }
    Ok(cycles)
}

/// Cycle counts per range bin: `counts[k]` holds the cycles with `range` in
/// `[k·bin_width, (k + 1)·bin_width)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RangeHistogram {
    /// Bin width (unit of the history).
    pub bin_width: f64,
    /// Counts per bin (full cycles 1, half cycles ½), up to the bin of the largest range.
    pub counts: Vec<f64>,
}

impl RangeHistogram {
    /// Bins `cycles` by range. Errors: `bin_width` not finite and > 0.
    pub fn of(cycles: &[Cycle], bin_width: f64) -> Result<Self, MetricsError> {
        if !(bin_width.is_finite() && bin_width > 0.0) {
            return Err(ConfigError::invalid(
                "bin_width",
                format!("{bin_width} must be finite and > 0"),
            )
            .into());
        }
        let mut counts: Vec<f64> = Vec::new();
        for c in cycles {
            // Ranges are finite (from finite samples), so the bin index is too.
            let k = (c.range / bin_width).floor() as usize;
            if counts.len() <= k {
                counts.resize(k + 1, 0.0);
            }
            counts[k] += c.count;
        }
        Ok(Self { bin_width, counts })
    }
}

/// The damage-equivalent range of `cycles` for an S–N curve of slope `m` (Basquin,
/// `N·Sᵐ = const`, Palmgren–Miner summation): the constant range that does the same damage in
/// `n_equivalent` cycles, `(Σ nᵢ Sᵢᵐ / n_equivalent)^(1/m)`.
///
/// Errors: `m` or `n_equivalent` not finite and > 0.
pub fn damage_equivalent_range(
    cycles: &[Cycle],
    m: f64,
    n_equivalent: f64,
) -> Result<f64, MetricsError> {
    for (field, v) in [("m", m), ("n_equivalent", n_equivalent)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ConfigError::invalid(field, format!("{v} must be finite and > 0")).into());
        }
    }
    let damage: f64 = cycles.iter().map(|c| c.count * c.range.powf(m)).sum();
    Ok((damage / n_equivalent).powf(1.0 / m))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts per integer range of the cycles.
    fn by_range(cycles: &[Cycle]) -> Vec<(i64, f64)> {
        let mut out: Vec<(i64, f64)> = Vec::new();
        for c in cycles {
            let r = c.range.round() as i64;
            assert!((c.range - r as f64).abs() < 1e-12);
            match out.iter_mut().find(|(k, _)| *k == r) {
                Some(e) => e.1 += c.count,
                None => out.push((r, c.count)),
            }
        }
        out.sort_by_key(|e| e.0);
        out
    }

    /// ASTM E1049-85 Fig. 6 and its table of counts (ranges 3: ½, 4: 1½, 6: ½, 8: 1, 9: ½).
    #[test]
    fn astm_e1049_example() {
        let x = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];
        let c = rainflow(&x).unwrap();
        assert_eq!(
            by_range(&c),
            vec![(3, 0.5), (4, 1.5), (6, 0.5), (8, 1.0), (9, 0.5)]
        );
        // The one full cycle is −1 → 3 (range 4, mean 1); the first closed cycle is the half
        // cycle −2 → 1.
        let full: Vec<&Cycle> = c.iter().filter(|c| c.count == 1.0).collect();
        assert_eq!(full.len(), 1);
        assert_eq!((full[0].range, full[0].mean), (4.0, 1.0));
        assert_eq!((c[0].range, c[0].mean, c[0].count), (3.0, -0.5, 0.5));
    }

    /// Points between reversals and plateaus change nothing.
    #[test]
    fn intermediate_points_and_plateaus_carry_no_cycle() {
        let dense = [
            -2.0, -0.5, 1.0, 1.0, -3.0, 0.0, 5.0, 5.0, 5.0, -1.0, 3.0, 2.0, -4.0, 4.0, -2.0,
        ];
        let sparse = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];
        assert_eq!(rainflow(&dense).unwrap(), rainflow(&sparse).unwrap());
        assert!(rainflow(&[7.0, 7.0, 7.0]).unwrap().is_empty());
        assert!(rainflow(&[1.0]).unwrap().is_empty());
    }

    /// N periods of a sine of amplitude A about 10, from and back to its mean: every cycle
    /// touches the moving starting point, so all are half cycles — 2N − 1 of range 2A about the
    /// mean, and the first rise and the last fall (range A) — N + ½ cycles in all.
    #[test]
    fn a_sine_gives_its_periods_at_twice_its_amplitude() {
        let (n, a, per) = (20usize, 3.0, 64usize);
        let x: Vec<f64> = (0..=n * per)
            .map(|k| 10.0 + a * (2.0 * std::f64::consts::PI * k as f64 / per as f64).sin())
            .collect();
        let c = rainflow(&x).unwrap();
        assert!(c.iter().all(|c| c.count == 0.5));
        let big: Vec<&Cycle> = c.iter().filter(|c| c.range > 1.5 * a).collect();
        assert_eq!(big.len(), 2 * n - 1);
        for f in big {
            assert!((f.range - 2.0 * a).abs() < 1e-12 && (f.mean - 10.0).abs() < 1e-12);
        }
        let small: Vec<f64> = c
            .iter()
            .filter(|c| c.range < 1.5 * a)
            .map(|c| c.range)
            .collect();
        assert_eq!(small.len(), 2);
        assert!(small.iter().all(|r| (r - a).abs() < 1e-12), "{small:?}");
    }

    #[test]
    fn histogram_and_equivalent_range() {
        let c = rainflow(&[-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]).unwrap();
        let h = RangeHistogram::of(&c, 2.0).unwrap();
        // Bins [0,2) [2,4) [4,6) [6,8) [8,10): 0, ½ (3), 1½ (4), ½ (6), 1 + ½ (8, 9).
        assert_eq!(h.counts, vec![0.0, 0.5, 1.5, 0.5, 1.5]);
        // m = 1: the count-weighted mean range times the count ratio.
        let sum: f64 = c.iter().map(|c| c.count * c.range).sum();
        let eq = damage_equivalent_range(&c, 1.0, 4.0).unwrap();
        assert!((eq - sum / 4.0).abs() < 1e-12);
        // A single range repeated: its own range at its own count, for any m.
        let same = [Cycle {
            range: 5.0,
            mean: 0.0,
            count: 10.0,
        }];
        assert!((damage_equivalent_range(&same, 5.0, 10.0).unwrap() - 5.0).abs() < 1e-12);
        assert!(RangeHistogram::of(&c, 0.0).is_err());
        assert!(damage_equivalent_range(&c, f64::NAN, 1.0)
            .unwrap_err()
            .to_string()
            .contains('m'));
        assert!(rainflow(&[1.0, f64::INFINITY])
            .unwrap_err()
            .to_string()
            .contains("x[1]"));
    }
}
