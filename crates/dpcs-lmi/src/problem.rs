//! Decision variables, constraints and the objective of an LMI problem.
//!
//! ```
//! use dpcs_lmi::{Problem, Expr, SolveSettings, Margin};
//! use nalgebra::dmatrix;
//! // minimise tr(P) s.t. A'P + PA + I ⪯ 0, P ⪰ 0: the optimum is the Lyapunov solution.
//! let a = dmatrix![-1.0, 0.0; 0.0, -2.0];
//! let mut p = Problem::new();
//! let pv = p.symmetric("P", 2);
//! let lyap = pv.expr().left_mul(&a.transpose()).he() + Expr::identity(2);
//! p.negative_semidefinite("lyapunov", &lyap).unwrap();
//! p.positive_semidefinite("P >= 0", &pv.expr()).unwrap();
//! p.minimise(&pv.expr().trace()).unwrap();
//! let sol = p.solve(Margin::Fixed(0.0), &SolveSettings::default()).unwrap();
//! let point = sol.point.expect("solved");
//! assert!((point.value(&pv).unwrap().trace() - 0.75).abs() < 1e-6);
//! ```

use crate::error::LmiError;
use crate::expr::{Expr, Term};
use std::sync::atomic::{AtomicU64, Ordering};

static NEXT_PROBLEM_ID: AtomicU64 = AtomicU64::new(1);

/// The structure of a decision variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum VarKind {
    /// A real scalar (one entry).
    Scalar,
    /// A symmetric `n × n` matrix: `n(n+1)/2` entries, upper triangle column by column.
    Symmetric {
        /// Order.
        n: usize,
    },
    /// A full `rows × cols` matrix: entries column by column.
    Full {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
}

impl VarKind {
    /// Number of scalar entries in the decision vector.
    pub fn len(&self) -> usize {
        match *self {
            VarKind::Scalar => 1,
            VarKind::Symmetric { n } => n * (n + 1) / 2,
            VarKind::Full { rows, cols } => rows * cols,
        }
    }

    /// `true` for an empty matrix.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `(rows, cols)` of the matrix the variable stands for.
    pub fn shape(&self) -> (usize, usize) {
        match *self {
            VarKind::Scalar => (1, 1),
            VarKind::Symmetric { n } => (n, n),
            VarKind::Full { rows, cols } => (rows, cols),
        }
    }
}

/// A handle to a decision variable of one [`Problem`].
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    pub(crate) owner: u64,
    /// Name given at creation.
    pub name: String,
    /// Structure.
    pub kind: VarKind,
    /// Index of its first entry in the decision vector.
    pub offset: usize,
}

impl Variable {
    /// The variable as an affine expression (its matrix, symmetric ones filled on both triangles).
    pub fn expr(&self) -> Expr {
        let (rows, cols) = self.kind.shape();
        let mut e = Expr::zeros(rows, cols);
        e.owner = Some(self.owner);
        match self.kind {
            VarKind::Scalar => e.terms.push(Term {
                row: 0,
                col: 0,
                var: self.offset,
                coef: 1.0,
            }),
            VarKind::Symmetric { n } => {
                for j in 0..n {
                    for i in 0..=j {
                        let var = self.offset + crate::svec::svec_index(i, j);
                        e.terms.push(Term {
                            row: i,
                            col: j,
                            var,
                            coef: 1.0,
                        });
                        if i != j {
                            e.terms.push(Term {
                                row: j,
                                col: i,
                                var,
                                coef: 1.0,
                            });
                        }
                    }
                }
            }
            VarKind::Full { rows, .. } => {
                for j in 0..cols {
                    for i in 0..rows {
                        e.terms.push(Term {
                            row: i,
                            col: j,
                            var: self.offset + j * rows + i,
                            coef: 1.0,
                        });
                    }
                }
            }
        }
        e
    }
}

/// Whether a matrix inequality is strict (`≺`, imposed through a margin) or not (`⪯`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Strictness {
    /// `F ≺ 0`: imposed as `F ⪯ −δ I` (fixed margin) or `F ⪯ −t I` (maximised margin).
    Strict,
    /// `F ⪯ 0`: imposed as it stands; checked against a small tolerance afterwards.
    NonStrict,
}

/// Sense of a scalar linear constraint `e (sense) 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Sense {
    /// `e ≤ 0`.
    LessEqual,
    /// `e ≥ 0`.
    GreaterEqual,
    /// `e = 0`.
    Equal,
}

/// A matrix inequality, stored in the normal form `F(x) ⪯ 0` (or `≺ 0`).
#[derive(Debug, Clone)]
pub struct LmiConstraint {
    /// Name given at creation (used in errors and in the eigenvalue report).
    pub name: String,
    /// `F`, symmetric.
    pub(crate) f: Expr,
    /// Strict or not.
    pub strictness: Strictness,
}

impl LmiConstraint {
    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.f.nrows()
    }
}

/// A scalar linear constraint `e (sense) 0`.
#[derive(Debug, Clone)]
pub struct ScalarConstraint {
    /// Name given at creation.
    pub name: String,
    pub(crate) e: Expr,
    /// `≤`, `≥` or `=`.
    pub sense: Sense,
}

