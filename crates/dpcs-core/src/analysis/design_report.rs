//! The static design report of a catenary at a train speed: elasticity along a span and its
//! non-uniformity, the wires' wave speeds and impedances, v/c (with a warning above 0.7), the
//! Doppler factor and the reflection and amplification coefficients, and the span- and
//! dropper-passing frequencies a spectrum plot marks.
//!
//! The formulas and their sources are in `docs/design-report.md`:
//! c = √(T/ρ), Z = √(T·ρ), α = (c − v)/(c + v), r = Z_cw/(Z_cw + Z_mw), γ = r/α,
//! ε = (e_max − e_min)/(e_max + e_min).
//!
//! ```
//! use dpcs_core::catenary::CatenaryParams;
//! use dpcs_core::analysis::design_report::WaveFigures;
//! let w = WaveFigures::new(&CatenaryParams::wuhan_guangzhou(), 100.0).unwrap();
//! assert!((w.contact_wire.wave_speed_m_s - (30_000.0f64 / 1.35).sqrt()).abs() < 1e-12);
//! assert!(w.warnings.is_empty());
//! ```

use serde::{Deserialize, Serialize};

use crate::catenary::{Catenary, CatenaryParams, WireParams};
use crate::error::{require_positive, ConfigError};
use crate::model::stiffness_profile::{contact_stiffness, StiffnessError};

/// v/c above which the report warns: the operating speed should stay below about 70 % of the
/// contact wire's wave speed (see `docs/design-report.md`).
pub const SPEED_RATIO_WARNING: f64 = 0.7;

/// A wire's wave propagation figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WireWave {
    /// Tension T \[N\].
    pub tension_n: f64,
    /// Linear density ρ [kg/m].
    pub density_kg_m: f64,
    /// Transverse wave speed c = √(T/ρ) [m/s].
    pub wave_speed_m_s: f64,
    /// Wave impedance Z = √(T·ρ) [N·s/m].
    pub impedance_n_s_m: f64,
}

impl WireWave {
    /// The figures of `wire` (valid parameters: T, ρ > 0).
    pub fn of(wire: &WireParams) -> Self {
        Self {
            tension_n: wire.tension,
            density_kg_m: wire.density,
            wave_speed_m_s: (wire.tension / wire.density).sqrt(),
            impedance_n_s_m: (wire.tension * wire.density).sqrt(),
        }
    }
}

/// The wave figures of a catenary at a train speed (no mesh needed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaveFigures {
    /// Train speed v [m/s].
    pub speed_m_s: f64,
    /// Contact wire.
    pub contact_wire: WireWave,
    /// Messenger wire.
    pub messenger_wire: WireWave,
    /// v / c of the contact wire.
    pub speed_ratio: f64,
    /// Doppler factor α = (c − v)/(c + v) of the contact wire.
    pub doppler_factor: f64,
    /// Reflection coefficient r = Z_cw/(Z_cw + Z_mw) at a dropper.
    pub reflection_coefficient: f64,
    /// Amplification coefficient γ = r/α.
    pub amplification_coefficient: f64,
    /// Span length L \[m\] (the reference span `span_length` when the spans differ).
    pub span_length_m: f64,
    /// Mean distance between neighbouring droppers of a span \[m\] (the span length with one
    /// dropper).
    pub dropper_spacing_m: f64,
    /// Span-passing frequency v/L \[Hz\].
    pub span_passing_hz: f64,
    /// Dropper-passing frequency v/(dropper spacing) \[Hz\].
    pub dropper_passing_hz: f64,
    /// Design warnings (v/c above [`SPEED_RATIO_WARNING`]; unequal spans, whose passing
    /// frequencies differ from the reference span's).
    pub warnings: Vec<String>,
}

