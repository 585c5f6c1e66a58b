//! A-posteriori checks of a designed gain on the physical plant (§E.6).
//!
//! 1. Spectral abscissa of `A_j + B2 K` at every vertex (delay-free loop).
//! 2. Peak over a log frequency grid of `σ_max[(C1 + D12 K e^{−jωτ})(jωI − A − B2 K e^{−jωτ})⁻¹ B1 + D11]`
//!    at constant delays τ spread over the design range, at every vertex; it must not exceed γ.
//!    This is necessary, not sufficient, for time-varying k and τ.
//! 3. Energy-to-peak of each input, `sqrt(w_max · (K Wc K')_ii)` with the controllability Gramian
//!    `Wc` of `(A_j + B2 K, B1_j)` (delay-free loop), against `u_max`.

use super::plant::PolytopicPlant;
use nalgebra::{Complex, DMatrix};

/// Settings of [`verify`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VerifySettings {
    /// Lowest frequency [rad/s]; default 1e-2; > 0.
    pub omega_min: f64,
    /// Highest frequency [rad/s]; default 1e4; > omega_min.
    pub omega_max: f64,
    /// Log-spaced frequency points; default 600; ≥ 2.
    pub n_omega: usize,
    /// Constant delays tried across `[h1, h2]` (endpoints included); default 4; ≥ 1.
    pub n_delays: usize,
}

impl Default for VerifySettings {
    fn default() -> Self {
        Self {
            omega_min: 1e-2,
            omega_max: 1e4,
            n_omega: 600,
            n_delays: 4,
        }
    }
}

/// The frequency-response peak at one vertex and one constant delay.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrequencyPeak {
    /// Vertex index.
    pub vertex: usize,
    /// Constant delay \[s\].
    pub delay_s: f64,
    /// Peak of σ_max over the grid.
    pub peak: f64,
    /// Frequency of the peak [rad/s].
    pub omega: f64,
}

/// Result of [`verify`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Verification {
    /// Spectral abscissa of `A_j + B2 K` per vertex [1/s] (must be < 0).
    pub spectral_abscissa: Vec<f64>,
    /// Frequency-response peaks per vertex and delay.
    pub frequency_peaks: Vec<FrequencyPeak>,
    /// Largest of the peaks.
    pub peak_max: f64,
    /// `peak_max ≤ γ` (with a 1e-9 relative slack for rounding).
    pub peak_below_gamma: bool,
    /// Energy-to-peak bound of each input per vertex, `[vertex][input]` (present with `w_max`).
    pub u_peak: Option<Vec<Vec<f64>>>,
    /// Every `u_peak ≤ u_max` (present with `w_max` and `u_max`).
    pub u_peak_below_limit: Option<bool>,
}

fn spectral_abscissa(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Controllability Gramian: `M W + W M' + B B' = 0` (Kronecker form), `None` if singular.
fn gramian(m: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = m.nrows();
    let i = DMatrix::<f64>::identity(n, n);
    let big = i.kronecker(m) + m.kronecker(&i);
    let bb = b * b.transpose();
    let rhs = -DMatrix::from_column_slice(n * n, 1, bb.as_slice());
    let w = big.lu().solve(&rhs)?;
    Some(DMatrix::from_column_slice(n, n, w.as_slice()))
}

fn to_complex(m: &DMatrix<f64>) -> DMatrix<Complex<f64>> {
    m.map(|v| Complex::new(v, 0.0))
}

/// Peak gain of the delayed closed loop at vertex j and constant delay tau.
fn frequency_peak(
    plant: &PolytopicPlant,
    j: usize,
    k: &DMatrix<f64>,
    tau: f64,
    s: &VerifySettings,
) -> (f64, f64) {
    let n = plant.n_states();
    let a = to_complex(&plant.a()[j]);
    let b1 = to_complex(&plant.b1()[j]);
    let c1 = to_complex(&plant.c1()[j]);
    let b2k = to_complex(&(plant.b2() * k));
    let d12k = to_complex(&(plant.d12() * k));
    let d11 = to_complex(plant.d11());
    let mut best = (f64::NEG_INFINITY, 0.0);
    let n_omega = s.n_omega.max(2);
    let ratio = (s.omega_max / s.omega_min).ln();
    for i in 0..n_omega {
        let w = s.omega_min * (ratio * i as f64 / (n_omega - 1) as f64).exp();
        let delay = Complex::new(0.0, -w * tau).exp();
        let jw = DMatrix::from_diagonal_element(n, n, Complex::new(0.0, w));
        let m = jw - &a - &b2k * delay;
        let gain = match m.lu().solve(&b1) {
            Some(x) => {
                let g = (&c1 + &d12k * delay) * x + &d11;
                g.singular_values().max()
            }
            // A pole on the imaginary axis: infinite gain.
            None => f64::INFINITY,
        };
        if gain > best.0 || gain.is_nan() {
            best = (if gain.is_nan() { f64::INFINITY } else { gain }, w);
        }
    }
    best
}

/// Runs the checks of §E.6 for gain `k` (physical units) on the physical `plant`.
///
/// `gamma` is the certified L2 gain, `delay` the design range `[h1, h2]` \[s\], `w_max` the
/// guaranteed disturbance energy and `u_max` the force bound per input.
pub fn verify(
    plant: &PolytopicPlant,
    k: &DMatrix<f64>,
    gamma: f64,
    delay: [f64; 2],
    w_max: Option<f64>,
    u_max: Option<&[f64]>,
    settings: &VerifySettings,
) -> Verification {
    let nv = plant.n_vertices();
    let mut abscissa = Vec::with_capacity(nv);
    let mut peaks = Vec::new();
    let mut u_peak = w_max.map(|_| Vec::with_capacity(nv));
    let nd = settings.n_delays.max(1);
    for j in 0..nv {
        let acl = &plant.a()[j] + plant.b2() * k;
        abscissa.push(spectral_abscissa(&acl));
        for d in 0..nd {
            let tau = if nd == 1 {
                delay[1]
            } else {
                delay[0] + (delay[1] - delay[0]) * d as f64 / (nd - 1) as f64
            };
            let (peak, omega) = frequency_peak(plant, j, k, tau, settings);
            peaks.push(FrequencyPeak {
                vertex: j,
                delay_s: tau,
                peak,
                omega,
            });
            if delay[0] == delay[1] {
                break;
            }
        }
        if let (Some(wm), Some(list)) = (w_max, u_peak.as_mut()) {
            let row = match gramian(&acl, &plant.b1()[j]) {
                Some(wc) => {
                    let kwk = k * wc * k.transpose();
                    (0..k.nrows())
                        .map(|i| (wm * kwk[(i, i)].max(0.0)).sqrt())
                        .collect()
                }
                None => vec![f64::INFINITY; k.nrows()],
            };
            list.push(row);
        }
    }
    let peak_max = peaks
        .iter()
        .map(|p| p.peak)
        .fold(f64::NEG_INFINITY, f64::max);
    let u_ok = match (&u_peak, u_max) {
        (Some(list), Some(um)) => Some(
            list.iter()
                .all(|row| row.iter().zip(um).all(|(u, m)| u <= m)),
        ),
        _ => None,
    };
    Verification {
        spectral_abscissa: abscissa,
        frequency_peaks: peaks,
        peak_max,
        peak_below_gamma: peak_max <= gamma * (1.0 + 1e-9),
        u_peak,
        u_peak_below_limit: u_ok,
    }
}
