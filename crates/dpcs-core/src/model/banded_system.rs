//! The model data of the banded step: the band `L D Lᵀ` of the effective matrix, the mass
//! matrix by diagonals, the folding coefficients and the truncated influence columns, built once
//! per model (the step itself is [`crate::step::banded_step`]).

use crate::linalg::band::{BandError, BandLdl};
use crate::linalg::diag_band::DiagBand;
use crate::linalg::influence::{Influence, TRUNCATION};
use crate::linalg::sparse_cholesky::SymPattern;
use crate::linalg::split_band::{Lanes, SplitLdl};
use crate::model::dropper::DropperVec;

/// Model data of the banded step (built when the effective matrix is narrow).
#[derive(Debug)]
pub(crate) struct BandedData {
    /// `L D Lᵀ` of the effective matrix (all droppers taut, no contact).
    pub factor: BandLdl,
    /// The same matrix split into blocks solved side by side: the step's full solve (`None` on
    /// systems too short to split; the single chain `factor` then).
    pub split: Option<SplitLdl>,
    /// Catenary block of the mass matrix, by diagonals.
    pub mass: DiagBand,
    /// `s = Σ s_coef · (u, v, a)` on the catenary.
    pub s_coef: [f64; 3],
    /// `y = Σ y_coef · (u, v, a)` on the catenary.
    pub y_coef: [f64; 3],
    /// Half-window [DOFs] of the contact columns' catenary part, from the measured decay.
    pub radius: usize,
    /// Largest DOF span of one contact-wire element.
    pub element_span: usize,
    /// `A⁻¹ e_h` of each pantograph (its stages only).
    pub head_cols: Vec<Influence>,
    /// `A⁻¹ v_d` of each dropper, truncated.
    pub dropper_cols: Vec<Influence>,
    /// `A⁻¹ e_h`, `A⁻¹ d` of each pantograph (with collector variation), 3-sparse.
    pub collector_cols: Vec<Influence>,
    /// Two-thread step: the mass product's rows `..mass_seam` on the caller, the rest on the
    /// helper (a [seam](DiagBand::is_seam) near the middle of the catenary rows).
    pub mass_seam: usize,
}

