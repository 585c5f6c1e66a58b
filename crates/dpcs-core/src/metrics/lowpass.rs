//! Zero-phase Butterworth low-pass for uniformly sampled series (the EN 50318 20 Hz filter).
//!
//! Design: the analog Butterworth prototype of order n is mapped to second-order sections by the
//! bilinear transform with the cutoff pre-warped, K = tan(π f_c / f_s). One pass then has exactly
//! |H(f)|² = 1 / (1 + (tan(π f / f_s) / K)^{2n}), i.e. −3 dB at f_c. [`LowPass::filtfilt`] runs the
//! cascade forward and backward: zero phase, magnitude |H|², so the gain at f_c is 0.5 (−6 dB) and
//! the effective order is 2n.
//!
//! Edge treatment: before filtering, the series is extended at each end by an odd (point)
//! reflection about the end sample, x[−k] = 2 x[0] − x[k], over [`LowPass::pad_len`] samples (about
//! fourteen time constants of the slowest pole, so the start-up transient has decayed below 1e-6
//! before the data start), and each section starts in the steady state of the first padded
//! value. The reflection keeps the value and the slope continuous at the ends, so a constant or a
//! linear trend passes unchanged up to the very first and last sample; mean-padding or zero-padding
//! would instead pull the ends towards the pad value. Still, filter the whole record and cut the
//! analysed window afterwards: then the edges lie outside the window anyway.

use nalgebra::Complex;

use super::error::{require_samples, MetricsError};
use crate::error::{require_positive, ConfigError};

/// Cutoff of the EN 50318 contact-force filter \[Hz\].
pub const EN50318_CUTOFF_HZ: f64 = 20.0;
/// Order of the single pass of the project's EN 50318 filter (forward-backward doubles it).
pub const EN50318_ORDER: usize = 4;

/// Largest supported single-pass order.
const MAX_ORDER: usize = 10;
/// Padding length in time constants of the slowest pole: its envelope e^{-14} ≈ 8e-7 of the
/// start-up transient is left when the data begin.
const PAD_TIME_CONSTANTS: f64 = 14.0;

/// One second-order section in transposed direct form II (a first-order one has b2 = a2 = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
}

impl Section {
    /// Runs the section in place over `x`, starting in the steady state of `x[0]`.
    fn run_in_place(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else { return };
        // Steady state for a constant input x0 with output g·x0 (g = DC gain, 1 by design).
        let g = (self.b0 + self.b1 + self.b2) / (1.0 + self.a1 + self.a2);
        let y0 = g * x0;
        let mut z2 = self.b2 * x0 - self.a2 * y0;
        let mut z1 = self.b1 * x0 - self.a1 * y0 + z2;
        for v in x.iter_mut() {
            let xin = *v;
            let y = self.b0 * xin + z1;
            z1 = self.b1 * xin - self.a1 * y + z2;
            z2 = self.b2 * xin - self.a2 * y;
            *v = y;
        }
    }

    /// Complex response at z = e^{jω}.
    fn response(&self, omega: f64) -> Complex<f64> {
        let zi = Complex::new(0.0, -omega).exp(); // z^{-1}
        let zi2 = zi * zi;
        let num = Complex::new(self.b0, 0.0) + zi * self.b1 + zi2 * self.b2;
        let den = Complex::new(1.0, 0.0) + zi * self.a1 + zi2 * self.a2;
        num / den
    }
}

/// A designed Butterworth low-pass: second-order sections plus the settings they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct LowPass {
    sections: Vec<Section>,
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
}

