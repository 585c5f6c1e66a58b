//! The compiled, immutable model: DOF layout, assembled matrices, integrator constants, the
//! factorisation of the effective matrix and the static initial condition.
//!
//! Unknowns: `q = [catenary DOFs (mesh numbering) | pantograph 0 stages | pantograph 1 stages …]`,
//! displacements from the catenary's static equilibrium. The linear part of the system is
//! `M q̈ + C q̇ + K q = F`, with `K` = wires + all droppers taut + pantograph springs and `C` =
//! Rayleigh damping of the catenary (`α M + β K`, droppers taut) + pantograph dampers. Contacts
//! and slack droppers enter as rank-one terms (see [`crate::step`](mod@crate::step)).
//!
//! ```
//! use dpcs_core::catenary::single_wire::SingleWire;
//! use dpcs_core::{Model, PantographSetup, SimConfig, State, Workspace};
//! use dpcs_core::pantograph::PantographParams;
//! let mesh = SingleWire { length: 100.0, n_elements: 200, ei: 195.0, tension: 20e3, density: 1.35 }
//!     .build().unwrap();
//! let p = PantographSetup { params: PantographParams::sss400plus(), x0: 20.0 };
//! let model = Model::build(&SimConfig::new(mesh, vec![p], 200.0, 0.5)).unwrap();
//! let mut state = State::new(&model);
//! let mut ws = Workspace::new(&model);
//! for _ in 0..100 {
//!     dpcs_core::step(&model, &mut state, &mut ws, &[0.0]).unwrap();
//! }
//! assert!(state.contacts[0].force > 0.0);
//! ```

pub(crate) mod banded_system;
pub mod collector;
pub mod config;
pub mod contact;
pub(crate) mod dropper;
pub mod error;
pub(crate) mod initial_equilibrium;
pub mod newmark;
pub mod place;
pub mod state;
pub mod stiffness_profile;

use crate::catenary::CatenaryMesh;
use crate::error::{require_non_negative, require_positive, ConfigError};
use crate::linalg::band::BandError;
use crate::linalg::sparse_cholesky::{Cholesky, SymPattern};
use crate::linalg::split_band::{Lanes, LANES};
use crate::model::banded_system::BandedData;
use crate::model::collector::CollectorParams;
use crate::model::config::{
    ActiveSetSolver, InitialCondition, Integrator, LinearSolver, SimConfig,
};
use crate::model::contact::ContactVector;
pub(crate) use crate::model::dropper::DropperVec;
use crate::model::error::{BuildError, BuiltMatrix};
use crate::model::initial_equilibrium::{static_equilibrium, StaticProblem};
use crate::model::newmark::fold_coefficients;
pub use crate::model::newmark::StepCoefficients;
use crate::model::place::Place;
use crate::pantograph::dynamics;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::Mat;