impl WaveFigures {
    /// The figures of `params` at `speed_m_s`.
    ///
    /// Errors: invalid parameters (named `catenary.…`); `speed_m_s` not > 0, or at or above the
    /// contact-wire wave speed (α ≤ 0: no figure is meaningful there).
    pub fn new(params: &CatenaryParams, speed_m_s: f64) -> Result<Self, ConfigError> {
        params.validate()?;
        require_positive("speed_m_s", speed_m_s)?;
        let cw = WireWave::of(&params.contact_wire);
        let mw = WireWave::of(&params.messenger_wire);
        let c = cw.wave_speed_m_s;
        if speed_m_s >= c {
            return Err(ConfigError::out_of_range(
                "speed_m_s",
                speed_m_s,
                format!("< {c:.3} m/s (the contact-wire wave speed √(T/ρ))"),
            ));
        }
        let v = speed_m_s;
        let alpha = (c - v) / (c + v);
        let r = cw.impedance_n_s_m / (cw.impedance_n_s_m + mw.impedance_n_s_m);
        let dropper_spacing_m = mean_dropper_spacing(params);
        let mut warnings = Vec::new();
        if !params.has_equal_spans() {
            warnings.push(format!(
                "unequal spans ({:.3} to {:.3} m): the span- and dropper-passing frequencies are the reference span's ({} m)",
                params.shortest_span(),
                params.support_positions().windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max),
                params.span_length
            ));
        }
        if params.span_droppers.is_some() {
            warnings.push(format!(
                "each span has its own dropper list: the dropper-passing frequency is that of the reference layout ({} droppers)",
                params.droppers.positions.len()
            ));
        }
        if v / c > SPEED_RATIO_WARNING {
            warnings.push(format!(
                "v/c = {:.3} > {SPEED_RATIO_WARNING}: {:.1} km/h is above 70 % of the contact-wire wave speed {:.1} km/h",
                v / c,
                3.6 * v,
                3.6 * c
            ));
        }
        Ok(Self {
            speed_m_s: v,
            contact_wire: cw,
            messenger_wire: mw,
            speed_ratio: v / c,
            doppler_factor: alpha,
            reflection_coefficient: r,
            amplification_coefficient: r / alpha,
            span_length_m: params.span_length,
            dropper_spacing_m,
            span_passing_hz: v / params.span_length,
            dropper_passing_hz: v / dropper_spacing_m,
            warnings,
        })
    }
}

/// Mean distance between neighbouring droppers of a span, `(x_last − x_first)/(n − 1)` \[m\]; the
/// span length with a single dropper.
pub fn mean_dropper_spacing(params: &CatenaryParams) -> f64 {
    let pos = &params.droppers.positions;
    match (pos.first(), pos.last()) {
        (Some(a), Some(b)) if pos.len() > 1 => (b - a) / (pos.len() - 1) as f64,
        _ => params.span_length,
    }
}

/// (e_max − e_min)/(e_max + e_min) of an elasticity profile; errors on an empty profile or one
/// with a non-positive or non-finite value.
pub fn non_uniformity(elasticity: &[f64]) -> Result<f64, ConfigError> {
    if elasticity.is_empty() {
        return Err(ConfigError::invalid("elasticity", "no sample"));
    }
    for (i, &e) in elasticity.iter().enumerate() {
        require_positive(&format!("elasticity[{i}]"), e)?;
    }
    let max = elasticity.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = elasticity.iter().copied().fold(f64::INFINITY, f64::min);
    Ok((max - min) / (max + min))
}

/// The static elasticity (deflection per unit load, 1/k of [`contact_stiffness`]) along one
/// span.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElasticityProfile {
    /// Sample positions \[m\].
    pub x_m: Vec<f64>,
    /// Elasticity at each position [m/N].
    pub elasticity_m_per_n: Vec<f64>,
    /// Largest elasticity [m/N].
    pub max_m_per_n: f64,
    /// Smallest elasticity [m/N].
    pub min_m_per_n: f64,
    /// Mean of the samples [m/N].
    pub mean_m_per_n: f64,
    /// Non-uniformity (e_max − e_min)/(e_max + e_min).
    pub non_uniformity: f64,
}

