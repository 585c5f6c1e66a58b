//! The catenary side of the control-oriented model: the contact-wire stiffness `k(x)` the
//! pantograph meets, sampled on the FEM catenary by unit-load stepping over central spans, its
//! cosine fit (span harmonics 1–3 and the dropper harmonic `round(L / dropper spacing)`), and the
//! polytope `[k_min, k_max]` the designs cover, widened by a relative margin on each side (default
//! 5 %: the fit is to the static, linearised stiffness and the dynamic stiffness seen by a moving
//! head differs; errata 6 in `docs/control-estimation.md`). Optionally the wire's damping at the
//! contact point, identified from the FEM.
//!
//! ```no_run
//! use dpcs_core::control::oriented_model::ControlOrientedModel;
//! # fn demo() -> Result<(), Box<dyn std::error::Error>> {
//! let cat = dpcs_core::catenary::CatenaryParams::wuhan_guangzhou().build()?;
//! let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05)?;
//! println!("k in [{:.0}, {:.0}] N/m", com.k_range[0], com.k_range[1]);
//! # Ok(()) }
//! ```

use serde::Serialize;

use crate::catenary::Catenary;
use crate::error::ConfigError;
use crate::model::stiffness_profile::{
    contact_stiffness, CosineFit, StiffnessError, StiffnessProfile,
};

/// Why a control-oriented model could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// Bad input.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The static stiffness could not be computed.
    #[error(transparent)]
    Stiffness(#[from] StiffnessError),
}

/// The catenary side of the control-oriented model.
#[derive(Debug, Clone, Serialize)]
pub struct ControlOrientedModel {
    /// Sampled static stiffness.
    pub profile: StiffnessProfile,
    /// Cosine fit of the profile.
    pub fit: CosineFit,
    /// Sampled minimum and maximum stiffness [N/m].
    pub k_sampled: [f64; 2],
    /// Polytope bounds after the margin [N/m].
    pub k_range: [f64; 2],
    /// Mean stiffness [N/m] (the estimator's model stiffness).
    pub k_mean: f64,
    /// Relative margin applied on each side of the sampled range.
    pub margin: f64,
    /// Wire damping `c_w` at the contact point [N·s/m] (`F = k ỹ1 + c_w ỹ1'`); 0 = spring only
    /// (the seed's model). Set it with [`ControlOrientedModel::with_contact_damping`] from an
    /// identification (`dpcs::design::identify`); see `docs/learning-feedforward.md` §2.
    pub contact_damping: f64,
}

impl ControlOrientedModel {
    /// Stiffness over `spans` (≥ 1) central spans of `catenary` at 0.25 m, fitted, with the
    /// polytope widened by `margin` (in [0, 0.5)) on each side.
    pub fn from_catenary(
        catenary: &Catenary,
        spans: usize,
        margin: f64,
    ) -> Result<Self, ModelError> {
        let l = catenary.params.span_length;
        if !catenary.params.is_span_periodic() {
            // The fit below is a Fourier series in the span period.
            return Err(ConfigError::invalid(
                "catenary.span_lengths",
                "the control-oriented model fits a stiffness periodic in the span: active control needs equal spans with one dropper layout",
            )
            .into());
        }
        let (x0, _) = catenary.params.central_spans("com.spans", spans)?;
        if !(margin.is_finite() && (0.0..0.5).contains(&margin)) {
            return Err(ConfigError::out_of_range("com.margin", margin, "in [0, 0.5)").into());
        }
        let samples = (spans as f64 * l / 0.25).round() as usize;
        let xs: Vec<f64> = (0..=samples)
            .map(|i| x0 + i as f64 * spans as f64 * l / samples as f64)
            .collect();
        let profile = contact_stiffness(&catenary.mesh, &xs)?;
        let mut harmonics = vec![1, 2, 3];
        let dh = dropper_harmonic(&catenary.params.droppers.positions, l);
        for h in [dh.saturating_sub(1), dh, dh + 1] {
            if h > 3 && !harmonics.contains(&h) {
                harmonics.push(h);
            }
        }
        let fit = CosineFit::fit(&profile.x, &profile.k, l, &harmonics)?;
        let (kmin, kmax) = (profile.k_min(), profile.k_max());
        Ok(Self {
            k_mean: profile.k_mean(),
            k_sampled: [kmin, kmax],
            k_range: [kmin * (1.0 - margin), kmax * (1.0 + margin)],
            margin,
            fit,
            profile,
            contact_damping: 0.0,
        })
    }

    /// The same model with the wire's damping `c_w` [N·s/m] (finite, ≥ 0; field `com.contact_damping`).
    pub fn with_contact_damping(mut self, c_w: f64) -> Result<Self, ModelError> {
        crate::error::require_non_negative("com.contact_damping", c_w)?;
        self.contact_damping = c_w;
        Ok(self)
    }
}

/// The harmonic of the span length that matches the mean dropper spacing.
fn dropper_harmonic(positions: &[f64], span: f64) -> usize {
    if positions.len() < 2 {
        return 0;
    }
    let spacing = (positions[positions.len() - 1] - positions[0]) / (positions.len() - 1) as f64;
    (span / spacing).round() as usize
}
