//! The EN 50318:2002 reference case: the `en50318_2002` catenary (10 spans of 60 m) with the
//! two-mass reference pantograph, statistics over spans 5–6 (240–360 m) after the 20 Hz
//! low-pass, checked against the published acceptance ranges. Shared by `dpcs validate en50318`
//! and `examples/en50318.rs`.
//!
//! The catenary and pantograph inputs are recalled, not confirmed (see their doc comments): a
//! match is plausibility, not proof.

use dpcs_core::analysis::passage::{passage_metrics, PassagePlan};
use dpcs_core::catenary::{Catenary, CatenaryParams};
use dpcs_core::metrics::{AcceptancePass, AcceptanceRanges, En50318Metrics};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{simulate_observed, Model, Observer, PantographSetup, Passive, SimConfig};
use serde::Serialize;

/// The speeds of the reference case [km/h].
pub const EN50318_SPEEDS_KMH: [f64; 2] = [250.0, 300.0];

/// One speed's result, serialised in this field order.
#[derive(Debug, Clone, Serialize)]
pub struct En50318Case {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// The simulated statistics.
    pub metrics: En50318Metrics,
    /// The acceptance ranges at this speed.
    pub ranges: AcceptanceRanges,
    /// Pass/fail per statistic.
    pub pass: AcceptancePass,
    /// Model DOFs.
    pub dofs: usize,
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock time of the stepping loop \[s\].
    pub wall_s: f64,
}

/// The reference catenary, built once for all speeds.
pub fn en50318_catenary() -> Result<Catenary, Box<dyn std::error::Error + Send + Sync>> {
    Ok(CatenaryParams::en50318_2002().build()?)
}

/// Runs the reference case at `speed_kmh` on `catenary` (from [`en50318_catenary`]), calling
/// `progress` after every step.
pub fn en50318_case(
    catenary: &Catenary,
    speed_kmh: f64,
    progress: &mut dyn Observer,
) -> Result<En50318Case, Box<dyn std::error::Error + Send + Sync>> {
    let span = catenary.params.span_length;
    let section = (4.0 * span, 6.0 * span);
    let plan = PassagePlan::new(
        catenary.mesh.contact_range(),
        &[0.0],
        section,
        speed_kmh / 3.6,
        span / 2.0,
        5.0,
    )?;
    let panto = PantographSetup {
        params: PantographParams::en50318(),
        x0: plan.x0[0],
    };
    let cfg = SimConfig::for_catenary(catenary, vec![panto], speed_kmh, plan.duration);
    let model = Model::build(&cfg)?;
    let res = simulate_observed(&model, &mut Passive, progress)?;
    let metrics = passage_metrics(&model, &plan, &res)?[0];
    let ranges = AcceptanceRanges::en50318_2002(speed_kmh)?;
    let pass = ranges.check(&metrics);
    Ok(En50318Case {
        speed_kmh,
        metrics,
        ranges,
        pass,
        dofs: model.n_dof(),
        steps: res.steps,
        wall_s: res.wall_s,
    })
}

/// The rows of a case's table: statistic, value, range, pass.
pub fn en50318_rows(case: &En50318Case) -> Vec<(&'static str, f64, [f64; 2], bool)> {
    let (m, r, p) = (&case.metrics, &case.ranges, &case.pass);
    vec![
        ("mean [N]", m.mean, r.mean, p.mean),
        ("σ [N]", m.std, r.std, p.std),
        ("mean + 3σ [N]", m.stat_max, r.stat_max, p.stat_max),
        ("mean − 3σ [N]", m.stat_min, r.stat_min, p.stat_min),
        ("actual max [N]", m.max, r.max, p.max),
        ("actual min [N]", m.min, r.min, p.min),
        (
            "max uplift [mm]",
            m.uplift_max_mm.unwrap_or(f64::NAN),
            r.uplift_max_mm,
            p.uplift_max_mm.unwrap_or(false),
        ),
        ("loss of contact [%]", m.loss_pct, r.loss_pct, p.loss_pct),
    ]
}

/// A case as a text table (header line and one line per statistic).
pub fn en50318_table(case: &En50318Case) -> String {
    let mut s = format!(
        "EN 50318:2002 reference case, {} km/h ({} DOFs, {} steps, {:.2} s wall)\n  statistic              value      range        pass\n",
        case.speed_kmh, case.dofs, case.steps, case.wall_s
    );
    for (name, v, r, ok) in en50318_rows(case) {
        s.push_str(&format!(
            "  {name:<20} {v:8.2}   [{:6.1}, {:6.1}]   {}\n",
            r[0],
            r[1],
            if ok { "yes" } else { "NO" }
        ));
    }
    s
}
