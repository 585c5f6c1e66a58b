//! Identification of the catenary at the contact point from the FEM: the point impedance
//! `Z(jω) = F/y1` the pantograph head sees, and its spring+dashpot fit `Z ≈ k + jω·c_w`.
//!
//! Probe passages drive each actuator with band-limited random noise ([`ProbeNoise`], tens of
//! N, 1–20 Hz, independent per pantograph and passage) on the collector actually fitted
//! ([`ProbeTrain::plant`]). The response is measured as a train measures it
//! ([`ProbeMeasurement::Sensor`]): the force sensor's noisy readings, lost packets filled by
//! linear interpolation between their neighbours, and the passive part — the wire's own force,
//! the same at the same place on every passage — removed by position-synchronised averaging:
//! the mean over `N` passages at each position estimates it, and the residual of each passage is
//! its response to its own probe, scaled by `(N − 1)/N` (the mean holds `1/N` of it), which the
//! estimate undoes. [`ProbeMeasurement::ExactRerun`] instead subtracts a bit-identical passive
//! rerun from the simulator's exact contact force (no train can; kept as the reference the
//! honest probe is compared with). Welch cross-spectra summed over the passages give
//! `H(jω) = S_uF/S_uu` and the coherence `γ² = |S_uF|²/(S_uu·S_FF)` ([`welch_frf`]). The
//! pantograph's model is known (the nominal one, [`ProbeTrain::nominal`]: what the controller
//! assumes, not the fitted collector), so each frequency yields an impedance: with `G_u = y1/u`
//! and the head receptance `G_F` of the free three-stage pantograph (`y1 = G_u·u − G_F·F`),
//! `H = Z·G_u/(1 + Z·G_F)`, i.e. `Z = H/(G_u − H·G_F)` ([`impedance_from_frf`]). The fit of `k`
//! and `c_w` minimises `Σ γ²·|H_model/H − 1|²` (gain and phase errors alike) by a grid search and a
//! pattern search ([`fit_spring_dashpot`]). Maths:
//! `docs/learning-feedforward.md` §3.
//!
//! ```no_run
//! # fn demo() -> Result<(), Box<dyn std::error::Error>> {
//! use dpcs::design::identify::{identify_contact, ProbeSettings, ProbeTrain};
//! let cat = dpcs::core::catenary::CatenaryParams::wuhan_guangzhou().build()?;
//! let p = dpcs::core::pantograph::PantographParams::sss400plus();
//! let id = identify_contact(&cat, &ProbeTrain::nominal(&p), 360.0, 8, &ProbeSettings::default())?;
//! for (i, fit) in id.fits.iter().enumerate() {
//!     println!("pantograph {i}: k = {:.0} N/m, c_w = {:.0} N·s/m", fit.k, fit.c_w);
//! }
//! # Ok(()) }
//! ```

use std::f64::consts::PI;

use dpcs_core::analysis::passage::{train_on_catenary, window_indices};
use dpcs_core::catenary::Catenary;
use dpcs_core::control::estimation::{Sensor, SensorConfig, Signal};
use dpcs_core::error::{require_positive, ConfigError};
use dpcs_core::model::collector::CollectorSchedule;
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{simulate_with, Actuation, Model, Passive, State, StepError};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

use dpcs_core::control::feedforward::ImpedancePoint;

