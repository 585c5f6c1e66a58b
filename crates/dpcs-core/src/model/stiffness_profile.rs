//! Static contact-wire stiffness along the line and its cosine-series fit: the stiffness function
//! of the control-oriented model.
//!
//! A unit vertical load is placed on the contact wire at each sample point ("unit-load
//! stepping"); the stiffness is the load over the deflection at the load point,
//! `k(x) = 1 / (N(x)ᵀ K⁻¹ N(x))`, with `K` the linear catenary stiffness with every dropper taut
//! (the linearisation about equilibrium; a 1 N load slackens none) and `N(x)` the Hermite shape
//! weights of the element containing `x`. One sparse Cholesky factorisation serves every point.
//!
//! The fit is `k(x) ≈ c₀ + Σₙ [aₙ cos(2πn x/L) + bₙ sin(2πn x/L)]` over the chosen harmonics of the
//! span length `L` (span harmonics and the dropper-spacing harmonic), by linear least squares.
//!
//! ```no_run
//! # use dpcs_core::model::stiffness_profile::{contact_stiffness, CosineFit};
//! # fn demo(mesh: &dpcs_core::catenary::CatenaryMesh) -> Result<(), Box<dyn std::error::Error>> {
//! let xs: Vec<f64> = (0..=200).map(|i| 500.0 + i as f64 * 0.5).collect();
//! let profile = contact_stiffness(mesh, &xs)?;
//! let fit = CosineFit::fit(&profile.x, &profile.k, mesh.span_length, &[1, 2, 3, 7])?;
//! println!("k in [{}, {}] N/m, fit residual {} %", profile.k_min(), profile.k_max(), 100.0 * fit.max_rel_residual);
//! # Ok(()) }
//! ```

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use serde::{Deserialize, Serialize};

use crate::catenary::element::hermite;
use crate::catenary::CatenaryMesh;
use crate::error::ConfigError;

/// Why a stiffness profile could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StiffnessError {
    /// A sample point is not on the contact wire, or the input is otherwise invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The assembled stiffness is not positive definite (the catenary is not supported).
    #[error("catenary stiffness matrix is not positive definite: {0}")]
    NotPositiveDefinite(String),
}

/// Static contact-wire stiffness sampled along the line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StiffnessProfile {
    /// Sample positions \[m\].
    pub x: Vec<f64>,
    /// Stiffness at each position [N/m].
    pub k: Vec<f64>,
}

impl StiffnessProfile {
    /// Smallest sampled stiffness [N/m].
    pub fn k_min(&self) -> f64 {
        self.k.iter().copied().fold(f64::INFINITY, f64::min)
    }
    /// Largest sampled stiffness [N/m].
    pub fn k_max(&self) -> f64 {
        self.k.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
    /// Mean sampled stiffness [N/m].
    pub fn k_mean(&self) -> f64 {
        self.k.iter().sum::<f64>() / self.k.len().max(1) as f64
    }
}

/// Static stiffness of the contact wire at each point of `xs` (see the module doc).
pub fn contact_stiffness(
    mesh: &CatenaryMesh,
    xs: &[f64],
) -> Result<StiffnessProfile, StiffnessError> {
    if xs.is_empty() {
        return Err(ConfigError::invalid("stiffness.x", "no sample points").into());
    }
    let n = mesh.n_dof;
    let mut entries: Vec<Triplet<usize, usize, f64>> = mesh
        .stiffness_linear
        .iter()
        .map(|&(r, c, v)| Triplet::new(r, c, v))
        .collect();
    for d in &mesh.droppers {
        let dofs = [(d.dof_upper, 1.0), (d.dof_lower, -1.0)];
        for (a, sa) in dofs {
            for (b, sb) in dofs {
                if let (Some(a), Some(b)) = (a, b) {
                    entries.push(Triplet::new(a, b, sa * sb * d.stiffness));
                }
            }
        }
    }
    let k = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &entries)
        .map_err(|e| StiffnessError::NotPositiveDefinite(format!("{e:?}")))?;
    let llt = k
        .sp_cholesky(Side::Lower)
        .map_err(|e| StiffnessError::NotPositiveDefinite(format!("{e:?}")))?;

