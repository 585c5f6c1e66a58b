//! Spectra of a contact-force series: the Welch power spectral density (against frequency and,
//! for a train at constant speed, against wavelength) and the standard deviation per frequency
//! band.
//!
//! Conventions:
//! - the PSD is one-sided, in N²/Hz, so that its integral over [0, f_s/2] is the variance of the
//!   (segment-mean-removed) force; segments are Hann-windowed (periodic Hann), overlap by half,
//!   and have their own mean removed;
//! - the band σ is exact in the discrete sense: the mean-removed series is transformed once (no
//!   window) and σ² of a band is the Parseval sum of its FFT bins with the N − 1 normaliser, so
//!   bands that tile [0, f_s/2] add up to the series' variance. A bin at `f` belongs to the band
//!   `low ≤ f < high` (a band ending at the Nyquist frequency also holds the Nyquist bin).
//!
//! The FFT comes from `realfft` (on `rustfft`): any length, real input.

use realfft::num_complex::Complex;
use realfft::RealFftPlanner;
use serde::{Deserialize, Serialize};

use super::error::{require_samples, MetricsError};
use crate::error::{require_positive, ConfigError};

/// A frequency band `[low_hz, high_hz)` \[Hz\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrequencyBand {
    /// Lower edge \[Hz\]; ≥ 0.
    pub low_hz: f64,
    /// Upper edge \[Hz\]; > `low_hz` and ≤ the Nyquist frequency.
    pub high_hz: f64,
}

impl FrequencyBand {
    /// Checks `0 ≤ low_hz < high_hz ≤ sample_rate_hz / 2`; errors name `field.low_hz` or
    /// `field.high_hz`.
    pub fn validate(&self, field: &str, sample_rate_hz: f64) -> Result<(), ConfigError> {
        let nyquist = 0.5 * sample_rate_hz;
        if !(self.low_hz.is_finite() && self.low_hz >= 0.0) {
            return Err(ConfigError::out_of_range(
                format!("{field}.low_hz"),
                self.low_hz,
                ">= 0",
            ));
        }
        if !(self.high_hz.is_finite() && self.high_hz > self.low_hz && self.high_hz <= nyquist) {
            return Err(ConfigError::out_of_range(
                format!("{field}.high_hz"),
                self.high_hz,
                format!(
                    "in ({}, {nyquist}]: above low_hz and at most the Nyquist frequency (sample rate / 2)",
                    self.low_hz
                ),
            ));
        }
        Ok(())
    }
}

/// The standard deviation of a series within one frequency band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BandStd {
    /// The band.
    pub band: FrequencyBand,
    /// σ of the band-passed series (N − 1 normaliser) [N for a force].
    pub std: f64,
}

/// Weight of bin `k` of an `n`-point real FFT in a one-sided spectrum: 2 for the bins that stand
/// for a ± pair, 1 for DC and (even `n`) the Nyquist bin.
fn one_sided_weight(k: usize, n: usize) -> f64 {
    if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
        1.0
    } else {
        2.0
    }
}

/// One-sided spectrum of the mean-removed `x` (bins k = 0..=n/2).
fn real_spectrum(x: &[f64], mean: f64) -> Result<Vec<Complex<f64>>, MetricsError> {
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(x.len());
    let mut input: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let mut output = fft.make_output_vec();
    // Only a length mismatch fails, and the buffers come from the plan itself.
    fft.process(&mut input, &mut output)
        .map_err(|e| ConfigError::invalid("fft", e.to_string()))?;
    Ok(output)
}

