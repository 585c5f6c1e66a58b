//! Message structs of the simulator's topics and their JSON schemas (Foxglove plots numeric fields
//! by path, e.g. `/lp/contact_force.force_n` or `/lp/state.displacement_m[0]`).

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::metrics::En50318Metrics;

/// Prefix of the leading pantograph's topics.
pub const LEADING_PREFIX: &str = "/lp";
/// Prefix of the trailing pantograph's topics.
pub const TRAILING_PREFIX: &str = "/tp";
/// Topic of the support uplift.
pub const UPLIFT_TOPIC: &str = "/catenary/uplift";
/// Topic of the end-of-run metrics.
pub const METRICS_TOPIC: &str = "/run/metrics";

/// A message type with a JSON schema: what [`Recorder::channel_for`](super::Recorder::channel_for)
/// needs to register a channel for it.
pub trait RecordMessage: Serialize {
    /// Schema name shown by viewers, e.g. `dpcs.ContactForce`.
    const SCHEMA_NAME: &'static str;
    /// JSON Schema (draft 2020-12 subset) describing the serialised message.
    fn json_schema() -> Value;
}

fn number(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

fn numbers(description: &str) -> Value {
    json!({ "type": "array", "items": { "type": "number" }, "description": description })
}

fn object(title: &str, properties: Value) -> Value {
    let required: Vec<String> = properties
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

/// `/<pantograph>/contact_force`: contact force at the moving contact point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactForce {
    /// Contact force (compression positive; 0 when separated) \[N\].
    pub force_n: f64,
    /// Position of the contact point along the line \[m\].
    pub x_m: f64,
}

impl RecordMessage for ContactForce {
    const SCHEMA_NAME: &'static str = "dpcs.ContactForce";
    fn json_schema() -> Value {
        object(
            Self::SCHEMA_NAME,
            json!({
                "force_n": number("contact force, compression positive, 0 when separated [N]"),
                "x_m": number("position of the contact point along the line [m]"),
            }),
        )
    }
}

/// `/<pantograph>/state`: the true pantograph state, head first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PantographState {
    /// Stage displacements from the static position, upwards, head first \[m\].
    pub displacement_m: Vec<f64>,
    /// Stage velocities, upwards, head first [m/s].
    pub velocity_m_s: Vec<f64>,
}

impl RecordMessage for PantographState {
    const SCHEMA_NAME: &'static str = "dpcs.PantographState";
    fn json_schema() -> Value {
        object(
            Self::SCHEMA_NAME,
            json!({
                "displacement_m": numbers("stage displacements, upwards, head first [m]"),
                "velocity_m_s": numbers("stage velocities, upwards, head first [m/s]"),
            }),
        )
    }
}

/// `/<pantograph>/estimate`: the estimator's state estimate (order of the control-oriented model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Estimated state vector x̂ (SI units, order of the control-oriented model).
    pub state: Vec<f64>,
}

impl RecordMessage for Estimate {
    const SCHEMA_NAME: &'static str = "dpcs.Estimate";
    fn json_schema() -> Value {
        object(
            Self::SCHEMA_NAME,
            json!({ "state": numbers("estimated state x̂, order of the control-oriented model (SI)") }),
        )
    }
}

/// `/<pantograph>/measurement`: what the loop's sensors read, in the intermittent-observation
/// form `y = η·x + v` (a lost channel, η = 0, carries its noise `v` only), and the contact-force
/// reading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Measured state channels (for the three-mass loop `[y1, y1', y2, y2', y3, y3']` about the
    /// static start, head first) [m, m/s]; recorded even when lost, so the loss can be inspected.
    pub y: Vec<f64>,
    /// Whether each state channel reached the estimator (η_k = 1).
    pub arrived: Vec<bool>,
    /// Measured contact force `F_r + η·(F − F_r) + v` \[N\] (`F_r` + noise when lost).
    pub force_n: f64,
    /// Whether the force reading reached the controller.
    pub force_arrived: bool,
}

