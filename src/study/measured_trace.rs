//! A measured contact-force trace (CSV, columns `position_m` and `force_n`) compared with a
//! simulated pantograph statistic by statistic.
//!
//! The trace is treated exactly as the simulated force: resampled (linear interpolation) onto
//! the pantograph's recorded positions, low-passed by the same zero-phase filter over every
//! sample it covers, and its statistics taken over the same passage of the analysed section
//! (the loss of contact on the unfiltered resampled samples). Positions are stations along
//! the line in the model's frame (from its first support), strictly increasing. The trace must
//! cover the pantograph's whole passage of the section; where it also covers the rest of the
//! record, the filter sees the same samples as the simulated one (a trace covering only the
//! section starts and ends the filter there: its edge transients differ from the simulated
//! ones).

use std::ops::Range;
use std::path::Path;

use dpcs_core::metrics::{ContactForceStats, LowPass};
use dpcs_core::ConfigError;
use serde::Serialize;

use crate::scenario::csv_table::{interpolate, CsvTable};

/// The key measured-trace errors name.
pub const TRACE_FIELD: &str = "trace";

/// A measured contact-force trace.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredTrace {
    /// Stations along the line \[m\], strictly increasing.
    pub position_m: Vec<f64>,
    /// Contact force at each station \[N\].
    pub force_n: Vec<f64>,
}

/// One statistic of the simulated and the measured force.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatComparison {
    /// Name: `mean`, `std`, `max`, `min`, `stat_max`, `stat_min`, `loss_pct`.
    pub statistic: &'static str,
    /// The simulated value [N; % for `loss_pct`].
    pub simulated: f64,
    /// The measured value.
    pub measured: f64,
    /// measured − simulated.
    pub difference: f64,
}

/// A comparison: the statistics and both filtered forces over the section passage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TraceComparison {
    /// Mean, σ, max, min, F_m ± 3σ and contact loss, simulated against measured.
    pub statistics: Vec<StatComparison>,
    /// The pantograph's positions over its passage of the section \[m\].
    pub position_m: Vec<f64>,
    /// The filtered simulated force there \[N\].
    pub simulated_n: Vec<f64>,
    /// The filtered measured force there \[N\].
    pub measured_n: Vec<f64>,
}

impl MeasuredTrace {
    /// Reads a trace file; errors name [`TRACE_FIELD`], the file, the row and the column.
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let t = CsvTable::read(TRACE_FIELD, path, &["position_m", "force_n"], &[])?;
        let (position_m, force_n) = t.increasing_pair("position_m", "force_n", "positions")?;
        let trace = Self {
            position_m,
            force_n,
        };
        if trace.position_m.len() < 2 {
            return Err(ConfigError::invalid(
                TRACE_FIELD,
                format!("{}: a trace needs at least 2 rows", path.display()),
            ));
        }
        Ok(trace)
    }

    /// The force at station `x` by linear interpolation, `None` outside the trace.
    pub fn at(&self, x: f64) -> Option<f64> {
        interpolate(&self.position_m, &self.force_n, x)
    }
}

/// Compares `trace` with a simulated pantograph: `x` its recorded positions, `force` its
/// unfiltered contact force (same length), `window` the sample indices of its section passage
/// and `filter` the statistics' low-pass at the record's rate. Errors name [`TRACE_FIELD`]: a
/// trace that does not cover the passage, too few samples for the filter.
pub fn compare(
    x: &[f64],
    force: &[f64],
    window: Range<usize>,
    filter: &LowPass,
    trace: &MeasuredTrace,
) -> Result<TraceComparison, ConfigError> {
    let metric =
        |e: dpcs_core::metrics::MetricsError| ConfigError::invalid(TRACE_FIELD, e.to_string());
    if x.len() != force.len() || window.start >= window.end || window.end > x.len() {
        return Err(ConfigError::invalid(
            TRACE_FIELD,
            format!(
                "a record of {} positions and {} forces with the passage at samples {}..{}",
                x.len(),
                force.len(),
                window.start,
                window.end
            ),
        ));
    }
    // The samples the trace covers: a contiguous run (positions only grow along a passage).
    let covered: Vec<usize> = (0..x.len()).filter(|&k| trace.at(x[k]).is_some()).collect();
    let (first, last) = (
        trace.position_m[0],
        trace.position_m[trace.position_m.len() - 1],
    );
    let span = match (covered.first(), covered.last()) {
        (Some(&a), Some(&b)) if a <= window.start && b + 1 >= window.end => a..b + 1,
        _ => {
            return Err(ConfigError::invalid(
                TRACE_FIELD,
                format!(
                    "the trace covers [{first}, {last}] m; the pantograph passes the section over [{}, {}] m: the trace must cover it",
                    x[window.start],
                    x[window.end - 1]
                ),
            ))
        }
    };
    let measured: Vec<f64> = x[span.clone()]
        .iter()
        .map(|&xk| trace.at(xk).unwrap_or(f64::NAN))
        .collect();
    let filtered_sim = filter.filtfilt(force).map_err(metric)?;
    let filtered_meas = filter.filtfilt(&measured).map_err(metric)?;
    let w = window.clone();
    let wm = (w.start - span.start)..(w.end - span.start);
    let sim =
        ContactForceStats::compute_with_loss_from(&filtered_sim[w.clone()], &force[w.clone()])
            .map_err(metric)?;
    let meas = ContactForceStats::compute_with_loss_from(
        &filtered_meas[wm.clone()],
        &measured[wm.clone()],
    )
    .map_err(metric)?;
    let row = |statistic, simulated: f64, measured: f64| StatComparison {
        statistic,
        simulated,
        measured,
        difference: measured - simulated,
    };
    Ok(TraceComparison {
        statistics: vec![
            row("mean", sim.mean, meas.mean),
            row("std", sim.std, meas.std),
            row("max", sim.max, meas.max),
            row("min", sim.min, meas.min),
            row("stat_max", sim.stat_max, meas.stat_max),
            row("stat_min", sim.stat_min, meas.stat_min),
            row("loss_pct", sim.loss_pct, meas.loss_pct),
        ],
        position_m: x[w.clone()].to_vec(),
        simulated_n: filtered_sim[w].to_vec(),
        measured_n: filtered_meas[wm].to_vec(),
    })
}

/// Compares `trace` with pantograph `pantograph` (0 leads) of a finished run of `scenario`,
/// filtered as its statistics are (`[postprocess]` filter, else EN 50318's 20 Hz): the
/// simulated column is the report's statistics. Errors name [`TRACE_FIELD`] (or `pantograph`
/// for an index past the train).
pub fn compare_run(
    scenario: &crate::scenario::Scenario,
    report: &crate::run::RunReport,
    pantograph: usize,
    trace: &MeasuredTrace,
) -> Result<TraceComparison, ConfigError> {
    let (Some(tr), Some(&win)) = (
        report.result.pantographs.get(pantograph),
        report.windows_s.get(pantograph),
    ) else {
        return Err(ConfigError::out_of_range(
            "pantograph",
            pantograph as f64,
            format!("< {} (pantographs of the run)", report.pantographs.len()),
        ));
    };
    let fs = 1.0 / (scenario.integrator.dt_s * scenario.output.decimation as f64);
    let filter = scenario
        .postprocess
        .clone()
        .unwrap_or_default()
        .filter(fs)
        .map_err(|e| e.map_field(|f| format!("postprocess.{f}")))?;
    let window = dpcs_core::analysis::passage::window_indices(&report.result.time, win);
    compare(&tr.x, &tr.contact_force, window, &filter, trace)
}
