//! The `[postprocess]` section of a scenario: the low-pass of the statistics and the figures
//! beyond EN 50318 that `dpcs run` adds to each pantograph's report (contact-loss events, σ per
//! frequency band, Welch PSD, statistics per span; [`dpcs_core::analysis::postprocess`]).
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

use dpcs_core::analysis::postprocess::PostprocessOptions;
use dpcs_core::ConfigError;

/// The section as written in a scenario file: the core's options themselves (one type, no
/// field-by-field copy).
pub type PostprocessSection = PostprocessOptions;

/// Checks `section` for signals at `sample_rate_hz` whose analysed windows last at least
/// `shortest_window_s`; errors name the `postprocess.*` key and the bound.
pub fn check(
    section: &PostprocessSection,
    sample_rate_hz: f64,
    shortest_window_s: f64,
) -> Result<(), ConfigError> {
    section
        .validate(sample_rate_hz, shortest_window_s)
        .map_err(|e| e.map_field(|f| format!("postprocess.{f}")))
}
