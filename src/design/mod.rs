//! From the FEM catenary to controller gains: the control-oriented model (COM) and the LMI designs.
//!
//! 1. [`ControlOrientedModel::from_catenary`] (in dpcs-core's `control::oriented_model`): the
//!    contact-wire stiffness of the FEM catenary over central spans, its cosine fit and the
//!    stiffness polytope `[k_min, k_max]` with its margin.
//! 2. [`Designer`]: builds the §A.4 plant at the polytope vertices (2 for the nominal collector, 16
//!    for the (1/m1, c1, k1, k) box), synthesises Controllers I/II/III with `dpcs-lmi` and caches
//!    every gain by (controller, box), so a design for a delay is reused across speeds.
//!
//! ```no_run
//! use dpcs::core::control::oriented_model::ControlOrientedModel;
//! use dpcs::design::{DesignSettings, Designer};
//! use dpcs::lmi::synth::Controller;
//! # fn demo() -> Result<(), Box<dyn std::error::Error>> {
//! let cat = dpcs::core::catenary::CatenaryParams::wuhan_guangzhou().build()?;
//! let p = dpcs::core::pantograph::PantographParams::sss400plus();
//! let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05)?;
//! let mut designer = Designer::new(p, com, DesignSettings::default())?;
//! let ii = designer.design(Controller::ConstantDelay { h: 0.03 }, None)?;
//! println!("K = {:?}, γ = {}", ii.gain, ii.gamma);
//! # Ok(()) }
//! ```

pub mod identify;

use dpcs_core::control::closed_loop::GainDesign;
use dpcs_core::control::oriented_model::{ControlOrientedModel, ModelError};
use dpcs_core::control::plant::{
    box_vertices_with_damping, stiffness_vertices_with_damping, OutputWeights, PlantVertex,
    UncertaintyBox,
};
use dpcs_core::error::{require_positive, ConfigError};
use dpcs_core::model::stiffness_profile::StiffnessError;
use dpcs_core::pantograph::PantographParams;
use dpcs_lmi::synth::{
    synthesise, Controller, DelayBound, EpsSearch, ForceLimit, PolytopicPlant, Scaling,
    SynthesisSettings, SynthesisStatus,
};
use dpcs_lmi::LmiError;
use serde::Serialize;

/// The plant of the LMI syntheses from the control-oriented model's vertices: each vertex's
/// `A`, `B1`, `C1`; `B2`, `D11`, `D12` (the same at every vertex) from the first.
///
/// Errors: no vertices, inconsistent shapes ([`LmiError::Shape`]).
pub fn polytopic_plant(vertices: &[PlantVertex]) -> Result<PolytopicPlant, LmiError> {
    let shared = |f: fn(&PlantVertex) -> &nalgebra::DMatrix<f64>| {
        vertices
            .first()
            .map_or_else(|| nalgebra::DMatrix::zeros(0, 0), |v| f(v).clone())
    };
    PolytopicPlant::new(
        vertices.iter().map(|v| v.plant.a.clone()).collect(),
        vertices.iter().map(|v| v.plant.b1.clone()).collect(),
        vertices.iter().map(|v| v.plant.c1.clone()).collect(),
        shared(|v| &v.plant.b2),
        shared(|v| &v.plant.d11),
        shared(|v| &v.plant.d12),
    )
}

/// The scaling of the syntheses (`docs`: mm, 0.1 m/s, `u_max`, 10 N, 10 ms), which keeps the
/// LMI entries within a few decades of one.
pub fn design_scaling(u_max: f64) -> Scaling {
    Scaling {
        state: vec![1e-3, 1e-1, 1e-3, 1e-1, 1e-3, 1e-1, 1.0],
        input: u_max,
        disturbance: 10.0,
        time: 0.01,
    }
}

impl From<ModelError> for DesignError {
    fn from(e: ModelError) -> Self {
        match e {
            ModelError::Config(e) => Self::Config(e),
            ModelError::Stiffness(e) => Self::Stiffness(e),
        }
    }
}

/// What the closed loop needs of a controller: its label and the delay range it is certified
/// for.
pub fn gain_design(controller: Controller) -> GainDesign {
    GainDesign {
        label: controller.label(),
        delay_range: controller.delay_range(),
    }
}