/// The compiled model (immutable; build once, step many times).
#[derive(Debug)]
pub struct Model {
    pub(crate) config: SimConfig,
    pub(crate) n_cat: usize,
    pub(crate) n_dof: usize,
    pub(crate) speed: f64,
    pub(crate) n_steps: u64,
    pub(crate) coef: StepCoefficients,
    pub(crate) panto_first: Vec<usize>,
    pub(crate) panto_force: Vec<Vec<f64>>,
    pub(crate) panto_ref_z: Vec<f64>,
    pub(crate) contact_z: Vec<[f64; 2]>,
    pub(crate) droppers: Vec<DropperVec>,
    pub(crate) dof_place: Vec<Place>,
    /// Base pattern (no contact couplings) and its matrices.
    pub(crate) pattern: SymPattern,
    pub(crate) mass: Vec<f64>,
    pub(crate) damping: Vec<f64>,
    pub(crate) stiffness: Vec<f64>,
    /// Factor of the effective matrix (all droppers taut, no contact).
    pub(crate) factor: Cholesky,
    /// The banded step's factor and columns (low-rank path, narrow band); `None`: faer path.
    pub(crate) banded: Option<BandedData>,
    /// `A⁻¹ v_d` of every dropper, column-major `n_dof × n_droppers` (low-rank solver only).
    pub(crate) dropper_cols: Vec<f64>,
    /// `v_dᵀ A⁻¹ v_e` of every dropper pair, row-major (low-rank solver only).
    pub(crate) dropper_gram: Vec<f64>,
    /// Pattern with every head–contact-wire coupling (refactor path, statics).
    pub(crate) full_pattern: SymPattern,
    /// Effective matrix on `full_pattern`.
    pub(crate) full_effective: Vec<f64>,
    /// Static initial displacement.
    pub(crate) initial_q: Vec<f64>,
    /// Configured collector (stage 0) of each pantograph: the parameters `M`, `C`, `K` hold.
    pub(crate) collector_nominal: Vec<CollectorParams>,
    /// Head DOF and stage-1 DOF (`None` for a one-stage chain) of each pantograph.
    pub(crate) collector_dofs: Vec<(usize, Option<usize>)>,
    /// Whether any pantograph's collector varies ([`SimConfig::collector_variation`]).
    pub(crate) collector_varies: bool,
    /// `A⁻¹ e_h` and `A⁻¹ d` (`d = e_h − e_{h+1}`) of every pantograph, column-major
    /// `n_dof × 2 n_pantographs` (low-rank solver with collector variation only).
    pub(crate) collector_cols: Vec<f64>,
    /// Row `k` of `2 n_pantographs` rows: `v_kᵀ A⁻¹ v` for every dropper, then for every collector
    /// term (contiguous, so the active-set loop does not stride through `dropper_cols`).
    pub(crate) collector_gram: Vec<f64>,
}

fn place_of_dofs(
    mesh: &CatenaryMesh,
    n_dof: usize,
    panto_first: &[usize],
    stages: &[usize],
) -> Vec<Place> {
    let mut places = vec![
        Place::Pantograph {
            index: usize::MAX,
            stage: usize::MAX
        };
        n_dof
    ];
    for n in &mesh.nodes {
        if let Some(d) = n.dof_w {
            places[d] = Place::Catenary {
                dof: d,
                x: n.x,
                wire: n.wire,
                rotation: false,
            };
        }
        if let Some(d) = n.dof_theta {
            places[d] = Place::Catenary {
                dof: d,
                x: n.x,
                wire: n.wire,
                rotation: true,
            };
        }
    }
    for (p, (&first, &ns)) in panto_first.iter().zip(stages).enumerate() {
        for s in 0..ns {
            places[first + s] = Place::Pantograph { index: p, stage: s };
        }
    }
    places
}

/// Equilibrium height of each contact-wire element's ends, from the mesh nodes.
fn contact_heights(mesh: &CatenaryMesh) -> Result<Vec<[f64; 2]>, ConfigError> {
    let mut nodes: Vec<(f64, f64)> = mesh
        .nodes
        .iter()
        .filter(|n| n.wire == crate::catenary::WireKind::Contact)
        .map(|n| (n.x, n.z))
        .collect();
    nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let height = |x: f64| -> Option<f64> {
        let i = nodes.partition_point(|n| n.0 < x - 1e-9);
        nodes
            .get(i)
            .filter(|n| (n.0 - x).abs() <= 1e-6)
            .map(|n| n.1)
    };
    mesh.contact_wire
        .iter()
        .enumerate()
        .map(|(i, e)| match (height(e.x0), height(e.x0 + e.length)) {
            (Some(a), Some(b)) => Ok([a, b]),
            _ => Err(ConfigError::invalid(
                format!("mesh.contact_wire[{i}]"),
                "no contact-wire node at the element's ends",
            )),
        })
        .collect()
}