/// Why an identification failed.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// Bad input.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The model could not be built.
    #[error(transparent)]
    Build(#[from] dpcs_core::BuildError),
    /// The plant diverged.
    #[error(transparent)]
    Step(#[from] StepError),
}

/// Band-limited Gaussian noise: white noise at the sample rate through a 2nd-order Butterworth
/// high-pass and low-pass, scaled to an RMS. Deterministic for a seed (SplitMix64 + Box–Muller).
#[derive(Debug, Clone)]
pub struct ProbeNoise {
    state: u64,
    hp: Biquad,
    lp: Biquad,
    gain: f64,
    spare: Option<f64>,
}

#[derive(Debug, Clone, Copy)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    /// RBJ cookbook Butterworth (Q = 1/√2) low- or high-pass at `f0` for sample rate `fs`.
    fn butterworth(f0: f64, fs: f64, high: bool) -> Self {
        let w0 = 2.0 * PI * f0 / fs;
        let alpha = w0.sin() / (2.0 * std::f64::consts::FRAC_1_SQRT_2);
        let c = w0.cos();
        let a0 = 1.0 + alpha;
        let (b0, b1) = if high {
            ((1.0 + c) / 2.0, -(1.0 + c))
        } else {
            ((1.0 - c) / 2.0, 1.0 - c)
        };
        Self {
            b: [b0 / a0, b1 / a0, b0 / a0],
            a: [-2.0 * c / a0, (1.0 - alpha) / a0],
            z: [0.0; 2],
        }
    }

    fn step(&mut self, x: f64) -> f64 {
        // Transposed direct form II.
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// |H(e^{jω})|² at normalised frequency `w` [rad/sample].
    fn power(&self, w: f64) -> f64 {
        let z1 = Complex::new(0.0, -w).exp();
        let z2 = z1 * z1;
        let num = z1 * self.b[1] + z2 * self.b[2] + self.b[0];
        let den = z1 * self.a[0] + z2 * self.a[1] + 1.0;
        (num / den).norm_sqr()
    }
}

impl ProbeNoise {
    /// Noise band `[f_lo, f_hi]` \[Hz\] at sample rate `fs` \[Hz\], RMS `rms` \[N\], seeded.
    /// Errors: non-positive values, `f_hi ≤ f_lo` or `f_hi ≥ fs/2` (`probe.*`).
    pub fn new(f_lo: f64, f_hi: f64, fs: f64, rms: f64, seed: u64) -> Result<Self, ConfigError> {
        require_positive("probe.f_lo_hz", f_lo)?;
        require_positive("probe.sample_rate", fs)?;
        require_positive("probe.rms_n", rms)?;
        if !(f_hi > f_lo && f_hi < fs / 2.0) {
            return Err(ConfigError::out_of_range(
                "probe.f_hi_hz",
                f_hi,
                format!("in ({f_lo}, {}) (above f_lo, below Nyquist)", fs / 2.0),
            ));
        }
        let hp = Biquad::butterworth(f_lo, fs, true);
        let lp = Biquad::butterworth(f_hi, fs, false);
        // Output variance of unit white noise through both filters: (1/π)∫₀^π |H|² dw.
        let n = 20_000;
        let var: f64 = (0..n)
            .map(|i| {
                let w = PI * (i as f64 + 0.5) / n as f64;
                hp.power(w) * lp.power(w)
            })
            .sum::<f64>()
            / n as f64;
        Ok(Self {
            state: seed ^ 0x9e37_79b9_7f4a_7c15,
            hp,
            lp,
            gain: rms / var.sqrt(),
            spare: None,
        })
    }

    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn gaussian(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        self.spare = Some(r * (2.0 * PI * u2).sin());
        r * (2.0 * PI * u2).cos()
    }

    /// The next sample \[N\].
    pub fn next_sample(&mut self) -> f64 {
        let w = self.gaussian();
        self.gain * self.lp.step(self.hp.step(w))
    }
}

/// The probe as an [`Actuation`]: one [`ProbeNoise`] per pantograph, a new sample every plant step.
#[derive(Debug, Clone)]
pub struct ProbeActuation {
    noise: Vec<ProbeNoise>,
}

impl ProbeActuation {
    /// One noise source per pantograph.
    pub fn new(noise: Vec<ProbeNoise>) -> Self {
        Self { noise }
    }
}

impl Actuation for ProbeActuation {
    fn actuate(&mut self, _model: &Model, _state: &State, forces: &mut [f64]) {
        for (n, f) in self.noise.iter_mut().zip(forces.iter_mut()) {
            *f = n.next_sample();
        }
    }
}

/// An estimated frequency response with its coherence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frf {
    /// Frequencies \[Hz\].
    pub frequency_hz: Vec<f64>,
    /// H = S_uy/S_uu (re, im).
    pub h: Vec<[f64; 2]>,
    /// Coherence γ² ∈ [0, 1].
    pub coherence: Vec<f64>,
}

impl Frf {
    /// H at index `i` as a complex number.
    pub fn at(&self, i: usize) -> Complex<f64> {
        Complex::new(self.h[i][0], self.h[i][1])
    }
}

