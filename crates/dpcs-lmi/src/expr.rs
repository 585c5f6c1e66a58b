//! Affine matrix expressions in the decision variables.
//!
//! An [`Expr`] is `F(x) = F0 + Σ_k c_k x_{v_k} E_{r_k c_k}`: a constant matrix plus a sparse list of
//! terms, each adding `coef · x[var]` to one entry. Sums, products with constant matrices,
//! transposes, `He(·)` and block matrices are exact on this representation, so the conic data of an
//! LMI can be read off the terms without evaluating the builder at unit vectors.
//!
//! Operators never panic: a shape clash poisons the expression, and the error surfaces (typed) when
//! the expression is used in a constraint or objective.
//!
//! ```
//! use dpcs_lmi::{Expr, Problem};
//! use nalgebra::dmatrix;
//! let mut p = Problem::new();
//! let x = p.symmetric("X", 2);
//! let a = dmatrix![0.0, 1.0; -2.0, -3.0];
//! // He(A X) = A X + X A'
//! let lyap = x.expr().left_mul(&a).he();
//! assert_eq!(lyap.shape(), (2, 2));
//! # let _ = Expr::identity(2);
//! ```

use nalgebra::DMatrix;
use std::ops::{Add, Neg, Sub};

/// One sparse term: entry `(row, col)` gains `coef · x[var]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Term {
    pub row: usize,
    pub col: usize,
    pub var: usize,
    pub coef: f64,
}

/// An affine matrix expression `F0 + Σ coef · x[var] · E_(row,col)` (see the module docs).
#[derive(Debug, Clone)]
pub struct Expr {
    pub(crate) constant: DMatrix<f64>,
    pub(crate) terms: Vec<Term>,
    /// Problem that owns the variables referenced by `terms` (`None` for constants).
    pub(crate) owner: Option<u64>,
    /// First shape clash met while building this expression.
    pub(crate) fault: Option<String>,
}

