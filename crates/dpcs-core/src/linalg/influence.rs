//! Influence columns `W = A⁻¹ v` of the low-rank terms, stored on at most two index ranges.
//!
//! The effective matrix is block diagonal between the catenary and the pantographs (contacts
//! couple them only through the rank-one terms), and its inverse decays geometrically along the
//! catenary away from the load: on the default model by 1e-10 within about 5 m and below 1e-18
//! within 10–20 m. A column is therefore kept on a catenary window, cut where it has fallen below
//! [`TRUNCATION`] of its largest entry (measured per column, or with a radius measured at build
//! for the contact columns formed in the step), and on the few DOFs of one pantograph. A
//! pantograph column `A⁻¹ e_h` has only that pantograph's stages (three for the SSS400+).

/// Relative size below which a column's entries are dropped (`ε/16`: below rounding of `q`).
pub const TRUNCATION: f64 = f64::EPSILON / 16.0;

/// A column that is zero outside `[cat_start, cat_start + cat_len)` and
/// `[pan_start, pan_start + pan_len)`; values are stored catenary part first.
#[derive(Debug, Clone, Default)]
pub(crate) struct Influence {
    pub cat_start: usize,
    pub cat_len: usize,
    pub pan_start: usize,
    pub pan_len: usize,
    pub vals: Vec<f64>,
}

impl Influence {
    /// An empty column with room for `capacity` values (so filling it does not allocate).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            vals: Vec::with_capacity(capacity),
            ..Self::default()
        }
    }

    /// The column `full` (length `n`) cut to the catenary window `[0, n_cat)` where
    /// `|x| > TRUNCATION · max|x|`, plus its pantograph part `[pan.0, pan.0 + pan.1)` kept whole.
    pub fn truncated(full: &[f64], n_cat: usize, pan: (usize, usize)) -> Self {
        let cat = &full[..n_cat];
        let peak = cat.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let keep = |v: &f64| v.abs() > TRUNCATION * peak;
        let (cat_start, cat_len) = match (cat.iter().position(keep), cat.iter().rposition(keep)) {
            (Some(a), Some(b)) => (a, b + 1 - a),
            _ => (0, 0),
        };
        let mut vals = Vec::with_capacity(cat_len + pan.1);
        vals.extend_from_slice(&cat[cat_start..cat_start + cat_len]);
        vals.extend_from_slice(&full[pan.0..pan.0 + pan.1]);
        Self {
            cat_start,
            cat_len,
            pan_start: pan.0,
            pan_len: pan.1,
            vals,
        }
    }

    /// Entry `i` (0 outside the stored ranges).
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        let c = i.wrapping_sub(self.cat_start);
        if c < self.cat_len {
            return self.vals[c];
        }
        let p = i.wrapping_sub(self.pan_start);
        if p < self.pan_len {
            self.vals[self.cat_len + p]
        } else {
            0.0
        }
    }

    /// `x += a · W`.
    #[inline]
    pub fn axpy(&self, a: f64, x: &mut [f64]) {
        let (cat, pan) = self.vals.split_at(self.cat_len);
        for (xi, w) in x[self.cat_start..self.cat_start + self.cat_len]
            .iter_mut()
            .zip(cat)
        {
            *xi += a * w;
        }
        for (xi, w) in x[self.pan_start..self.pan_start + self.pan_len]
            .iter_mut()
            .zip(pan)
        {
            *xi += a * w;
        }
    }

    /// Stored values.
    pub fn len(&self) -> usize {
        self.cat_len + self.pan_len
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncation_keeps_what_matters_and_get_reads_both_parts() {
        // A decaying column on 20 catenary DOFs and 3 pantograph DOFs.
        let mut full = vec![0.0; 23];
        for i in 0..20 {
            full[i] = 10f64.powi(-((i as i32 - 8).abs() * 3));
        }
        full[20] = 0.5;
        full[22] = -0.25;
        let w = Influence::truncated(&full, 20, (20, 3));
        // 1e-18 relative is dropped (ε/16 ≈ 1.4e-17), 1e-15 kept.
        assert_eq!((w.cat_start, w.cat_len), (3, 11));
        for i in 0..23 {
            let expect = if (3..14).contains(&i) || i >= 20 {
                full[i]
            } else {
                0.0
            };
            assert_eq!(w.get(i), expect, "entry {i}");
        }
        let mut x = vec![1.0; 23];
        w.axpy(2.0, &mut x);
        assert_eq!(x[8], 3.0);
        assert_eq!(x[22], 0.5);
        assert_eq!(x[0], 1.0);
        assert_eq!(w.len(), 14);
    }
}