/// Welch estimate of the response of `y` to `u` (both sampled at `fs` \[Hz\]): Hann segments of
/// `segment` samples, 50 % overlap, `H = S_uy/S_uu`, `γ² = |S_uy|²/(S_uu S_yy)`, at the bins in
/// `[f_lo, f_hi]` \[Hz\]. Errors: unequal lengths (`u`), fewer than two segments (`segment`).
pub fn welch_frf(
    u: &[f64],
    y: &[f64],
    fs: f64,
    segment: usize,
    f_lo: f64,
    f_hi: f64,
) -> Result<Frf, ConfigError> {
    let mut sums = WelchSums::new(fs, segment, f_lo, f_hi)?;
    sums.add(u, y)?;
    Ok(sums.frf(1.0))
}

/// Welch cross-spectral sums over one or more records of `(u, y)`: the same segments, window
/// and bins as [`welch_frf`], summed record by record (the passages of a probe).
#[derive(Debug, Clone)]
pub struct WelchSums {
    fs: f64,
    segment: usize,
    window: Vec<f64>,
    bins: Vec<usize>,
    suu: Vec<f64>,
    syy: Vec<f64>,
    suy: Vec<Complex<f64>>,
}

impl WelchSums {
    /// Empty sums for `segment`-sample segments at `fs` \[Hz\], bins in `[f_lo, f_hi]` \[Hz\].
    pub fn new(fs: f64, segment: usize, f_lo: f64, f_hi: f64) -> Result<Self, ConfigError> {
        require_positive("fs", fs)?;
        if segment < 8 {
            return Err(ConfigError::out_of_range(
                "segment",
                segment as f64,
                "≥ 8 samples",
            ));
        }
        let window: Vec<f64> = (0..segment)
            .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / segment as f64).cos())
            .collect();
        let df = fs / segment as f64;
        let bins: Vec<usize> = (1..segment / 2)
            .filter(|&b| {
                let f = b as f64 * df;
                f >= f_lo - 1e-9 && f <= f_hi + 1e-9
            })
            .collect();
        let n = bins.len();
        Ok(Self {
            fs,
            segment,
            window,
            bins,
            suu: vec![0.0; n],
            syy: vec![0.0; n],
            suy: vec![Complex::new(0.0, 0.0); n],
        })
    }

    /// Adds the segments of one record. Errors: unequal lengths (`u`), a record shorter than
    /// two segments (`segment`).
    pub fn add(&mut self, u: &[f64], y: &[f64]) -> Result<(), ConfigError> {
        if u.len() != y.len() {
            return Err(ConfigError::invalid(
                "u",
                format!("{} samples against {} of y", u.len(), y.len()),
            ));
        }
        let segment = self.segment;
        let hop = segment / 2;
        if u.len() < segment + hop {
            return Err(ConfigError::out_of_range(
                "segment",
                segment as f64,
                format!("≥ 8 and ≤ 2/3 of the {} samples (two segments)", u.len()),
            ));
        }
        // Direct DFT at the needed bins only, twiddles by rotation.
        let mut start = 0;
        let (mut us, mut ys) = (vec![0.0; segment], vec![0.0; segment]);
        while start + segment <= u.len() {
            let mu = u[start..start + segment].iter().sum::<f64>() / segment as f64;
            let my = y[start..start + segment].iter().sum::<f64>() / segment as f64;
            for i in 0..segment {
                us[i] = (u[start + i] - mu) * self.window[i];
                ys[i] = (y[start + i] - my) * self.window[i];
            }
            for (k, &b) in self.bins.iter().enumerate() {
                let step = Complex::new(0.0, -2.0 * PI * b as f64 / segment as f64).exp();
                let mut rot = Complex::new(1.0, 0.0);
                let (mut fu, mut fy) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
                for i in 0..segment {
                    fu += rot * us[i];
                    fy += rot * ys[i];
                    rot *= step;
                }
                self.suu[k] += fu.norm_sqr();
                self.syy[k] += fy.norm_sqr();
                self.suy[k] += fu.conj() * fy;
            }
            start += hop;
        }
        Ok(())
    }

    /// The response `scale · S_uy/S_uu` and the coherence of the sums so far.
    pub fn frf(&self, scale: f64) -> Frf {
        let df = self.fs / self.segment as f64;
        let mut out = Frf {
            frequency_hz: Vec::with_capacity(self.bins.len()),
            h: Vec::with_capacity(self.bins.len()),
            coherence: Vec::with_capacity(self.bins.len()),
        };
        for (k, &b) in self.bins.iter().enumerate() {
            let h = self.suy[k] / self.suu[k] * scale;
            out.frequency_hz.push(b as f64 * df);
            out.h.push([h.re, h.im]);
            out.coherence
                .push((self.suy[k].norm_sqr() / (self.suu[k] * self.syy[k])).clamp(0.0, 1.0));
        }
        out
    }
}

