//! The Newmark/HHT constants of the fixed step, and the Rayleigh-damping folding of the banded
//! step (derivation in the private module `banded_step`).

use crate::model::config::Integrator;

/// Newmark/HHT constants for the fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCoefficients {
    /// HHT α (0 for Newmark).
    pub alpha: f64,
    /// Newmark β.
    pub beta: f64,
    /// Newmark γ.
    pub gamma: f64,
    /// Step \[s\].
    pub dt: f64,
    /// `1/(β dt²)`.
    pub a0: f64,
    /// `γ/(β dt)`.
    pub a1: f64,
    /// `1/(β dt)`.
    pub a2: f64,
    /// `1/(2β) − 1`.
    pub a3: f64,
    /// `γ/β − 1`.
    pub b1: f64,
    /// `dt (γ/(2β) − 1)`.
    pub b2: f64,
}

impl StepCoefficients {
    /// Constants of the step ([`crate::step()`]) at step `dt`.
    pub fn new(integrator: Integrator, dt: f64) -> Self {
        let alpha = integrator.alpha();
        let beta = (1.0 - alpha).powi(2) / 4.0;
        let gamma = 0.5 - alpha;
        Self {
            alpha,
            beta,
            gamma,
            dt,
            a0: 1.0 / (beta * dt * dt),
            a1: gamma / (beta * dt),
            a2: 1.0 / (beta * dt),
            a3: 1.0 / (2.0 * beta) - 1.0,
            b1: gamma / beta - 1.0,
            b2: dt * (gamma / (2.0 * beta) - 1.0),
        }
    }
}

/// Folding coefficients `(s_coef, y_coef)` for Rayleigh `(alpha_r, beta_r)`.
pub(crate) fn fold_coefficients(
    c: &StepCoefficients,
    alpha_r: f64,
    beta_r: f64,
) -> ([f64; 3], [f64; 3]) {
    let al = c.alpha;
    let w = 1.0 + al;
    let c_m = c.a0 + w * c.a1 * alpha_r;
    let c_k = w * (1.0 + c.a1 * beta_r);
    let g_a = beta_r / c_k;
    let g_m = alpha_r - g_a * c_m;
    // p = a0 u + a2 v + a3 a, q_c = w (a1 u + b1 v + b2 a) + α v, r = α u.
    let s = [
        c.a0 + g_m * w * c.a1 - c_m / c_k * al,
        c.a2 + g_m * (w * c.b1 + al),
        c.a3 + g_m * w * c.b2,
    ];
    let y = [
        g_a * w * c.a1 + al / c_k,
        g_a * (w * c.b1 + al),
        g_a * w * c.b2,
    ];
    (s, y)
}