/// Why a design could not be made.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// Bad input.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The static stiffness could not be computed.
    #[error(transparent)]
    Stiffness(#[from] StiffnessError),
    /// The LMI layer rejected the problem.
    #[error(transparent)]
    Lmi(#[from] LmiError),
    /// The synthesis found no certified gain.
    #[error("controller {controller} (delay {delay_ms:?} ms): synthesis status {status:?}, no certified gain")]
    NoGain {
        /// Controller label.
        controller: &'static str,
        /// Design delay range \[ms\].
        delay_ms: [f64; 2],
        /// Synthesis outcome.
        status: SynthesisStatus,
    },
}

/// Design weights and limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSettings {
    /// Output weights (qF, qξ, qu).
    pub weights: OutputWeights,
    /// Actuator force bound \[N\]; > 0.
    pub u_max: f64,
    /// ρ of the energy-to-peak force constraint (scaled units); > 0.
    pub rho: f64,
    /// Descriptor ε values tried for II and III, in this order (each after the first only
    /// tests whether it beats the best γ so far, so the likely best goes first: measured
    /// optima ε ≈ 10–17 for the nominal and the 16-vertex box designs, in the scaled units).
    pub eps_grid: Vec<f64>,
    /// ε refinement steps.
    pub eps_refine: usize,
    /// Integral inequality of the delay LMIs (II, III); default Jensen (the seed's). Wirtinger
    /// is less conservative (lower γ; the only one that certifies useful robust designs on the
    /// collector box) but its syntheses take 2–20× longer.
    pub delay_bound: DelayBound,
}

/// The defaults were chosen by `examples/weight_study.rs` (coordinate search over ρ, then qξ,
/// then qu, with qF = 1) on a calibration condition that is none of the seed's evaluated cases:
/// short catenary (10 spans), 330 km/h, Controller I without delay and II designed for and run at
/// a fixed 20 ms. Criterion: II's SD reduction on its worse pantograph, among points where neither
/// controller saturates and the mean force moves < 2 %. Only ρ changed from the first guess
/// (1e3 → 1e5): at ρ = 1e3 the force bound guarantees |u| ≤ u_max only for a disturbance energy
/// ‖d‖₂² ≤ ~3 N²·s (the FEM's is ~1e3 N²·s over two spans), so Controller I came out with
/// ‖K‖ ≈ 1.5e5 and saturated; qξ = 30 was best of {3, 10, 20, 30, 50, 100} and qu ∈ [0.01, 1]
/// hardly matters (errata 9).
impl Default for DesignSettings {
    fn default() -> Self {
        Self {
            weights: OutputWeights {
                q_force: 1.0,
                q_integral: 30.0,
                q_input: 0.1,
            },
            u_max: 100.0,
            rho: 1e5,
            eps_grid: vec![10.0, 30.0, 3.0, 1.0],
            eps_refine: 2,
            delay_bound: DelayBound::Jensen,
        }
    }
}

/// A certified gain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// Which controller (and design delay).
    pub controller: Controller,
    /// The collector box the design is robust to (`None` = nominal collector).
    pub uncertainty: Option<[f64; 3]>,
    /// State-feedback gain `ũ = K x`, x = [ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3', ξ] (SI).
    pub gain: [f64; 7],
    /// Guaranteed H∞ level γ.
    pub gamma: f64,
    /// Descriptor scalar ε of the design (II, III).
    pub eps: Option<f64>,
    /// Synthesis wall time \[s\].
    pub solve_s: f64,
}

/// Designs controllers for one pantograph on one COM, caching every result.
#[derive(Debug)]
pub struct Designer {
    pantograph: PantographParams,
    com: ControlOrientedModel,
    settings: DesignSettings,
    cache: Vec<Design>,
}

impl Designer {
    /// A designer; checks the settings.
    pub fn new(
        pantograph: PantographParams,
        com: ControlOrientedModel,
        settings: DesignSettings,
    ) -> Result<Self, DesignError> {
        require_positive("design.u_max", settings.u_max)?;
        require_positive("design.rho", settings.rho)?;
        settings.weights.validate()?;
        pantograph.validate("design.pantograph")?;
        Ok(Self {
            pantograph,
            com,
            settings,
            cache: Vec::new(),
        })
    }