/// `(G_u, G_F)` of the free three-stage pantograph `p` at `omega` [rad/s]: head displacement per
/// unit actuator force on the last stage and per unit upward force on the head (the head
/// receptance), so that `y1 = G_u·u − G_F·F` under the contact force `F` (downwards on the head).
pub fn pantograph_receptances(
    p: &PantographParams,
    omega: f64,
) -> Result<(Complex<f64>, Complex<f64>), ConfigError> {
    let plant = dpcs_core::control::plant::augmented_plant(
        p,
        1.0,
        &dpcs_core::control::plant::OutputWeights::default(),
    )?;
    let m1 = p.stages[0].mass;
    let n = 6;
    let mut m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(-plant.a[(i, j)], 0.0));
    // Remove the 1 N/m catenary the plant was built with.
    m[(1, 0)] -= Complex::new(1.0 / m1, 0.0);
    for i in 0..n {
        m[(i, i)] += Complex::new(0.0, omega);
    }
    let mut rhs = DMatrix::<Complex<f64>>::zeros(n, 2);
    rhs[(5, 0)] = Complex::new(plant.b2[(5, 0)], 0.0);
    rhs[(1, 1)] = Complex::new(1.0 / m1, 0.0);
    let x = m.lu().solve(&rhs).ok_or_else(|| {
        ConfigError::out_of_range(
            "omega",
            omega,
            "a frequency where the pantograph is regular",
        )
    })?;
    Ok((x[(0, 0)], x[(0, 1)]))
}

/// `dF/du` of pantograph `p` pressed against the point impedance `z` at `omega`:
/// `Z·G_u/(1 + Z·G_F)`.
pub fn force_response(
    p: &PantographParams,
    z: Complex<f64>,
    omega: f64,
) -> Result<Complex<f64>, ConfigError> {
    let (gu, gf) = pantograph_receptances(p, omega)?;
    Ok(z * gu / (z * gf + 1.0))
}

/// The point impedance `Z = H/(G_u − H·G_F)` at each frequency of `frf` (an `F/u` response of
/// pantograph `p`).
pub fn impedance_from_frf(
    p: &PantographParams,
    frf: &Frf,
) -> Result<Vec<ImpedancePoint>, ConfigError> {
    let mut out = Vec::with_capacity(frf.h.len());
    for (i, f) in frf.frequency_hz.iter().enumerate() {
        let (gu, gf) = pantograph_receptances(p, 2.0 * PI * f)?;
        let h = frf.at(i);
        let z = h / (gu - h * gf);
        out.push(ImpedancePoint {
            frequency_hz: *f,
            re: z.re,
            im: z.im,
        });
    }
    Ok(out)
}

/// A spring+dashpot fit of a point impedance and its error per frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactFit {
    /// Stiffness k [N/m].
    pub k: f64,
    /// Damping c_w [N·s/m].
    pub c_w: f64,
    /// Per frequency: FEM vs spring-only (`k_spring`) vs spring+dashpot.
    pub points: Vec<FitPoint>,
    /// The identified impedance (for the learning's phase check).
    pub impedance: Vec<ImpedancePoint>,
}