impl LowPass {
    /// Designs a Butterworth low-pass of `order` (1..=10) with its −3 dB single-pass cutoff at
    /// `cutoff_hz` for a series sampled at `sample_rate_hz`.
    ///
    /// Errors: `sample_rate_hz` not finite and > 0; `cutoff_hz` not in (0, sample_rate_hz / 2);
    /// `order` outside 1..=10.
    pub fn butterworth(
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
    ) -> Result<Self, MetricsError> {
        require_positive("sample_rate_hz", sample_rate_hz)?;
        let nyquist = 0.5 * sample_rate_hz;
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < nyquist) {
            return Err(ConfigError::out_of_range(
                "cutoff_hz",
                cutoff_hz,
                format!("in (0, {nyquist}) (below the Nyquist frequency sample_rate_hz / 2)"),
            )
            .into());
        }
        if !(1..=MAX_ORDER).contains(&order) {
            return Err(ConfigError::out_of_range(
                "order",
                order as f64,
                format!("an integer in 1..={MAX_ORDER}"),
            )
            .into());
        }
        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        let n = order as f64;
        let mut sections = Vec::with_capacity(order.div_ceil(2));
        for i in 0..order / 2 {
            // Angle of the pole pair from the negative real axis of the analog prototype.
            let psi = if order.is_multiple_of(2) {
                (2.0 * i as f64 + 1.0) * std::f64::consts::PI / (2.0 * n)
            } else {
                (i as f64 + 1.0) * std::f64::consts::PI / n
            };
            let inv_q = 2.0 * psi.cos();
            let d = 1.0 + k * inv_q + k * k;
            let b0 = k * k / d;
            sections.push(Section {
                b0,
                b1: 2.0 * b0,
                b2: b0,
                a1: 2.0 * (k * k - 1.0) / d,
                a2: (1.0 - k * inv_q + k * k) / d,
            });
        }
        if order % 2 == 1 {
            let b0 = k / (1.0 + k);
            sections.push(Section {
                b0,
                b1: b0,
                b2: 0.0,
                a1: (k - 1.0) / (1.0 + k),
                a2: 0.0,
            });
        }
        Ok(Self {
            sections,
            order,
            cutoff_hz,
            sample_rate_hz,
        })
    }

    /// The project's EN 50318 filter: order [`EN50318_ORDER`] at [`EN50318_CUTOFF_HZ`].
    pub fn en50318(sample_rate_hz: f64) -> Result<Self, MetricsError> {
        Self::butterworth(EN50318_ORDER, EN50318_CUTOFF_HZ, sample_rate_hz)
    }

    /// Single-pass order.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Single-pass −3 dB cutoff \[Hz\].
    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// Sample rate the filter was designed for \[Hz\].
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }

    /// Samples of odd-reflection padding at each end (capped at the series length − 1 when
    /// filtering): 14 time constants 1/(ω_c sin(π/(2n))) of the slowest pole.
    pub fn pad_len(&self) -> usize {
        let omega_c = 2.0 * std::f64::consts::PI * self.cutoff_hz;
        let slowest_decay = omega_c * (std::f64::consts::PI / (2.0 * self.order as f64)).sin();
        (PAD_TIME_CONSTANTS * self.sample_rate_hz / slowest_decay).ceil() as usize
    }

    /// Magnitude of one pass at `freq_hz`, evaluated from the section coefficients.
    pub fn single_pass_gain(&self, freq_hz: f64) -> f64 {
        let omega = 2.0 * std::f64::consts::PI * freq_hz / self.sample_rate_hz;
        self.sections
            .iter()
            .map(|s| s.response(omega).norm())
            .product()
    }

    /// Gain of [`filtfilt`](Self::filtfilt) at `freq_hz` (the square of one pass), in closed form:
    /// 1 / (1 + (tan(π f / f_s) / tan(π f_c / f_s))^{2n}).
    pub fn zero_phase_gain(&self, freq_hz: f64) -> f64 {
        let pi = std::f64::consts::PI;
        let ratio = (pi * freq_hz / self.sample_rate_hz).tan()
            / (pi * self.cutoff_hz / self.sample_rate_hz).tan();
        1.0 / (1.0 + ratio.powi(2 * self.order as i32))
    }

    /// Zero-phase (forward-backward) filtering of `x`; see the module doc for the edge treatment.
    ///
    /// Errors: `x` empty or holding a non-finite sample.
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>, MetricsError> {
        let mut out = Vec::new();
        self.filtfilt_into(x, &mut out)?;
        Ok(out)
    }

    /// [`filtfilt`](Self::filtfilt) into a caller-owned buffer (resized to `x.len()`); the buffer
    /// also holds the padding, so repeated calls reuse its allocation.
    pub fn filtfilt_into(&self, x: &[f64], out: &mut Vec<f64>) -> Result<(), MetricsError> {
        require_samples("x", x, 1)?;
        let n = x.len();
        let pad = self.pad_len().min(n - 1);
        let (first, last) = (x[0], x[n - 1]);
        out.clear();
        out.reserve(n + 2 * pad);
        out.extend((1..=pad).rev().map(|k| 2.0 * first - x[k]));
        out.extend_from_slice(x);
        out.extend((1..=pad).map(|k| 2.0 * last - x[n - 1 - k]));
        for s in &self.sections {
            s.run_in_place(out);
        }
        out.reverse();
        for s in &self.sections {
            s.run_in_place(out);
        }
        out.reverse();
        out.drain(..pad);
        out.truncate(n);
        Ok(())
    }
}