impl BandedData {
    /// Factorises `effective` on `pattern` as a band and precomputes the truncated columns.
    /// `stages[p]` is pantograph `p`'s DOF range `(first, count)`.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        pattern: &SymPattern,
        effective: &[f64],
        mass: &[f64],
        n_cat: usize,
        fold: ([f64; 3], [f64; 3]),
        stages: &[(usize, usize)],
        droppers: &[DropperVec],
        contact_dofs: &[[Option<usize>; 4]],
        collector: Option<&[(usize, Option<usize>)]>,
    ) -> Result<(Self, Vec<f64>, Vec<f64>), BandError> {
        let factor = BandLdl::new(pattern, effective)?;
        let split = SplitLdl::new(pattern, effective)?;
        let mass = DiagBand::from_pattern(pattern, mass, n_cat)?;
        let n = pattern.n();
        let mut x = vec![0.0; n];
        let solve_unit = |x: &mut Vec<f64>, entries: &[(usize, f64)]| {
            x.fill(0.0);
            for &(i, a) in entries {
                x[i] += a;
            }
            factor.solve_in_place(x);
        };

        // Measured decay: how far from its load a column stays above TRUNCATION of its peak.
        let mut radius = 0usize;
        let mut reach = |x: &[f64], at: usize| {
            let cat = &x[..n_cat];
            let peak = cat.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let keep = |v: &f64| v.abs() > TRUNCATION * peak;
            if let (Some(a), Some(b)) = (cat.iter().position(keep), cat.iter().rposition(keep)) {
                radius = radius.max(at.saturating_sub(a)).max(b.saturating_sub(at));
            }
        };
        // Contact-wire DOFs of every 8th element (and the last), each DOF kind.
        let picks = (0..contact_dofs.len())
            .step_by(8)
            .chain(contact_dofs.len().checked_sub(1));
        for e in picks {
            for d in contact_dofs[e].iter().flatten() {
                solve_unit(&mut x, &[(*d, 1.0)]);
                reach(&x, *d);
            }
        }

        let nd = droppers.len();
        let mut dropper_cols = Vec::with_capacity(nd);
        let mut full_cols_dots = vec![0.0; nd * nd];
        for (j, d) in droppers.iter().enumerate() {
            let (e, m) = d.entries();
            solve_unit(&mut x, &e[..m]);
            for (i, di) in droppers.iter().enumerate() {
                full_cols_dots[i * nd + j] = di.dot(&x);
            }
            for &(i, _) in &e[..m] {
                reach(&x, i);
            }
            dropper_cols.push(Influence::truncated(&x, n_cat, (n, 0)));
        }
        // The contact windows span an element's DOFs plus the radius each way; 25 % margin.
        let radius = radius + radius / 4 + 4;
        let element_span = contact_dofs
            .iter()
            .map(|d| {
                let it = d.iter().flatten();
                it.clone().max().unwrap_or(&0) - it.min().unwrap_or(&0)
            })
            .max()
            .unwrap_or(0);

        let head_cols = stages
            .iter()
            .map(|&(first, ns)| {
                solve_unit(&mut x, &[(first, 1.0)]);
                Influence::truncated(&x, n_cat, (first, ns))
            })
            .collect();

        let mut collector_cols = Vec::new();
        let mut collector_gram = Vec::new();
        if let Some(dofs) = collector {
            for (p, &(h, next)) in dofs.iter().enumerate() {
                let (first, ns) = stages[p];
                solve_unit(&mut x, &[(h, 1.0)]);
                collector_cols.push(Influence::truncated(&x, n_cat, (first, ns)));
                match next {
                    Some(j) => solve_unit(&mut x, &[(h, 1.0), (j, -1.0)]),
                    None => solve_unit(&mut x, &[(h, 1.0)]),
                }
                collector_cols.push(Influence::truncated(&x, n_cat, (first, ns)));
            }
            // Row k: v_kᵀ A⁻¹ v_d for every dropper (zero: the columns live on different
            // blocks, kept for the layout), then v_kᵀ A⁻¹ v_j for every collector term.
            let nk = collector_cols.len();
            for k in 0..nk {
                for d in droppers {
                    collector_gram.push(
                        d.upper.map_or(0.0, |u| collector_cols[k].get(u))
                            - d.lower.map_or(0.0, |l| collector_cols[k].get(l)),
                    );
                }
                let (h, next) = dofs[k / 2];
                for col in &collector_cols {
                    collector_gram.push(match next {
                        Some(n1) if k % 2 == 1 => col.get(h) - col.get(n1),
                        _ => col.get(h),
                    });
                }
            }
        }
        Ok((
            Self {
                factor,
                split,
                mass_seam: mass.seam_near(n_cat / 2),
                mass,
                s_coef: fold.0,
                y_coef: fold.1,
                radius,
                element_span,
                head_cols,
                dropper_cols,
                collector_cols,
            },
            full_cols_dots,
            collector_gram,
        ))
    }

    /// `x ← A⁻¹ x` with the split solve where there is one (`lanes` from the workspace), else
    /// the single chain.
    pub fn solve_in_place(&self, x: &mut [f64], lanes: &mut [Lanes]) {
        match &self.split {
            Some(s) => s.solve_in_place(x, lanes),
            None => self.factor.solve_in_place(x),
        }
    }

    /// Values a contact column needs at most (catenary window + pantograph stages).
    pub fn contact_capacity(&self) -> usize {
        2 * self.radius
            + self.element_span
            + 1
            + self.head_cols.iter().map(Influence::len).max().unwrap_or(0)
    }
}
