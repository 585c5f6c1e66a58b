//! Scenario files: one TOML or JSON document describing a run (catenary, pantographs, speed,
//! passage, integrator, output and recording), compiled by [`Scenario::build`] into the
//! simulator's [`SimConfig`] and the [`PassagePlan`] its statistics are taken over.
//!
//! Every section and field has a default, so an empty file is the default case (the
//! Wuhan–Guangzhou catenary with two SSS400+ pantographs 150 m apart at 360 km/h). Unknown keys
//! are errors naming the key and its line.
//!
//! ```
//! use dpcs::scenario::Scenario;
//! let s = Scenario::from_toml_str("speed_kmh = 300\n[catenary]\nn_spans = 12\n").unwrap();
//! assert_eq!(s.speed_kmh, 300.0);
//! let err = Scenario::from_toml_str("speed_kmh = 300\nsped = 1\n").unwrap_err();
//! assert!(err.to_string().contains("sped") && err.to_string().contains("line 2"));
//! ```
//!
//! The optional `[postprocess]` section ([`crate::scenario::postprocess::PostprocessSection`])
//! sets the statistics' low-pass and adds contact-loss events, band σ, the PSD and per-span
//! statistics to the report.
//!
//! The optional `[control]` section ([`crate::scenario::control::ControlSection`]) makes the
//! pantographs active: controller design, actuator delay and force bound, sensors, estimator,
//! control rate and the design's uncertainty box; `dpcs run` then runs the closed loop.

pub mod catenary;
pub mod control;
pub mod csv_table;
pub mod height_profile;
pub mod line_file;
pub mod postprocess;
pub mod presets;
mod text_position;

use std::path::{Path, PathBuf};

use dpcs_core::analysis::passage::PassagePlan;
use dpcs_core::catenary::CatenaryParams;
use dpcs_core::error::{require_non_negative, require_positive};
use dpcs_core::metrics::EN50318_CUTOFF_HZ;
use dpcs_core::model::{MAX_SAMPLES, MAX_STEPS};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{
    ActiveSetSolver, ConfigError, InitialCondition, Integrator, OutputPlan, PantographSetup,
    SimConfig,
};
use serde::{Deserialize, Serialize};

pub use crate::scenario::catenary::{CatenarySection, DEFAULT_CATENARY_PRESET};
pub use crate::scenario::presets::{
    catenary_preset, pantograph_preset, CATENARY_PRESETS, PANTOGRAPH_PRESETS,
};
use crate::scenario::text_position::line_column;

/// A run, as written in a scenario file. Field names carry their unit where they have one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Train speed [km/h]; default 360; > 0 and below the contact-wire wave speed.
    pub speed_kmh: f64,
    /// The catenary: a preset and overrides, or a catenary of one's own (`params` inline or
    /// `file`).
    pub catenary: CatenarySection,
    /// The pantographs, leading first; default two SSS400+ 150 m apart; at least one.
    pub pantographs: Vec<PantographSection>,
    /// Where the statistics are taken and how long the run lasts.
    pub passage: PassageSection,
    /// Time integration settings.
    pub integrator: IntegratorSection,
    /// In-memory output (what the metrics are computed from).
    pub output: OutputSection,
    /// MCAP run log.
    pub recording: RecordingSection,
    /// Active control (design and closed loop); default none (passive pantographs).
    pub control: Option<crate::scenario::control::ControlSection>,
    /// Post-processing (filter, contact-loss events, bands, PSD, per-span statistics); default
    /// none (the EN 50318 statistics at 20 Hz only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub postprocess: Option<crate::scenario::postprocess::PostprocessSection>,
}

/// One pantograph: a preset or explicit parameters, and its place in the train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PantographSection {
    /// Preset name: `sss400plus` (default), `dsa380` or `en50318`. Ignored when `params` is
    /// given.
    pub preset: String,
    /// Explicit lumped parameters instead of the preset (`name`, `stages = [{mass, stiffness,
    /// damping}, …]` head first, `static_lift`, `aero = {a, b, c}`, `aero_stage`).
    pub params: Option<PantographParams>,
    /// Distance behind the leading pantograph \[m\]; default 0 (the leader); ≥ 0.
    pub offset_m: f64,
    /// Static lift override \[N\]; default: the preset's (70 / 70 / 120); ≥ 0.
    pub static_lift_n: Option<f64>,
}

