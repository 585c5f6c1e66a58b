//! Sweeps from the command line (`dpcs sweep FILE`): a base scenario, axes of dotted scenario
//! keys crossed into a grid, every point run on local threads, one tidy row per point.
//!
//! The keys, the grid order and the row's columns are those of the Python package's
//! `dpcs.study` (`with_fields`, `grid`, `run_study`), so a table from either reads the same:
//! the point's keys; `ok`, `error`, `error_type`, `error_field`, `wall_s`; per pantograph `i`
//! (0 leads) `p{i}_mean_n`, `p{i}_std_n`, `p{i}_stat_max_n`, `p{i}_stat_min_n`, `p{i}_max_n`,
//! `p{i}_min_n`, `p{i}_loss_pct`, `p{i}_uplift_max_mm`; for controlled points
//! `p{i}_u_max_abs_n`, `p{i}_saturated_commands`, `p{i}_ff_diverged` and, against the same
//! scenario without `control` (run once per distinct passive scenario), `p{i}_sd_reduction_pct`.
//! A point that fails — an unknown key, bad input, a run that stops — is a row with `ok = false`
//! and the error; nothing is dropped. Sweep runs write no MCAP logs (they would share one path).
//!
//! A sweep file (TOML):
//!
//! ```toml
//! base = "controlled.toml"   # relative to the sweep file; omitted: the default scenario
//! workers = 2                # threads; default: the machine's cores
//! baseline = true            # passive baseline of the controlled points; default true
//!
//! [[axis]]
//! key = "speed_kmh"
//! values = [300, 340, 380]
//!
//! [[axis]]                   # the last axis varies fastest
//! key = "control.delay.max_ms"
//! values = [20, 40]
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::Deserialize;
use serde_json::Value;

use crate::run::{run_quiet, RunError, RunReport};
use crate::scenario::{Scenario, ScenarioError};

/// One axis of the grid: a dotted scenario key (the JSON form's names, list entries by index,
/// e.g. `pantographs.1.offset_m`) and its values.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Dotted scenario key.
    pub key: String,
    /// Values, at least one.
    pub values: Vec<Value>,
}

/// A sweep file: base scenario, axes, workers, baseline.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Base scenario file (.toml or .json), relative to the sweep file; none: the default run.
    pub base: Option<PathBuf>,
    /// Threads; default: the machine's cores; ≥ 1.
    pub workers: Option<usize>,
    /// Run the passive version of each controlled point once and add the SD reduction;
    /// default true.
    #[serde(default = "default_baseline")]
    pub baseline: bool,
    /// The grid's axes (none: the base scenario alone).
    #[serde(default)]
    pub axis: Vec<Axis>,
}

fn default_baseline() -> bool {
    true
}

/// Why a sweep file (or an assessment file, [`crate::study::assess::AssessError`]) cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The file cannot be read or parsed (with the TOML parser's position).
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The base scenario cannot be read.
    #[error("{0}")]
    Base(#[from] ScenarioError),
    /// A value out of its bound (`field`: reason).
    #[error("{field}: {reason}")]
    Invalid {
        /// The sweep file's key.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// A point of the grid: `(dotted key, value)` in axis order.
pub type Point = Vec<(String, Value)>;

/// One row of the table: `(column, value)` in column order.
pub type Row = Vec<(String, Value)>;

impl SweepFile {
    /// Reads a sweep file (TOML).
    pub fn from_file(path: &Path) -> Result<Self, SweepError> {
        let file = |message: String| SweepError::File {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| file(e.to_string()))?;
        toml::from_str(&text).map_err(|e| file(e.to_string().trim_end().to_string()))
    }

    /// The base scenario (its path resolved against `dir`, the sweep file's directory).
    pub fn base_scenario(&self, dir: &Path) -> Result<Scenario, SweepError> {
        match &self.base {
            None => Ok(Scenario::default()),
            Some(p) => Ok(Scenario::from_file(dir.join(p))?),
        }
    }

    /// Threads to run on: `workers`, else the machine's cores.
    pub fn threads(&self) -> Result<usize, SweepError> {
        match self.workers {
            Some(0) => Err(SweepError::Invalid {
                field: "workers".into(),
                reason: "0: at least 1 thread".into(),
            }),
            Some(n) => Ok(n),
            None => Ok(std::thread::available_parallelism().map_or(1, usize::from)),
        }
    }

    /// Every combination of the axes' values, the last axis varying fastest.
    pub fn points(&self) -> Result<Vec<Point>, SweepError> {
        for (i, a) in self.axis.iter().enumerate() {
            if a.values.is_empty() {
                return Err(SweepError::Invalid {
                    field: format!("axis[{i}].values"),
                    reason: format!("{}: an axis needs at least one value", a.key),
                });
            }
        }
        let mut points: Vec<Point> = vec![Vec::new()];
        for a in &self.axis {
            points = points
                .into_iter()
                .flat_map(|p| {
                    a.values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push((a.key.clone(), v.clone()));
                        q
                    })
                })
                .collect();
        }
        Ok(points)
    }
}