fn validate(cfg: &SimConfig) -> Result<(), ConfigError> {
    let mesh = &cfg.mesh;
    if mesh.contact_wire.is_empty() {
        return Err(ConfigError::invalid(
            "mesh.contact_wire",
            "no contact-wire elements",
        ));
    }
    require_positive("mesh.contact_tension", mesh.contact_tension)?;
    require_positive("mesh.contact_density", mesh.contact_density)?;
    require_positive("dt", cfg.dt)?;
    require_positive("duration", cfg.duration)?;
    require_non_negative("speed_kmh", cfg.speed_kmh)?;
    let c = mesh.wave_speed();
    if cfg.speed() >= c {
        return Err(ConfigError::out_of_range(
            "speed_kmh",
            cfg.speed_kmh,
            format!("< {:.1} (contact-wire wave speed √(T/ρ))", c * 3.6),
        ));
    }
    check_step(cfg)?;
    require_positive("contact_stiffness", cfg.contact_stiffness)?;
    require_non_negative("rayleigh.alpha", cfg.rayleigh.alpha)?;
    require_non_negative("rayleigh.beta", cfg.rayleigh.beta)?;
    require_positive("divergence_limit", cfg.divergence_limit)?;
    if !(1..=2).contains(&cfg.step_threads) {
        return Err(ConfigError::out_of_range(
            "step_threads",
            cfg.step_threads as f64,
            "1 or 2",
        ));
    }
    if let Integrator::Hht { alpha } = cfg.integrator {
        if !(alpha.is_finite() && (-1.0 / 3.0..=0.0).contains(&alpha)) {
            return Err(ConfigError::out_of_range(
                "integrator.alpha",
                alpha,
                "in [-1/3, 0]",
            ));
        }
    }
    check_samples(cfg)?;
    if cfg.max_active_set_iterations == 0 {
        return Err(ConfigError::out_of_range(
            "max_active_set_iterations",
            0.0,
            ">= 1",
        ));
    }
    let (a, b) = mesh.contact_range();
    let travel = cfg.speed() * cfg.duration;
    for (i, p) in cfg.pantographs.iter().enumerate() {
        p.params.validate(&format!("pantographs[{i}].params"))?;
        let field = format!("pantographs[{i}].x0");
        if !p.x0.is_finite() || p.x0 < a || p.x0 > b {
            return Err(ConfigError::out_of_range(
                field,
                p.x0,
                format!("on the contact wire, in [{a}, {b}] m"),
            ));
        }
        if p.x0 + travel > b {
            return Err(ConfigError::out_of_range(
                field,
                p.x0,
                format!(
                    "<= {:.3} m so that it stays on the wire for {} s at {} km/h",
                    b - travel,
                    cfg.duration,
                    cfg.speed_kmh
                ),
            ));
        }
    }
    let cv = &cfg.collector_variation;
    if !cv.is_empty() && cv.len() != cfg.pantographs.len() {
        return Err(ConfigError::invalid(
            "collector_variation",
            format!(
                "{} entries for {} pantographs (give one per pantograph, or none)",
                cv.len(),
                cfg.pantographs.len()
            ),
        ));
    }
    let n_steps = (cfg.duration / cfg.dt).round().max(1.0) as u64;
    for (i, s) in cv.iter().enumerate() {
        if let Some(s) = s {
            s.validate(&format!("collector_variation[{i}]"), n_steps)?;
        }
    }
    for (i, d) in mesh.droppers.iter().enumerate() {
        require_positive(&format!("mesh.droppers[{i}].stiffness"), d.stiffness)?;
        require_non_negative(&format!("mesh.droppers[{i}].pretension"), d.pretension)?;
        for (name, dof) in [("dof_upper", d.dof_upper), ("dof_lower", d.dof_lower)] {
            if dof.is_some_and(|k| k >= mesh.n_dof) {
                return Err(ConfigError::invalid(
                    format!("mesh.droppers[{i}].{name}"),
                    format!("DOF beyond the mesh's {} DOFs", mesh.n_dof),
                ));
            }
        }
    }
    for (name, t) in [
        ("mesh.mass", &mesh.mass),
        ("mesh.stiffness_linear", &mesh.stiffness_linear),
    ] {
        if let Some(k) = t
            .iter()
            .position(|&(r, c, v)| r >= mesh.n_dof || c >= mesh.n_dof || !v.is_finite())
        {
            return Err(ConfigError::invalid(
                format!("{name}[{k}]"),
                "index beyond n_dof or non-finite value",
            ));
        }
    }
    Ok(())
}

/// Most steps one run may take: 10⁸ (a day of simulated time at 1 ms).
pub const MAX_STEPS: f64 = 1.0e8;
/// Most samples one recorded signal may hold in memory: 10⁶ (1000 s at 1 kHz; 8 MB per signal).
pub const MAX_SAMPLES: f64 = 1.0e6;

