//! The estimator model of one pantograph, built from its parameters and a sensor.
//!
//! The continuous plant is [`crate::control::plant::augmented_plant`] at the model stiffness
//! `k0`, with the wire disturbance `d` as process noise (nw = 1) and the applied actuator
//! deviation `ũ` as input (nu = 1). By default the integral state ξ is left out (n = 6): the
//! controller integrates the measured force itself (§F.5), and the mechanical rows do not depend
//! on ξ, so the truncation is exact. The sensitivities are taken with respect to normalised
//! parameters `ε_i = δθ_i / (r_i θ_i)`, i.e. per unit of the uncertainty half-width, so one λ
//! weighs all parameters alike.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::discretize::{discretize, discretize_with_derivative, ContinuousModel};
use super::{DiscreteModel, ModelSensitivity, SensorConfig};
use crate::control::plant::{
    augmented_plant, plant_derivatives, OutputWeights, UncertainParameter, UncertaintyBox, N_STATES,
};
use crate::error::{require_positive, ConfigError};
use crate::pantograph::PantographParams;

/// Settings of the pantograph estimator model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PantographModelConfig {
    /// Sample time \[s\]; default 1e-3; > 0.
    pub sample_time: f64,
    /// Catenary stiffness the model assumes [N/m]; default 4000; > 0.
    pub stiffness: f64,
    /// Keep the integral state ξ (n = 7) instead of the six mechanical states; default false.
    pub include_integral: bool,
    /// Standard deviation of the wire disturbance d, held over each sample \[N\]; default 20; > 0.
    pub disturbance_std: f64,
    /// Parameters the robust estimator desensitises; default (m1, c1, k1); non-empty, no repeats.
    pub uncertain: Vec<UncertainParameter>,
    /// Half-widths that scale the collector sensitivities; default ±5 %.
    pub uncertainty: UncertaintyBox,
    /// Relative half-width that scales the stiffness sensitivity [-]; default 0.2; > 0.
    pub stiffness_halfwidth: f64,
}

impl Default for PantographModelConfig {
    fn default() -> Self {
        Self {
            sample_time: 1e-3,
            stiffness: 4000.0,
            include_integral: false,
            disturbance_std: 20.0,
            uncertain: vec![
                UncertainParameter::HeadMass,
                UncertainParameter::HeadDamping,
                UncertainParameter::HeadStiffness,
            ],
            uncertainty: UncertaintyBox::default(),
            stiffness_halfwidth: 0.2,
        }
    }
}

impl PantographModelConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        require_positive("estimator.sample_time", self.sample_time)?;
        require_positive("estimator.stiffness", self.stiffness)?;
        require_positive("estimator.disturbance_std", self.disturbance_std)?;
        require_positive("estimator.stiffness_halfwidth", self.stiffness_halfwidth)?;
        self.uncertainty.validate()?;
        if self.uncertain.is_empty() {
            return Err(ConfigError::invalid(
                "estimator.uncertain",
                "needs at least one parameter",
            ));
        }
        for (i, a) in self.uncertain.iter().enumerate() {
            if self.uncertain[..i].contains(a) {
                return Err(ConfigError::invalid(
                    "estimator.uncertain",
                    format!("{a:?} is listed twice"),
                ));
            }
        }
        Ok(())
    }
}

/// The estimator model of a pantograph and its parameter sensitivities.
#[derive(Debug, Clone, PartialEq)]
pub struct PantographEstimationModel {
    /// Discrete model (ZOH), states `[ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3', (ξ)]`, w = d, u = ũ.
    pub model: DiscreteModel,
    /// Sensitivities with respect to the normalised parameters, in `config.uncertain` order.
    pub sensitivity: ModelSensitivity,
    /// The continuous plant the model was discretised from.
    pub continuous: ContinuousModel,
    /// Sample time of the discretisation \[s\].
    pub sample_time: f64,
}

