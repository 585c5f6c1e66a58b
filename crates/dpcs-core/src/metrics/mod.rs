//! Contact-quality metrics: the EN 50318 statistics after a zero-phase 20 Hz low-pass, MATLAB-style
//! (Hyndman–Fan type 5) quantiles and boxplot statistics, and the SD reduction of active control.
//!
//! ```
//! use dpcs_core::metrics::{en50318_contact_stats, AcceptanceRanges, En50318Metrics, MaxUplift};
//!
//! // 10 s of a 1 kHz contact-force record: 115 N mean with a 2 Hz ripple of amplitude 40 N.
//! let fs = 1000.0;
//! let force: Vec<f64> = (0..10_000)
//!     .map(|i| 115.0 + 40.0 * (2.0 * std::f64::consts::PI * 2.0 * i as f64 / fs).sin())
//!     .collect();
//! // Filter the whole record at 20 Hz, then take the statistics over seconds 2–8.
//! let stats = en50318_contact_stats(&force, fs, 2000..8000).unwrap();
//! assert!((stats.mean - 115.0).abs() < 1e-3);
//! let uplift = MaxUplift::from_supports(&[&[0.010, 0.052, 0.031][..]]).unwrap();
//! let metrics = En50318Metrics::new(&stats, Some(&uplift));
//! let verdict = AcceptanceRanges::en50318_2002(250.0).unwrap().check(&metrics);
//! assert!(verdict.mean);
//! ```
//!
//! Conventions, chosen once for the whole project:
//! - the low-pass is a Butterworth filter run forward and backward ([`LowPass::filtfilt`]): zero
//!   phase, magnitude |H|², so the designed −3 dB cutoff of the single pass becomes a gain of 0.5
//!   (−6 dB) at 20 Hz;
//! - σ uses the N − 1 (sample) normaliser;
//! - loss of contact is counted on the *unfiltered* force as the share of samples with F ≤ 0 (the
//!   unilateral contact gives exactly zero while separated; the low-pass would smear those intervals);
//! - quantiles are Hyndman–Fan type 5 (MATLAB's `quantile`/`prctile`/`boxplot`).
//!
//! Beyond EN 50318 (post-processing): contact-loss events ([`ContactLoss`]), the
//! Welch PSD and σ per frequency band ([`welch_psd`], [`band_std`]), statistics per span
//! ([`span_stats`]), a filter of any cut-off and order ([`contact_stats_filtered`]) and each
//! dropper's force extremes and slack counts ([`dropper_force_stats`]) and the uplift envelope at the supports
//! ([`UpliftEnvelope`]).

mod acceptance;
mod contact_loss;
mod dropper_stats;
mod error;
mod lowpass;
mod quantile;
mod rainflow;
mod span_stats;
mod spectrum;
mod stats;
mod uplift_envelope;

pub use acceptance::{AcceptancePass, AcceptanceRanges};
pub use contact_loss::{ContactLoss, ContactLossEvent};
pub use dropper_stats::{dropper_force_stats, DropperForceStats, RANGE_BIN_N};
pub use error::MetricsError;
pub use lowpass::{low_pass_zero_phase, LowPass, EN50318_CUTOFF_HZ, EN50318_ORDER};
pub use quantile::{
    boxplot_stats, boxplot_stats_with_whisker, quantile_sorted_type5, quantile_type5,
    quantiles_type5, BoxplotStats,
};
pub use rainflow::{damage_equivalent_range, rainflow, Cycle, RangeHistogram};
pub use span_stats::{span_stats, SpanStats};
pub use spectrum::{band_std, welch_psd, BandStd, FrequencyBand, Psd, SpatialPsd};
pub use stats::{
    contact_stats_filtered, en50318_contact_stats, sd_reduction_pct, sd_reduction_pct_of_series,
    ContactForceStats, En50318Metrics, MaxUplift,
};
pub use uplift_envelope::UpliftEnvelope;
