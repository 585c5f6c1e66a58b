//! What a scenario's `[control]` section asks for, built on the scenario: the control-oriented
//! model of its catenary, the controller design per pantograph and the closed loop on its model.
//! (The section's types and checks are in [`crate::scenario::control`]; this module joins them
//! to the [`Scenario`].)

use dpcs_core::catenary::Catenary;
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{ConfigError, Model};
use serde::Serialize;

use dpcs_core::control::closed_loop::{ClosedLoop, LoopError, LoopSettings, PantographLoopSpec};
use dpcs_core::control::oriented_model::{ControlOrientedModel, ModelError};

use crate::design::{Design, DesignError, Designer};
use crate::run::error::RunError;
use crate::run::log::pantograph_prefix;
use crate::scenario::control::ControlSection;
use crate::scenario::{BuiltScenario, Scenario};

/// The pantograph the controller and estimator of pantograph `index` assume: the section's
/// nominal override (`nominal_preset`/`nominal_params`), else the preset the pantograph is
/// named by (with its `static_lift_n`, an operating setting the train knows).
///
/// Errors: a pantograph given by explicit `params` with neither override — the controller
/// would otherwise be handed the simulated collector itself, which a train never knows
/// exactly; the message names both keys.
pub fn nominal_pantograph(
    control: &ControlSection,
    scenario: &Scenario,
    index: usize,
) -> Result<PantographParams, ConfigError> {
    if let Some(p) = control.nominal_override()? {
        return Ok(p);
    }
    if scenario
        .pantographs
        .get(index)
        .is_some_and(|s| s.params.is_some())
    {
        return Err(ConfigError::invalid(
            "control.nominal_preset",
            format!(
                "pantographs[{index}] gives explicit params: say which pantograph the controller and \
                 the estimator assume — control.nominal_preset = \"sss400plus\" (the preset the \
                 plant departs from) or control.nominal_params = {{ … }} (the parameters as \
                 identified; the same as the plant's to control it as given)"
            ),
        ));
    }
    scenario.pantograph_params(index)
}

/// One pantograph's design.
#[derive(Debug, Clone, Serialize)]
pub struct PantographDesign {
    /// Topic prefix / label (`/lp`, `/tp`, …).
    pub label: String,
    /// Pantograph name.
    pub name: String,
    /// The certified gain and γ (γ is NaN and `solve_s` 0 for an explicit `gain`).
    pub design: Design,
}

fn control_section(scenario: &Scenario) -> Result<&ControlSection, ConfigError> {
    scenario
        .control
        .as_ref()
        .ok_or_else(|| ConfigError::invalid("control", "the scenario has no [control] section"))
}

/// The control-oriented model of the scenario's catenary (`control.com_spans`,
/// `control.com_margin`). Errors if the scenario has no `[control]` section.
pub fn scenario_com(scenario: &Scenario) -> Result<ControlOrientedModel, DesignError> {
    control_section(scenario)?;
    let catenary = scenario.catenary_params()?.build()?;
    scenario_com_on(scenario, &catenary)
}

/// [`scenario_com`] on the scenario's already built `catenary` ([`BuiltScenario::catenary`]).
pub fn scenario_com_on(
    scenario: &Scenario,
    catenary: &Catenary,
) -> Result<ControlOrientedModel, DesignError> {
    let control = control_section(scenario)?;
    ControlOrientedModel::from_catenary(catenary, control.com_spans, control.com_margin).map_err(
        |e| match e {
            ModelError::Config(c) => DesignError::Config(c.map_field(|f| {
                f.replace("com.spans", "control.com_spans")
                    .replace("com.margin", "control.com_margin")
            })),
            other => other.into(),
        },
    )
}