/// `base` with every dotted key of `point` set, validated as any scenario. Errors name the key:
/// one the scenario does not have, an index past a list's end, a key inside a section the base
/// does not set (`control.*` on a passive scenario), or a value of the wrong type.
pub fn with_fields(
    base: &Scenario,
    point: &[(String, Value)],
) -> Result<Scenario, (String, String)> {
    let mut data = serde_json::to_value(base).map_err(|e| (String::new(), e.to_string()))?;
    for (key, value) in point {
        let parts: Vec<&str> = key.split('.').collect();
        let mut node = &mut data;
        for (depth, part) in parts.iter().enumerate() {
            let here = parts[..=depth].join(".");
            let last = depth + 1 == parts.len();
            let next = match node {
                Value::Array(list) => {
                    let n = list.len();
                    match part.parse::<usize>() {
                        Ok(i) if i < n => &mut list[i],
                        _ => {
                            return Err((
                                key.clone(),
                                format!("{here} is not an index of a {n}-entry list"),
                            ))
                        }
                    }
                }
                Value::Object(map) => match map.get_mut(*part) {
                    Some(v) => v,
                    None => return Err((key.clone(), format!("no field {here}"))),
                },
                _ => {
                    return Err((
                        key.clone(),
                        format!("{} is not a section", parts[..depth].join(".")),
                    ))
                }
            };
            if last {
                *next = value.clone();
                break;
            }
            if next.is_null() {
                return Err((
                    key.clone(),
                    format!("section {here} is not set in the base scenario"),
                ));
            }
            node = next;
        }
    }
    let text = data.to_string();
    Scenario::from_json_str(&text).map_err(|e| {
        let field = match &e {
            ScenarioError::Parse { key: Some(k), .. } => k.clone(),
            _ => String::new(),
        };
        (field, e.to_string())
    })
}

/// The scenario without `control` (its passive baseline), or none for a passive one.
fn passive_of(s: &Scenario) -> Option<Scenario> {
    s.control.as_ref()?;
    let mut p = s.clone();
    p.control = None;
    Some(p)
}

/// A point's jobs: its own run and, for a controlled point, its passive baseline's.
type Plan = (usize, Option<usize>);

/// What one run gives its row (or its failure).
#[derive(Debug, Clone)]
enum Outcome {
    Ran {
        wall_s: f64,
        report: Box<RunReport>,
    },
    Failed {
        error_type: &'static str,
        field: Option<String>,
        message: String,
    },
}

fn run_one(s: &Scenario) -> Outcome {
    let t0 = Instant::now();
    match run_quiet(s, None) {
        Ok(report) => Outcome::Ran {
            wall_s: t0.elapsed().as_secs_f64(),
            report: Box::new(report),
        },
        Err(e) => failed(&e),
    }
}

fn failed(e: &RunError) -> Outcome {
    let field = match e {
        RunError::Config(c) => Some(c.field().to_string()),
        _ => None,
    };
    Outcome::Failed {
        error_type: if e.is_bad_input() {
            "bad input"
        } else {
            "run failed"
        },
        field,
        message: e.to_string(),
    }
}

fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn error_cells(row: &mut Row, error_type: &str, field: Option<String>, message: String) {
    row.push(("ok".into(), Value::Bool(false)));
    row.push(("error".into(), Value::String(message)));
    row.push(("error_type".into(), Value::String(error_type.into())));
    row.push((
        "error_field".into(),
        field.map_or(Value::Null, Value::String),
    ));
}

fn report_cells(row: &mut Row, wall_s: f64, report: &RunReport) {
    row.push(("ok".into(), Value::Bool(true)));
    row.push(("error".into(), Value::Null));
    row.push(("wall_s".into(), number(wall_s)));
    for (i, p) in report.pantographs.iter().enumerate() {
        let m = &p.metrics;
        for (name, v) in [
            ("mean_n", m.mean),
            ("std_n", m.std),
            ("stat_max_n", m.stat_max),
            ("stat_min_n", m.stat_min),
            ("max_n", m.max),
            ("min_n", m.min),
            ("loss_pct", m.loss_pct),
        ] {
            row.push((format!("p{i}_{name}"), number(v)));
        }
        row.push((
            format!("p{i}_uplift_max_mm"),
            m.uplift_max_mm.map_or(Value::Null, number),
        ));
    }
    if let Some(c) = &report.control {
        for (i, p) in c.pantographs.iter().enumerate() {
            row.push((format!("p{i}_u_max_abs_n"), number(p.u_max_abs_n)));
            row.push((
                format!("p{i}_saturated_commands"),
                Value::from(p.saturated_commands),
            ));
            row.push((
                format!("p{i}_ff_diverged"),
                p.feedforward
                    .as_ref()
                    .map_or(Value::Null, |f| Value::Bool(f.diverged)),
            ));
        }
    }
}