/// An LMI problem: variables, matrix and scalar constraints, a linear objective (minimised).
#[derive(Debug, Clone)]
pub struct Problem {
    pub(crate) id: u64,
    pub(crate) variables: Vec<Variable>,
    pub(crate) n_dec: usize,
    pub(crate) lmis: Vec<LmiConstraint>,
    pub(crate) scalars: Vec<ScalarConstraint>,
    pub(crate) objective: Option<Expr>,
}

impl Default for Problem {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem {
    /// An empty problem.
    pub fn new() -> Self {
        Self {
            id: NEXT_PROBLEM_ID.fetch_add(1, Ordering::Relaxed),
            variables: Vec::new(),
            n_dec: 0,
            lmis: Vec::new(),
            scalars: Vec::new(),
            objective: None,
        }
    }

    fn add_variable(&mut self, name: &str, kind: VarKind) -> Variable {
        let v = Variable {
            owner: self.id,
            name: name.to_string(),
            kind,
            offset: self.n_dec,
        };
        self.n_dec += kind.len();
        self.variables.push(v.clone());
        v
    }

    /// A new real scalar variable.
    pub fn scalar(&mut self, name: &str) -> Variable {
        self.add_variable(name, VarKind::Scalar)
    }

    /// A new symmetric `n × n` matrix variable.
    pub fn symmetric(&mut self, name: &str, n: usize) -> Variable {
        self.add_variable(name, VarKind::Symmetric { n })
    }

    /// A new full `rows × cols` matrix variable.
    pub fn full(&mut self, name: &str, rows: usize, cols: usize) -> Variable {
        self.add_variable(name, VarKind::Full { rows, cols })
    }

    /// Number of scalar decision variables.
    pub fn n_decision(&self) -> usize {
        self.n_dec
    }

    /// The variables, in creation order.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// The matrix constraints, each in the form `F ⪯ 0` / `F ≺ 0`.
    pub fn lmis(&self) -> &[LmiConstraint] {
        &self.lmis
    }

    fn check_expr(&self, context: &str, e: &Expr) -> Result<(), LmiError> {
        if let Some(f) = &e.fault {
            return Err(LmiError::Shape {
                context: context.to_string(),
                detail: f.clone(),
            });
        }
        if let Some(o) = e.owner {
            if o != self.id {
                return Err(LmiError::ForeignVariable {
                    name: context.to_string(),
                });
            }
        }
        crate::error::require_finite_matrix(context, &e.constant)?;
        if let Some(t) = e.terms.iter().find(|t| !t.coef.is_finite()) {
            return Err(LmiError::NonFinite {
                argument: context.to_string(),
                row: t.row,
                col: t.col,
                value: t.coef,
            });
        }
        Ok(())
    }

    fn push_lmi(&mut self, name: &str, f: Expr, strictness: Strictness) -> Result<(), LmiError> {
        self.check_expr(name, &f)?;
        if f.nrows() != f.ncols() {
            return Err(LmiError::Shape {
                context: name.to_string(),
                detail: format!("an LMI needs a square matrix, got {:?}", f.shape()),
            });
        }
        crate::svec::check_symmetric(name, &f)?;
        self.lmis.push(LmiConstraint {
            name: name.to_string(),
            f,
            strictness,
        });
        Ok(())
    }

    /// `F ≺ 0` (strict; imposed through the margin chosen at solve time).
    pub fn negative_definite(&mut self, name: &str, f: &Expr) -> Result<(), LmiError> {
        self.push_lmi(name, f.clone(), Strictness::Strict)
    }

    /// `F ⪯ 0`.
    pub fn negative_semidefinite(&mut self, name: &str, f: &Expr) -> Result<(), LmiError> {
        self.push_lmi(name, f.clone(), Strictness::NonStrict)
    }

    /// `G ≻ 0` (strict; imposed through the margin chosen at solve time).
    pub fn positive_definite(&mut self, name: &str, g: &Expr) -> Result<(), LmiError> {
        self.push_lmi(name, g.scale(-1.0), Strictness::Strict)
    }

    /// `G ⪰ 0`.
    pub fn positive_semidefinite(&mut self, name: &str, g: &Expr) -> Result<(), LmiError> {
        self.push_lmi(name, g.scale(-1.0), Strictness::NonStrict)
    }

    /// A scalar linear constraint `e (sense) 0` for a 1 × 1 expression `e`.
    pub fn scalar_constraint(
        &mut self,
        name: &str,
        e: &Expr,
        sense: Sense,
    ) -> Result<(), LmiError> {
        self.check_expr(name, e)?;
        if e.shape() != (1, 1) {
            return Err(LmiError::Shape {
                context: name.to_string(),
                detail: format!(
                    "a scalar constraint needs a 1 × 1 expression, got {:?}",
                    e.shape()
                ),
            });
        }
        self.scalars.push(ScalarConstraint {
            name: name.to_string(),
            e: e.clone(),
            sense,
        });
        Ok(())
    }

    /// Minimise the 1 × 1 expression `e` (replaces any earlier objective; the constant is ignored).
    pub fn minimise(&mut self, e: &Expr) -> Result<(), LmiError> {
        self.check_expr("objective", e)?;
        if e.shape() != (1, 1) {
            return Err(LmiError::Shape {
                context: "objective".to_string(),
                detail: format!("needs a 1 × 1 expression, got {:?}", e.shape()),
            });
        }
        self.objective = Some(e.clone());
        Ok(())
    }
}