/// One frequency of a [`ContactFit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitPoint {
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// Coherence of the FEM estimate.
    pub coherence: f64,
    /// |dF/du| of the FEM [N/N].
    pub fem_gain: f64,
    /// arg dF/du of the FEM \[deg\].
    pub fem_phase_deg: f64,
    /// |dF/du| of the spring-only model [N/N].
    pub spring_gain: f64,
    /// Phase of the spring-only model \[deg\].
    pub spring_phase_deg: f64,
    /// |dF/du| of the spring+dashpot fit [N/N].
    pub fit_gain: f64,
    /// Phase of the spring+dashpot fit \[deg\].
    pub fit_phase_deg: f64,
    /// Gain error of the spring-only model, model/FEM − 1 [%].
    pub spring_gain_error_pct: f64,
    /// Phase error of the spring-only model, arg(model/FEM) \[deg\].
    pub spring_phase_error_deg: f64,
    /// Gain error of the fit [%].
    pub fit_gain_error_pct: f64,
    /// Phase error of the fit \[deg\].
    pub fit_phase_error_deg: f64,
}

/// Fits `Z ≈ k + jω·c_w` to the `F/u` response `frf` of pantograph `p` (bins with coherence ≥
/// `min_coherence`); `k_spring` [N/m] is the spring-only model the fit is compared with (e.g. the
/// control-oriented model's mean stiffness). Errors: fewer than two usable bins (`frf`).
pub fn fit_spring_dashpot(
    p: &PantographParams,
    frf: &Frf,
    k_spring: f64,
    min_coherence: f64,
) -> Result<ContactFit, ConfigError> {
    let impedance = impedance_from_frf(p, frf)?;
    let used: Vec<usize> = (0..frf.h.len())
        .filter(|&i| frf.coherence[i] >= min_coherence && impedance[i].re.is_finite())
        .collect();
    if used.len() < 2 {
        return Err(ConfigError::invalid(
            "frf",
            format!("only {} bins with coherence ≥ {min_coherence}", used.len()),
        ));
    }
    // Least squares on the relative error of dF/du, Σ γ²·|H_model/H − 1|² (gain and phase errors
    // alike), over a log grid in k and a linear grid in c_w, then a shrinking pattern search.
    // Per bin: (ω, H, G_u, G_F, γ²).
    type Bin = (f64, Complex<f64>, Complex<f64>, Complex<f64>, f64);
    let bins: Vec<Bin> = used
        .iter()
        .map(|&i| {
            let omega = 2.0 * PI * frf.frequency_hz[i];
            let (gu, gf) = pantograph_receptances(p, omega)?;
            Ok((omega, frf.at(i), gu, gf, frf.coherence[i]))
        })
        .collect::<Result<_, ConfigError>>()?;
    let cost = |k: f64, c: f64| -> f64 {
        bins.iter()
            .map(|(omega, h, gu, gf, g2)| {
                let z = Complex::new(k, omega * c);
                let hm = z * gu / (z * gf + 1.0);
                g2 * (hm / h - 1.0).norm_sqr()
            })
            .sum()
    };
    let mut best = (f64::INFINITY, k_spring.max(1.0), 0.0);
    for i in 0..=80 {
        let k = 100.0 * (1e3f64).powf(i as f64 / 80.0); // 100 N/m … 100 kN/m
        for j in 0..=80 {
            let c = 2000.0 * j as f64 / 80.0; // 0 … 2000 N·s/m
            let v = cost(k, c);
            if v < best.0 {
                best = (v, k, c);
            }
        }
    }
    let (mut dk, mut dc) = (0.1 * best.1, 25.0);
    for _ in 0..60 {
        let mut moved = false;
        for (sk, sc) in [(dk, 0.0), (-dk, 0.0), (0.0, dc), (0.0, -dc)] {
            let (k, c) = (best.1 + sk, (best.2 + sc).max(0.0));
            if k > 0.0 {
                let v = cost(k, c);
                if v < best.0 {
                    best = (v, k, c);
                    moved = true;
                }
            }
        }
        if !moved {
            dk *= 0.5;
            dc *= 0.5;
        }
    }
    let fit = (best.1, best.2);
    let (k, c_w) = fit;
    let mut points = Vec::with_capacity(frf.h.len());
    for i in 0..frf.h.len() {
        let omega = 2.0 * PI * frf.frequency_hz[i];
        let fem = frf.at(i);
        let spring = force_response(p, Complex::new(k_spring, 0.0), omega)?;
        let model = force_response(p, Complex::new(k, omega * c_w), omega)?;
        points.push(FitPoint {
            frequency_hz: frf.frequency_hz[i],
            coherence: frf.coherence[i],
            fem_gain: fem.norm(),
            fem_phase_deg: fem.arg().to_degrees(),
            spring_gain: spring.norm(),
            spring_phase_deg: spring.arg().to_degrees(),
            fit_gain: model.norm(),
            fit_phase_deg: model.arg().to_degrees(),
            spring_gain_error_pct: 100.0 * (spring.norm() / fem.norm() - 1.0),
            spring_phase_error_deg: (spring / fem).arg().to_degrees(),
            fit_gain_error_pct: 100.0 * (model.norm() / fem.norm() - 1.0),
            fit_phase_error_deg: (model / fem).arg().to_degrees(),
        });
    }
    Ok(ContactFit {
        k,
        c_w,
        points,
        impedance,
    })
}

