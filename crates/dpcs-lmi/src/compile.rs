//! Compilation of a [`Problem`] into Clarabel's conic form `min q'x s.t. A x + s = b, s ∈ K`.
//!
//! Cone order: equalities (`ZeroConeT`), then inequalities (`NonnegativeConeT`), then one
//! `PSDTriangleConeT` per LMI in creation order. A PSD block of order `m` uses the svec convention
//! of Clarabel: the upper triangle stacked column by column, off-diagonal entries × √2, so `(i, j)`
//! with `i ≤ j` sits at row `j(j+1)/2 + i` of the block.
//!
//! An LMI `F(x) ⪯ −μ I` becomes `s = svec(−F(x) − μ I) ∈ S₊`; with a fixed margin `μ = δ` the
//! margin goes into `b`, with a maximised margin `μ = t` is an extra last variable with objective
//! `−t` and the cap `t ≤ t_max`.

use crate::error::LmiError;
use crate::problem::{Problem, Sense, Strictness, VarKind};
pub use crate::svec::{smat, svec, svec_index};
use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT;
use std::f64::consts::SQRT_2;

/// How strict LMIs are imposed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Margin {
    /// `F ⪯ −δ I` with the given `δ ≥ 0` (the user objective is minimised).
    Fixed(f64),
    /// Maximise a common margin `t ≤ cap` with `F ⪯ −t I` for every strict LMI (the user
    /// objective is ignored). The verdict of a feasibility question is the sign of `t*`.
    Maximise {
        /// Upper bound on `t`; keeps the problem bounded (e.g. 1e-2).
        cap: f64,
    },
}

/// One cone of the compiled problem, as exported to JSON.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConeBlock {
    /// `"zero"`, `"nonneg"` or `"psd_triangle"`.
    pub kind: &'static str,
    /// Rows of `A` it occupies (for `psd_triangle`: `m(m+1)/2`).
    pub rows: usize,
    /// Matrix order for `psd_triangle`, else equal to `rows`.
    pub order: usize,
    /// First row of the block in `A` and `b`.
    pub first_row: usize,
    /// Constraint names covered by this block (one per LMI; several for scalar rows).
    pub names: Vec<String>,
}

/// Where a variable sits in the decision vector, as exported to JSON.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct VarLayout {
    /// Name.
    pub name: String,
    /// Structure (symmetric entries unscaled, upper triangle column-major; full column-major).
    pub kind: VarKind,
    /// First index in `x`.
    pub offset: usize,
}

/// The exact conic data handed to Clarabel: `min q'x s.t. A x + s = b, s ∈ K` (P = 0).
///
/// Serialises to JSON (`serde_json::to_string(&conic)`) for a cross-check with another solver;
/// `A` is given in compressed sparse column form with 0-based indices.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ConicProblem {
    /// Number of decision variables (including the margin `t` when it is maximised, last).
    pub n: usize,
    /// Number of constraint rows.
    pub m: usize,
    /// Linear objective.
    pub q: Vec<f64>,
    /// Column pointers of `A` (length `n + 1`).
    pub a_colptr: Vec<usize>,
    /// Row indices of `A`.
    pub a_rowval: Vec<usize>,
    /// Values of `A`.
    pub a_nzval: Vec<f64>,
    /// Right-hand side.
    pub b: Vec<f64>,
    /// Cones in order.
    pub cones: Vec<ConeBlock>,
    /// Variable layout.
    pub variables: Vec<VarLayout>,
    /// Index of the margin variable `t` when [`Margin::Maximise`] was used.
    pub margin_index: Option<usize>,
    #[serde(skip)]
    pub(crate) a: CscMatrix<f64>,
    #[serde(skip)]
    pub(crate) clarabel_cones: Vec<SupportedConeT<f64>>,
}

