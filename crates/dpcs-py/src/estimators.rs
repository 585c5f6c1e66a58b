//! State estimators on numpy arrays: the intermittent-observation Kalman filter and the
//! sensitivity-penalised robust estimator, step by step or over a whole record.
use dpcs::core::control::estimation::{
    Arrival, DiscreteModel, Estimator as CoreEstimator, IntermittentKalman, ModelSensitivity,
    RobustEstimator,
};
use dpcs::core::error::ConfigError;
use nalgebra::DMatrix;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::errors::{config_err, estimation_err};

/// A recursive estimator (see `dpcs.Estimator`).
#[pyclass(module = "dpcs._dpcs")]
pub struct Estimator {
    inner: Box<dyn CoreEstimator + Send + Sync>,
}

fn dmatrix(a: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let v = a.as_array();
    DMatrix::from_row_iterator(v.nrows(), v.ncols(), v.iter().copied())
}

fn dmatrices(list: &[PyReadonlyArray2<'_, f64>]) -> Vec<DMatrix<f64>> {
    list.iter().map(dmatrix).collect()
}

fn to_numpy<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = m.row_iter().map(|r| r.iter().copied().collect()).collect();
    Ok(PyArray2::from_vec2(py, &rows)?)
}

/// `Arrival` from per-channel flags: uniform flags are `All`/`None` (the cheaper paths).
fn arrival(flags: &[bool]) -> Arrival<'_> {
    if flags.iter().all(|&f| f) {
        Arrival::All
    } else if flags.iter().all(|&f| !f) {
        Arrival::None
    } else {
        Arrival::Channels(flags)
    }
}

/// The model both constructors take, as the tuple `(a, b_u, b_w, c, q, r)`:
/// `x⁺ = A x + Bu u + Bw w`, `y = C x + v`, `w ~ N(0, Q)`, `v ~ N(0, R)`.
type ModelArrays<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

/// The [`DiscreteModel`] of the constructors' model tuple.
fn model((a, b_u, b_w, c, q, r): ModelArrays<'_>) -> DiscreteModel {
    DiscreteModel {
        a: dmatrix(&a),
        b_u: dmatrix(&b_u),
        b_w: dmatrix(&b_w),
        c: dmatrix(&c),
        q: dmatrix(&q),
        r: dmatrix(&r),
    }
}

fn vector<'a>(
    py: Python<'_>,
    a: &'a PyReadonlyArray1<'_, f64>,
    field: &str,
) -> PyResult<&'a [f64]> {
    crate::metrics::slice(py, a, field)
}

#[pymethods]
impl Estimator {
    /// Kalman filter with intermittent observations on the model `(a, b_u, b_w, c, q, r)`
    /// (`x⁺ = A x + Bu u + Bw w`, `y = C x + v`), from `x0`, `p0`.
    #[staticmethod]
    fn kalman(
        py: Python<'_>,
        model_arrays: ModelArrays<'_>,
        x0: PyReadonlyArray1<'_, f64>,
        p0: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Self> {
        let m = model(model_arrays);
        let kf = IntermittentKalman::new(m, vector(py, &x0, "x0")?, &dmatrix(&p0))
            .map_err(|e| config_err(py, e))?;
        Ok(Self {
            inner: Box::new(kf),
        })
    }

    /// Robust estimator: the same model plus parameter derivatives (lists of one matrix per
    /// uncertain parameter) and the penalty `lam` ≥ 0 (0 gives the Kalman filter).
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn robust(
        py: Python<'_>,
        model_arrays: ModelArrays<'_>,
        x0: PyReadonlyArray1<'_, f64>,
        p0: PyReadonlyArray2<'_, f64>,
        d_a: Vec<PyReadonlyArray2<'_, f64>>,
        d_bw: Vec<PyReadonlyArray2<'_, f64>>,
        d_bu: Vec<PyReadonlyArray2<'_, f64>>,
        d_c: Vec<PyReadonlyArray2<'_, f64>>,
        lam: f64,
    ) -> PyResult<Self> {
        let m = model(model_arrays);
        let s = ModelSensitivity {
            d_a: dmatrices(&d_a),
            d_bw: dmatrices(&d_bw),
            d_bu: dmatrices(&d_bu),
            d_c: dmatrices(&d_c),
        };
        let est = RobustEstimator::new(m, &s, lam, vector(py, &x0, "x0")?, &dmatrix(&p0))
            .map_err(|e| config_err(py, e))?;
        Ok(Self {
            inner: Box::new(est),
        })
    }

    /// State dimension.
    #[getter]
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }

    /// Measurement dimension.
    #[getter]
    fn n_outputs(&self) -> usize {
        self.inner.n_outputs()
    }

    /// Input dimension.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.inner.n_inputs()
    }

    /// Predicts with input `u`, then updates with `y` on the channels flagged in `arrived`.
    fn step(
        &mut self,
        py: Python<'_>,
        u: PyReadonlyArray1<'_, f64>,
        y: PyReadonlyArray1<'_, f64>,
        arrived: Vec<bool>,
    ) -> PyResult<()> {
        let (u, y) = (vector(py, &u, "u")?, vector(py, &y, "y")?);
        if arrived.len() != self.inner.n_outputs() {
            return Err(config_err(
                py,
                ConfigError::invalid(
                    "arrived",
                    format!(
                        "must have length {}, got {}",
                        self.inner.n_outputs(),
                        arrived.len()
                    ),
                ),
            ));
        }
        self.inner
            .step(u, y, arrival(&arrived))
            .map_err(|e| estimation_err(py, e))
    }

    /// Current estimate x̂ₖ|ₖ.
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.estimate().to_vec().into_pyarray(py)
    }

    /// Current (pseudo-)covariance Pₖ|ₖ.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_numpy(py, self.inner.covariance())
    }

    /// Restarts from `x0`, `p0`.
    fn reset(
        &mut self,
        py: Python<'_>,
        x0: PyReadonlyArray1<'_, f64>,
        p0: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        self.inner
            .reset(vector(py, &x0, "x0")?, &dmatrix(&p0))
            .map_err(|e| config_err(py, e))
    }

    /// Runs over a record (GIL released): `u` (T×nu), `y` (T×p), `arrived` (T×p bool); returns
    /// the estimates after each step (T×n).
    fn filter<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray2<'py, f64>,
        y: PyReadonlyArray2<'py, f64>,
        arrived: PyReadonlyArray2<'py, bool>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (u, y, arr) = (u.as_array(), y.as_array(), arrived.as_array());
        let (t, n) = (u.nrows(), self.inner.n_states());
        if y.nrows() != t || arr.nrows() != t || arr.ncols() != self.inner.n_outputs() {
            return Err(config_err(
                py,
                ConfigError::invalid(
                    "y/arrived",
                    format!(
                        "need {t} rows each and arrived with {} columns, got y {:?}, arrived {:?}",
                        self.inner.n_outputs(),
                        y.shape(),
                        arr.shape()
                    ),
                ),
            ));
        }
        let inner = &mut self.inner;
        let out = py.detach(|| {
            let mut out = Vec::with_capacity(t * n);
            let (mut uk, mut yk, mut ak) = (Vec::new(), Vec::new(), Vec::new());
            for k in 0..t {
                uk.clear();
                uk.extend(u.row(k).iter().copied());
                yk.clear();
                yk.extend(y.row(k).iter().copied());
                ak.clear();
                ak.extend(arr.row(k).iter().copied());
                inner.step(&uk, &yk, arrival(&ak))?;
                out.extend_from_slice(inner.estimate());
            }
            Ok(out)
        });
        let out = out.map_err(|e| estimation_err(py, e))?;
        Ok(PyArray2::from_vec2(
            py,
            &out.chunks(n.max(1)).map(|c| c.to_vec()).collect::<Vec<_>>(),
        )?)
    }
}