/// How the probe's force response is measured and the passive part removed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum ProbeMeasurement {
    /// As a train can: the contact-force sensor (Gaussian noise `noise_std_n` \[N\], packets
    /// lost with probability `1 − arrival_probability` and filled by linear interpolation) over
    /// `passages` probe passages with independent probe signals, the passive part removed by
    /// position-synchronised averaging (module doc).
    Sensor {
        /// Sensor noise \[N\]; default 2 (the closed loop's force sensor); > 0.
        noise_std_n: f64,
        /// Packet arrival probability; default 0.9; in (0, 1].
        arrival_probability: f64,
        /// Probe passages averaged; default 8; ≥ 2.
        passages: usize,
    },
    /// The simulator's exact contact force minus a bit-identical passive rerun: a reference no
    /// train has, for comparison.
    ExactRerun,
}

impl Default for ProbeMeasurement {
    fn default() -> Self {
        Self::Sensor {
            noise_std_n: 2.0,
            arrival_probability: 0.9,
            passages: 8,
        }
    }
}

/// Settings of a probe passage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeSettings {
    /// RMS of the probe force \[N\]; default 20.
    pub rms_n: f64,
    /// Probe band \[Hz\]; default [1, 20].
    pub band_hz: [f64; 2],
    /// Welch segment length \[s\]; default 2 (0.5 Hz bins).
    pub segment_s: f64,
    /// Seed of the probe noise (pantograph p uses seed + p); default 7.
    pub seed: u64,
    /// Bins below this coherence are left out of the fit; default 0.5.
    pub min_coherence: f64,
    /// Spring-only stiffness to compare with [N/m]; default 0 = the FEM's static mean from the
    /// control-oriented model of two central spans.
    pub k_spring: f64,
    /// How the response is measured; default as a train can ([`ProbeMeasurement::Sensor`]).
    pub measurement: ProbeMeasurement,
}

impl Default for ProbeSettings {
    fn default() -> Self {
        Self {
            rms_n: 20.0,
            band_hz: [1.0, 20.0],
            segment_s: 2.0,
            seed: 7,
            min_coherence: 0.5,
            k_spring: 0.0,
            measurement: ProbeMeasurement::default(),
        }
    }
}

/// The identification of each pantograph of a passage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactIdentification {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Per pantograph, the measured response.
    pub frf: Vec<Frf>,
    /// Per pantograph, the fit.
    pub fits: Vec<ContactFit>,
}

/// `dF/du` of a simulated plant from a probe run minus a passive run: [`welch_frf`] of the
/// applied forces against the force difference over `range` of the samples.
pub fn frf_from_runs(
    u: &[f64],
    f_probe: &[f64],
    f_passive: &[f64],
    range: std::ops::Range<usize>,
    fs: f64,
    settings: &ProbeSettings,
) -> Result<Frf, ConfigError> {
    let df: Vec<f64> = f_probe[range.clone()]
        .iter()
        .zip(&f_passive[range.clone()])
        .map(|(a, b)| a - b)
        .collect();
    let segment = (settings.segment_s * fs).round() as usize;
    welch_frf(
        &u[range],
        &df,
        fs,
        segment,
        settings.band_hz[0],
        settings.band_hz[1],
    )
}