/// σ of `x` sampled at `sample_rate_hz` in each of `bands` (see the module doc).
///
/// Errors: fewer than 2 samples or a non-finite one; sample rate not > 0; a band outside
/// `0 ≤ low < high ≤ f_s/2` (named `bands[i].low_hz` / `bands[i].high_hz`).
pub fn band_std(
    x: &[f64],
    sample_rate_hz: f64,
    bands: &[FrequencyBand],
) -> Result<Vec<BandStd>, MetricsError> {
    require_samples("x", x, 2)?;
    require_positive("sample_rate_hz", sample_rate_hz)?;
    for (i, b) in bands.iter().enumerate() {
        b.validate(&format!("bands[{i}]"), sample_rate_hz)?;
    }
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let spectrum = real_spectrum(x, mean)?;
    let last = n / 2;
    let power = |k: usize| spectrum[k].norm_sqr() * one_sided_weight(k, n);
    let bin_of = |f: f64| (f * n as f64 / sample_rate_hz).ceil() as usize;
    Ok(bands
        .iter()
        .map(|b| {
            let k0 = bin_of(b.low_hz).min(last + 1);
            let k1 = if b.high_hz >= 0.5 * sample_rate_hz {
                last + 1
            } else {
                bin_of(b.high_hz).min(last + 1)
            };
            let sum_sq: f64 = (k0..k1).map(power).sum::<f64>() / n as f64;
            BandStd {
                band: *b,
                std: (sum_sq / (n as f64 - 1.0)).sqrt(),
            }
        })
        .collect())
}

/// A one-sided power spectral density against frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Psd {
    /// Bin frequencies k·f_s/N_seg, k = 0..=N_seg/2 \[Hz\].
    pub freq_hz: Vec<f64>,
    /// Density at each bin [unit²/Hz, N²/Hz for a force].
    pub density: Vec<f64>,
    /// Bin spacing f_s/N_seg \[Hz\].
    pub resolution_hz: f64,
    /// Samples per segment.
    pub segment_len: usize,
    /// Segments averaged.
    pub segments: usize,
}

impl Psd {
    /// ∫ PSD df by the bin sum (equal to the mean over segments of the window-weighted
    /// variance; ≈ the variance of the series) \[unit²\].
    pub fn integral(&self) -> f64 {
        self.density.iter().sum::<f64>() * self.resolution_hz
    }

    /// Frequency of the largest density above DC \[Hz\] (`None` with only the DC bin).
    pub fn peak_hz(&self) -> Option<f64> {
        (1..self.density.len())
            .max_by(|&a, &b| self.density[a].total_cmp(&self.density[b]))
            .map(|k| self.freq_hz[k])
    }

    /// The same spectrum against wavelength for a pantograph at `speed_m_s`: λ = v/f, density per
    /// unit wavenumber S(1/λ) = v·S(f) so that its integral over the wavenumber is unchanged. The
    /// DC bin (λ = ∞) is left out; wavelengths come longest first.
    ///
    /// Errors: `speed_m_s` not finite and > 0.
    pub fn against_wavelength(&self, speed_m_s: f64) -> Result<SpatialPsd, ConfigError> {
        require_positive("speed_m_s", speed_m_s)?;
        let bins = 1..self.freq_hz.len();
        Ok(SpatialPsd {
            wavelength_m: bins.clone().map(|k| speed_m_s / self.freq_hz[k]).collect(),
            density: bins.map(|k| speed_m_s * self.density[k]).collect(),
        })
    }
}

/// A power spectral density against wavelength (from [`Psd::against_wavelength`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpatialPsd {
    /// Wavelengths v/f \[m\], longest first.
    pub wavelength_m: Vec<f64>,
    /// Density per unit wavenumber (1/λ) [unit²·m].
    pub density: Vec<f64>,
}