impl ConicProblem {
    /// The exact conic data as a JSON string.
    pub fn to_json(&self) -> String {
        // Serialising plain numbers and strings cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }
}

struct Triplets {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
}

impl Triplets {
    fn push(&mut self, i: usize, j: usize, v: f64) {
        if v != 0.0 {
            self.i.push(i);
            self.j.push(j);
            self.v.push(v);
        }
    }
}

impl Problem {
    /// Compiles the problem into Clarabel's conic form with the given treatment of strict LMIs.
    pub fn compile(&self, margin: Margin) -> Result<ConicProblem, LmiError> {
        let (delta, t_index) = match margin {
            Margin::Fixed(d) => {
                if !(d.is_finite() && d >= 0.0) {
                    return Err(LmiError::OutOfRange {
                        argument: "margin".into(),
                        value: d,
                        expected: "finite and ≥ 0".into(),
                    });
                }
                (d, None)
            }
            Margin::Maximise { cap } => {
                crate::error::require_positive("margin.cap", cap)?;
                (0.0, Some(self.n_dec))
            }
        };
        let n = self.n_dec + usize::from(t_index.is_some());
        let mut q = vec![0.0; n];
        match t_index {
            Some(t) => q[t] = -1.0,
            None => {
                if let Some(obj) = &self.objective {
                    for term in &obj.terms {
                        q[term.var] += term.coef;
                    }
                }
            }
        }

        let mut trip = Triplets {
            i: Vec::new(),
            j: Vec::new(),
            v: Vec::new(),
        };
        let mut b = Vec::new();
        let mut cones = Vec::new();
        let mut blocks = Vec::new();

        // s = e0 + Σ c x  ⇒  b = e0, A = −c   (for ≥ and =; ≤ is negated first)
        let mut scalar_rows =
            |sense_filter: &[Sense], kind: &'static str, extra_cap: Option<f64>| {
                let first_row = b.len();
                let mut names = Vec::new();
                for c in self
                    .scalars
                    .iter()
                    .filter(|c| sense_filter.contains(&c.sense))
                {
                    let sign = if c.sense == Sense::LessEqual {
                        -1.0
                    } else {
                        1.0
                    };
                    let row = b.len();
                    b.push(sign * c.e.constant[(0, 0)]);
                    for term in &c.e.terms {
                        trip.push(row, term.var, -sign * term.coef);
                    }
                    names.push(c.name.clone());
                }
                if let (Some(cap), Some(t)) = (extra_cap, t_index) {
                    // cap − t ≥ 0
                    let row = b.len();
                    b.push(cap);
                    trip.push(row, t, 1.0);
                    names.push("margin cap".to_string());
                }
                let rows = b.len() - first_row;
                if rows > 0 {
                    blocks.push(ConeBlock {
                        kind,
                        rows,
                        order: rows,
                        first_row,
                        names,
                    });
                }
                rows
            };
        let n_eq = scalar_rows(&[Sense::Equal], "zero", None);
        let cap = match margin {
            Margin::Maximise { cap } => Some(cap),
            Margin::Fixed(_) => None,
        };
        let n_ineq = scalar_rows(&[Sense::GreaterEqual, Sense::LessEqual], "nonneg", cap);
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if n_ineq > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_ineq));
        }

        for lmi in &self.lmis {
            let m = lmi.order();
            let first_row = b.len();
            let strict = lmi.strictness == Strictness::Strict;
            let mut rhs = svec(&(-&lmi.f.constant));
            if strict && delta > 0.0 {
                for i in 0..m {
                    rhs[svec_index(i, i)] -= delta;
                }
            }
            b.extend_from_slice(&rhs);
            for term in &lmi.f.terms {
                let (i, j) = if term.row <= term.col {
                    (term.row, term.col)
                } else {
                    (term.col, term.row)
                };
                // The two mirrored terms of a symmetric entry each carry half of √2·F_ij.
                let w = if i == j { 1.0 } else { 0.5 * SQRT_2 };
                trip.push(first_row + svec_index(i, j), term.var, w * term.coef);
            }
            if let (true, Some(t)) = (strict, t_index) {
                for i in 0..m {
                    trip.push(first_row + svec_index(i, i), t, 1.0);
                }
            }
            cones.push(SupportedConeT::PSDTriangleConeT(m));
            blocks.push(ConeBlock {
                kind: "psd_triangle",
                rows: m * (m + 1) / 2,
                order: m,
                first_row,
                names: vec![lmi.name.clone()],
            });
        }

        let m_rows = b.len();
        let a = CscMatrix::new_from_triplets(m_rows, n, trip.i, trip.j, trip.v);
        Ok(ConicProblem {
            n,
            m: m_rows,
            q,
            a_colptr: a.colptr.clone(),
            a_rowval: a.rowval.clone(),
            a_nzval: a.nzval.clone(),
            b,
            cones: blocks,
            variables: self
                .variables
                .iter()
                .map(|v| VarLayout {
                    name: v.name.clone(),
                    kind: v.kind,
                    offset: v.offset,
                })
                .collect(),
            margin_index: t_index,
            a,
            clarabel_cones: cones,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn svec_3x3_matches_clarabel_layout() {
        let m = dmatrix![1.0, 2.0, 4.0; 2.0, 3.0, 5.0; 4.0, 5.0, 6.0];
        let v = svec(&m);
        let r = SQRT_2;
        // (0,0) (0,1) (1,1) (0,2) (1,2) (2,2)
        let expected = [1.0, 2.0 * r, 3.0, 4.0 * r, 5.0 * r, 6.0];
        for (a, e) in v.iter().zip(expected) {
            assert!((a - e).abs() < 1e-15, "{v:?}");
        }
        assert_eq!(svec_index(1, 2), 4);
        assert!((smat(&v) - &m).amax() < 1e-15);
        // svec is an isometry: <A, B>_F = svec(A)·svec(B)
        let b2 = dmatrix![0.5, -1.0, 2.0; -1.0, 4.0, 0.0; 2.0, 0.0, -3.0];
        let frob: f64 = m.component_mul(&b2).sum();
        let dot: f64 = v.iter().zip(svec(&b2)).map(|(a, b)| a * b).sum();
        assert!((frob - dot).abs() < 1e-12);
    }

    #[test]
    fn asymmetric_lmi_is_rejected_with_position() {
        let mut p = Problem::new();
        let y = p.full("Y", 2, 2);
        let err = p.negative_semidefinite("bad", &y.expr()).unwrap_err();
        assert!(
            matches!(err, LmiError::NotSymmetric { row: 0, col: 1, .. }),
            "{err}"
        );
    }
}