impl Default for PantographSection {
    fn default() -> Self {
        Self {
            preset: "sss400plus".into(),
            params: None,
            offset_m: 0.0,
            static_lift_n: None,
        }
    }
}

/// The analysed section and the run length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PassageSection {
    /// Spans in the middle of the catenary over which each pantograph's statistics are taken;
    /// default 8; in [1, n_spans].
    pub analysed_spans: usize,
    /// Distance of the rearmost pantograph's start from the wire's start \[m\]; default: half
    /// the first span; ≥ 0.
    pub start_margin_m: Option<f64>,
    /// Distance the rearmost pantograph runs past the analysed section \[m\]; default 5; ≥ 0.
    pub end_margin_m: f64,
    /// Simulated time \[s\]; default: until the rearmost pantograph is `end_margin_m` past the
    /// section; > 0. A shorter run truncates the analysed windows.
    pub duration_s: Option<f64>,
}

impl Default for PassageSection {
    fn default() -> Self {
        Self {
            analysed_spans: 8,
            start_margin_m: None,
            end_margin_m: 5.0,
            duration_s: None,
        }
    }
}

/// Integration scheme of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Hilber–Hughes–Taylor α with `hht_alpha`.
    Hht,
    /// Newmark average acceleration.
    Newmark,
}

/// Time integration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorSection {
    /// Time step \[s\]; default 1e-3; > 0.
    pub dt_s: f64,
    /// `hht` (default) or `newmark`.
    pub scheme: Scheme,
    /// HHT α; default −0.05; in [−1/3, 0]; used with `scheme = "hht"` only.
    pub hht_alpha: f64,
    /// Penalty contact stiffness [N/m]; default 50 000; > 0.
    pub contact_stiffness_n_m: f64,
    /// `low_rank` (default) or `refactor`.
    pub solver: ActiveSetSolver,
    /// `static_equilibrium` (default) or `undeformed`.
    pub initial: InitialCondition,
    /// A displacement beyond this \[m\] stops the run as diverged; default 5; > 0.
    pub divergence_limit_m: f64,
    /// Active-set iterations per step before a step is accepted as is; default 20; ≥ 1.
    pub max_active_set_iterations: usize,
    /// Threads one step runs on: 1 (default) or 2 (half of the banded step's passes on a helper
    /// thread; the same results to the bit). For a single run; sweeps already use every core.
    pub step_threads: usize,
}

impl Default for IntegratorSection {
    fn default() -> Self {
        Self {
            dt_s: 1.0e-3,
            scheme: Scheme::Hht,
            hht_alpha: -0.05,
            contact_stiffness_n_m: 50_000.0,
            solver: ActiveSetSolver::LowRank,
            initial: InitialCondition::StaticEquilibrium,
            divergence_limit_m: 5.0,
            max_active_set_iterations: 20,
            step_threads: 1,
        }
    }
}

/// In-memory output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSection {
    /// Keep pantograph signals every `decimation` steps; default 1; ≥ 1. The EN 50318
    /// statistics use this rate (keep 1/(dt·decimation) well above the 20 Hz filter).
    pub decimation: usize,
    /// Keep support uplift every `field_decimation` steps; default 1; ≥ 1.
    pub field_decimation: usize,
    /// Also keep every dropper's force every `field_decimation` steps and report each
    /// dropper's smallest and largest force and its slack samples and events over the whole run
    /// (`RunReport::droppers`); default false (memory: droppers × samples).
    pub droppers: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            decimation: 1,
            field_decimation: 1,
            droppers: false,
        }
    }
}

/// MCAP run log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordingSection {
    /// Output file, relative to the working directory; default none (no recording). The
    /// command line's `--mcap OUT` overrides it.
    pub mcap: Option<PathBuf>,
    /// Write every `decimation`-th step (1 = every step, 1 kHz at dt = 1 ms); default 1; ≥ 1.
    pub decimation: usize,
}

