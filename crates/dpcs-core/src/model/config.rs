//! Simulation settings: what [`crate::Model::build`] compiles.
//!
//! Flat structs of public fields with defaults; every field's doc gives its unit, default and
//! admissible range. Everything is validated by `Model::build`, which names the failing field.

use serde::{Deserialize, Serialize};

use crate::catenary::CatenaryMesh;
use crate::model::collector::CollectorSchedule;
use crate::pantograph::PantographParams;

/// Time integrator (fixed step, implicit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Integrator {
    /// Newmark average acceleration (γ = 1/2, β = 1/4): second order, no numerical damping,
    /// conserves the energy of a linear undamped system.
    Newmark,
    /// Hilber–Hughes–Taylor α: second order, damps high frequencies; `alpha` in [−1/3, 0]
    /// (0 is Newmark average acceleration).
    Hht {
        /// HHT parameter; in [−1/3, 0].
        alpha: f64,
    },
}

impl Integrator {
    /// The HHT α of this integrator (0 for Newmark).
    pub fn alpha(&self) -> f64 {
        match *self {
            Integrator::Newmark => 0.0,
            Integrator::Hht { alpha } => alpha,
        }
    }
}

/// How the step handles the moving contacts and slack droppers, which change the system matrix
/// by a few rank-one terms.
///
/// Written `low_rank` / `refactor` (scenario key `integrator.solver`); the CamelCase names of
/// older configuration files are still read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActiveSetSolver {
    /// Keep the factor of the matrix with all droppers taut and no contact fixed; correct it
    /// through a small dense capacitance (Woodbury) system. One multi-column sparse solve per
    /// step. The default: about 2× faster than `Refactor` on the default double-pantograph
    /// model (`cargo bench --bench step`).
    #[serde(alias = "LowRank")]
    LowRank,
    /// Refactor the full matrix (numeric factorisation, symbolic reused) on every active-set
    /// iteration of every step. The reference twin of `LowRank`.
    #[serde(alias = "Refactor")]
    Refactor,
}

/// The per-step linear solver of the low-rank path (the refactoring path always uses the sparse
/// Cholesky).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LinearSolver {
    /// Banded `L D Lᵀ` when the effective matrix's measured half-bandwidth is at most
    /// [`crate::linalg::band::MAX_HALF_BANDWIDTH`] (natural x-ordering of a catenary), else sparse.
    #[default]
    Auto,
    /// Banded `L D Lᵀ` with the damping folded into it and truncated influence columns; an error
    /// if the matrix is too wide.
    Banded,
    /// faer's sparse Cholesky with full influence columns: the reference twin.
    Sparse,
}

impl LinearSolver {
    /// Whether this is the default.
    pub fn is_auto(&self) -> bool {
        *self == LinearSolver::Auto
    }
}

/// Rayleigh damping of the catenary, `C = α M + β K` (K with all droppers taut).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rayleigh {
    /// Mass-proportional coefficient α [1/s]; default 0.0125; ≥ 0.
    pub alpha: f64,
    /// Stiffness-proportional coefficient β \[s\]; default 1e-4; ≥ 0.
    pub beta: f64,
}

impl Rayleigh {
    /// No damping.
    pub const NONE: Self = Self {
        alpha: 0.0,
        beta: 0.0,
    };
}

impl Default for Rayleigh {
    fn default() -> Self {
        Self {
            alpha: 0.0125,
            beta: 1.0e-4,
        }
    }
}

/// One pantograph on the train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PantographSetup {
    /// Lumped parameters.
    pub params: PantographParams,
    /// Position along the track at t = 0 \[m\]; the train runs towards +x, so the leading
    /// pantograph has the largest `x0`. Must stay on the contact wire for the whole run.
    pub x0: f64,
}

/// What the runner records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OutputPlan {
    /// Record pantograph signals (contact force, stage states) every `decimation` steps;
    /// default 1; ≥ 1.
    pub decimation: usize,
    /// Record support uplift and dropper forces every `field_decimation` steps; default 1; ≥ 1.
    pub field_decimation: usize,
    /// Record the uplift at every support; default true.
    pub supports: bool,
    /// Record every dropper's force; default false (memory: droppers × samples).
    pub droppers: bool,
}

impl Default for OutputPlan {
    fn default() -> Self {
        Self {
            decimation: 1,
            field_decimation: 1,
            supports: true,
            droppers: false,
        }
    }
}

