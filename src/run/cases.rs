//! One double-pantograph passage, passive or in closed loop, and its statistics: the building block
//! of the seed's cases (`examples/paper.rs`) and of the closed-loop tests.
//!
//! The train is a set of identical pantographs (the seed's: two, 150 m apart, [`SEED_OFFSETS_M`])
//! on a built catenary, statistics over the middle
//! `analysed_spans` spans ([`dpcs_core::analysis::passage::train_on_catenary`]); each pantograph's contact force
//! is low-passed at 20 Hz (EN 50318) and summarised over its own window: mean, σ, max, min and the
//! type-5 quartiles.

use dpcs_core::analysis::passage::{train_on_catenary, window_indices};
use dpcs_core::catenary::Catenary;
use dpcs_core::metrics::{
    boxplot_stats, low_pass_zero_phase, ContactForceStats, MetricsError, EN50318_CUTOFF_HZ,
};
use dpcs_core::model::collector::{CollectorBox, CollectorSchedule};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{Model, NoObserver};

use serde::Serialize;

use crate::run::{Run, RunError};
use dpcs_core::control::closed_loop::{
    ClosedLoop, EstimationErrorStats, GainDesign, LoopSettings, PantographLoopSpec,
};

/// Why a passage failed.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// Bad input.
    #[error(transparent)]
    Config(#[from] dpcs_core::error::ConfigError),
    /// The model could not be built.
    #[error(transparent)]
    Build(#[from] dpcs_core::BuildError),
    /// The run failed (the plant diverged, the closed loop failed): when and where.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The statistics could not be computed.
    #[error(transparent)]
    Metrics(#[from] MetricsError),
}

/// Contact-force statistics of one pantograph over its window (20 Hz low-passed) \[N\]: the
/// EN 50318 statistics of [`ContactForceStats`] plus the quartiles of the seed's boxplots.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ForceStats {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (N − 1).
    pub std: f64,
    /// Maximum.
    pub max: f64,
    /// Minimum.
    pub min: f64,
    /// Share of the window's unfiltered samples with F ≤ 0 [%].
    pub loss_pct: f64,
    /// First quartile (type 5).
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
}

/// The controller of a passage (`None` in [`Passage::control`] = passive pantographs).
#[derive(Debug, Clone, PartialEq)]
pub struct PassageControl {
    /// Gain (SI, 7 entries).
    pub gain: [f64; 7],
    /// What the gain was designed for (label, certified delay range).
    pub design: GainDesign,
    /// Loop settings (delay, estimator, sensors, seed).
    pub settings: LoopSettings,
}

/// The seed's train: the leading pantograph and the trailing one 150 m behind it \[m\].
pub const SEED_OFFSETS_M: [f64; 2] = [0.0, 150.0];

/// One passage to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Passage {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// The pantograph of the plant (may differ from the nominal one: parametric uncertainty).
    pub plant: PantographParams,
    /// The nominal pantograph the estimator and controller assume.
    pub nominal: PantographParams,
    /// Spans analysed (middle of the catenary).
    pub analysed_spans: usize,
    /// Offset of each pantograph behind the leader \[m\], leader first at 0 (the seed's:
    /// [`SEED_OFFSETS_M`]).
    pub offsets_m: Vec<f64>,
    /// Closed loop, or passive.
    pub control: Option<PassageControl>,
    /// Collector parameters of the plant redrawn at every plant step (the seed's uncertainty
    /// "example I"); `None`: fixed at `plant`.
    pub collector_redraw: Option<CollectorRedraw>,
}

/// The plant's collector parameters (m1, c1, k1) redrawn uniformly in a box at every plant step,
/// independently for each pantograph (seeds `seed`, `seed + 1`, …).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollectorRedraw {
    /// The box (absolute bounds, SI).
    pub bounds: CollectorBox,
    /// Seed of the leading pantograph's draws.
    pub seed: u64,
}

impl CollectorRedraw {
    /// The seed's example I: ± `fraction` around `p`'s collector (for `fraction = 0.05` the
    /// ±5 % box that holds both of the seed's fixed perturbed collectors).
    pub fn relative(
        p: &PantographParams,
        fraction: f64,
        seed: u64,
    ) -> Result<Self, dpcs_core::error::ConfigError> {
        Ok(Self {
            bounds: CollectorBox::relative(p, fraction)?,
            seed,
        })
    }

