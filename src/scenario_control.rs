//! The `[control]` section of a scenario and the controller design it asks for (`dpcs design`):
//! the control-oriented model of the scenario's catenary and a certified H∞ gain per pantograph,
//! through [`crate::design::Designer`].
//!
//! Closed-loop runs of a controlled scenario are not wired into [`crate::run`] yet: a scenario
//! with this section is rejected by `dpcs run` rather than run passively.

use dpcs_core::control_model::{OutputWeights, UncertaintyBox};
use dpcs_lmi::synth::Controller;
use serde::{Deserialize, Serialize};

use crate::design::{ControlOrientedModel, Design, DesignError, DesignSettings, Designer};
use crate::run_log::pantograph_prefix;
use crate::scenario::Scenario;

/// Controller kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControllerKind {
    /// Controller I: no input delay.
    I,
    /// Controller II: known constant delay `delay_s`.
    II,
    /// Controller III: unknown delay in `[delay_min_s, delay_s]`.
    III,
}

/// Relative half-widths of the collector (m1, c1, k1) box a design is robust to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UncertaintySection {
    /// Relative half-width on the head mass m1; default 0.05; in [0, 1).
    pub m1: f64,
    /// Relative half-width on the head damping c1; default 0.05; in [0, 1).
    pub c1: f64,
    /// Relative half-width on the head stiffness k1; default 0.05; in [0, 1).
    pub k1: f64,
}

impl Default for UncertaintySection {
    fn default() -> Self {
        Self {
            m1: 0.05,
            c1: 0.05,
            k1: 0.05,
        }
    }
}

/// Controller design settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSection {
    /// `"I"`, `"II"` or `"III"`; default `"III"`.
    pub controller: ControllerKind,
    /// Design delay [s]: the delay of II, the upper bound of III (ignored by I); default 0.03;
    /// > 0 for II and III.
    pub delay_s: f64,
    /// Lower delay bound of III [s]; default 0; in [0, delay_s].
    pub delay_min_s: f64,
    /// Actuator force bound [N]; default 100; > 0.
    pub u_max_n: f64,
    /// Weight of the contact-force deviation; default 1; ≥ 0.
    pub q_force: f64,
    /// Weight of the integral state ξ; default 30; ≥ 0.
    pub q_integral: f64,
    /// Weight of the actuator force; default 0.1; > 0.
    pub q_input: f64,
    /// ρ of the energy-to-peak force bound (scaled units); default 1000; > 0.
    pub rho: f64,
    /// Central spans sampled for the control-oriented stiffness model; default 2; in [1, n_spans].
    pub com_spans: usize,
    /// Relative widening of the stiffness polytope on each side; default 0.05; in [0, 0.5).
    pub com_margin: f64,
    /// Collector uncertainty box; default none (nominal collector).
    pub uncertainty: Option<UncertaintySection>,
}

impl Default for ControlSection {
    fn default() -> Self {
        let d = DesignSettings::default();
        Self {
            controller: ControllerKind::III,
            delay_s: 0.03,
            delay_min_s: 0.0,
            u_max_n: d.u_max,
            q_force: d.weights.q_force,
            q_integral: d.weights.q_integral,
            q_input: d.weights.q_input,
            rho: d.rho,
            com_spans: 2,
            com_margin: 0.05,
            uncertainty: None,
        }
    }
}

impl ControlSection {
    /// The controller this section asks for.
    pub fn controller(&self) -> Controller {
        match self.controller {
            ControllerKind::I => Controller::NoDelay,
            ControllerKind::II => Controller::ConstantDelay { h: self.delay_s },
            ControllerKind::III => Controller::IntervalDelay {
                h1: self.delay_min_s,
                h2: self.delay_s,
            },
        }
    }

    /// The design settings this section asks for.
    pub fn settings(&self) -> DesignSettings {
        DesignSettings {
            weights: OutputWeights {
                q_force: self.q_force,
                q_integral: self.q_integral,
                q_input: self.q_input,
            },
            u_max: self.u_max_n,
            rho: self.rho,
            ..DesignSettings::default()
        }
    }
}

/// One pantograph's design.
#[derive(Debug, Clone, Serialize)]
pub struct PantographDesign {
    /// Topic prefix / label (`/lp`, `/tp`, …).
    pub label: String,
    /// Pantograph name.
    pub name: String,
    /// The certified gain and γ.
    pub design: Design,
}

/// Designs the scenario's controller for each of its pantographs on the control-oriented model
/// of its catenary (identical pantographs share one synthesis). Errors if the scenario has no
/// `[control]` section.
pub fn design_scenario(scenario: &Scenario) -> Result<Vec<PantographDesign>, DesignError> {
    let control = scenario.control.as_ref().ok_or_else(|| {
        dpcs_core::ConfigError::invalid("control", "the scenario has no [control] section")
    })?;
    let catenary = scenario.catenary_params()?.build()?;
    let com =
        ControlOrientedModel::from_catenary(&catenary, control.com_spans, control.com_margin)?;
    let uncertainty = control.uncertainty.map(|u| UncertaintyBox {
        m1: u.m1,
        c1: u.c1,
        k1: u.k1,
    });
    if let Some(u) = &uncertainty {
        u.validate()?;
    }
    let mut out: Vec<PantographDesign> = Vec::new();
    let mut done: Vec<(dpcs_core::pantograph::PantographParams, Design)> = Vec::new();
    for i in 0..scenario.pantographs.len() {
        let params = scenario.pantograph_params(i)?;
        let design = match done.iter().find(|(p, _)| *p == params) {
            Some((_, d)) => d.clone(),
            None => {
                let mut designer = Designer::new(params.clone(), com.clone(), control.settings())?;
                let d = designer.design(control.controller(), uncertainty)?;
                done.push((params.clone(), d.clone()));
                d
            }
        };
        out.push(PantographDesign {
            label: pantograph_prefix(i),
            name: params.name.clone(),
            design,
        });
    }
    Ok(out)
}