/// The step size against the mesh and the run length.
///
/// The contact point moves `v·dt` per step and the contact force acts through the Hermite shape
/// functions of the element it is in at the step's end. If `v·dt` exceeds the shortest
/// contact-wire element, the point can step over that element: its nodes never carry the contact
/// load and the passage is aliased onto the coarser grid of step positions. So
/// `dt ≤ h_min / v` (no bound at v = 0). The step count `duration / dt` is capped at
/// [`MAX_STEPS`] so that a tiny step is refused rather than left to run for ever.
fn check_step(cfg: &SimConfig) -> Result<(), ConfigError> {
    let h_min = cfg
        .mesh
        .contact_wire
        .iter()
        .map(|e| e.length)
        .fold(f64::INFINITY, f64::min);
    let v = cfg.speed();
    if v * cfg.dt > h_min {
        return Err(ConfigError::out_of_range(
            "dt",
            cfg.dt,
            format!(
                "<= {:.4e} s: at {} km/h the contact point must not step over the shortest contact-wire element ({h_min:.4} m) in one step (dt <= h_min / v)",
                h_min / v,
                cfg.speed_kmh
            ),
        ));
    }
    if cfg.duration / cfg.dt > MAX_STEPS {
        return Err(ConfigError::out_of_range(
            "dt",
            cfg.dt,
            format!(
                ">= {:.4e} s: a run of {} s may take at most {MAX_STEPS:e} steps",
                cfg.duration / MAX_STEPS,
                cfg.duration
            ),
        ));
    }
    Ok(())
}

/// The recorded signals against [`MAX_SAMPLES`] (they are preallocated for the whole run).
fn check_samples(cfg: &SimConfig) -> Result<(), ConfigError> {
    let steps = (cfg.duration / cfg.dt).round().max(1.0);
    for (field, decimation) in [
        ("output.decimation", cfg.output.decimation),
        ("output.field_decimation", cfg.output.field_decimation),
    ] {
        if decimation == 0 {
            return Err(ConfigError::out_of_range(field, 0.0, ">= 1"));
        }
        if steps / decimation as f64 + 1.0 > MAX_SAMPLES {
            return Err(ConfigError::out_of_range(
                field,
                decimation as f64,
                format!(
                    ">= {}: {steps} steps, at most {MAX_SAMPLES:e} samples per signal are kept in memory",
                    (steps / (MAX_SAMPLES - 1.0)).ceil()
                ),
            ));
        }
    }
    Ok(())
}

/// Entries of the collector spring vector `d = e_h − e_{h+1}` (`e_h` for a one-stage chain).
pub(crate) fn spring_entries((h, next): (usize, Option<usize>)) -> ([(usize, f64); 2], usize) {
    match next {
        Some(j) => ([(h, 1.0), (j, -1.0)], 2),
        None => ([(h, 1.0), (h, 0.0)], 1),
    }
}