/// Welch PSD of `x` sampled at `sample_rate_hz`: Hann segments of `segment_len` samples, half
/// overlapping, each with its mean removed (see the module doc).
///
/// Errors: a non-finite sample; sample rate not > 0; `segment_len` < 4 or longer than `x`.
pub fn welch_psd(x: &[f64], sample_rate_hz: f64, segment_len: usize) -> Result<Psd, MetricsError> {
    require_positive("sample_rate_hz", sample_rate_hz)?;
    require_samples("x", x, 4)?;
    if segment_len < 4 || segment_len > x.len() {
        return Err(ConfigError::out_of_range(
            "segment_len",
            segment_len as f64,
            format!("in [4, {}] (the series' length)", x.len()),
        )
        .into());
    }
    let m = segment_len;
    let window: Vec<f64> = (0..m)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / m as f64).cos())
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(m);
    let mut input = fft.make_input_vec();
    let mut output = fft.make_output_vec();
    let mut acc = vec![0.0; m / 2 + 1];
    let step = (m / 2).max(1);
    let mut segments = 0;
    let mut start = 0;
    while start + m <= x.len() {
        let seg = &x[start..start + m];
        let mean = seg.iter().sum::<f64>() / m as f64;
        for ((dst, &v), &w) in input.iter_mut().zip(seg).zip(&window) {
            *dst = (v - mean) * w;
        }
        fft.process(&mut input, &mut output)
            .map_err(|e| ConfigError::invalid("fft", e.to_string()))?;
        for (a, c) in acc.iter_mut().zip(&output) {
            *a += c.norm_sqr();
        }
        segments += 1;
        start += step;
    }
    let last = m / 2;
    let scale = 1.0 / (sample_rate_hz * window_power * segments as f64);
    let density = acc
        .iter()
        .enumerate()
        .map(|(k, a)| a * scale * one_sided_weight(k, m))
        .collect();
    let resolution_hz = sample_rate_hz / m as f64;
    Ok(Psd {
        freq_hz: (0..=last).map(|k| k as f64 * resolution_hz).collect(),
        density,
        resolution_hz,
        segment_len: m,
        segments,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    const FS: f64 = 1000.0;

    fn two_tone(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / FS;
                120.0 + 30.0 * (2.0 * PI * 3.0 * t).sin() + 10.0 * (2.0 * PI * 12.0 * t + 0.4).sin()
            })
            .collect()
    }

    #[test]
    fn band_std_of_two_tones_is_amplitude_over_root_two() {
        // 8 s: whole periods of 3 Hz and 12 Hz, so each tone falls on one bin.
        let n = 8000;
        let x = two_tone(n);
        let bands = [
            FrequencyBand {
                low_hz: 0.0,
                high_hz: 5.0,
            },
            FrequencyBand {
                low_hz: 5.0,
                high_hz: 20.0,
            },
            FrequencyBand {
                low_hz: 20.0,
                high_hz: 500.0,
            },
        ];
        let s = band_std(&x, FS, &bands).unwrap();
        // σ with the N − 1 normaliser of a whole-period sinusoid of amplitude A: A/√2·√(N/(N−1)).
        let corr = (n as f64 / (n as f64 - 1.0)).sqrt();
        assert!((s[0].std - 30.0 / 2f64.sqrt() * corr).abs() < 1e-9, "{s:?}");
        assert!((s[1].std - 10.0 / 2f64.sqrt() * corr).abs() < 1e-9, "{s:?}");
        assert!(s[2].std < 1e-9, "{s:?}");
        // Tiling bands add up to the total variance (computed directly, N − 1).
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        let sum: f64 = s.iter().map(|b| b.std * b.std).sum();
        assert!((sum - var).abs() < 1e-9 * var, "{sum} vs {var}");
    }

    #[test]
    fn bands_tile_the_variance_of_noise_for_odd_lengths_too() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let normal = Normal::new(0.0, 25.0).unwrap();
        for n in [4001, 4096] {
            let x: Vec<f64> = (0..n).map(|_| 100.0 + normal.sample(&mut rng)).collect();
            let bands = [
                FrequencyBand {
                    low_hz: 0.0,
                    high_hz: 5.0,
                },
                FrequencyBand {
                    low_hz: 5.0,
                    high_hz: 137.3,
                },
                FrequencyBand {
                    low_hz: 137.3,
                    high_hz: 500.0,
                },
            ];
            let s = band_std(&x, FS, &bands).unwrap();
            let mean = x.iter().sum::<f64>() / n as f64;
            let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
            let sum: f64 = s.iter().map(|b| b.std * b.std).sum();
            assert!((sum - var).abs() < 1e-9 * var, "n {n}: {sum} vs {var}");
            // White noise: each band holds its share of the bandwidth, within sampling scatter.
            let share = s[1].std.powi(2) / var;
            assert!((share - 132.3 / 500.0).abs() < 0.04, "n {n}: share {share}");
        }
    }

    #[test]
    fn welch_peaks_at_the_lines_and_integrates_to_the_variance() {
        // 20 s at 1 kHz, 2 s Hann segments (0.5 Hz bins), lines at 3 and 12.25 Hz (off-bin).
        let n = 20_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / FS;
                100.0 + 30.0 * (2.0 * PI * 3.0 * t).sin() + 10.0 * (2.0 * PI * 12.25 * t).sin()
            })
            .collect();
        let p = welch_psd(&x, FS, 2000).unwrap();
        assert_eq!((p.segment_len, p.segments), (2000, 19));
        assert!((p.resolution_hz - 0.5).abs() < 1e-12);
        assert!(
            (p.peak_hz().unwrap() - 3.0).abs() <= p.resolution_hz,
            "{:?}",
            p.peak_hz()
        );
        // The second line: the largest density above 8 Hz lies within a bin of 12.25 Hz.
        let k12 = (17..p.density.len())
            .max_by(|&a, &b| p.density[a].total_cmp(&p.density[b]))
            .unwrap();
        assert!((p.freq_hz[k12] - 12.25).abs() <= p.resolution_hz);
        // Parseval: ∫ PSD df = (30² + 10²)/2 = 500 N² to 1 % (Hann leakage stays in the sum; the
        // segment means remove only the DC).
        let integral = p.integral();
        assert!((integral - 500.0).abs() < 5.0, "∫PSD = {integral}");
        // Against wavelength at 80 m/s: the 3 Hz line sits at λ = 26.67 m, and the integral over
        // wavenumber is the same.
        let s = p.against_wavelength(80.0).unwrap();
        let k = (0..s.density.len())
            .max_by(|&a, &b| s.density[a].total_cmp(&s.density[b]))
            .unwrap();
        assert!((s.wavelength_m[k] - 80.0 / 3.0).abs() < 1e-9);
        let dk = p.resolution_hz / 80.0;
        let spatial: f64 = s.density.iter().sum::<f64>() * dk;
        let no_dc = integral - p.density[0] * p.resolution_hz;
        assert!((spatial - no_dc).abs() < 1e-9 * no_dc);
    }

    #[test]
    fn welch_of_white_noise_is_flat_at_the_variance_over_nyquist() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let normal = Normal::new(0.0, 10.0).unwrap();
        let x: Vec<f64> = (0..200_000).map(|_| normal.sample(&mut rng)).collect();
        let p = welch_psd(&x, FS, 1000).unwrap();
        // σ²/(f_s/2) = 100/500 = 0.2 N²/Hz; 399 averaged segments leave a few % of scatter.
        let mid = &p.density[10..490];
        let mean = mid.iter().sum::<f64>() / mid.len() as f64;
        assert!((mean - 0.2).abs() < 0.005, "mean density {mean}");
        assert!((p.integral() - 100.0).abs() < 2.0, "{}", p.integral());
    }

    #[test]
    fn bad_input_gives_typed_errors() {
        let x = two_tone(1000);
        let field_of = |e: MetricsError| match e {
            MetricsError::Config(ConfigError::OutOfRange { field, .. }) => field,
            other => panic!("unexpected {other:?}"),
        };
        let band = |low_hz, high_hz| [FrequencyBand { low_hz, high_hz }];
        assert_eq!(
            field_of(band_std(&x, FS, &band(5.0, 5.0)).unwrap_err()),
            "bands[0].high_hz"
        );
        assert_eq!(
            field_of(band_std(&x, FS, &band(8.0, 5.0)).unwrap_err()),
            "bands[0].high_hz"
        );
        assert_eq!(
            field_of(band_std(&x, FS, &band(0.0, 501.0)).unwrap_err()),
            "bands[0].high_hz"
        );
        assert_eq!(
            field_of(band_std(&x, FS, &band(-1.0, 5.0)).unwrap_err()),
            "bands[0].low_hz"
        );
        assert_eq!(
            field_of(band_std(&x, 0.0, &band(0.0, 5.0)).unwrap_err()),
            "sample_rate_hz"
        );
        assert_eq!(field_of(welch_psd(&x, FS, 3).unwrap_err()), "segment_len");
        assert_eq!(
            field_of(welch_psd(&x, FS, 1001).unwrap_err()),
            "segment_len"
        );
        assert!(matches!(
            welch_psd(&[1.0, 2.0, f64::INFINITY, 3.0], FS, 4),
            Err(MetricsError::NonFinite { index: 2, .. })
        ));
        let p = welch_psd(&x, FS, 100).unwrap();
        assert!(p.against_wavelength(0.0).is_err());
    }
}
