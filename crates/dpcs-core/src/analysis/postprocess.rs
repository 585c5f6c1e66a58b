//! Post-processing of a passage beyond the EN 50318 statistics, per pantograph over its own
//! analysed window: contact-loss events, σ per frequency band, the Welch PSD (against frequency
//! and wavelength, with the span- and dropper-passing frequencies) and statistics per span.
//!
//! Which signal each figure is taken on, and why:
//! - contact-loss events: the unfiltered force (the project's loss definition, see
//!   [`crate::metrics::ContactForceStats::loss_pct`]);
//! - band σ and PSD: the unfiltered force over the window (a band above the low-pass cut-off
//!   would be empty on the filtered one);
//! - per-span statistics: the low-passed force (the same filter as the passage's statistics).

use serde::{Deserialize, Serialize};

use crate::analysis::passage::{window_indices, PassagePlan};
use crate::error::ConfigError;
use crate::metrics::{
    band_std, span_stats, welch_psd, BandStd, ContactLoss, FrequencyBand, LowPass, MetricsError,
    Psd, SpanStats, SpatialPsd, EN50318_CUTOFF_HZ, EN50318_ORDER,
};
use crate::model::Model;
use crate::step::simulation::SimResult;

/// What to compute, in SI units; also the `[postprocess]` section of a scenario file (missing
/// keys take the defaults, unknown keys are refused).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PostprocessOptions {
    /// Low-pass cut-off of the statistics \[Hz\]; default 20 (EN 50318); in (0, f_s/2) with f_s
    /// the output rate.
    pub filter_cutoff_hz: f64,
    /// Single-pass Butterworth order (the filter runs forward and backward); default 4 (the
    /// project's EN 50318 convention); 1..=10.
    pub filter_order: usize,
    /// Frequency bands `{ low_hz, high_hz }` for σ per band of the unfiltered force; default
    /// none (not computed); 0 ≤ low_hz < high_hz ≤ f_s/2.
    pub bands: Vec<FrequencyBand>,
    /// Welch PSD segment length \[s\]; default none (no PSD); at least 4 samples and at most the
    /// shortest analysed window.
    pub psd_segment_s: Option<f64>,
}

impl Default for PostprocessOptions {
    fn default() -> Self {
        Self {
            filter_cutoff_hz: EN50318_CUTOFF_HZ,
            filter_order: EN50318_ORDER,
            bands: Vec::new(),
            psd_segment_s: None,
        }
    }
}

impl PostprocessOptions {
    /// The low-pass these options ask for at `sample_rate_hz`; errors name `filter_cutoff_hz`
    /// (in (0, f_s/2)) and `filter_order` (1..=10).
    pub fn filter(&self, sample_rate_hz: f64) -> Result<LowPass, ConfigError> {
        LowPass::butterworth(self.filter_order, self.filter_cutoff_hz, sample_rate_hz).map_err(
            |e| match e {
                MetricsError::Config(c) => c.map_field(|f| match f {
                    "cutoff_hz" => "filter_cutoff_hz".into(),
                    "order" => "filter_order".into(),
                    other => other.into(),
                }),
                other => ConfigError::invalid("filter", other.to_string()),
            },
        )
    }