impl Default for RecordingSection {
    fn default() -> Self {
        Self {
            mcap: None,
            decimation: 1,
        }
    }
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            speed_kmh: 360.0,
            catenary: CatenarySection::default(),
            pantographs: vec![
                PantographSection::default(),
                PantographSection {
                    offset_m: 150.0,
                    ..PantographSection::default()
                },
            ],
            passage: PassageSection::default(),
            integrator: IntegratorSection::default(),
            output: OutputSection::default(),
            recording: RecordingSection::default(),
            control: None,
            postprocess: None,
        }
    }
}

/// Lowest admissible output and recording rate: twice the 20 Hz EN 50318 cutoff (the filter's
/// Nyquist condition) \[Hz\].
pub const MIN_OUTPUT_RATE_HZ: f64 = 2.0 * EN50318_CUTOFF_HZ;

/// A scenario that could not be read or built.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The document is not a valid scenario (syntax, unknown key, wrong type).
    #[error("{}line {line}, column {column}: {message}", origin.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Parse {
        /// The file, if read from one.
        origin: Option<PathBuf>,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The offending key if the error is an unknown key.
        key: Option<String>,
        /// The parser's message.
        message: String,
    },
    /// The file extension is neither `.toml` nor `.json`.
    #[error("{0}: unknown scenario format (expected a .toml or .json file)")]
    Format(PathBuf),
    /// A value is out of range or inconsistent.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// The key named by a serde "unknown field `key`" message.
fn unknown_key(message: &str) -> Option<String> {
    let rest = message.split("unknown field `").nth(1)?;
    Some(rest.split('`').next()?.to_string())
}