impl RecordMessage for Measurement {
    const SCHEMA_NAME: &'static str = "dpcs.Measurement";
    fn json_schema() -> Value {
        let flags = json!({ "type": "array", "items": { "type": "boolean" },
            "description": "whether each state channel reached the estimator" });
        object(
            Self::SCHEMA_NAME,
            json!({
                "y": numbers("measured eta*x + v per state channel (SI), noise only where not arrived"),
                "arrived": flags,
                "force_n": number("measured contact force F_r + eta*(F - F_r) + v [N]"),
                "force_arrived": { "type": "boolean", "description": "whether the force reading reached the controller" },
            }),
        )
    }
}

/// `/<pantograph>/control`: the controller's command, the actuator's force and the delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Control {
    /// Controller output before saturation \[N\].
    pub command_n: f64,
    /// The command after saturation `|u| ≤ u_max` \[N\].
    pub saturated_n: f64,
    /// Actuator force acting over the step from this time (a delayed, saturated command) \[N\].
    pub applied_n: f64,
    /// Delay drawn for the latest command \[s\].
    pub delay_s: f64,
    /// Learning-feedforward part of the command \[N\] (0 without one).
    pub feedforward_n: f64,
}

impl RecordMessage for Control {
    const SCHEMA_NAME: &'static str = "dpcs.Control";
    fn json_schema() -> Value {
        object(
            Self::SCHEMA_NAME,
            json!({
                "command_n": number("controller output before saturation [N]"),
                "saturated_n": number("command after saturation [N]"),
                "applied_n": number("actuator force over the step from this time, delayed and saturated [N]"),
                "delay_s": number("delay drawn for the latest command [s]"),
                "feedforward_n": number("learning-feedforward part of the command [N]"),
            }),
        )
    }
}

/// `/catenary/uplift`: vertical displacement of the contact wire at each support.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CatenaryUplift {
    /// Uplift at each support, upwards from the static position, in support order \[m\].
    pub uplift_m: Vec<f64>,
}

impl RecordMessage for CatenaryUplift {
    const SCHEMA_NAME: &'static str = "dpcs.CatenaryUplift";
    fn json_schema() -> Value {
        object(
            Self::SCHEMA_NAME,
            json!({ "uplift_m": numbers("uplift at each support, upwards, support order [m]") }),
        )
    }
}

/// EN 50318 metrics of one pantograph inside [`RunMetrics`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PantographMetrics {
    /// Topic prefix of the pantograph, e.g. `/lp`.
    pub pantograph: String,
    /// Its statistics over the analysed window.
    pub metrics: En50318Metrics,
}

/// `/run/metrics`: one message at the end of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Simulated time \[s\].
    pub sim_s: f64,
    /// Wall-clock time of the run \[s\].
    pub wall_s: f64,
    /// Time steps taken.
    pub steps: u64,
    /// Per-pantograph EN 50318 statistics.
    pub pantographs: Vec<PantographMetrics>,
}

impl RecordMessage for RunMetrics {
    const SCHEMA_NAME: &'static str = "dpcs.RunMetrics";
    fn json_schema() -> Value {
        let nullable = |d: &str| json!({ "type": ["number", "null"], "description": d });
        let metrics = object(
            "dpcs.En50318Metrics",
            json!({
                "mean": number("mean contact force [N]"),
                "std": number("standard deviation, N-1 [N]"),
                "stat_max": number("mean + 3 sigma [N]"),
                "stat_min": number("mean - 3 sigma [N]"),
                "max": number("actual maximum [N]"),
                "min": number("actual minimum [N]"),
                "uplift_max_mm": nullable("maximum uplift at the supports [mm], null if not recorded"),
                "loss_pct": number("samples with F <= 0 [%]"),
            }),
        );
        let pantograph = json!({
            "type": "object",
            "properties": {
                "pantograph": { "type": "string", "description": "topic prefix, e.g. /lp" },
                "metrics": metrics,
            },
            "required": ["pantograph", "metrics"],
        });
        object(
            Self::SCHEMA_NAME,
            json!({
                "sim_s": number("simulated time [s]"),
                "wall_s": number("wall-clock time [s]"),
                "steps": { "type": "integer", "description": "time steps taken" },
                "pantographs": { "type": "array", "items": pantograph },
            }),
        )
    }
}