    /// The COM the designs use.
    pub fn com(&self) -> &ControlOrientedModel {
        &self.com
    }

    /// The settings.
    pub fn settings(&self) -> &DesignSettings {
        &self.settings
    }

    /// Every design made so far.
    pub fn designs(&self) -> &[Design] {
        &self.cache
    }

    /// ε search and first γ bracket: Controller III on [0, h] takes the ε of a cached Controller
    /// II at h and its γ as the first trial (errata 8: the constant delay τ = h is III's binding
    /// case, γ_III ≈ γ_II; as `SynthesisSettings::seeded_by_constant_delay`), which cuts III's
    /// synthesis to a few solves; otherwise the grid of the settings and no hint.
    fn eps_search(
        &self,
        controller: Controller,
        key: Option<[f64; 3]>,
    ) -> (EpsSearch, Option<f64>) {
        if let Controller::IntervalDelay { h1, h2 } = controller {
            if h1 == 0.0 {
                let twin = self.cache.iter().find(|d| {
                    d.controller == Controller::ConstantDelay { h: h2 } && d.uncertainty == key
                });
                if let Some((e, gamma)) = twin.and_then(|d| Some((d.eps?, d.gamma))) {
                    return (EpsSearch::Fixed(e), Some(gamma));
                }
            }
        }
        let grid = EpsSearch::Grid {
            values: self.settings.eps_grid.clone(),
            refine: self.settings.eps_refine,
        };
        (grid, None)
    }

    /// The gain for `controller`, robust to the relative collector box `uncertainty` if given
    /// (`None`: nominal collector, 2 stiffness vertices). Cached.
    pub fn design(
        &mut self,
        controller: Controller,
        uncertainty: Option<UncertaintyBox>,
    ) -> Result<Design, DesignError> {
        let key = uncertainty.map(|u| [u.m1, u.c1, u.k1]);
        if let Some(d) = self
            .cache
            .iter()
            .find(|d| d.controller == controller && d.uncertainty == key)
        {
            return Ok(d.clone());
        }
        let [kmin, kmax] = self.com.k_range;
        let cw = self.com.contact_damping;
        let w = &self.settings.weights;
        let vertices = match &uncertainty {
            None => stiffness_vertices_with_damping(&self.pantograph, kmin, kmax, cw, w)?,
            Some(b) => box_vertices_with_damping(&self.pantograph, kmin, kmax, cw, b, w)?,
        };
        let plant = polytopic_plant(&vertices)?;
        let (eps, gamma_hint) = self.eps_search(controller, key);
        let settings = SynthesisSettings {
            scaling: design_scaling(self.settings.u_max),
            eps,
            gamma_hint,
            rel_tol: 1e-3,
            delay_bound: self.settings.delay_bound,
            // γ ≈ 2–10 for this plant; at γ = 1e4 (the default bracket) the fixed-γ SDPs come back
            // AlmostSolved and the bisection never starts.
            gamma_max: 300.0,
            ..Default::default()
        };
        let force = ForceLimit {
            u_max: vec![self.settings.u_max],
            rho: self.settings.rho,
        };
        let s = synthesise(&plant, controller, Some(&force), &settings)?;
        let range = controller.delay_range();
        let no_gain = || DesignError::NoGain {
            controller: controller.label(),
            delay_ms: [range[0] * 1e3, range[1] * 1e3],
            status: s.status,
        };
        let (k, gamma) = match (&s.gain, s.gamma) {
            (Some(k), Some(g)) if k.len() == 7 => (k, g),
            _ => return Err(no_gain()),
        };
        let mut gain = [0.0; 7];
        for (i, g) in gain.iter_mut().enumerate() {
            *g = k[(0, i)];
        }
        let d = Design {
            controller,
            uncertainty: key,
            gain,
            gamma,
            eps: s.eps,
            solve_s: s.stats.wall_time_s,
        };
        self.cache.push(d.clone());
        Ok(d)
    }
}