/// Zero-phase low-pass of `x` with the project's filter ([`EN50318_ORDER`]-th order Butterworth,
/// forward-backward) at `cutoff_hz`.
pub fn low_pass_zero_phase(
    x: &[f64],
    sample_rate_hz: f64,
    cutoff_hz: f64,
) -> Result<Vec<f64>, MetricsError> {
    LowPass::butterworth(EN50318_ORDER, cutoff_hz, sample_rate_hz)?.filtfilt(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const FS: f64 = 1000.0;

    fn sine(freq_hz: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| (2.0 * PI * freq_hz * i as f64 / FS).sin())
            .collect()
    }

    /// Amplitude of the `freq_hz` component of `y[range]` by projection on sin and cos
    /// (the range spans whole periods).
    fn amplitude(y: &[f64], freq_hz: f64, range: std::ops::Range<usize>) -> f64 {
        let (mut s, mut c) = (0.0, 0.0);
        let n = range.len() as f64;
        for i in range {
            let ph = 2.0 * PI * freq_hz * i as f64 / FS;
            s += y[i] * ph.sin();
            c += y[i] * ph.cos();
        }
        2.0 * (s * s + c * c).sqrt() / n
    }

    #[test]
    fn dc_passes_exactly_including_the_edges() {
        let f = LowPass::en50318(FS).unwrap();
        let y = f.filtfilt(&vec![3.7; 2000]).unwrap();
        let worst = y.iter().map(|v| (v - 3.7).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "DC error {worst}");
        assert!((f.single_pass_gain(0.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn coefficients_match_the_closed_form_butterworth_magnitude() {
        // One pass is −3 dB at the cutoff; the evaluated coefficients agree with the closed form
        // 1/(1 + (tan(πf/fs)/tan(πfc/fs))^{2n}) for even and odd orders.
        for order in [1, 2, 3, 4, 7] {
            let f = LowPass::butterworth(order, 20.0, FS).unwrap();
            assert!((f.single_pass_gain(20.0) - 0.5f64.sqrt()).abs() < 1e-12);
            for freq in [0.0, 1.0, 5.0, 19.0, 20.0, 33.0, 100.0, 400.0] {
                let g = f.single_pass_gain(freq);
                let closed = f.zero_phase_gain(freq);
                assert!(
                    (g * g - closed).abs() < 1e-12 * (1.0 + closed),
                    "order {order} f {freq}"
                );
            }
        }
    }

    #[test]
    fn cutoff_sine_comes_out_at_half_amplitude() {
        // Forward-backward of a −3 dB Butterworth: |H|² = 0.5 at 20 Hz.
        let x = sine(20.0, 10_000);
        let y = LowPass::en50318(FS).unwrap().filtfilt(&x).unwrap();
        let a = amplitude(&y, 20.0, 2000..8000);
        assert!((a - 0.5).abs() < 1e-3, "amplitude at 20 Hz {a}");
    }

    #[test]
    fn five_hz_sine_passes_within_1e_3_everywhere() {
        let x = sine(5.0, 10_000);
        let y = LowPass::en50318(FS).unwrap().filtfilt(&x).unwrap();
        let worst = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "5 Hz worst error {worst}");
    }

    #[test]
    fn hundred_hz_sine_is_attenuated_to_the_analytic_bound() {
        let f = LowPass::en50318(FS).unwrap();
        let bound = f.zero_phase_gain(100.0);
        let x = sine(100.0, 10_000);
        let y = f.filtfilt(&x).unwrap();
        let a = amplitude(&y, 100.0, 2000..8000);
        assert!(a <= bound * 1.001, "100 Hz amplitude {a} vs |H|² {bound}");
        // And it is the filter doing it, not a zeroed output.
        assert!(a >= bound * 0.999, "100 Hz amplitude {a} vs |H|² {bound}");
    }

    #[test]
    fn linear_trend_passes_up_to_the_ends() {
        // The odd reflection keeps slope continuity, so a ramp survives at the edges too.
        let x: Vec<f64> = (0..3000).map(|i| 100.0 + 0.05 * i as f64).collect();
        let y = LowPass::en50318(FS).unwrap().filtfilt(&x).unwrap();
        let worst = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6 * 150.0, "ramp worst error {worst}");
    }

    #[test]
    fn short_series_are_filtered_without_panicking() {
        let f = LowPass::en50318(FS).unwrap();
        let one = f.filtfilt(&[5.0]).unwrap();
        assert!(one.len() == 1 && (one[0] - 5.0).abs() < 1e-12);
        let y = f.filtfilt(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(y.len(), 3);
        assert!(y.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn bad_input_gives_typed_errors() {
        let field_of = |e: MetricsError| match e {
            MetricsError::Config(ConfigError::OutOfRange { field, .. }) => field,
            other => panic!("unexpected {other:?}"),
        };
        assert_eq!(
            field_of(LowPass::en50318(0.0).unwrap_err()),
            "sample_rate_hz"
        );
        assert_eq!(
            field_of(LowPass::en50318(-5.0).unwrap_err()),
            "sample_rate_hz"
        );
        assert_eq!(
            field_of(LowPass::en50318(f64::NAN).unwrap_err()),
            "sample_rate_hz"
        );
        // 20 Hz at 40 Hz sampling is exactly Nyquist: rejected.
        assert_eq!(field_of(LowPass::en50318(40.0).unwrap_err()), "cutoff_hz");
        assert_eq!(
            field_of(LowPass::butterworth(4, 0.0, FS).unwrap_err()),
            "cutoff_hz"
        );
        assert_eq!(
            field_of(LowPass::butterworth(0, 20.0, FS).unwrap_err()),
            "order"
        );
        assert_eq!(
            field_of(LowPass::butterworth(11, 20.0, FS).unwrap_err()),
            "order"
        );
        let f = LowPass::en50318(FS).unwrap();
        assert!(matches!(
            f.filtfilt(&[]),
            Err(MetricsError::TooShort { len: 0, min: 1, .. })
        ));
        assert!(matches!(
            f.filtfilt(&[1.0, f64::NAN, 2.0]),
            Err(MetricsError::NonFinite { index: 1, .. })
        ));
    }
}