/// Builds the estimator model for pantograph `p` measured by `sensor`.
pub fn pantograph_model(
    p: &PantographParams,
    sensor: &SensorConfig,
    config: &PantographModelConfig,
) -> Result<PantographEstimationModel, ConfigError> {
    config.validate()?;
    sensor.validate(p.n_stages())?;
    let k0 = config.stiffness;
    let plant = augmented_plant(p, k0, &OutputWeights::default())?;
    let n = if config.include_integral {
        N_STATES
    } else {
        N_STATES - 1
    };
    let cut = |m: &DMatrix<f64>, cols: usize| m.view((0, 0), (n, cols)).into_owned();
    let continuous = ContinuousModel {
        a: cut(&plant.a, n),
        b_w: cut(&plant.b1, 1),
        b_u: cut(&plant.b2, 1),
    };
    let d = discretize(&continuous, config.sample_time)?;
    let c = sensor.output_matrix(n, k0);
    let model = DiscreteModel {
        a: d.ad.clone(),
        b_u: d.bud.clone(),
        b_w: d.bwd.clone(),
        c: c.clone(),
        q: DMatrix::from_element(1, 1, config.disturbance_std * config.disturbance_std),
        r: sensor.noise_covariance(),
    };
    let derivs = plant_derivatives(p, k0)?;
    let head = &p.stages[0];
    let mut sens = ModelSensitivity {
        d_a: Vec::new(),
        d_bw: Vec::new(),
        d_bu: Vec::new(),
        d_c: Vec::new(),
    };
    for par in &config.uncertain {
        let half_width = match par {
            UncertainParameter::HeadMass => config.uncertainty.m1 * head.mass,
            UncertainParameter::HeadDamping => config.uncertainty.c1 * head.damping,
            UncertainParameter::HeadStiffness => config.uncertainty.k1 * head.stiffness,
            UncertainParameter::CatenaryStiffness => config.stiffness_halfwidth * k0,
        };
        let dp = derivs
            .iter()
            .find(|d| d.parameter == *par)
            .ok_or_else(|| ConfigError::invalid("estimator.uncertain", "unknown parameter"))?;
        let dc = ContinuousModel {
            a: cut(&dp.a, n),
            b_w: cut(&dp.b1, 1),
            b_u: cut(&dp.b2, 1),
        };
        let (_, dd) = discretize_with_derivative(&continuous, &dc, config.sample_time)?;
        sens.d_a.push(dd.ad * half_width);
        sens.d_bw.push(dd.bwd * half_width);
        sens.d_bu.push(dd.bud * half_width);
        sens.d_c
            .push(if *par == UncertainParameter::CatenaryStiffness {
                sensor.output_matrix_stiffness_derivative(n) * half_width
            } else {
                DMatrix::zeros(c.nrows(), n)
            });
    }
    model.validate()?;
    sens.validate(&model)?;
    Ok(PantographEstimationModel {
        model,
        sensitivity: sens,
        continuous,
        sample_time: config.sample_time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::estimation::Signal;

    #[test]
    fn sensitivities_are_derivatives_per_unit_half_width() {
        let p = PantographParams::sss400plus();
        let sensor = SensorConfig {
            channels: vec![Signal::Displacement(0), Signal::ContactForce],
            noise_std: vec![1e-3, 5.0],
            ..Default::default()
        };
        let cfg = PantographModelConfig {
            uncertain: UncertainParameter::ALL.to_vec(),
            ..Default::default()
        };
        let base = pantograph_model(&p, &sensor, &cfg).unwrap();
        assert_eq!(base.model.n_states(), 6);
        // ε_i = δθ_i/(r_i θ_i): central differences in ε of the whole pipeline.
        let h = 1e-2;
        for (i, par) in cfg.uncertain.iter().enumerate() {
            let build = |eps: f64| {
                let mut q = p.clone();
                let mut c = cfg.clone();
                match par {
                    UncertainParameter::HeadMass => q.stages[0].mass *= 1.0 + 0.05 * eps,
                    UncertainParameter::HeadDamping => q.stages[0].damping *= 1.0 + 0.05 * eps,
                    UncertainParameter::HeadStiffness => q.stages[0].stiffness *= 1.0 + 0.05 * eps,
                    UncertainParameter::CatenaryStiffness => c.stiffness *= 1.0 + 0.2 * eps,
                }
                pantograph_model(&q, &sensor, &c).unwrap().model
            };
            let (hi, lo) = (build(h), build(-h));
            let fd_a = (&hi.a - &lo.a) / (2.0 * h);
            let fd_c = (&hi.c - &lo.c) / (2.0 * h);
            let fd_w = (&hi.b_w - &lo.b_w) / (2.0 * h);
            let rel = (&base.sensitivity.d_a[i] - &fd_a).norm() / fd_a.norm();
            assert!(rel < 1e-4, "{par:?}: ∂A rel {rel:e}");
            let rel = (&base.sensitivity.d_bw[i] - &fd_w).norm() / fd_w.norm();
            assert!(rel < 1e-4, "{par:?}: ∂Bw rel {rel:e}");
            assert!(
                (&base.sensitivity.d_c[i] - &fd_c).abs().max() < 1e-9 * fd_c.abs().max().max(1.0)
            );
        }
        // The force channel reads k0 ỹ1.
        assert_eq!(base.model.c[(1, 0)], 4000.0);
    }

    #[test]
    fn integral_state_is_optional() {
        let p = PantographParams::sss400plus();
        let cfg = PantographModelConfig {
            include_integral: true,
            ..Default::default()
        };
        let m = pantograph_model(&p, &SensorConfig::default(), &cfg).unwrap();
        assert_eq!(m.model.n_states(), 7);
        let bad = PantographModelConfig {
            uncertain: vec![UncertainParameter::HeadMass, UncertainParameter::HeadMass],
            ..Default::default()
        };
        assert!(matches!(
            pantograph_model(&p, &SensorConfig::default(), &bad),
            Err(ConfigError::Invalid { ref field, .. }) if field == "estimator.uncertain"
        ));
    }
}
