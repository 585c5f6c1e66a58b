//! The polytopic plant and its numerical scaling (§A.5, §A.6 of the design note).
//!
//! `ẋ = A_j x + B1_j w + B2 u(t − τ)`, `z = C1_j x + D11 w + D12 u(t − τ)`, for the vertices `j`
//! of a polytope; the decision variables of every LMI are common to the vertices, so the
//! guarantees hold for any time-varying convex combination.

use crate::error::{require_finite_matrix, require_positive, LmiError};
use nalgebra::DMatrix;

/// A polytopic plant: vertices of `(A, B1, C1)`, common `B2, D11, D12`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PolytopicPlant {
    a: Vec<DMatrix<f64>>,
    b1: Vec<DMatrix<f64>>,
    c1: Vec<DMatrix<f64>>,
    b2: DMatrix<f64>,
    d11: DMatrix<f64>,
    d12: DMatrix<f64>,
}

fn shape_error(argument: &str, got: (usize, usize), expected: (usize, usize)) -> LmiError {
    LmiError::Shape {
        context: argument.to_string(),
        detail: format!(
            "is {} × {}, expected {} × {}",
            got.0, got.1, expected.0, expected.1
        ),
    }
}

impl PolytopicPlant {
    /// Validates and stores the plant.
    ///
    /// `a`, `b1`, `c1` hold one matrix per vertex; `b1` and `c1` may also hold a single matrix
    /// shared by every vertex. Sizes: `A_j` n×n, `B1_j` n×nw, `C1_j` nz×n, `B2` n×nu, `D11` nz×nw,
    /// `D12` nz×nu. Errors name the argument (`plant.A[2]`, `plant.D12`, …).
    pub fn new(
        a: Vec<DMatrix<f64>>,
        b1: Vec<DMatrix<f64>>,
        c1: Vec<DMatrix<f64>>,
        b2: DMatrix<f64>,
        d11: DMatrix<f64>,
        d12: DMatrix<f64>,
    ) -> Result<Self, LmiError> {
        let nv = a.len();
        if nv == 0 {
            return Err(LmiError::Shape {
                context: "plant.A".into(),
                detail: "needs at least one vertex".into(),
            });
        }
        let n = a[0].nrows();
        if n == 0 {
            return Err(LmiError::Shape {
                context: "plant.A[0]".into(),
                detail: "has no states".into(),
            });
        }
        let nu = b2.ncols();
        let nz = d12.nrows();
        let nw = d11.ncols();
        let mut b1 = b1;
        let mut c1 = c1;
        for (name, list) in [("plant.B1", &mut b1), ("plant.C1", &mut c1)] {
            if list.len() == 1 && nv > 1 {
                let m = list[0].clone();
                list.resize(nv, m);
            }
            if list.len() != nv {
                return Err(LmiError::Shape {
                    context: name.into(),
                    detail: format!(
                        "has {} vertices, plant.A has {nv} (give one or {nv})",
                        list.len()
                    ),
                });
            }
        }
        for (j, m) in a.iter().enumerate() {
            let arg = format!("plant.A[{j}]");
            if m.shape() != (n, n) {
                return Err(shape_error(&arg, m.shape(), (n, n)));
            }
            require_finite_matrix(&arg, m)?;
        }
        for (j, m) in b1.iter().enumerate() {
            let arg = format!("plant.B1[{j}]");
            if m.shape() != (n, nw) {
                return Err(shape_error(&arg, m.shape(), (n, nw)));
            }
            require_finite_matrix(&arg, m)?;
        }
        for (j, m) in c1.iter().enumerate() {
            let arg = format!("plant.C1[{j}]");
            if m.shape() != (nz, n) {
                return Err(shape_error(&arg, m.shape(), (nz, n)));
            }
            require_finite_matrix(&arg, m)?;
        }
        for (arg, m, expected) in [
            ("plant.B2", &b2, (n, nu)),
            ("plant.D11", &d11, (nz, nw)),
            ("plant.D12", &d12, (nz, nu)),
        ] {
            if m.shape() != expected || m.nrows() == 0 || m.ncols() == 0 {
                return Err(shape_error(arg, m.shape(), expected));
            }
            require_finite_matrix(arg, m)?;
        }
        Ok(Self {
            a,
            b1,
            c1,
            b2,
            d11,
            d12,
        })
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.a.len()
    }
    /// State dimension n.
    pub fn n_states(&self) -> usize {
        self.b2.nrows()
    }
    /// Input dimension nu.
    pub fn n_inputs(&self) -> usize {
        self.b2.ncols()
    }
    /// Disturbance dimension nw.
    pub fn n_disturbances(&self) -> usize {
        self.d11.ncols()
    }
    /// Controlled-output dimension nz.
    pub fn n_outputs(&self) -> usize {
        self.d11.nrows()
    }
    /// `A_j` for every vertex.
    pub fn a(&self) -> &[DMatrix<f64>] {
        &self.a
    }
    /// `B1_j` for every vertex.
    pub fn b1(&self) -> &[DMatrix<f64>] {
        &self.b1
    }
    /// `C1_j` for every vertex.
    pub fn c1(&self) -> &[DMatrix<f64>] {
        &self.c1
    }
    /// `B2`.
    pub fn b2(&self) -> &DMatrix<f64> {
        &self.b2
    }
    /// `D11`.
    pub fn d11(&self) -> &DMatrix<f64> {
        &self.d11
    }
    /// `D12`.
    pub fn d12(&self) -> &DMatrix<f64> {
        &self.d12
    }