impl Model {
    /// Validates `config`, assembles the matrices, factorises the effective matrix (symbolic
    /// analysis once), precomputes the low-rank dropper data and finds the static initial state.
    pub fn build(config: &SimConfig) -> Result<Model, BuildError> {
        validate(config)?;
        let cfg = config.clone();
        let mesh = &cfg.mesh;
        let n_cat = mesh.n_dof;
        let mut panto_first = Vec::with_capacity(cfg.pantographs.len());
        let mut n_dof = n_cat;
        for p in &cfg.pantographs {
            panto_first.push(n_dof);
            n_dof += p.params.n_stages();
        }
        let stages: Vec<usize> = cfg
            .pantographs
            .iter()
            .map(|p| p.params.n_stages())
            .collect();
        let droppers: Vec<DropperVec> = mesh.droppers.iter().map(DropperVec::of).collect();

        // Triplets of the catenary (with taut droppers) and the pantographs.
        let mut k_cat: Vec<(usize, usize, f64)> = mesh.stiffness_linear.clone();
        for d in &droppers {
            let (e, n) = d.entries();
            for &(i, a) in &e[..n] {
                for &(j, b) in &e[..n] {
                    k_cat.push((i, j, d.stiffness * a * b));
                }
            }
        }
        let mut m_all = mesh.mass.clone();
        let mut k_p = Vec::new();
        let mut c_p = Vec::new();
        for (p, &first) in cfg.pantographs.iter().zip(&panto_first) {
            dynamics::mass_triplets(&p.params, first, &mut m_all);
            dynamics::stiffness_triplets(&p.params, first, &mut k_p);
            dynamics::damping_triplets(&p.params, first, &mut c_p);
        }
        let base_entries = || {
            m_all
                .iter()
                .chain(&k_cat)
                .chain(&k_p)
                .chain(&c_p)
                .map(|&(r, c, _)| (r, c))
        };
        let pattern = SymPattern::from_entries(n_dof, base_entries());
        let mut contact_entries = Vec::new();
        for &first in &panto_first {
            for e in &mesh.contact_wire {
                let ds: Vec<usize> = e.dofs.iter().flatten().copied().collect();
                for &a in &ds {
                    contact_entries.push((first, a));
                    for &b in &ds {
                        contact_entries.push((a, b));
                    }
                }
            }
        }
        let full_pattern =
            SymPattern::from_entries(n_dof, base_entries().chain(contact_entries.iter().copied()));

        let coef = StepCoefficients::new(cfg.integrator, cfg.dt);
        let assemble = |pat: &SymPattern| {
            let nnz = pat.nnz();
            let (mut m, mut c, mut k) = (vec![0.0; nnz], vec![0.0; nnz], vec![0.0; nnz]);
            pat.scatter(&m_all, 1.0, &mut m);
            pat.scatter(&k_cat, 1.0, &mut k);
            pat.scatter(&k_p, 1.0, &mut k);
            // Rayleigh on the catenary only: α M_cat + β K_cat.
            pat.scatter(&mesh.mass, cfg.rayleigh.alpha, &mut c);
            pat.scatter(&k_cat, cfg.rayleigh.beta, &mut c);
            pat.scatter(&c_p, 1.0, &mut c);
            let w = 1.0 + coef.alpha;
            let eff: Vec<f64> = (0..nnz)
                .map(|i| coef.a0 * m[i] + w * coef.a1 * c[i] + w * k[i])
                .collect();
            (m, c, k, eff)
        };
        let (mass, damping, stiffness, effective) = assemble(&pattern);
        // `effective` is only needed for the first factorisation.
        let (_, _, mut full_stiffness, full_effective) = assemble(&full_pattern);
        let collector_nominal: Vec<CollectorParams> = cfg
            .pantographs
            .iter()
            .map(|p| {
                CollectorParams::of(&p.params).unwrap_or(CollectorParams {
                    mass: 0.0,
                    damping: 0.0,
                    stiffness: 0.0,
                })
            })
            .collect();
        let collector_dofs: Vec<(usize, Option<usize>)> = panto_first
            .iter()
            .zip(&stages)
            .map(|(&h, &ns)| (h, (ns > 1).then_some(h + 1)))
            .collect();
        let collector_varies = cfg.collector_variation.iter().any(Option::is_some);
        // The static equilibrium holds with the step-0 collector stiffness.
        for (p, s) in cfg.collector_variation.iter().enumerate() {
            if let Some(c0) = s.as_ref().and_then(|s| s.at(0)) {
                let dk = c0.stiffness - collector_nominal[p].stiffness;
                let (e, m) = spring_entries(collector_dofs[p]);
                full_pattern.add_rank_one(dk, &e[..m], &mut full_stiffness);
            }
        }
        let dof_place = place_of_dofs(mesh, n_dof, &panto_first, &stages);
        let banded = match (cfg.solver, cfg.linear_solver) {
            (ActiveSetSolver::LowRank, LinearSolver::Auto | LinearSolver::Banded) => {
                let ranges: Vec<(usize, usize)> = panto_first
                    .iter()
                    .copied()
                    .zip(stages.iter().copied())
                    .collect();
                let contact_dofs: Vec<[Option<usize>; 4]> =
                    mesh.contact_wire.iter().map(|e| e.dofs).collect();
                match BandedData::build(
                    &pattern,
                    &effective,
                    &mass,
                    n_cat,
                    fold_coefficients(&coef, cfg.rayleigh.alpha, cfg.rayleigh.beta),
                    &ranges,
                    &droppers,
                    &contact_dofs,
                    collector_varies.then_some(&collector_dofs[..]),
                ) {
                    Ok(b) => Some(b),
                    Err(BandError::TooWide { .. }) if cfg.linear_solver == LinearSolver::Auto => {
                        None
                    }
                    Err(BandError::TooWide {
                        half_bandwidth,
                        max,
                    }) => {
                        return Err(ConfigError::out_of_range(
                            "linear_solver",
                            half_bandwidth as f64,
                            format!("a half-bandwidth <= {max} for Banded (use Auto or Sparse)"),
                        )
                        .into())
                    }
                    Err(BandError::NotPositiveDefinite { pivot, .. }) => {
                        return Err(BuildError::NotPositiveDefinite {
                            matrix: BuiltMatrix::Effective,
                            pivot,
                            place: dof_place[pivot],
                        })
                    }
                }
            }
            _ => None,
        };

        let factor = Cholesky::new(&pattern, &effective)
            .map_err(|e| e.in_build(BuiltMatrix::Effective, &dof_place))?;

        // Low-rank data: A⁻¹ v_d for every dropper and the dropper Gram matrix.
        let nd = droppers.len();
        let (mut dropper_cols, mut dropper_gram) = (Vec::new(), Vec::new());
        let mut collector_cols = Vec::new();
        let mut collector_gram = Vec::new();
        let banded = match banded {
            Some((b, dg, cg)) => {
                dropper_gram = dg;
                collector_gram = cg;
                Some(b)
            }
            None => None,
        };
        if banded.is_none() && cfg.solver == ActiveSetSolver::LowRank && nd > 0 {
            let mut w = Mat::<f64>::zeros(n_dof, nd);
            for (j, d) in droppers.iter().enumerate() {
                d.axpy(1.0, w.col_as_slice_mut(j));
            }
            let mut buf = MemBuffer::new(factor.solve_scratch(nd));
            factor.solve_in_place(w.as_mut(), MemStack::new(&mut buf));
            dropper_gram = vec![0.0; nd * nd];
            for i in 0..nd {
                for j in 0..nd {
                    dropper_gram[i * nd + j] = droppers[i].dot(w.col_as_slice(j));
                }
            }
            dropper_cols = Vec::with_capacity(n_dof * nd);
            for j in 0..nd {
                dropper_cols.extend_from_slice(w.col_as_slice(j));
            }
        }

        // Low-rank data of the collector corrections.
        if banded.is_none() && collector_varies && cfg.solver == ActiveSetSolver::LowRank {
            let np = panto_first.len();
            let mut w = Mat::<f64>::zeros(n_dof, 2 * np);
            for (p, &(h, next)) in collector_dofs.iter().enumerate() {
                w[(h, 2 * p)] = 1.0;
                w[(h, 2 * p + 1)] = 1.0;
                if let Some(j) = next {
                    w[(j, 2 * p + 1)] = -1.0;
                }
            }
            let mut buf = MemBuffer::new(factor.solve_scratch(2 * np));
            factor.solve_in_place(w.as_mut(), MemStack::new(&mut buf));
            collector_cols = Vec::with_capacity(n_dof * 2 * np);
            for j in 0..2 * np {
                collector_cols.extend_from_slice(w.col_as_slice(j));
            }
            // v_kᵀ A⁻¹ v_d = v_dᵀ A⁻¹ v_k (A symmetric), from the collector columns.
            for k in 0..2 * np {
                for d in &droppers {
                    collector_gram.push(d.dot(w.col_as_slice(k)));
                }
                let (h, next) = collector_dofs[k / 2];
                for j in 0..2 * np {
                    let c = w.col_as_slice(j);
                    collector_gram.push(match next {
                        Some(n1) if k % 2 == 1 => c[h] - c[n1],
                        _ => c[h],
                    });
                }
            }
        }

        let mut model = Model {
            n_cat,
            n_dof,
            speed: cfg.speed(),
            n_steps: (cfg.duration / cfg.dt).round().max(1.0) as u64,
            coef,
            panto_force: cfg
                .pantographs
                .iter()
                .map(|p| dynamics::constant_forces(&p.params, cfg.speed_kmh))
                .collect(),
            panto_ref_z: Vec::new(),
            contact_z: contact_heights(mesh)?,
            dof_place,
            panto_first,
            droppers,
            pattern,
            mass,
            damping,
            stiffness,
            factor,
            banded,
            dropper_cols,
            dropper_gram,
            full_pattern,
            full_effective,
            initial_q: vec![0.0; n_dof],
            collector_nominal,
            collector_dofs,
            collector_varies,
            collector_cols,
            collector_gram,
            config: cfg,
        };
        model.panto_ref_z = (0..model.n_pantographs())
            .map(|p| {
                let x0 = model.config.pantographs[p].x0;
                let (e, s) = model.locate_checked(x0);
                let z = model.contact_z[e];
                let r = s / model.config.mesh.contact_wire[e].length;
                z[0] + r * (z[1] - z[0])
            })
            .collect();
        if model.config.initial == InitialCondition::StaticEquilibrium && model.n_pantographs() > 0
        {
            let contacts = (0..model.n_pantographs())
                .filter_map(|p| model.contact_vector(p, model.config.pantographs[p].x0))
                .map(|(v, _, _)| v)
                .collect();
            model.initial_q = static_equilibrium(&StaticProblem {
                pattern: &model.full_pattern,
                k_full: &full_stiffness,
                contact_stiffness: model.config.contact_stiffness,
                contacts,
                droppers: &model.droppers,
                panto_force: &model.panto_force,
                panto_first: &model.panto_first,
                dof_place: &model.dof_place,
            })?;
        }
        Ok(model)
    }