impl Expr {
    /// The `rows × cols` zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self::constant(DMatrix::zeros(rows, cols))
    }

    /// The `n × n` identity.
    pub fn identity(n: usize) -> Self {
        Self::constant(DMatrix::identity(n, n))
    }

    /// A constant matrix.
    pub fn constant(m: DMatrix<f64>) -> Self {
        Self {
            constant: m,
            terms: Vec::new(),
            owner: None,
            fault: None,
        }
    }

    /// A constant scalar (1 × 1).
    pub fn scalar(value: f64) -> Self {
        Self::constant(DMatrix::from_element(1, 1, value))
    }

    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        self.constant.shape()
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.constant.nrows()
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.constant.ncols()
    }

    /// The first shape clash met while building this expression, if any.
    pub fn fault(&self) -> Option<&str> {
        self.fault.as_deref()
    }

    fn poisoned(rows: usize, cols: usize, fault: String) -> Self {
        let mut e = Self::zeros(rows, cols);
        e.fault = Some(fault);
        e
    }

    fn merge_meta(a: &Expr, b: &Expr, op: &str) -> (Option<u64>, Option<String>) {
        let fault = a.fault.clone().or_else(|| b.fault.clone());
        match (a.owner, b.owner) {
            (Some(x), Some(y)) if x != y => (
                a.owner,
                fault.or_else(|| Some(format!("{op}: variables of two different problems"))),
            ),
            (o, None) | (None, o) => (o, fault),
            (o, _) => (o, fault),
        }
    }

    /// `self + other`.
    pub fn plus(&self, other: &Expr) -> Expr {
        if self.shape() != other.shape() {
            return Self::poisoned(
                self.nrows(),
                self.ncols(),
                format!("sum of {:?} and {:?}", self.shape(), other.shape()),
            );
        }
        let (owner, fault) = Self::merge_meta(self, other, "sum");
        let mut terms = Vec::with_capacity(self.terms.len() + other.terms.len());
        terms.extend_from_slice(&self.terms);
        terms.extend_from_slice(&other.terms);
        Expr {
            constant: &self.constant + &other.constant,
            terms,
            owner,
            fault,
        }
    }

    /// `c · self`.
    pub fn scale(&self, c: f64) -> Expr {
        let mut e = self.clone();
        e.constant *= c;
        for t in &mut e.terms {
            t.coef *= c;
        }
        e
    }

    /// The transpose.
    pub fn t(&self) -> Expr {
        Expr {
            constant: self.constant.transpose(),
            terms: self
                .terms
                .iter()
                .map(|t| Term {
                    row: t.col,
                    col: t.row,
                    ..*t
                })
                .collect(),
            owner: self.owner,
            fault: self.fault.clone(),
        }
    }

    /// `He(self) = self + selfᵀ` (square expressions only).
    pub fn he(&self) -> Expr {
        if self.nrows() != self.ncols() {
            return Self::poisoned(
                self.nrows(),
                self.ncols(),
                format!("He() of a non-square {:?}", self.shape()),
            );
        }
        self.plus(&self.t())
    }

    /// `M · self` for a constant matrix `M`.
    pub fn left_mul(&self, m: &DMatrix<f64>) -> Expr {
        if m.ncols() != self.nrows() {
            return Self::poisoned(
                m.nrows(),
                self.ncols(),
                format!("product {:?} · {:?}", m.shape(), self.shape()),
            );
        }
        let mut terms = Vec::with_capacity(self.terms.len() * m.nrows());
        for t in &self.terms {
            // Column t.row of M spreads the entry over the rows of the result.
            for i in 0..m.nrows() {
                let c = m[(i, t.row)];
                if c != 0.0 {
                    terms.push(Term {
                        row: i,
                        col: t.col,
                        var: t.var,
                        coef: c * t.coef,
                    });
                }
            }
        }
        Expr {
            constant: m * &self.constant,
            terms,
            owner: self.owner,
            fault: self.fault.clone(),
        }
    }

    /// `self · M` for a constant matrix `M`.
    pub fn right_mul(&self, m: &DMatrix<f64>) -> Expr {
        if self.ncols() != m.nrows() {
            return Self::poisoned(
                self.nrows(),
                m.ncols(),
                format!("product {:?} · {:?}", self.shape(), m.shape()),
            );
        }
        let mut terms = Vec::with_capacity(self.terms.len() * m.ncols());
        for t in &self.terms {
            for j in 0..m.ncols() {
                let c = m[(t.col, j)];
                if c != 0.0 {
                    terms.push(Term {
                        row: t.row,
                        col: j,
                        var: t.var,
                        coef: c * t.coef,
                    });
                }
            }
        }
        Expr {
            constant: &self.constant * m,
            terms,
            owner: self.owner,
            fault: self.fault.clone(),
        }
    }

    /// `s · M` for a 1 × 1 affine expression `s` (e.g. a scalar variable) and a constant matrix `M`.
    pub fn scalar_times(s: &Expr, m: &DMatrix<f64>) -> Expr {
        if s.shape() != (1, 1) {
            return Self::poisoned(
                m.nrows(),
                m.ncols(),
                format!("scalar_times with a non-scalar {:?}", s.shape()),
            );
        }
        let mut terms = Vec::new();
        for t in &s.terms {
            for j in 0..m.ncols() {
                for i in 0..m.nrows() {
                    let c = m[(i, j)];
                    if c != 0.0 {
                        terms.push(Term {
                            row: i,
                            col: j,
                            var: t.var,
                            coef: c * t.coef,
                        });
                    }
                }
            }
        }
        Expr {
            constant: m * s.constant[(0, 0)],
            terms,
            owner: s.owner,
            fault: s.fault.clone(),
        }
    }

    /// The sum of the diagonal (square expressions only) as a 1 × 1 expression.
    pub fn trace(&self) -> Expr {
        if self.nrows() != self.ncols() {
            return Self::poisoned(1, 1, format!("trace of a non-square {:?}", self.shape()));
        }
        Expr {
            constant: DMatrix::from_element(1, 1, self.constant.trace()),
            terms: self
                .terms
                .iter()
                .filter(|t| t.row == t.col)
                .map(|t| Term {
                    row: 0,
                    col: 0,
                    ..*t
                })
                .collect(),
            owner: self.owner,
            fault: self.fault.clone(),
        }
    }

    /// Entry `(i, j)` as a 1 × 1 expression.
    pub fn entry(&self, i: usize, j: usize) -> Expr {
        if i >= self.nrows() || j >= self.ncols() {
            return Self::poisoned(1, 1, format!("entry ({i}, {j}) of {:?}", self.shape()));
        }
        Expr {
            constant: DMatrix::from_element(1, 1, self.constant[(i, j)]),
            terms: self
                .terms
                .iter()
                .filter(|t| t.row == i && t.col == j)
                .map(|t| Term {
                    row: 0,
                    col: 0,
                    ..*t
                })
                .collect(),
            owner: self.owner,
            fault: self.fault.clone(),
        }
    }

    /// Evaluates the expression at the decision vector `x`.
    pub(crate) fn eval_raw(&self, x: &[f64]) -> DMatrix<f64> {
        let mut m = self.constant.clone();
        for t in &self.terms {
            m[(t.row, t.col)] += t.coef * x[t.var];
        }
        m
    }

    /// Places `block` with its top-left corner at `(r0, c0)` of `self` (sizes checked by callers).
    fn place(&mut self, block: &Expr, r0: usize, c0: usize) {
        let mut view = self.constant.view_mut((r0, c0), block.shape());
        view += &block.constant;
        self.terms.extend(block.terms.iter().map(|t| Term {
            row: t.row + r0,
            col: t.col + c0,
            ..*t
        }));
        let (owner, fault) = Self::merge_meta(self, block, "block matrix");
        self.owner = owner;
        self.fault = fault;
    }
}