    /// One schedule per pantograph.
    pub fn schedules(&self, n_pantographs: usize) -> Vec<Option<CollectorSchedule>> {
        (0..n_pantographs)
            .map(|p| {
                Some(CollectorSchedule::Uniform {
                    bounds: self.bounds,
                    seed: self.seed.wrapping_add(p as u64),
                })
            })
            .collect()
    }
}

/// What a passage produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PassageOutcome {
    /// Per pantograph (LP, TP).
    pub force: Vec<ForceStats>,
    /// Largest |u| commanded (after saturation) per pantograph \[N\]; 0 for passive.
    pub u_max_abs: Vec<f64>,
    /// Largest |applied actuator force| in the recorded trace per pantograph \[N\].
    pub u_applied_max_abs: Vec<f64>,
    /// Estimation RMSE per pantograph over its window (empty for passive).
    pub estimation: Vec<EstimationErrorStats>,
    /// Simulated time \[s\].
    pub sim_s: f64,
    /// Wall time of the stepping loop \[s\].
    pub wall_s: f64,
    /// Wall time inside the closed loop (sensing, estimation, control) \[s\].
    pub control_s: f64,
    /// Loop warnings (delays outside the design range).
    pub warnings: Vec<String>,
    /// The learning feedforward per pantograph at the end of the run (empty: passive or none).
    pub feedforward: Vec<Option<dpcs_core::control::feedforward::FeedforwardReport>>,
}

/// Runs `passage` on `catenary`.
pub fn run_passage(catenary: &Catenary, passage: &Passage) -> Result<PassageOutcome, CaseError> {
    let (cfg, plan) = train_on_catenary(
        catenary,
        &passage.plant,
        &passage.offsets_m,
        passage.analysed_spans,
        passage.speed_kmh,
    )?;
    let mut cfg = cfg;
    if let Some(r) = &passage.collector_redraw {
        cfg.collector_variation = r.schedules(cfg.pantographs.len());
    }
    let model = Model::build(&cfg)?;
    let control = match &passage.control {
        None => None,
        Some(c) => {
            let fr = passage.nominal.static_lift + passage.nominal.aero.force(passage.speed_kmh);
            let spec = PantographLoopSpec {
                nominal: passage.nominal.clone(),
                gain: c.gain,
                design: c.design,
                reference_force: fr,
            };
            let specs = vec![spec; passage.offsets_m.len()];
            let mut cl = ClosedLoop::new(&model, specs, &c.settings).map_err(RunError::from)?;
            for (p, w) in plan.windows.iter().enumerate() {
                cl.set_error_window(p, *w);
            }
            Some(cl)
        }
    };
    let mut run = Run::new(model, control, None);
    run.advance(u64::MAX, &mut NoObserver)?;
    let (u_max_abs, estimation, control_s, warnings, feedforward) = match run.closed_loop() {
        None => (
            vec![0.0; passage.offsets_m.len()],
            Vec::new(),
            0.0,
            Vec::new(),
            Vec::new(),
        ),
        Some(cl) => (
            cl.u_max_abs(),
            cl.estimation_errors(),
            cl.busy_s(),
            cl.warnings().to_vec(),
            cl.feedforward_reports(),
        ),
    };
    let model = run.model();
    let res = run.result();
    let fs = model.output_rate_hz();
    let mut force = Vec::new();
    let mut u_applied_max_abs = Vec::new();
    for (tr, win) in res.pantographs.iter().zip(&plan.windows) {
        let filtered = low_pass_zero_phase(&tr.contact_force, fs, EN50318_CUTOFF_HZ)?;
        let w = window_indices(&res.time, *win);
        let seg = &filtered[w.clone()];
        let s = ContactForceStats::compute_with_loss_from(seg, &tr.contact_force[w])?;
        let b = boxplot_stats(seg)?;
        force.push(ForceStats {
            mean: s.mean,
            std: s.std,
            max: s.max,
            min: s.min,
            loss_pct: s.loss_pct,
            q1: b.q1,
            median: b.median,
            q3: b.q3,
        });
        u_applied_max_abs.push(tr.actuator.iter().fold(0.0f64, |m, u| m.max(u.abs())));
    }
    Ok(PassageOutcome {
        force,
        u_max_abs,
        u_applied_max_abs,
        estimation,
        sim_s: plan.duration,
        wall_s: res.wall_s,
        control_s,
        warnings,
        feedforward,
    })
}