/// Runs `base` changed by each point on `threads` threads; one row per point, in point order.
/// `progress(done, total)` is called as runs finish.
pub fn run_sweep(
    base: &Scenario,
    points: &[Point],
    threads: usize,
    baseline: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<Row> {
    run_sweep_keeping(base, points, threads, baseline, progress, &|_| ())
        .into_iter()
        .map(|(row, _)| row)
        .collect()
}

/// [`run_sweep`], also returning `keep` of each point's own report (none when the point
/// failed): what a caller needs beyond the row's columns, e.g. a signal.
pub fn run_sweep_keeping<T>(
    base: &Scenario,
    points: &[Point],
    threads: usize,
    baseline: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
    keep: &dyn Fn(&RunReport) -> T,
) -> Vec<(Row, Option<T>)> {
    // Compile the points; distinct scenarios (own and passive) run once each.
    let mut jobs: Vec<Scenario> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut job_of = |s: Scenario| -> usize {
        let key = s.to_json();
        *index.entry(key).or_insert_with(|| {
            jobs.push(s);
            jobs.len() - 1
        })
    };
    let mut plans: Vec<Result<Plan, (String, String)>> = Vec::new();
    for point in points {
        plans.push(with_fields(base, point).map(|mut s| {
            // Sweep runs write no run logs: many runs would share the base's one path.
            s.recording.mcap = None;
            let passive = baseline.then(|| passive_of(&s)).flatten().map(&mut job_of);
            (job_of(s), passive)
        }));
    }

    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<Option<Outcome>>> = Mutex::new(vec![None; jobs.len()]);
    let total = jobs.len();
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, total.max(1)) {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                let Some(s) = jobs.get(j) else { break };
                let out = run_one(s);
                if let Ok(mut o) = outcomes.lock() {
                    o[j] = Some(out);
                }
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            });
        }
    });
    let outcomes = outcomes.into_inner().unwrap_or_default();
    let outcome = |j: usize| -> Outcome {
        outcomes
            .get(j)
            .cloned()
            .flatten()
            .unwrap_or(Outcome::Failed {
                error_type: "run failed",
                field: None,
                message: "the run's thread panicked".into(),
            })
    };

    points
        .iter()
        .zip(plans)
        .map(|(point, plan)| {
            let mut row: Row = point.clone();
            let (own, passive) = match plan {
                Ok(p) => p,
                Err((field, message)) => {
                    error_cells(&mut row, "bad input", Some(field), message);
                    return (row, None);
                }
            };
            let report = match outcome(own) {
                Outcome::Failed {
                    error_type,
                    field,
                    message,
                } => {
                    error_cells(&mut row, error_type, field, message);
                    return (row, None);
                }
                Outcome::Ran { wall_s, report } => {
                    report_cells(&mut row, wall_s, &report);
                    report
                }
            };
            let kept = keep(&report);
            if let Some(b) = passive {
                match outcome(b) {
                    Outcome::Ran { report: base, .. } => {
                        for (i, (c, p)) in
                            report.pantographs.iter().zip(&base.pantographs).enumerate()
                        {
                            row.push((
                                format!("p{i}_sd_reduction_pct"),
                                number(100.0 * (1.0 - c.metrics.std / p.metrics.std)),
                            ));
                        }
                    }
                    Outcome::Failed { message, .. } => {
                        row.push(("baseline_error".into(), Value::String(message)));
                    }
                }
            }
            (row, Some(kept))
        })
        .collect()
}

/// Every column of `rows`, in first-seen order.
pub fn columns(rows: &[Row]) -> Vec<String> {
    let mut cols: Vec<String> = Vec::new();
    for r in rows {
        for (k, _) in r {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    cols
}

/// `s` as one CSV cell (RFC 4180: quoted when it holds a comma, a quote or a line break).
pub(crate) fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The table as CSV (RFC 4180 quoting; empty cells where a row lacks a column).
pub fn to_csv(rows: &[Row]) -> String {
    let cols = columns(rows);
    let quote = csv_cell;
    let cell = |v: Option<&Value>| match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => quote(s),
        Some(Value::Bool(b)) => if *b { "True" } else { "False" }.to_string(),
        Some(other) => quote(&other.to_string()),
    };
    let mut out = cols.iter().map(|c| quote(c)).collect::<Vec<_>>().join(",");
    out.push('\n');
    for r in rows {
        let line: Vec<String> = cols
            .iter()
            .map(|c| cell(r.iter().find(|(k, _)| k == c).map(|(_, v)| v)))
            .collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// The table as a JSON array of objects (keys sorted; [`columns`] gives the column order).
pub fn to_json(rows: &[Row]) -> Value {
    Value::Array(
        rows.iter()
            .map(|r| Value::Object(r.iter().cloned().collect()))
            .collect(),
    )
}