impl Add for Expr {
    type Output = Expr;
    fn add(self, rhs: Expr) -> Expr {
        self.plus(&rhs)
    }
}

impl Add<&Expr> for &Expr {
    type Output = Expr;
    fn add(self, rhs: &Expr) -> Expr {
        self.plus(rhs)
    }
}

impl Add<&Expr> for Expr {
    type Output = Expr;
    fn add(self, rhs: &Expr) -> Expr {
        self.plus(rhs)
    }
}

impl Sub<&Expr> for Expr {
    type Output = Expr;
    fn sub(self, rhs: &Expr) -> Expr {
        self.plus(&rhs.scale(-1.0))
    }
}

impl Sub for Expr {
    type Output = Expr;
    fn sub(self, rhs: Expr) -> Expr {
        self.plus(&rhs.scale(-1.0))
    }
}

impl Sub<&Expr> for &Expr {
    type Output = Expr;
    fn sub(self, rhs: &Expr) -> Expr {
        self.plus(&rhs.scale(-1.0))
    }
}

impl Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        self.scale(-1.0)
    }
}

impl Neg for &Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        self.scale(-1.0)
    }
}

/// A symmetric block matrix assembled from its upper blocks; the lower ones are filled by symmetry.
///
/// ```
/// use dpcs_lmi::{Expr, SymBlocks};
/// let mut b = SymBlocks::new(&[2, 1]);
/// b.set(0, 0, Expr::identity(2).scale(-1.0));
/// b.set(0, 1, Expr::constant(nalgebra::dmatrix![1.0; 0.0]));
/// b.set(1, 1, Expr::scalar(-2.0));
/// let m = b.build();
/// assert_eq!(m.shape(), (3, 3));
/// ```
#[derive(Debug, Clone)]
pub struct SymBlocks {
    sizes: Vec<usize>,
    blocks: Vec<(usize, usize, Expr)>,
    fault: Option<String>,
}

impl SymBlocks {
    /// An all-zero block matrix with diagonal block sizes `sizes`.
    pub fn new(sizes: &[usize]) -> Self {
        Self {
            sizes: sizes.to_vec(),
            blocks: Vec::new(),
            fault: None,
        }
    }

    /// Sets block `(i, j)` with `i ≤ j` (a diagonal block should be symmetric itself).
    pub fn set(&mut self, i: usize, j: usize, block: Expr) -> &mut Self {
        let nb = self.sizes.len();
        if i > j || j >= nb {
            self.fault.get_or_insert(format!(
                "block ({i}, {j}) is not in the upper triangle of {nb} × {nb} blocks"
            ));
        } else if block.shape() != (self.sizes[i], self.sizes[j]) {
            self.fault.get_or_insert(format!(
                "block ({i}, {j}) is {:?}, expected {:?}",
                block.shape(),
                (self.sizes[i], self.sizes[j])
            ));
        } else {
            self.blocks.push((i, j, block));
        }
        self
    }

    /// The assembled symmetric expression.
    pub fn build(&self) -> Expr {
        let offsets: Vec<usize> = self
            .sizes
            .iter()
            .scan(0, |acc, s| {
                let o = *acc;
                *acc += s;
                Some(o)
            })
            .collect();
        let n: usize = self.sizes.iter().sum();
        let mut out = Expr::zeros(n, n);
        out.fault = self.fault.clone();
        for (i, j, b) in &self.blocks {
            out.place(b, offsets[*i], offsets[*j]);
            if i != j {
                out.place(&b.t(), offsets[*j], offsets[*i]);
            }
        }
        out
    }
}
