//! The run description the Python `Scenario` class wraps: a serde struct (its JSON is the Python
//! object's state, so Rust is the one schema), and what it compiles to.
//!
//! The defaults are the `double_pantograph` example's set-up: Wuhan–Guangzhou catenary, two
//! SSS400+ pantographs 150 m apart, statistics over the middle 8 spans, the simulator defaults.
use dpcs::core::catenary::CatenaryParams;
use dpcs::core::error::ConfigError;
use dpcs::core::pantograph::PantographParams;
use dpcs::core::passage::{train_on_catenary, PassagePlan};
use dpcs::core::{ActiveSetSolver, Integrator, OutputPlan, SimConfig};
use serde::{Deserialize, Serialize};

/// One train passage: catenary, pantographs, speed and numerical settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// Catenary parameters (a preset, possibly modified).
    pub catenary: CatenaryParams,
    /// Parameters of every pantograph on the train.
    pub pantograph: PantographParams,
    /// Distance of each pantograph behind the leading one [m]; `offsets[0] = 0`.
    pub offsets: Vec<f64>,
    /// Spans in the middle of the model over which the statistics are taken.
    pub analysed_spans: usize,
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Time step [s].
    pub dt: f64,
    /// Time integrator.
    pub integrator: Integrator,
    /// Penalty contact stiffness [N/m].
    pub contact_stiffness: f64,
    /// Active-set handling of contacts and slack droppers.
    pub solver: ActiveSetSolver,
    /// What is recorded.
    pub output: OutputPlan,
}

impl Default for Scenario {
    fn default() -> Self {
        // The simulator defaults of `SimConfig::new` (a test checks they agree).
        Self {
            catenary: CatenaryParams::wuhan_guangzhou(),
            pantograph: PantographParams::sss400plus(),
            offsets: vec![0.0, 150.0],
            analysed_spans: 8,
            speed_kmh: 360.0,
            dt: 1.0e-3,
            integrator: Integrator::Hht { alpha: -0.05 },
            contact_stiffness: 50_000.0,
            solver: ActiveSetSolver::LowRank,
            output: OutputPlan::default(),
        }
    }
}

impl Scenario {
    /// Parses and validates scenario JSON (missing fields take their defaults; unknown fields
    /// are an error naming them).
    pub fn from_json(json: &str) -> Result<Self, ConfigError> {
        let s: Scenario = serde_json::from_str(json)
            .map_err(|e| ConfigError::invalid("scenario", e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks what can be checked without building the catenary.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.catenary.validate()?;
        self.pantograph.validate("pantograph")?;
        dpcs::core::error::require_positive("speed_kmh", self.speed_kmh)?;
        dpcs::core::error::require_positive("dt", self.dt)?;
        if self.offsets.first() != Some(&0.0) {
            return Err(ConfigError::invalid(
                "offsets",
                "must start with 0 (the leading pantograph)",
            ));
        }
        Ok(())
    }

    /// Builds the catenary and plans the passage: the simulator settings and the analysed
    /// windows (the same path as the `double_pantograph` example).
    pub fn compile(&self) -> Result<(SimConfig, PassagePlan), ConfigError> {
        self.validate()?;
        let catenary = self.catenary.build()?;
        let (mut cfg, plan) = train_on_catenary(
            &catenary,
            &self.pantograph,
            &self.offsets,
            self.analysed_spans,
            self.speed_kmh,
        )?;
        cfg.dt = self.dt;
        cfg.integrator = self.integrator;
        cfg.contact_stiffness = self.contact_stiffness;
        cfg.solver = self.solver;
        cfg.output = self.output;
        Ok((cfg, plan))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scenario_compiles_to_the_example_config() {
        let mut s = Scenario::default();
        s.catenary.n_spans = 16;
        s.speed_kmh = 300.0;
        let (cfg, plan) = s.compile().unwrap();
        let cat = s.catenary.build().unwrap();
        let (cfg_ex, plan_ex) = train_on_catenary(
            &cat,
            &PantographParams::sss400plus(),
            &[0.0, 150.0],
            8,
            300.0,
        )
        .unwrap();
        assert_eq!(cfg, cfg_ex);
        assert_eq!(plan, plan_ex);
    }

    #[test]
    fn json_round_trip_and_unknown_field() {
        let s = Scenario::default();
        let back = Scenario::from_json(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        let e = Scenario::from_json(r#"{"speed_kmh": 300, "sped": 1}"#).unwrap_err();
        assert!(e.to_string().contains("sped"), "{e}");
        let e = Scenario::from_json(r#"{"speed_kmh": -3}"#).unwrap_err();
        assert!(e.to_string().contains("speed_kmh"), "{e}");
    }
}
