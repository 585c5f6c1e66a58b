//! Small dense linear solves on caller-owned buffers (the capacitance system of the low-rank
//! contact/dropper correction; a few dozen unknowns at most).

/// Solves `A x = b` for a row-major `n × n` matrix `a` by Gaussian elimination with partial
/// pivoting, overwriting `b` with `x` and destroying `a`. Returns `false` if a pivot is zero.
pub fn solve_in_place(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    debug_assert!(a.len() >= n * n && b.len() >= n);
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
        }
        let piv = a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] / piv;
            if f != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= f * a[k * n + j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = b[k];
        for j in k + 1..n {
            s -= a[k * n + j] * b[j];
        }
        b[k] = s / a[k * n + k];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_system_needing_pivoting() {
        // [[0, 2, 1], [1, 1, 0], [3, 0, 1]] x = b with x = (1, -2, 3)
        let mut a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let mut b = vec![-1.0, -1.0, 6.0];
        assert!(solve_in_place(&mut a, 3, &mut b));
        for (x, e) in b.iter().zip([1.0, -2.0, 3.0]) {
            assert!((x - e).abs() < 1e-14);
        }
    }

    #[test]
    fn singular_is_reported() {
        let mut a = vec![1.0, 2.0, 2.0, 4.0];
        let mut b = vec![1.0, 2.0];
        assert!(!solve_in_place(&mut a, 2, &mut b));
    }
}
