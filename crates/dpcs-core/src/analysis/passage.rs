//! A train passage: where the pantographs start, how long the run lasts, and which part of each
//! pantograph's record is analysed (its own passage over the analysed section).
//!
//! ```
//! use dpcs_core::analysis::passage::PassagePlan;
//! // 20 spans of 50 m, pantographs 150 m apart, middle 8 spans analysed, 100 m/s.
//! let plan = PassagePlan::new((0.0, 1000.0), &[0.0, 150.0], (300.0, 700.0), 100.0, 25.0, 5.0)
//!     .unwrap();
//! assert_eq!(plan.x0, vec![175.0, 25.0]);
//! assert!((plan.windows[1].0 - 2.75).abs() < 1e-12); // trailing one reaches 300 m at 2.75 s
//! ```

use crate::error::{require_non_negative, require_positive, ConfigError};
use crate::metrics::{contact_stats_filtered, En50318Metrics, LowPass, MaxUplift, MetricsError};
use crate::model::Model;
use crate::step::simulation::SimResult;

/// Start positions, duration and analysed time windows of a passage.
#[derive(Debug, Clone, PartialEq)]
pub struct PassagePlan {
    /// Start position of each pantograph \[m\] (index 0 leads).
    pub x0: Vec<f64>,
    /// Run duration \[s\]: until the last pantograph is `end_margin` past the analysed section.
    pub duration: f64,
    /// Analysed section `[x_a, x_b]` \[m\].
    pub section: (f64, f64),
    /// Per pantograph, the time window `[t_a, t_b]` \[s\] in which it is over the section.
    pub windows: Vec<(f64, f64)>,
}

impl PassagePlan {
    /// Plans a passage over the contact wire `wire = (a, b)`: `offsets[p]` is pantograph `p`'s
    /// distance behind the leading one (`offsets[0] = 0`), the rearmost starts `start_margin`
    /// after `a`, the run ends `end_margin` after the rearmost leaves `section`.
    pub fn new(
        wire: (f64, f64),
        offsets: &[f64],
        section: (f64, f64),
        speed: f64,
        start_margin: f64,
        end_margin: f64,
    ) -> Result<Self, ConfigError> {
        require_positive("speed", speed)?;
        require_non_negative("start_margin", start_margin)?;
        require_non_negative("end_margin", end_margin)?;
        for (i, o) in offsets.iter().enumerate() {
            require_non_negative(&format!("offsets[{i}]"), *o)?;
        }
        let rear = offsets.iter().copied().fold(0.0, f64::max);
        let lead_x0 = wire.0 + start_margin + rear;
        let x0: Vec<f64> = offsets.iter().map(|o| lead_x0 - o).collect();
        if section.0.partial_cmp(&section.1) != Some(std::cmp::Ordering::Less)
            || section.0 < lead_x0
            || section.1 > wire.1
        {
            return Err(ConfigError::invalid(
                "section",
                format!(
                    "[{}, {}] m must be non-empty, start after the leading pantograph's start {lead_x0} m and end before the wire's end {} m",
                    section.0, section.1, wire.1
                ),
            ));
        }
        let duration = (section.1 + end_margin - (lead_x0 - rear)) / speed;
        if lead_x0 + speed * duration > wire.1 {
            return Err(ConfigError::invalid(
                "offsets",
                format!(
                    "the leading pantograph would run off the wire (at {:.1} m > {} m) before the rearmost leaves the section",
                    lead_x0 + speed * duration,
                    wire.1
                ),
            ));
        }
        let windows = x0
            .iter()
            .map(|x| ((section.0 - x) / speed, (section.1 - x) / speed))
            .collect();
        Ok(Self {
            x0,
            duration,
            section,
            windows,
        })
    }
}

/// Sample indices of `time` within `[t_a, t_b]`.
pub fn window_indices(time: &[f64], (ta, tb): (f64, f64)) -> std::ops::Range<usize> {
    let a = time.partition_point(|&t| t < ta - 1e-12);
    let b = time.partition_point(|&t| t <= tb + 1e-12);
    a..b.max(a)
}

/// EN 50318 metrics of every pantograph over its own window: contact force low-passed at 20 Hz
/// (whole record, zero phase), statistics over the window; maximum uplift over the supports in
/// the section while that pantograph is over it (`None` if support uplift was not recorded).
pub fn passage_metrics(
    model: &Model,
    plan: &PassagePlan,
    result: &SimResult,
) -> Result<Vec<En50318Metrics>, MetricsError> {
    let fs = model.output_rate_hz();
    passage_metrics_filtered(plan, result, &LowPass::en50318(fs)?)
}

/// [`passage_metrics`] with the contact force low-passed by `filter` (designed for the output
/// rate `1/(dt · output.decimation)`) instead of the EN 50318 filter.
pub fn passage_metrics_filtered(
    plan: &PassagePlan,
    result: &SimResult,
    filter: &LowPass,
) -> Result<Vec<En50318Metrics>, MetricsError> {
    let supports: Vec<usize> = result
        .support_x
        .iter()
        .enumerate()
        .filter(|(_, &x)| x >= plan.section.0 - 1e-9 && x <= plan.section.1 + 1e-9)
        .map(|(i, _)| i)
        .collect();
    result
        .pantographs
        .iter()
        .zip(&plan.windows)
        .map(|(tr, &win)| {
            let w = window_indices(&result.time, win);
            let stats = contact_stats_filtered(&tr.contact_force, filter, w)?;
            let uplift = if result.support_uplift.is_empty() || supports.is_empty() {
                None
            } else {
                let fw = window_indices(&result.field_time, win);
                let series: Vec<&[f64]> = supports
                    .iter()
                    .map(|&s| &result.support_uplift[s][fw.clone()])
                    .collect();
                Some(MaxUplift::from_supports(&series)?)
            };
            Ok(En50318Metrics::new(&stats, uplift.as_ref()))
        })
        .collect()
}

/// A train of identical pantographs (`offsets` behind the leader, e.g. `[0, 150]`) on a built
/// catenary, with statistics over the middle `analysed_spans` spans: the seed's set-up. The
/// rearmost pantograph starts half the first span after the wire's start; the run ends 5 m after it leaves
/// the section.
pub fn train_on_catenary(
    catenary: &crate::catenary::Catenary,
    pantograph: &crate::pantograph::PantographParams,
    offsets: &[f64],
    analysed_spans: usize,
    speed_kmh: f64,
) -> Result<(crate::model::config::SimConfig, PassagePlan), ConfigError> {
    let span = catenary.params.span_length_of(0);
    let section = catenary
        .params
        .central_spans("analysed_spans", analysed_spans)?;
    let plan = PassagePlan::new(
        catenary.mesh.contact_range(),
        offsets,
        section,
        speed_kmh / 3.6,
        span / 2.0,
        5.0,
    )?;
    let pantos = plan
        .x0
        .iter()
        .map(|&x0| crate::model::config::PantographSetup {
            params: pantograph.clone(),
            x0,
        })
        .collect();
    let cfg =
        crate::model::config::SimConfig::for_catenary(catenary, pantos, speed_kmh, plan.duration);
    Ok((cfg, plan))
}