impl ElasticityProfile {
    /// The profile of the central span of `catenary` at `samples` + 1 evenly spaced points from
    /// support to support.
    ///
    /// Errors: `samples` = 0 (`samples`); a stiffness that cannot be computed.
    pub fn central_span(catenary: &Catenary, samples: usize) -> Result<Self, StiffnessError> {
        if samples == 0 {
            return Err(ConfigError::out_of_range("samples", 0.0, ">= 1").into());
        }
        let (a, b) = catenary.params.central_spans("span", 1)?;
        let xs: Vec<f64> = (0..=samples)
            .map(|i| a + (b - a) * i as f64 / samples as f64)
            .collect();
        let k = contact_stiffness(&catenary.mesh, &xs)?;
        let e: Vec<f64> = k.k.iter().map(|k| 1.0 / k).collect();
        Ok(Self {
            non_uniformity: non_uniformity(&e)?,
            max_m_per_n: e.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            min_m_per_n: e.iter().copied().fold(f64::INFINITY, f64::min),
            mean_m_per_n: e.iter().sum::<f64>() / e.len() as f64,
            x_m: xs,
            elasticity_m_per_n: e,
        })
    }
}

/// The static design report: wave figures and the elasticity of the central span.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignReport {
    /// Catenary name.
    pub catenary: String,
    /// Wave speeds, impedances, v/c, Doppler, reflection and amplification, passing
    /// frequencies, warnings.
    pub waves: WaveFigures,
    /// Elasticity along the central span.
    pub elasticity: ElasticityProfile,
}

/// Points per span of [`DesignReport::compute`]'s elasticity profile (every 0.25 m of a 50 m
/// span: the dropper-scale dips are resolved).
pub const ELASTICITY_SAMPLES: usize = 200;