    // All unit loads at once: one column per sample point.
    let mut rhs = Mat::<f64>::zeros(n, xs.len());
    let mut weights = Vec::with_capacity(xs.len());
    for (j, &x) in xs.iter().enumerate() {
        let (ie, s) = mesh.locate(x).ok_or_else(|| {
            let (a, b) = mesh.contact_range();
            ConfigError::out_of_range(
                format!("stiffness.x[{j}]"),
                x,
                format!("in [{a}, {b}] (the contact wire)"),
            )
        })?;
        let e = &mesh.contact_wire[ie];
        let w = hermite(s, e.length);
        for (dof, wi) in e.dofs.iter().zip(w) {
            if let Some(d) = dof {
                rhs[(*d, j)] += wi;
            }
        }
        weights.push((e.dofs, w));
    }
    llt.solve_in_place(rhs.as_mut());
    let mut kx = Vec::with_capacity(xs.len());
    for (j, (dofs, w)) in weights.iter().enumerate() {
        let defl: f64 = dofs
            .iter()
            .zip(w)
            .filter_map(|(d, wi)| d.map(|d| rhs[(d, j)] * wi))
            .sum();
        if defl.is_nan() || defl <= 0.0 {
            return Err(StiffnessError::NotPositiveDefinite(format!(
                "non-positive deflection {defl} at x = {}",
                xs[j]
            )));
        }
        kx.push(1.0 / defl);
    }
    Ok(StiffnessProfile {
        x: xs.to_vec(),
        k: kx,
    })
}

/// A cosine/sine series in the span coordinate, fitted by least squares.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CosineFit {
    /// Period \[m\] (the span length).
    pub period: f64,
    /// Constant term `c₀` [N/m].
    pub mean: f64,
    /// Harmonic numbers `n`.
    pub harmonics: Vec<usize>,
    /// Cosine coefficients `aₙ` [N/m], one per harmonic.
    pub cos: Vec<f64>,
    /// Sine coefficients `bₙ` [N/m], one per harmonic.
    pub sin: Vec<f64>,
    /// RMS of the residual relative to the mean stiffness.
    pub rms_rel_residual: f64,
    /// Largest absolute residual relative to the mean stiffness.
    pub max_rel_residual: f64,
}

impl CosineFit {
    /// Fits the series over `harmonics` (each ≥ 1, distinct) of `period` to samples `(x, k)`.
    pub fn fit(
        x: &[f64],
        k: &[f64],
        period: f64,
        harmonics: &[usize],
    ) -> Result<Self, ConfigError> {
        crate::error::require_positive("fit.period", period)?;
        if x.len() != k.len() {
            return Err(ConfigError::invalid(
                "fit.k",
                format!("length {} differs from fit.x's {}", k.len(), x.len()),
            ));
        }
        let n_cols = 1 + 2 * harmonics.len();
        if x.len() < n_cols {
            return Err(ConfigError::invalid(
                "fit.x",
                format!("{} samples cannot fit {} coefficients", x.len(), n_cols),
            ));
        }
        if harmonics.contains(&0) {
            return Err(ConfigError::invalid(
                "fit.harmonics",
                "harmonic numbers must be >= 1",
            ));
        }
        let basis = |xi: f64, row: &mut [f64]| {
            row[0] = 1.0;
            for (i, &h) in harmonics.iter().enumerate() {
                let arg = 2.0 * std::f64::consts::PI * h as f64 * xi / period;
                row[1 + 2 * i] = arg.cos();
                row[2 + 2 * i] = arg.sin();
            }
        };
        let mut a = nalgebra::DMatrix::<f64>::zeros(x.len(), n_cols);
        let mut row = vec![0.0; n_cols];
        for (r, &xi) in x.iter().enumerate() {
            basis(xi, &mut row);
            for c in 0..n_cols {
                a[(r, c)] = row[c];
            }
        }
        let b = nalgebra::DVector::from_column_slice(k);
        let svd = a.clone().svd(true, true);
        let coef = svd
            .solve(&b, 1e-12)
            .map_err(|e| ConfigError::invalid("fit.x", format!("least squares failed: {e}")))?;
        let resid = &a * &coef - &b;
        let mean = coef[0];
        let scale = mean.abs().max(f64::MIN_POSITIVE);
        let rms = (resid.norm_squared() / x.len() as f64).sqrt() / scale;
        let max = resid.amax() / scale;
        Ok(Self {
            period,
            mean,
            harmonics: harmonics.to_vec(),
            cos: (0..harmonics.len()).map(|i| coef[1 + 2 * i]).collect(),
            sin: (0..harmonics.len()).map(|i| coef[2 + 2 * i]).collect(),
            rms_rel_residual: rms,
            max_rel_residual: max,
        })
    }