impl Scenario {
    /// Parses a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_column(text, s.start));
            let message = e.message().to_string();
            ScenarioError::Parse {
                origin: None,
                line,
                column,
                key: unknown_key(&message),
                message,
            }
        })
    }

    /// Parses a JSON document.
    pub fn from_json_str(text: &str) -> Result<Self, ScenarioError> {
        serde_json::from_str(text).map_err(|e| {
            let full = e.to_string();
            // serde_json appends " at line L column C"; the position is reported separately.
            let message = full
                .rsplit_once(" at line ")
                .map_or(full.as_str(), |(m, _)| m)
                .to_string();
            ScenarioError::Parse {
                origin: None,
                line: e.line(),
                column: e.column(),
                key: unknown_key(&message),
                message,
            }
        })
    }

    /// Reads a `.toml` or `.json` file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let parsed = match path.extension().and_then(|e| e.to_str()) {
            Some("toml") => Self::from_toml_str(&text),
            Some("json") => Self::from_json_str(&text),
            _ => return Err(ScenarioError::Format(path.to_path_buf())),
        };
        let mut scenario = parsed.map_err(|e| match e {
            ScenarioError::Parse {
                line,
                column,
                key,
                message,
                ..
            } => ScenarioError::Parse {
                origin: Some(path.to_path_buf()),
                line,
                column,
                key,
                message,
            },
            other => other,
        })?;
        // `catenary.file` is written relative to the scenario, not to where dpcs runs.
        let dir = path.parent().unwrap_or_else(|| Path::new(""));
        scenario.catenary.resolve_file_against(dir);
        Ok(scenario)
    }

    /// The scenario as JSON (what run logs store as metadata).
    pub fn to_json(&self) -> String {
        // A Scenario holds only numbers, strings, options and vectors: serialisation cannot fail.
        serde_json::to_string(self).unwrap_or_else(|_| "{}".into())
    }

    /// The catenary parameters (not yet validated): the preset with the overrides applied, or
    /// the user's own (`catenary.params` or `catenary.file`); see [`CatenarySection::resolve`].
    pub fn catenary_params(&self) -> Result<CatenaryParams, ConfigError> {
        self.catenary.resolve()
    }

    /// The parameters of pantograph `index` (preset or explicit, with the lift override).
    pub fn pantograph_params(&self, index: usize) -> Result<PantographParams, ConfigError> {
        let field = format!("pantographs[{index}]");
        let s = self.pantographs.get(index).ok_or_else(|| {
            ConfigError::invalid(&field, format!("only {} given", self.pantographs.len()))
        })?;
        let mut p = match &s.params {
            Some(p) => p.clone(),
            None => pantograph_preset(&s.preset).map_err(|e| match e {
                ConfigError::Invalid { reason, .. } => ConfigError::Invalid {
                    field: format!("{field}.preset"),
                    reason,
                },
                other => other,
            })?,
        };
        if let Some(f) = s.static_lift_n {
            p.static_lift = f;
        }
        p.validate(&field)?;
        Ok(p)
    }

    /// Checks every value that can be checked without building the catenary (no shape-finding,
    /// no assembly, microseconds): what [`build`](Self::build) checks first, and the target of
    /// `examples/fuzz.rs`. Errors name the scenario key and the bound. The rules that follow
    /// from the physics and the numerics (step size, output rates, pantograph spacing, passage
    /// length, delays) are derived in `docs/input-bounds.md`.
    pub fn check(&self) -> Result<(), ConfigError> {
        self.plan_passage((0.0, self.catenary_params()?.total_length()))
            .map(|_| ())
    }

    /// The passage plan on a contact wire covering `wire` [m], after every cheap check.
    fn plan_passage(&self, wire: (f64, f64)) -> Result<PassagePlan, ConfigError> {
        let cat = self.catenary_params()?;
        cat.validate()
            .map_err(|e| self.catenary.scenario_field(e))?;
        require_positive("speed_kmh", self.speed_kmh)?;
        let v = self.speed_kmh / 3.6;
        let wave = (cat.contact_wire.tension / cat.contact_wire.density).sqrt();
        if v >= wave {
            return Err(ConfigError::out_of_range(
                "speed_kmh",
                self.speed_kmh,
                format!("< {:.1} (contact-wire wave speed √(T/ρ))", wave * 3.6),
            ));
        }
        if self.pantographs.is_empty() {
            return Err(ConfigError::invalid(
                "pantographs",
                "at least one is needed",
            ));
        }
        for i in 0..self.pantographs.len() {
            self.pantograph_params(i)?;
        }
        let offsets: Vec<f64> = self.pantographs.iter().map(|p| p.offset_m).collect();
        for (i, o) in offsets.iter().enumerate() {
            require_non_negative(&format!("pantographs[{i}].offset_m"), *o)?;
        }
        if offsets[0] != 0.0 {
            return Err(ConfigError::invalid(
                "pantographs[0].offset_m",
                "the first pantograph leads: its offset must be 0",
            ));
        }
        check_spacing(
            &offsets,
            cat.shortest_element().min(cat.mesh.element_length),
        )?;
        let span = cat.span_length_of(0);
        let start_margin = self.passage.start_margin_m.unwrap_or(span / 2.0);
        let analysed = self.passage.analysed_spans;
        let section = cat.central_spans("passage.analysed_spans", analysed)?;
        let plan_on = |cat: &CatenaryParams, analysed: usize| {
            let section = cat.central_spans("passage.analysed_spans", analysed)?;
            let wire = (0.0, cat.total_length());
            PassagePlan::new(
                wire,
                &offsets,
                section,
                v,
                start_margin,
                self.passage.end_margin_m,
            )
        };
        let mut plan = PassagePlan::new(
            wire,
            &offsets,
            section,
            v,
            start_margin,
            self.passage.end_margin_m,
        )
        .map_err(|e| match fit_hint(&cat, analysed, plan_on) {
            Some(hint) => match passage_field(e) {
                ConfigError::Invalid { field, reason } => {
                    ConfigError::invalid(field, format!("{reason}; {hint}"))
                }
                other => other,
            },
            None => passage_field(e),
        })?;
        if let Some(d) = self.passage.duration_s {
            require_positive("passage.duration_s", d)?;
            plan.duration = d;
        }
        self.check_integrator(&cat, v, plan.duration)?;
        self.check_windows(&plan)?;
        if let Some(pp) = &self.postprocess {
            if !cat.has_equal_spans() {
                return Err(ConfigError::invalid(
                    "postprocess",
                    "the per-span statistics and the span-passing line assume equal spans; catenary.span_lengths gives unequal ones (run without [postprocess])",
                ));
            }
            if !cat.is_span_periodic() {
                return Err(ConfigError::invalid(
                    "postprocess",
                    "the dropper-passing line assumes one dropper layout in every span; the catenary gives each span its own (a line file: run without [postprocess])",
                ));
            }
            let fs = 1.0 / (self.integrator.dt_s * self.output.decimation as f64);
            let shortest = plan
                .windows
                .iter()
                .map(|&(ta, tb)| tb.min(plan.duration) - ta)
                .fold(f64::INFINITY, f64::min);
            crate::scenario::postprocess::check(pp, fs, shortest)?;
        }
        if let Some(c) = &self.control {
            c.validate()?;
            c.check_against_run(self.integrator.dt_s, plan.duration)?;
        }
        Ok(plan)
    }

    /// Step size, scheme and output rates (`docs/input-bounds.md` §1–§2).
    fn check_integrator(
        &self,
        cat: &CatenaryParams,
        v: f64,
        duration: f64,
    ) -> Result<(), ConfigError> {
        let ig = &self.integrator;
        let dt = ig.dt_s;
        require_positive("integrator.dt_s", dt)?;
        let h_min = cat.shortest_element();
        if v * dt > h_min {
            return Err(ConfigError::out_of_range(
                "integrator.dt_s",
                dt,
                format!(
                    "<= {:.4e} s: at {} km/h the contact point must not step over the shortest contact-wire element ({h_min:.4} m) in one step (dt <= h_min / v)",
                    h_min / v,
                    self.speed_kmh
                ),
            ));
        }
        if duration / dt > MAX_STEPS {
            return Err(ConfigError::out_of_range(
                "integrator.dt_s",
                dt,
                format!(
                    ">= {:.4e} s: a run of {duration} s may take at most {MAX_STEPS:e} steps",
                    duration / MAX_STEPS
                ),
            ));
        }
        if ig.scheme == Scheme::Hht
            && !(ig.hht_alpha.is_finite() && (-1.0 / 3.0..=0.0).contains(&ig.hht_alpha))
        {
            return Err(ConfigError::out_of_range(
                "integrator.hht_alpha",
                ig.hht_alpha,
                "in [-1/3, 0]",
            ));
        }
        require_positive("integrator.contact_stiffness_n_m", ig.contact_stiffness_n_m)?;
        require_positive("integrator.divergence_limit_m", ig.divergence_limit_m)?;
        if ig.max_active_set_iterations == 0 {
            return Err(ConfigError::out_of_range(
                "integrator.max_active_set_iterations",
                0.0,
                ">= 1",
            ));
        }
        if !(1..=2).contains(&ig.step_threads) {
            return Err(ConfigError::out_of_range(
                "integrator.step_threads",
                ig.step_threads as f64,
                "1 or 2",
            ));
        }
        let steps = (duration / dt).round().max(1.0);
        for (key, decimation, carries) in [
            (
                "output.decimation",
                self.output.decimation,
                "the EN 50318 statistics",
            ),
            ("output.field_decimation", self.output.field_decimation, ""),
            // The run log may be sparse on purpose (smaller files): only 0 is refused.
            ("recording.decimation", self.recording.decimation, ""),
        ] {
            if decimation == 0 {
                return Err(ConfigError::out_of_range(key, 0.0, ">= 1"));
            }
            if key.starts_with("output") && steps / decimation as f64 + 1.0 > MAX_SAMPLES {
                return Err(ConfigError::out_of_range(
                    key,
                    decimation as f64,
                    format!(
                        ">= {}: {steps} steps, at most {MAX_SAMPLES:e} samples per signal are kept in memory",
                        (steps / (MAX_SAMPLES - 1.0)).ceil()
                    ),
                ));
            }
            let rate = 1.0 / (dt * decimation as f64);
            if !carries.is_empty() && rate <= MIN_OUTPUT_RATE_HZ {
                let most = largest_decimation(dt);
                if most == 0 {
                    return Err(ConfigError::out_of_range(
                        "integrator.dt_s",
                        dt,
                        format!(
                            "< {} s: the sample rate 1/integrator.dt_s must exceed {MIN_OUTPUT_RATE_HZ} Hz for {carries} to carry the {EN50318_CUTOFF_HZ} Hz filter band",
                            1.0 / MIN_OUTPUT_RATE_HZ
                        ),
                    ));
                }
                return Err(ConfigError::out_of_range(
                    key,
                    decimation as f64,
                    format!(
                        "<= {most}: the sample rate 1/(integrator.dt_s · {key}) = {rate:.4e} Hz must exceed {MIN_OUTPUT_RATE_HZ} Hz for {carries} to carry the {EN50318_CUTOFF_HZ} Hz filter band"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Each pantograph's analysed window, cut at the run's end, must last one period of the
    /// 20 Hz filter cutoff (`docs/input-bounds.md` §4).
    fn check_windows(&self, plan: &PassagePlan) -> Result<(), ConfigError> {
        let need = 1.0 / EN50318_CUTOFF_HZ;
        for (p, &(ta, tb)) in plan.windows.iter().enumerate() {
            let kept = tb.min(plan.duration) - ta;
            if kept < need - 1e-12 {
                return Err(ConfigError::out_of_range(
                    "passage.duration_s",
                    plan.duration,
                    format!(
                        ">= {:.4} s: pantograph {p} reaches the analysed section at t = {ta:.4} s and its analysed window needs at least one period of the {EN50318_CUTOFF_HZ} Hz filter ({need} s)",
                        ta + need
                    ),
                ));
            }
            // The maximum uplift is taken over the support samples inside the window.
            let field_period = self.integrator.dt_s * self.output.field_decimation as f64;
            if field_period > kept + 1e-9 {
                return Err(ConfigError::out_of_range(
                    "output.field_decimation",
                    self.output.field_decimation as f64,
                    format!(
                        "<= {}: pantograph {p}'s analysed window lasts {kept:.4} s and must hold a support-uplift sample (every integrator.dt_s · output.field_decimation = {field_period:.4e} s)",
                        (kept / self.integrator.dt_s).floor()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Compiles the scenario: checks it ([`check`](Self::check)), builds the catenary
    /// (shape-finding and assembly) and plans the passage. Errors name the scenario field that
    /// is out of range.
    pub fn build(&self) -> Result<BuiltScenario, ConfigError> {
        self.check()?;
        let pantos = (0..self.pantographs.len())
            .map(|i| self.pantograph_params(i))
            .collect::<Result<Vec<_>, _>>()?;
        let catenary = self
            .catenary_params()?
            .build()
            .map_err(|e| self.catenary.scenario_field(e))?;
        let plan = self.plan_passage(catenary.mesh.contact_range())?;
        let setups = pantos
            .iter()
            .zip(&plan.x0)
            .map(|(params, &x0)| PantographSetup {
                params: params.clone(),
                x0,
            })
            .collect();
        let ig = &self.integrator;
        let mut config = SimConfig::for_catenary(&catenary, setups, self.speed_kmh, plan.duration);
        config.dt = ig.dt_s;
        config.integrator = match ig.scheme {
            Scheme::Hht => Integrator::Hht {
                alpha: ig.hht_alpha,
            },
            Scheme::Newmark => Integrator::Newmark,
        };
        config.contact_stiffness = ig.contact_stiffness_n_m;
        config.solver = ig.solver;
        config.initial = ig.initial;
        config.divergence_limit = ig.divergence_limit_m;
        config.max_active_set_iterations = ig.max_active_set_iterations;
        config.step_threads = ig.step_threads;
        config.output = OutputPlan {
            decimation: self.output.decimation,
            field_decimation: self.output.field_decimation,
            supports: true,
            droppers: self.output.droppers,
        };
        Ok(BuiltScenario {
            config,
            plan,
            catenary_name: catenary.params.name.clone(),
            pantograph_names: pantos.into_iter().map(|p| p.name).collect(),
            catenary,
        })
    }
}

/// A compiled scenario: the simulator settings and the passage they were planned for.
#[derive(Debug, Clone)]
pub struct BuiltScenario {
    /// Settings for [`dpcs_core::Model::build`].
    pub config: SimConfig,
    /// Start positions, duration and analysed windows.
    pub plan: PassagePlan,
    /// Name of the catenary (preset name).
    pub catenary_name: String,
    /// Names of the pantographs, in scenario order.
    pub pantograph_names: Vec<String>,
    /// The shape-found catenary the model's mesh comes from (the controller design's
    /// control-oriented model is computed on it, so a controlled run builds it once).
    pub catenary: dpcs_core::catenary::Catenary,
}

/// The largest decimation whose sample rate `1/(dt · d)` exceeds [`MIN_OUTPUT_RATE_HZ`]; 0 if
/// even `d = 1` does not. Evaluated with the same expression as the rule, so the bound it
/// reports is the one it applies.
fn largest_decimation(dt: f64) -> u64 {
    let passes = |d: u64| 1.0 / (dt * d as f64) > MIN_OUTPUT_RATE_HZ;
    let mut d = (1.0 / (dt * MIN_OUTPUT_RATE_HZ)).floor().max(0.0) as u64;
    while d > 0 && !passes(d) {
        d -= 1;
    }
    while d < u64::MAX && passes(d + 1) {
        d += 1;
    }
    d
}

/// What to change when the train does not fit the catenary (the passage plan failed): the
/// fewest spans that hold it with `analysed` spans analysed (equal spans only: a line file
/// fixes its spans), and the most spans that can be analysed on this catenary. `plan_on` plans
/// the passage on a catenary with a given number of analysed spans. `None` if neither helps.
fn fit_hint(
    cat: &CatenaryParams,
    analysed: usize,
    plan_on: impl Fn(&CatenaryParams, usize) -> Result<PassagePlan, ConfigError>,
) -> Option<String> {
    let needed = (cat.span_lengths.is_none() && cat.span_droppers.is_none())
        .then(|| {
            (cat.n_spans + 1..=cat.n_spans + 500).find(|&n| {
                let longer = CatenaryParams {
                    n_spans: n,
                    height_offsets: None,
                    ..cat.clone()
                };
                plan_on(&longer, analysed).is_ok()
            })
        })
        .flatten();
    let most = (1..analysed).rev().find(|&a| plan_on(cat, a).is_ok());
    let spans = needed.map(|n| {
        format!(
            "this train needs at least {n} spans with {analysed} analysed (catenary.n_spans = {n}; the catenary has {})",
            cat.n_spans
        )
    });
    let fewer = most.map(|a| format!("analyse at most {a} spans (passage.analysed_spans = {a})"));
    match (spans, fewer) {
        (Some(s), Some(f)) => Some(format!("{s}, or {f}")),
        (Some(s), None) => Some(s),
        (None, Some(f)) => Some(f),
        (None, None) => None,
    }
}

/// Renames a [`PassagePlan::new`] argument to the scenario key it comes from.
fn passage_field(e: ConfigError) -> ConfigError {
    e.map_field(|field| match field {
        "speed" => "speed_kmh".to_string(),
        "start_margin" => "passage.start_margin_m".to_string(),
        "end_margin" => "passage.end_margin_m".to_string(),
        "offsets" => "pantographs[].offset_m".to_string(),
        other => format!("passage.{other}"),
    })
}

/// Pantographs closer than `h` [m] (the shortest contact-wire element) load the same element
/// at the same instant: the mesh cannot tell their contacts apart (`docs/input-bounds.md` §3).
/// Coincident pantographs (equal offsets) are the extreme case.
fn check_spacing(offsets: &[f64], h: f64) -> Result<(), ConfigError> {
    let mut order: Vec<usize> = (0..offsets.len()).collect();
    order.sort_by(|&a, &b| offsets[a].total_cmp(&offsets[b]).then(a.cmp(&b)));
    for w in order.windows(2) {
        let (front, back) = (w[0].min(w[1]), w[0].max(w[1]));
        let gap = (offsets[w[1]] - offsets[w[0]]).abs();
        if gap < h {
            return Err(ConfigError::invalid(
                format!("pantographs[{back}].offset_m"),
                format!(
                    "{} m is {gap} m from pantographs[{front}].offset_m = {} m: pantographs must be at least one contact-wire element ({h:.4} m) apart, else their contact points load the same element and the mesh cannot separate them",
                    offsets[back], offsets[front]
                ),
            ));
        }
    }
    Ok(())
}