/// Where the run starts. Written `static_equilibrium` / `undeformed` (scenario key
/// `integrator.initial`); the CamelCase names of older configuration files are still read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialCondition {
    /// Static equilibrium of the catenary and the pantographs in contact at their start
    /// positions (lift and aerodynamic forces applied, droppers allowed to slacken), at rest.
    #[serde(alias = "StaticEquilibrium")]
    StaticEquilibrium,
    /// Catenary at its equilibrium without pantograph load, pantographs unloaded, at rest.
    #[serde(alias = "Undeformed")]
    Undeformed,
}

/// Everything [`crate::Model::build`] needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// The linearised catenary.
    pub mesh: CatenaryMesh,
    /// The pantographs (any number, any spacing).
    pub pantographs: Vec<PantographSetup>,
    /// Train speed [km/h]; ≥ 0 and below the contact-wire wave speed.
    pub speed_kmh: f64,
    /// Time step \[s\]; default 1e-3; > 0.
    pub dt: f64,
    /// Simulated time \[s\]; > 0.
    pub duration: f64,
    /// Integrator; default HHT α = −0.05.
    pub integrator: Integrator,
    /// Penalty contact stiffness [N/m]; default 50 000; > 0.
    pub contact_stiffness: f64,
    /// Catenary Rayleigh damping; default α = 0.0125 1/s, β = 1e-4 s.
    pub rayleigh: Rayleigh,
    /// Active-set handling; default low-rank.
    pub solver: ActiveSetSolver,
    /// Output plan.
    pub output: OutputPlan,
    /// Initial condition; default static equilibrium.
    pub initial: InitialCondition,
    /// A displacement larger than this \[m\] counts as divergence; default 5; > 0.
    pub divergence_limit: f64,
    /// Active-set iterations per step before the step is accepted as is; default 20; ≥ 1.
    pub max_active_set_iterations: usize,
    /// Time-varying collector parameters (m1, c1, k1), one entry per pantograph (`None`: fixed at
    /// its `params`); default empty = none varies. See [`crate::model::collector`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub collector_variation: Vec<Option<CollectorSchedule>>,
    /// Per-step linear solver of the low-rank path; default automatic (banded when narrow).
    #[serde(default, skip_serializing_if = "LinearSolver::is_auto")]
    pub linear_solver: LinearSolver,
    /// Threads one step runs on: 1 (default) or 2. With 2, the banded split step hands half of
    /// its passes (mass product, block solves, update) to a helper thread owned by the
    /// [`crate::Workspace`]; the results are the same to the bit. Other solvers use one thread.
    /// Worth it for a single run; a batch that already keeps every core busy gains nothing.
    #[serde(default = "one_thread", skip_serializing_if = "is_one_thread")]
    pub step_threads: usize,
}

fn one_thread() -> usize {
    1
}

fn is_one_thread(n: &usize) -> bool {
    *n == 1
}

impl SimConfig {
    /// Settings with the defaults above for `mesh`, `pantographs`, `speed_kmh` and `duration`.
    pub fn new(
        mesh: CatenaryMesh,
        pantographs: Vec<PantographSetup>,
        speed_kmh: f64,
        duration: f64,
    ) -> Self {
        Self {
            mesh,
            pantographs,
            speed_kmh,
            dt: 1.0e-3,
            duration,
            integrator: Integrator::Hht { alpha: -0.05 },
            contact_stiffness: 50_000.0,
            rayleigh: Rayleigh::default(),
            solver: ActiveSetSolver::LowRank,
            output: OutputPlan::default(),
            initial: InitialCondition::StaticEquilibrium,
            divergence_limit: 5.0,
            max_active_set_iterations: 20,
            collector_variation: Vec::new(),
            linear_solver: LinearSolver::Auto,
            step_threads: 1,
        }
    }

    /// Settings for a built catenary: its mesh and its Rayleigh damping, defaults otherwise.
    pub fn for_catenary(
        catenary: &crate::catenary::Catenary,
        pantographs: Vec<PantographSetup>,
        speed_kmh: f64,
        duration: f64,
    ) -> Self {
        let r = catenary.rayleigh();
        Self {
            rayleigh: Rayleigh {
                alpha: r.alpha,
                beta: r.beta,
            },
            ..Self::new(catenary.mesh.clone(), pantographs, speed_kmh, duration)
        }
    }

    /// Train speed [m/s].
    pub fn speed(&self) -> f64 {
        self.speed_kmh / 3.6
    }
}