    /// The plant in scaled coordinates `x = T xs`, `u = su us`, `w = sw ws`, `t = T0 t'` (§A.6).
    pub fn scaled(&self, s: &Scaling) -> Result<PolytopicPlant, LmiError> {
        s.validate(self.n_states())?;
        let st = s.state_or_ones(self.n_states());
        let t = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&st));
        let tinv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            st.len(),
            st.iter().map(|v| 1.0 / v),
        ));
        let t0 = s.time;
        Ok(PolytopicPlant {
            a: self.a.iter().map(|a| &tinv * a * &t * t0).collect(),
            b1: self
                .b1
                .iter()
                .map(|b| &tinv * b * (t0 * s.disturbance))
                .collect(),
            c1: self.c1.iter().map(|c| c * &t).collect(),
            b2: &tinv * &self.b2 * (t0 * s.input),
            d11: &self.d11 * s.disturbance,
            d12: &self.d12 * s.input,
        })
    }
}

/// Diagonal scaling of states, input, disturbance and time (§A.6).
///
/// The LMIs are solved for the scaled plant; gains and γ are mapped back:
/// `K = su · Ks · T⁻¹`, `γ = γs / sw` (z is not scaled), delays enter as `h / T0`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scaling {
    /// Diagonal of T (state unit per scaled unit), one entry per state; empty = identity.
    pub state: Vec<f64>,
    /// Input unit `su` (e.g. 100 N); default 1; > 0.
    pub input: f64,
    /// Disturbance unit `sw`; default 1; > 0.
    pub disturbance: f64,
    /// Time unit `T0` \[s\]; default 1; > 0.
    pub time: f64,
}

impl Default for Scaling {
    fn default() -> Self {
        Self {
            state: Vec::new(),
            input: 1.0,
            disturbance: 1.0,
            time: 1.0,
        }
    }
}

impl Scaling {
    /// Checks lengths and signs; fills an empty `state` with ones for `n` states.
    fn validate(&self, n: usize) -> Result<(), LmiError> {
        if !self.state.is_empty() && self.state.len() != n {
            return Err(LmiError::Shape {
                context: "scaling.state".into(),
                detail: format!("has {} entries, the plant has {n} states", self.state.len()),
            });
        }
        for (i, v) in self.state.iter().enumerate() {
            require_positive(&format!("scaling.state[{i}]"), *v)?;
        }
        require_positive("scaling.input", self.input)?;
        require_positive("scaling.disturbance", self.disturbance)?;
        require_positive("scaling.time", self.time)
    }

    /// The state scaling, with an empty one expanded to ones.
    pub(crate) fn state_or_ones(&self, n: usize) -> Vec<f64> {
        if self.state.is_empty() {
            vec![1.0; n]
        } else {
            self.state.clone()
        }
    }
}