    /// The configuration this model was built from.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The catenary mesh.
    pub fn mesh(&self) -> &CatenaryMesh {
        &self.config.mesh
    }

    /// Total number of DOFs (catenary + pantograph stages).
    pub fn n_dof(&self) -> usize {
        self.n_dof
    }

    /// Number of catenary DOFs (the first `n_catenary_dof()` entries of `q`).
    pub fn n_catenary_dof(&self) -> usize {
        self.n_cat
    }

    /// Number of pantographs.
    pub fn n_pantographs(&self) -> usize {
        self.panto_first.len()
    }

    /// Collector parameters of pantograph `p` at step `step` (0 = initial state): its
    /// [`crate::model::collector::CollectorSchedule`], or its configured stage 0 if it has none;
    /// `None` past the end of a sequence.
    pub fn collector_at(&self, p: usize, step: u64) -> Option<CollectorParams> {
        match self.config.collector_variation.get(p) {
            Some(Some(s)) => s.at(step),
            _ => Some(self.collector_nominal[p]),
        }
    }

    /// Whether any pantograph's collector parameters vary over the run.
    pub fn collector_varies(&self) -> bool {
        self.collector_varies
    }

    /// Global DOF of stage `stage` of pantograph `p` (0 = head).
    pub fn pantograph_dof(&self, p: usize, stage: usize) -> usize {
        self.panto_first[p] + stage
    }