    /// The fitted stiffness at `x` [N/m].
    pub fn eval(&self, x: f64) -> f64 {
        let mut k = self.mean;
        for (i, &h) in self.harmonics.iter().enumerate() {
            let arg = 2.0 * std::f64::consts::PI * h as f64 * x / self.period;
            k += self.cos[i] * arg.cos() + self.sin[i] * arg.sin();
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catenary::single_wire::SingleWire;

    #[test]
    fn string_stiffness_matches_t_l_over_a_l_minus_a() {
        // EI → 0: a tensioned string's point-load stiffness is T·L/(a(L−a)). The Hermite mesh
        // keeps the slope continuous at the load, so it converges as O(element length): 0.05 m
        // elements land within 0.5 %.
        let (len, t) = (20.0, 20_000.0);
        let mesh = SingleWire {
            length: len,
            n_elements: 400,
            ei: 1e-6,
            tension: t,
            density: 1.35,
        }
        .build()
        .expect("valid wire");
        let xs = [2.5, 5.0, 10.0, 13.75];
        let p = contact_stiffness(&mesh, &xs).expect("solvable");
        for (x, k) in xs.iter().zip(&p.k) {
            let exact = t * len / (x * (len - x));
            assert!((k - exact).abs() / exact < 5e-3, "x={x}: {k} vs {exact}");
        }
    }

    #[test]
    fn point_off_the_wire_names_the_sample() {
        let mesh = SingleWire {
            length: 10.0,
            n_elements: 10,
            ei: 1.0,
            tension: 1000.0,
            density: 1.0,
        }
        .build()
        .expect("valid wire");
        let e = contact_stiffness(&mesh, &[5.0, 11.0]).unwrap_err();
        assert!(
            matches!(e, StiffnessError::Config(ConfigError::OutOfRange { ref field, .. }) if field == "stiffness.x[1]")
        );
    }

    #[test]
    fn fit_recovers_a_known_series() {
        let period = 50.0;
        let truth = |x: f64| {
            4000.0 - 600.0 * (2.0 * std::f64::consts::PI * x / period).cos()
                + 150.0 * (2.0 * std::f64::consts::PI * 7.0 * x / period).sin()
        };
        let x: Vec<f64> = (0..400).map(|i| i as f64 * 0.25).collect();
        let k: Vec<f64> = x.iter().map(|&xi| truth(xi)).collect();
        let f = CosineFit::fit(&x, &k, period, &[1, 2, 7]).expect("fit");
        assert!((f.mean - 4000.0).abs() < 1e-8);
        assert!((f.cos[0] + 600.0).abs() < 1e-8);
        assert!((f.sin[2] - 150.0).abs() < 1e-8);
        assert!(f.cos[1].abs() < 1e-8 && f.max_rel_residual < 1e-10);
        assert!((f.eval(12.3) - truth(12.3)).abs() < 1e-8);
    }
}