/// Designs (or, with `control.gain`, takes) the scenario's controller for each of its
/// pantographs on `com` (identical pantographs share one synthesis).
pub fn design_with(
    scenario: &Scenario,
    com: &ControlOrientedModel,
) -> Result<Vec<PantographDesign>, DesignError> {
    let control = control_section(scenario)?;
    control.validate()?;
    let controller = control.controller()?;
    let uncertainty = control.uncertainty_box()?;
    let mut out: Vec<PantographDesign> = Vec::new();
    let mut done: Vec<(PantographParams, Design)> = Vec::new();
    for i in 0..scenario.pantographs.len() {
        let params = nominal_pantograph(control, scenario, i)?;
        let design = match (control.gain, done.iter().find(|(p, _)| *p == params)) {
            (Some(gain), _) => Design {
                controller,
                uncertainty: uncertainty.map(|u| [u.m1, u.c1, u.k1]),
                gain,
                gamma: f64::NAN,
                eps: None,
                solve_s: 0.0,
            },
            (None, Some((_, d))) => d.clone(),
            (None, None) => {
                let mut designer = Designer::new(params.clone(), com.clone(), control.settings())?;
                let d = designer.design(controller, uncertainty)?;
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

/// Designs the scenario's controller for each of its pantographs on the control-oriented model
/// of its catenary (identical pantographs share one synthesis). Errors if the scenario has no
/// `[control]` section.
pub fn design_scenario(scenario: &Scenario) -> Result<Vec<PantographDesign>, DesignError> {
    let com = scenario_com(scenario)?;
    design_with(scenario, &com)
}

/// The closed loop of a controlled scenario, with what it was built from.
#[derive(Debug)]
pub struct ScenarioLoop {
    /// The loop, ready for [`dpcs_core::simulate_with`] (error windows set to each
    /// pantograph's analysed window).
    pub closed_loop: ClosedLoop,
    /// Per pantograph: the gain and γ.
    pub designs: Vec<PantographDesign>,
    /// The loop settings (SI).
    pub settings: LoopSettings,
    /// Reference contact force per pantograph, `F_l + F_aero(v)` \[N\].
    pub reference_force: Vec<f64>,
}

/// The closed loop `scenario`'s `[control]` section asks for, on `model` (built from the same
/// scenario): designs the gains ([`design_with`], seconds to a minute for II/III) unless
/// `control.gain` is given, and wires sensors, estimator and actuator. `Ok(None)` when the
/// scenario has no `[control]` section (passive pantographs).
///
/// Errors: bad `control.*` values ([`RunError::Config`], naming the key), a failed design
/// ([`RunError::Design`]), a delay outside the design range with `delay_policy = "reject"`
/// ([`RunError::Loop`]).
pub fn closed_loop_for(
    scenario: &Scenario,
    model: &Model,
) -> Result<Option<ScenarioLoop>, RunError> {
    let Some(control) = scenario.control.as_ref() else {
        return Ok(None);
    };
    // Cheap checks first: a bad loop setting should not cost a design.
    control.validate()?;
    let com = scenario_com(scenario)?;
    closed_loop_on(scenario, control, &com, model)
}

/// [`closed_loop_for`] on a compiled scenario: the control-oriented model is computed on
/// `built.catenary` (no second shape-finding) and each pantograph's estimation-error window is
/// set to its analysed window.
pub fn closed_loop_for_built(
    scenario: &Scenario,
    built: &BuiltScenario,
    model: &Model,
) -> Result<Option<ScenarioLoop>, RunError> {
    let Some(control) = scenario.control.as_ref() else {
        return Ok(None);
    };
    control.validate()?;
    let com = scenario_com_on(scenario, &built.catenary)?;
    let mut l = closed_loop_on(scenario, control, &com, model)?;
    if let Some(l) = l.as_mut() {
        for (p, w) in built.plan.windows.iter().enumerate() {
            l.closed_loop.set_error_window(p, *w);
        }
    }
    Ok(l)
}

fn closed_loop_on(
    scenario: &Scenario,
    control: &ControlSection,
    com: &ControlOrientedModel,
    model: &Model,
) -> Result<Option<ScenarioLoop>, RunError> {
    let mut settings = control.loop_settings(com.k_mean)?;
    if let Some(ff) = &control.feedforward {
        let cat = scenario.catenary_params()?;
        settings.feedforward = Some(ff.feedforward_loop(
            cat.span_length,
            cat.contact_wire.tension,
            cat.contact_wire.density,
            com.k_mean,
        )?);
    }
    let designs = design_with(scenario, com)?;
    let mut specs = Vec::with_capacity(designs.len());
    let mut reference_force = Vec::with_capacity(designs.len());
    for (i, d) in designs.iter().enumerate() {
        let nominal = nominal_pantograph(control, scenario, i)?;
        let fr = nominal.static_lift + nominal.aero.force(scenario.speed_kmh);
        reference_force.push(fr);
        specs.push(PantographLoopSpec {
            nominal,
            gain: d.design.gain,
            design: crate::design::gain_design(d.design.controller),
            reference_force: fr,
        });
    }
    let closed_loop = ClosedLoop::new(model, specs, &settings).map_err(|e| match e {
        LoopError::Config(c) => RunError::Config(c.map_field(loop_field)),
        other => RunError::from(other),
    })?;
    Ok(Some(ScenarioLoop {
        closed_loop,
        designs,
        settings,
        reference_force,
    }))
}

/// `loop.specs[p].…` → `pantographs[p]`; other `loop.*` names stay (they were checked above).
fn loop_field(f: &str) -> String {
    match f.strip_prefix("loop.specs") {
        Some(rest) => format!("pantographs{}]", rest.split(']').next().unwrap_or("[")),
        None => f.to_string(),
    }
}