    /// Train speed [m/s].
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Time step \[s\].
    pub fn dt(&self) -> f64 {
        self.coef.dt
    }

    /// Sample rate of the recorded signals, one sample every `output.decimation` steps \[Hz\].
    pub fn output_rate_hz(&self) -> f64 {
        1.0 / (self.coef.dt * self.config.output.decimation as f64)
    }

    /// Number of steps of the configured duration.
    pub fn n_steps(&self) -> u64 {
        self.n_steps
    }

    /// Integrator constants.
    pub fn coefficients(&self) -> &StepCoefficients {
        &self.coef
    }

    /// Position of pantograph `p` at time `t` \[m\].
    pub fn pantograph_x(&self, p: usize, t: f64) -> f64 {
        self.config.pantographs[p].x0 + self.speed * t
    }

    /// What DOF `dof` is (for messages).
    pub fn place(&self, dof: usize) -> Place {
        self.dof_place[dof]
    }

    /// Stored non-zeros of the effective matrix (lower triangle) and of its Cholesky factor.
    pub fn matrix_nnz(&self) -> (usize, usize) {
        (self.pattern.nnz(), self.factor.factor_nnz())
    }

    /// Initial displacement of the configured initial condition.
    pub fn initial_displacement(&self) -> &[f64] {
        &self.initial_q
    }