    /// Checks the options for signals sampled at `sample_rate_hz` whose analysed windows last at
    /// least `shortest_window_s`: the filter, each band (`bands[i].low_hz` / `.high_hz`) within
    /// [0, f_s/2], and the PSD segment (`psd_segment_s`) of at least 4 samples and no longer
    /// than the shortest window.
    pub fn validate(&self, sample_rate_hz: f64, shortest_window_s: f64) -> Result<(), ConfigError> {
        self.filter(sample_rate_hz)?;
        for (i, b) in self.bands.iter().enumerate() {
            b.validate(&format!("bands[{i}]"), sample_rate_hz)?;
        }
        if let Some(seg) = self.psd_segment_s {
            let samples = segment_samples(seg, sample_rate_hz);
            if !(seg.is_finite() && samples >= 4 && seg <= shortest_window_s + 1e-12) {
                return Err(ConfigError::out_of_range(
                    "psd_segment_s",
                    seg,
                    format!(
                        "in [{:.4e}, {shortest_window_s:.4}] s: at least 4 samples at {sample_rate_hz} Hz and no longer than the shortest analysed window",
                        4.0 / sample_rate_hz
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Samples in a segment of `seconds` at `sample_rate_hz` (rounded).
fn segment_samples(seconds: f64, sample_rate_hz: f64) -> usize {
    let n = (seconds * sample_rate_hz).round();
    if n.is_finite() && n > 0.0 {
        n as usize
    } else {
        0
    }
}

/// The Welch PSD of one pantograph's window and the lines a plot marks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassagePsd {
    /// Against frequency [N²/Hz].
    pub frequency: Psd,
    /// Against wavelength λ = v/f [N²·m].
    pub wavelength: SpatialPsd,
    /// Span-passing frequency v/L \[Hz\].
    pub span_passing_hz: f64,
    /// Dropper-passing frequency v/(mean dropper spacing) \[Hz\].
    pub dropper_passing_hz: f64,
}

/// One pantograph's post-processing over its analysed window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PantographPostprocess {
    /// Low-pass cut-off used for the statistics and the per-span figures \[Hz\].
    pub filter_cutoff_hz: f64,
    /// Its single-pass order.
    pub filter_order: usize,
    /// Contact-loss events in the window.
    pub contact_loss: ContactLoss,
    /// σ per requested band (empty without bands).
    pub bands: Vec<BandStd>,
    /// The PSD, if a segment length was given.
    pub psd: Option<PassagePsd>,
    /// Statistics of the filtered force per span of the analysed section.
    pub spans: Vec<SpanStats>,
}

/// The catenary's layout the passing lines come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpanLayout {
    /// Span length \[m\].
    pub span_length_m: f64,
    /// Mean dropper spacing within a span \[m\].
    pub dropper_spacing_m: f64,
}

/// The post-processing of every pantograph of `result` over its own window of `plan` (see the
/// module doc), with the signals sampled every `output.decimation` steps of `model`.
///
/// Errors: options out of range (named as in [`PostprocessOptions::validate`]); a window too
/// short for a statistic.
pub fn passage_postprocess(
    model: &Model,
    plan: &PassagePlan,
    result: &SimResult,
    layout: SpanLayout,
    options: &PostprocessOptions,
) -> Result<Vec<PantographPostprocess>, MetricsError> {
    let fs = model.output_rate_hz();
    let filter = options.filter(fs)?;
    let v = model.speed();
    result
        .pantographs
        .iter()
        .zip(&plan.windows)
        .map(|(tr, &win)| {
            let w = window_indices(&result.time, win);
            let raw = &tr.contact_force[w.clone()];
            let contact_loss =
                ContactLoss::from_series(raw, &result.time[w.clone()], &tr.x[w.clone()])?;
            let bands = if options.bands.is_empty() {
                Vec::new()
            } else {
                band_std(raw, fs, &options.bands)?
            };
            let psd = match options.psd_segment_s {
                None => None,
                Some(seg) => {
                    let p = welch_psd(raw, fs, segment_samples(seg, fs))?;
                    Some(PassagePsd {
                        wavelength: p.against_wavelength(v)?,
                        frequency: p,
                        span_passing_hz: v / layout.span_length_m,
                        dropper_passing_hz: v / layout.dropper_spacing_m,
                    })
                }
            };
            let filtered = filter.filtfilt(&tr.contact_force)?;
            let spans = span_stats(
                &filtered[w.clone()],
                &tr.x[w],
                plan.section,
                layout.span_length_m,
            )?;
            Ok(PantographPostprocess {
                filter_cutoff_hz: options.filter_cutoff_hz,
                filter_order: options.filter_order,
                contact_loss,
                bands,
                psd,
                spans,
            })
        })
        .collect()
}
