//! Robust H∞ state-feedback synthesis for polytopic plants with an input delay and |u| ≤ u_max.
//!
//! ```no_run
//! use dpcs_lmi::synth::{synthesise, Controller, ForceLimit, PolytopicPlant, SynthesisSettings};
//! # fn plant() -> PolytopicPlant { unimplemented!() }
//! let plant: PolytopicPlant = plant();
//! let force = ForceLimit { u_max: vec![100.0], rho: 1e3 };
//! let s = synthesise(&plant, Controller::IntervalDelay { h1: 0.0, h2: 0.03 }, Some(&force),
//!                    &SynthesisSettings::default()).unwrap();
//! if let (Some(k), Some(gamma)) = (&s.gain, s.gamma) { println!("K = {k}, γ = {gamma}"); }
//! ```
//!
//! * Controller I ([`Controller::NoDelay`]): §B.2, X symmetric, `K = Y X⁻¹`.
//! * Controller II ([`Controller::ConstantDelay`]): §C.2, descriptor + Jensen, `P3 = ε P2`.
//! * Controller III ([`Controller::IntervalDelay`]): §D.4 for `h1 = 0`, §D.3 for `h1 > 0`, with the
//!   reciprocally convex coupling and the force bound.
//! * [`DelayBound::Wirtinger`] replaces Jensen's inequality in II and III by the Wirtinger-based
//!   one with a state-integral-augmented functional (derivation in the `wirtinger` module source):
//!   less conservative, never worse at a fixed ε, larger LMIs.
//! * [`certify`] runs the same γ search for a given gain (analysis: `Y = K X`).
//!
//! γ is minimised by geometric bisection over margin-maximisation problems at fixed γ (errata 3):
//! a γ is *feasible* only when Clarabel reports `Solved`, the margin `t*` is positive and every
//! LMI passes an eigenvalue check at the returned point; a failed solve counts as unknown, never
//! as a proof of infeasibility. The reported γ is always one with such a certificate.

mod assembly;
mod lmis;
mod outcome;
mod plant;
mod search;
mod spec;
mod verify;
mod wirtinger;

pub use outcome::{Evaluation, GammaPath, SearchStats, Synthesis, SynthesisStatus};
pub use plant::{PolytopicPlant, Scaling};
pub use spec::{Controller, DelayBound, EpsSearch, ForceLimit, GammaMethod, SynthesisSettings};
pub use verify::{verify, FrequencyPeak, Verification, VerifySettings};

use crate::error::LmiError;
use nalgebra::DMatrix;
use search::search;

/// Designs a robust H∞ state-feedback gain `u = K x` for `plant` (physical units).
///
/// Errors (typed, naming the argument) for bad delays (`delay.h`, `delay.h1`, `delay.h2`), force
/// limits (`force.u_max[i]`, `force.rho`), settings and scaling; the plant was validated by
/// [`PolytopicPlant::new`]. Infeasibility and solver failures are a [`SynthesisStatus`], not errors.
pub fn synthesise(
    plant: &PolytopicPlant,
    controller: Controller,
    force: Option<&ForceLimit>,
    settings: &SynthesisSettings,
) -> Result<Synthesis, LmiError> {
    search(plant, controller, force, settings, None)
}

/// Certifies a given gain `u = K x` (physical units, nu × n): the same LMIs and γ search as
/// [`synthesise`] with `Y = K X` fixed, so the result is the smallest γ (over the ε tried) for which
/// the LMIs prove `‖z‖₂ < γ‖w‖₂` (and, with `force`, `|u| ≤ u_max`) for this K. `gain` in the
/// result is `K` itself. With `B1 = 0`, `C1 = 0` it is a pure delay-dependent stability test.
///
/// Errors as [`synthesise`], plus `gain` of the wrong shape or with non-finite entries.
pub fn certify(
    plant: &PolytopicPlant,
    controller: Controller,
    gain: &DMatrix<f64>,
    force: Option<&ForceLimit>,
    settings: &SynthesisSettings,
) -> Result<Synthesis, LmiError> {
    let shape = (plant.n_inputs(), plant.n_states());
    if gain.shape() != shape {
        return Err(LmiError::Shape {
            context: "gain".into(),
            detail: format!(
                "is {:?}, expected {shape:?} (inputs × states)",
                gain.shape()
            ),
        });
    }
    if gain.iter().any(|v| !v.is_finite()) {
        return Err(LmiError::Shape {
            context: "gain".into(),
            detail: "has non-finite entries".into(),
        });
    }
    search(plant, controller, force, settings, Some(gain))
}