impl DesignReport {
    /// The report of a built `catenary` at `speed_m_s`.
    ///
    /// Errors: those of [`WaveFigures::new`] and [`ElasticityProfile::central_span`].
    pub fn compute(catenary: &Catenary, speed_m_s: f64) -> Result<Self, StiffnessError> {
        Ok(Self {
            catenary: catenary.params.name.clone(),
            waves: WaveFigures::new(&catenary.params, speed_m_s)?,
            elasticity: ElasticityProfile::central_span(catenary, ELASTICITY_SAMPLES)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wave_figures_of_round_numbers() {
        // T/ρ chosen for round values: c_cw = √(22 500/1) = 150 m/s, c_mw = √(14 400/1) = 120 m/s,
        // Z_cw = 150, Z_mw = 120 N·s/m; at 100 m/s α = 50/250 = 0.2, r = 150/270, γ = r/0.2.
        let mut p = CatenaryParams::en50318_2002();
        p.contact_wire.tension = 22_500.0;
        p.contact_wire.density = 1.0;
        p.messenger_wire.tension = 14_400.0;
        p.messenger_wire.density = 1.0;
        let w = WaveFigures::new(&p, 100.0).unwrap();
        assert!((w.contact_wire.wave_speed_m_s - 150.0).abs() < 1e-12);
        assert!((w.messenger_wire.wave_speed_m_s - 120.0).abs() < 1e-12);
        assert!((w.contact_wire.impedance_n_s_m - 150.0).abs() < 1e-12);
        assert!((w.doppler_factor - 0.2).abs() < 1e-15);
        assert!((w.reflection_coefficient - 5.0 / 9.0).abs() < 1e-15);
        assert!((w.amplification_coefficient - 25.0 / 9.0).abs() < 1e-12);
        assert!((w.speed_ratio - 2.0 / 3.0).abs() < 1e-15);
        assert!(w.warnings.is_empty());
        // 60 m spans, 9 droppers from 4.5 to 55.5 m: 6.375 m apart.
        assert!((w.span_passing_hz - 100.0 / 60.0).abs() < 1e-12);
        assert!((w.dropper_spacing_m - 6.375).abs() < 1e-12);
        assert!((w.dropper_passing_hz - 100.0 / 6.375).abs() < 1e-12);
        // Above 0.7 c = 105 m/s: a warning; at c: refused.
        let fast = WaveFigures::new(&p, 110.0).unwrap();
        assert_eq!(fast.warnings.len(), 1, "{:?}", fast.warnings);
        assert!(fast.warnings[0].contains("v/c = 0.733"));
        assert!(WaveFigures::new(&p, 105.0).unwrap().warnings.is_empty());
        assert!(matches!(
            WaveFigures::new(&p, 150.0),
            Err(ConfigError::OutOfRange { ref field, .. }) if field == "speed_m_s"
        ));
    }

    #[test]
    fn wave_figures_of_every_preset_follow_the_formulas() {
        for p in [
            CatenaryParams::wuhan_guangzhou(),
            CatenaryParams::en50318_2002(),
            CatenaryParams::benchmark_55m(),
        ] {
            let v = 300.0 / 3.6;
            let w = WaveFigures::new(&p, v).unwrap();
            let (tc, rc) = (p.contact_wire.tension, p.contact_wire.density);
            let (tm, rm) = (p.messenger_wire.tension, p.messenger_wire.density);
            let c = (tc / rc).sqrt();
            let alpha = (c - v) / (c + v);
            let r = (tc * rc).sqrt() / ((tc * rc).sqrt() + (tm * rm).sqrt());
            assert!(
                (w.contact_wire.wave_speed_m_s - c).abs() < 1e-12 * c,
                "{}",
                p.name
            );
            assert!((w.messenger_wire.wave_speed_m_s - (tm / rm).sqrt()).abs() < 1e-12 * c);
            assert!((w.doppler_factor - alpha).abs() < 1e-14, "{}", p.name);
            assert!((w.reflection_coefficient - r).abs() < 1e-14, "{}", p.name);
            assert!(
                (w.amplification_coefficient - r / alpha).abs() < 1e-12,
                "{}",
                p.name
            );
            assert_eq!(w.warnings.is_empty(), v / c <= 0.7, "{}", p.name);
        }
    }

    #[test]
    fn non_uniformity_of_a_constructed_profile() {
        assert!((non_uniformity(&[1.0, 3.0, 2.0]).unwrap() - 0.5).abs() < 1e-15);
        assert_eq!(non_uniformity(&[0.4e-3; 5]).unwrap(), 0.0);
        // 0.5 and 0.3 mm/N: (0.5 − 0.3)/(0.5 + 0.3) = 0.25.
        let e = [0.3e-3, 0.42e-3, 0.5e-3, 0.41e-3, 0.3e-3];
        assert!((non_uniformity(&e).unwrap() - 0.25).abs() < 1e-12);
        assert!(matches!(
            non_uniformity(&[1.0, 0.0]),
            Err(ConfigError::OutOfRange { ref field, .. }) if field == "elasticity[1]"
        ));
        assert!(non_uniformity(&[]).is_err());
    }

    #[test]
    fn elasticity_of_a_built_catenary_is_softest_mid_span() {
        let mut p = CatenaryParams::en50318_2002();
        p.n_spans = 4;
        let cat = crate::catenary::build(&p).unwrap();
        let prof = ElasticityProfile::central_span(&cat, 120).unwrap();
        // The central span of 4 (`central_spans` rounds down) is the second: [60, 120] m, 0.5 m
        // apart.
        assert_eq!(prof.x_m.len(), 121);
        assert!((prof.x_m[0] - 60.0).abs() < 1e-12 && (prof.x_m[120] - 120.0).abs() < 1e-12);
        // Reused, not recomputed: the elasticity is 1/k of the static stiffness.
        let k = contact_stiffness(&cat.mesh, &prof.x_m).unwrap();
        for (e, k) in prof.elasticity_m_per_n.iter().zip(&k.k) {
            assert!((e * k - 1.0).abs() < 1e-12);
        }
        // A simple catenary is softest near mid-span (the messenger sags most there).
        let (imax, _) = prof
            .elasticity_m_per_n
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        assert!(
            (prof.x_m[imax] - 90.0).abs() < 10.0,
            "softest at {}",
            prof.x_m[imax]
        );
        let min = prof
            .elasticity_m_per_n
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        assert_eq!(prof.min_m_per_n, min);
        let eps = (prof.max_m_per_n - prof.min_m_per_n) / (prof.max_m_per_n + prof.min_m_per_n);
        assert!((prof.non_uniformity - eps).abs() < 1e-15 && eps > 0.0 && eps < 1.0);
    }
}