    /// Contact vector of pantograph `p` at `x`, or `None` off the wire.
    pub(crate) fn contact_vector(&self, p: usize, x: f64) -> Option<(ContactVector, usize, f64)> {
        let (e, s) = self.config.mesh.locate(x)?;
        let el = &self.config.mesh.contact_wire[e];
        Some((
            ContactVector::new(
                self.panto_first[p],
                el,
                s,
                self.contact_z[e],
                self.panto_ref_z[p],
            ),
            e,
            s,
        ))
    }

    fn locate_checked(&self, x: f64) -> (usize, f64) {
        // Positions were validated to lie on the wire.
        self.config.mesh.locate(x).unwrap_or((0, 0.0))
    }

    /// Energy `½ q̇ᵀ M q̇ + ½ qᵀ K q` of the linear part (droppers taut, no contact, configured
    /// collectors) \[J\]; for conservation checks.
    pub fn linear_energy(&self, q: &[f64], qd: &[f64], scratch: &mut [f64]) -> f64 {
        self.pattern.sym_matvec(&self.mass, qd, scratch);
        let kin: f64 = qd.iter().zip(scratch.iter()).map(|(a, b)| a * b).sum();
        self.pattern.sym_matvec(&self.stiffness, q, scratch);
        let pot: f64 = q.iter().zip(scratch.iter()).map(|(a, b)| a * b).sum();
        0.5 * (kin + pot)
    }

    /// Half-bandwidth of the effective matrix when the step uses the banded factor, else `None`
    /// (sparse Cholesky).
    pub fn half_bandwidth(&self) -> Option<usize> {
        self.banded.as_ref().map(|b| b.factor.half_bandwidth())
    }

    /// Half-window \[DOFs\] of the contact influence columns, measured from the decay of `A⁻¹`
    /// (banded step only).
    pub fn influence_radius(&self) -> Option<usize> {
        self.banded.as_ref().map(|b| b.radius)
    }

    /// One forward/backward solve with the effective matrix, in place, as one chain (banded if
    /// [`Model::half_bandwidth`] is `Some`, else sparse): the floor a step was measured against,
    /// for benchmarks.
    pub fn solve_effective_in_place(&self, rhs: &mut [f64], buf: &mut MemBuffer) {
        match &self.banded {
            Some(b) => b.factor.solve_in_place(rhs),
            None => self.solve_effective_sparse_in_place(rhs, buf),
        }
    }

    /// The banded step's own full solve, in place: the effective matrix split into blocks
    /// solved side by side ([`crate::linalg::split_band`]), in the lane buffer `lanes` (sized on first
    /// use). Returns `false` (and leaves `rhs` alone) if the model has no split (sparse step, or
    /// too few DOFs).
    pub fn solve_effective_split_in_place(&self, rhs: &mut [f64], lanes: &mut Vec<Lanes>) -> bool {
        match self.banded.as_ref().and_then(|b| b.split.as_ref()) {
            Some(s) => {
                lanes.resize(s.block_rows(), [0.0; LANES]);
                s.solve_in_place(rhs, lanes);
                true
            }
            None => false,
        }
    }

    /// One sparse (faer) forward/backward solve with the effective matrix, in place.
    pub fn solve_effective_sparse_in_place(&self, rhs: &mut [f64], buf: &mut MemBuffer) {
        let n = rhs.len();
        let m = faer::MatMut::from_column_major_slice_mut(rhs, n, 1);
        self.factor.solve_in_place(m, MemStack::new(buf));
    }

    /// Scratch buffer for [`Model::solve_effective_in_place`].
    pub fn solve_buffer(&self) -> MemBuffer {
        MemBuffer::new(self.factor.solve_scratch(1))
    }
}