/// The train a probe runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeTrain {
    /// The collector actually fitted: the plant the probe passages run on.
    pub plant: PantographParams,
    /// Per pantograph, the collector redrawn during each passage (the seed's uncertainty
    /// example I; empty: none).
    pub collector_variation: Vec<Option<CollectorSchedule>>,
    /// The pantograph model the impedance is extracted with: what the controller assumes.
    pub nominal: PantographParams,
}

impl ProbeTrain {
    /// A train whose fitted pantograph is the nominal one.
    pub fn nominal(p: &PantographParams) -> Self {
        Self {
            plant: p.clone(),
            collector_variation: Vec::new(),
            nominal: p.clone(),
        }
    }
}

/// Readings of `force` through a sensor of noise `noise` \[N\] and arrival probability
/// `arrival`, each lost one replaced by the linear interpolation of its arrived neighbours
/// (the nearest one at the ends; zero if none arrived).
fn sensed(force: &[f64], noise: f64, arrival: f64, seed: u64) -> Result<Vec<f64>, ConfigError> {
    let mut sensor = Sensor::new(
        SensorConfig {
            channels: vec![Signal::ContactForce],
            noise_std: vec![noise],
            arrival_probability: arrival,
            seed,
            ..Default::default()
        },
        3,
    )?;
    let (mut y, mut arrived) = ([0.0], [false]);
    let mut out = Vec::with_capacity(force.len());
    let mut got = Vec::with_capacity(force.len());
    for &f in force {
        sensor
            .measure(&[0.0; 6], f, &mut y, &mut arrived)
            .map_err(|e| ConfigError::invalid("probe.sensor", e.to_string()))?;
        out.push(y[0]);
        got.push(arrived[0]);
    }
    let arrived_at: Vec<usize> = (0..out.len()).filter(|&i| got[i]).collect();
    let (Some(&first), Some(&last)) = (arrived_at.first(), arrived_at.last()) else {
        return Ok(vec![0.0; force.len()]);
    };
    for i in 0..first {
        out[i] = out[first];
    }
    for i in last + 1..out.len() {
        out[i] = out[last];
    }
    for w in arrived_at.windows(2) {
        let (a, b) = (w[0], w[1]);
        for i in a + 1..b {
            let t = (i - a) as f64 / (b - a) as f64;
            out[i] = out[a] + t * (out[b] - out[a]);
        }
    }
    Ok(out)
}

/// `dF/du` from `passes` (per passage: the probe force and the measured contact force at the
/// same positions): the passive part — the same at the same position on every passage — is
/// their mean, each passage's residual is its own response scaled by `(N − 1)/N`, and the Welch
/// sums over all passages, rescaled by `N/(N − 1)`, give the response (module doc).
/// Errors: fewer than two passages or unequal lengths (`passes`), records too short for two
/// segments (`segment`).
pub fn frf_synchronous(
    passes: &[(&[f64], &[f64])],
    fs: f64,
    settings: &ProbeSettings,
) -> Result<Frf, ConfigError> {
    let len = passes.first().map_or(0, |(_, y)| y.len());
    if passes.len() < 2 || passes.iter().any(|(u, y)| u.len() != len || y.len() != len) {
        return Err(ConfigError::invalid(
            "passes",
            format!(
                "needs at least two passages of equal length, got {}",
                passes.len()
            ),
        ));
    }
    let n = passes.len() as f64;
    let mut mean = vec![0.0; len];
    for (_, y) in passes {
        for (m, v) in mean.iter_mut().zip(y.iter()) {
            *m += v / n;
        }
    }
    let segment = (settings.segment_s * fs).round() as usize;
    let mut sums = WelchSums::new(fs, segment, settings.band_hz[0], settings.band_hz[1])?;
    for (u, y) in passes {
        let residual: Vec<f64> = y.iter().zip(&mean).map(|(y, m)| y - m).collect();
        sums.add(u, &residual)?;
    }
    Ok(sums.frf(n / (n - 1.0)))
}

