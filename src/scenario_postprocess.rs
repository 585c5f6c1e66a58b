//! The `[postprocess]` section of a scenario: the low-pass of the statistics and the figures
//! beyond EN 50318 that `dpcs run` adds to each pantograph's report (contact-loss events, σ per
//! frequency band, Welch PSD, statistics per span; [`dpcs_core::postprocess`]).
//!
//! ```toml
//! [postprocess]
//! filter_cutoff_hz = 20.0      # low-pass of the statistics; default 20 (EN 50318)
//! filter_order = 4             # single-pass Butterworth order; default 4; 1..=10
//! bands = [{ low_hz = 0.0, high_hz = 5.0 }, { low_hz = 5.0, high_hz = 20.0 }]
//! psd_segment_s = 2.0          # Welch segment; default none (no PSD)
//! ```
//!
//! Without the section the report is as before (EN 50318 statistics at 20 Hz only).

use dpcs_core::metrics::{FrequencyBand, EN50318_CUTOFF_HZ, EN50318_ORDER};
use dpcs_core::postprocess::PostprocessOptions;
use dpcs_core::ConfigError;
use serde::{Deserialize, Serialize};

/// Post-processing settings, as written in a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PostprocessSection {
    /// Low-pass cut-off of the statistics [Hz]; default 20 (EN 50318); in (0, f_s/2) with f_s
    /// the output rate 1/(integrator.dt_s · output.decimation).
    pub filter_cutoff_hz: f64,
    /// Single-pass Butterworth order (the filter runs forward and backward); default 4; 1..=10.
    pub filter_order: usize,
    /// Frequency bands `{ low_hz, high_hz }` for σ per band of the unfiltered force; default
    /// none; 0 ≤ low_hz < high_hz ≤ f_s/2.
    pub bands: Vec<FrequencyBand>,
    /// Welch PSD segment length [s]; default none (no PSD); at least 4 samples and at most the
    /// shortest analysed window.
    pub psd_segment_s: Option<f64>,
}

impl Default for PostprocessSection {
    fn default() -> Self {
        Self {
            filter_cutoff_hz: EN50318_CUTOFF_HZ,
            filter_order: EN50318_ORDER,
            bands: Vec::new(),
            psd_segment_s: None,
        }
    }
}

impl PostprocessSection {
    /// The core's options.
    pub fn options(&self) -> PostprocessOptions {
        PostprocessOptions {
            filter_cutoff_hz: self.filter_cutoff_hz,
            filter_order: self.filter_order,
            bands: self.bands.clone(),
            psd_segment_s: self.psd_segment_s,
        }
    }

    /// Checks the section for signals at `sample_rate_hz` whose analysed windows last at least
    /// `shortest_window_s`; errors name the `postprocess.*` key and the bound.
    pub fn validate(&self, sample_rate_hz: f64, shortest_window_s: f64) -> Result<(), ConfigError> {
        self.options()
            .validate(sample_rate_hz, shortest_window_s)
            .map_err(|e| e.map_field(|f| format!("postprocess.{f}")))
    }
}