/// Probe passages of two pantographs 150 m apart on `catenary` at `speed_kmh`, statistics window
/// the middle `analysed_spans` spans; identifies `dF/du` per pantograph as `settings.measurement`
/// says and fits `k`, `c_w` with the train's nominal pantograph.
pub fn identify_contact(
    catenary: &Catenary,
    train: &ProbeTrain,
    speed_kmh: f64,
    analysed_spans: usize,
    settings: &ProbeSettings,
) -> Result<ContactIdentification, IdentifyError> {
    let (mut cfg, plan) = train_on_catenary(
        catenary,
        &train.plant,
        &[0.0, 150.0],
        analysed_spans,
        speed_kmh,
    )?;
    cfg.collector_variation = train.collector_variation.clone();
    let model = Model::build(&cfg)?;
    let fs = model.output_rate_hz();
    let [f_lo, f_hi] = settings.band_hz;
    let noise = |passage: u64| {
        (0..model.n_pantographs())
            .map(|p| {
                ProbeNoise::new(
                    f_lo,
                    f_hi,
                    1.0 / model.dt(),
                    settings.rms_n,
                    settings
                        .seed
                        .wrapping_add(p as u64)
                        .wrapping_add(1000 * passage),
                )
            })
            .collect::<Result<Vec<_>, _>>()
    };
    let k_spring = if settings.k_spring > 0.0 {
        settings.k_spring
    } else {
        dpcs_core::control::oriented_model::ControlOrientedModel::from_catenary(catenary, 2, 0.0)
            .map_err(|e| ConfigError::invalid("probe.k_spring", e.to_string()))?
            .k_mean
    };
    let ranges = |time: &[f64]| -> Vec<std::ops::Range<usize>> {
        plan.windows
            .iter()
            .map(|w| window_indices(time, *w))
            .collect()
    };
    let frf: Vec<Frf> = match settings.measurement {
        ProbeMeasurement::ExactRerun => {
            let passive = simulate_with(&model, &mut Passive)?;
            let probe = simulate_with(&model, &mut ProbeActuation::new(noise(0)?))?;
            let ranges = ranges(&probe.time);
            (0..model.n_pantographs())
                .map(|p| {
                    frf_from_runs(
                        &probe.pantographs[p].actuator,
                        &probe.pantographs[p].contact_force,
                        &passive.pantographs[p].contact_force,
                        ranges[p].clone(),
                        fs,
                        settings,
                    )
                })
                .collect::<Result<_, _>>()?
        }
        ProbeMeasurement::Sensor {
            noise_std_n,
            arrival_probability,
            passages,
        } => {
            if passages < 2 {
                return Err(ConfigError::out_of_range(
                    "probe.measurement.passages",
                    passages as f64,
                    "≥ 2 (the passive part is their position-synchronised mean)",
                )
                .into());
            }
            // Per passage and pantograph: the probe command and the sensed force.
            let mut records = Vec::with_capacity(passages);
            let mut windows = Vec::new();
            for i in 0..passages as u64 {
                let run = simulate_with(&model, &mut ProbeActuation::new(noise(i)?))?;
                if i == 0 {
                    windows = ranges(&run.time);
                }
                let per_pantograph = run
                    .pantographs
                    .iter()
                    .enumerate()
                    .map(|(p, tr)| {
                        let seed = settings.seed ^ 0x5eed_0000 ^ (1000 * i + p as u64);
                        let y = sensed(&tr.contact_force, noise_std_n, arrival_probability, seed)?;
                        Ok((tr.actuator.clone(), y))
                    })
                    .collect::<Result<Vec<_>, ConfigError>>()?;
                records.push(per_pantograph);
            }
            (0..model.n_pantographs())
                .map(|p| {
                    let r = windows[p].clone();
                    let passes: Vec<(&[f64], &[f64])> = records
                        .iter()
                        .map(|rec| (&rec[p].0[r.clone()], &rec[p].1[r.clone()]))
                        .collect();
                    frf_synchronous(&passes, fs, settings)
                })
                .collect::<Result<_, ConfigError>>()?
        }
    };
    let fits = frf
        .iter()
        .map(|h| fit_spring_dashpot(&train.nominal, h, k_spring, settings.min_coherence))
        .collect::<Result<_, _>>()?;
    Ok(ContactIdentification {
        speed_kmh,
        frf,
        fits,
    })
}
