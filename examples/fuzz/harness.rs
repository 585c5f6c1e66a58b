//! The mutation fuzzer shared by `cargo run --release --example fuzz` (long mode) and
//! `tests/fuzz_ci.rs` (CI mode): mutated scenario files (bytes and TOML/JSON values, seeded from
//! `examples/scenarios/`) through the parser and [`Scenario::check`], and random LMI problems
//! and plants through the builder's input checks. No simulation, no solve.
//!
//! Every input ends in one *kind*: accepted, or the typed error's variant with the key it names
//! (indices folded, `pantographs[]`). A panic is caught and kept with its input; the caller
//! decides what a finding means (the CI test fails on any).

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::Instant;

use dpcs::lmi::{Expr, LmiError, Problem, SymBlocks};
use dpcs::scenario::{Scenario, ScenarioError};
use dpcs_core::ConfigError;
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};

/// Top-level keys of a scenario: every error's key must start with one.
pub const SCENARIO_KEYS: [&str; 9] = [
    "speed_kmh",
    "catenary",
    "pantographs",
    "passage",
    "integrator",
    "output",
    "recording",
    "control",
    "postprocess",
];

/// The seed corpus.
pub struct Seeds {
    /// TOML documents.
    pub toml: Vec<String>,
    /// JSON documents.
    pub json: Vec<String>,
    /// A table holding every scenario key (all options set), the source of inserted keys.
    pub full: toml::Table,
}

/// Reads `dir/*.toml` and `dir/*.json` and adds the fully populated scenario.
pub fn load_seeds(dir: &Path) -> Result<Seeds, String> {
    let mut toml_docs = Vec::new();
    let mut json_docs = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    names.sort();
    for p in names {
        let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        match p.extension().and_then(|e| e.to_str()) {
            Some("toml") => toml_docs.push(text),
            Some("json") => json_docs.push(text),
            _ => {}
        }
    }
    let full = full_table()?;
    let full_text = toml::to_string(&full).map_err(|e| e.to_string())?;
    toml_docs.push(full_text);
    json_docs.push(Scenario::default().to_json());
    if toml_docs.len() < 2 || json_docs.len() < 2 {
        return Err(format!("too few seeds in {}", dir.display()));
    }
    Ok(Seeds {
        toml: toml_docs,
        json: json_docs,
        full,
    })
}

/// A scenario with every optional key set, as a TOML table.
fn full_table() -> Result<toml::Table, String> {
    use dpcs::scenario::control::{ControlSection, FeedforwardSection, UncertaintySection};
    let mut s = Scenario::default();
    s.catenary.n_spans = Some(20);
    s.catenary.element_length_m = Some(0.5);
    s.catenary.contact_tension_n = Some(30_000.0);
    s.catenary.messenger_tension_n = Some(21_000.0);
    s.catenary.presag_m = Some(0.0);
    s.catenary.rayleigh_alpha = Some(0.0125);
    s.catenary.rayleigh_beta = Some(1e-4);
    s.pantographs[1].params = Some(dpcs_core::pantograph::PantographParams::dsa380());
    s.pantographs[0].static_lift_n = Some(70.0);
    s.passage.start_margin_m = Some(25.0);
    s.passage.duration_s = Some(6.0);
    s.recording.mcap = Some("fuzz-never-written.mcap".into());
    let mut c = ControlSection {
        design_delay_ms: Some(30.0),
        design_delay_min_ms: Some(0.0),
        gain: Some([0.0; 7]),
        uncertainty: Some(UncertaintySection::default()),
        nominal_preset: Some("sss400plus".into()),
        feedforward: Some(FeedforwardSection {
            contact_stiffness_n_m: Some(4000.0),
            contact_damping_n_s_m: Some(400.0),
            nominal_delay_ms: Some(15.0),
            ..FeedforwardSection::default()
        }),
        ..ControlSection::default()
    };
    c.delay.kind = dpcs::scenario::control::DelayKind::Networked;
    c.delay.min_ms = Some(0.0);
    c.delay.max_ms = Some(30.0);
    c.estimator.lambda = Some(1.0);
    c.estimator.model_stiffness_n_m = Some(4000.0);
    c.estimator.disturbance_std_n = Some(20.0);
    s.control = Some(c);
    toml::Table::try_from(&s).map_err(|e| e.to_string())
}

/// What the fuzzer saw.
#[derive(Debug, Default)]
pub struct Tally {
    /// Inputs tried.
    pub inputs: u64,
    /// Inputs per outcome kind.
    pub kinds: BTreeMap<String, u64>,
    /// Panics: message and the input that caused it (first 20 kept).
    pub panics: Vec<(String, String)>,
    /// Errors whose key is not a scenario key (first 20 kept).
    pub unnamed: Vec<(String, String)>,
    /// Slowest input: seconds and the input.
    pub slowest: (f64, String),
}

impl Tally {
    /// Panics caught.
    pub fn panic_count(&self) -> u64 {
        self.kinds
            .iter()
            .filter(|(k, _)| k.starts_with("PANIC"))
            .map(|(_, n)| n)
            .sum()
    }

    /// Inputs of kinds starting with `prefix`.
    pub fn count(&self, prefix: &str) -> u64 {
        self.kinds
            .iter()
            .filter(|(k, _)| k.starts_with(prefix))
            .map(|(_, n)| n)
            .sum()
    }

    fn add(&mut self, kind: String, input: &str, seconds: f64) {
        self.inputs += 1;
        if kind.starts_with("PANIC") && self.panics.len() < 20 {
            self.panics.push((kind.clone(), input.to_string()));
        }
        if seconds > self.slowest.0 {
            self.slowest = (seconds, input.chars().take(4000).collect());
        }
        *self.kinds.entry(kind).or_default() += 1;
    }
}

/// `pantographs[3].offset_m` → `pantographs[].offset_m`.
fn fold_indices(field: &str) -> String {
    let mut out = String::with_capacity(field.len());
    let mut in_index = false;
    for ch in field.chars() {
        match ch {
            '[' => {
                in_index = true;
                out.push('[');
            }
            ']' => {
                in_index = false;
                out.push(']');
            }
            _ if in_index => {}
            _ => out.push(ch),
        }
    }
    out
}

/// The kind of a scenario outcome, and whether a rejection names a scenario key.
fn scenario_kind(r: &Result<(), ScenarioError>) -> (String, bool) {
    match r {
        Ok(()) => ("scenario accepted".into(), true),
        Err(ScenarioError::Parse { key, message, .. }) => {
            let what = if key.is_some() {
                "unknown key"
            } else if message.contains("invalid type") {
                "wrong type"
            } else if message.contains("unknown variant") {
                "unknown variant"
            } else if message.contains("invalid value") || message.contains("invalid length") {
                "invalid value"
            } else if message.contains("duplicate") {
                "duplicate key"
            } else if message.contains("missing field") {
                "missing field"
            } else {
                "syntax"
            };
            (format!("scenario parse: {what}"), true)
        }
        Err(ScenarioError::Config(e)) => {
            let (variant, field) = match e {
                ConfigError::OutOfRange { field, .. } => ("out of range", field),
                ConfigError::Invalid { field, .. } => ("invalid", field),
            };
            let head = field.split(['.', '[']).next().unwrap_or("");
            (
                format!("scenario {variant}: {}", fold_indices(field)),
                SCENARIO_KEYS.contains(&head) && !e.to_string().is_empty(),
            )
        }
        Err(e @ (ScenarioError::Io { .. } | ScenarioError::Format(_))) => {
            (format!("scenario file: {e}"), false)
        }
    }
}

/// The kind of an LMI builder outcome.
fn lmi_kind(r: &Result<(), LmiError>) -> String {
    let v = match r {
        Ok(()) => return "lmi accepted".into(),
        Err(LmiError::Shape { .. }) => "Shape",
        Err(LmiError::NotSymmetric { .. }) => "NotSymmetric",
        Err(LmiError::NonFinite { .. }) => "NonFinite",
        Err(LmiError::OutOfRange { .. }) => "OutOfRange",
        Err(LmiError::ForeignVariable { .. }) => "ForeignVariable",
        Err(LmiError::Solver(_)) => "Solver",
        Err(LmiError::UpdateRefused(_)) => "UpdateRefused",
    };
    format!("lmi {v}")
}

/// A number worth trying in place of `old`.
fn number(rng: &mut StdRng, old: Option<f64>) -> f64 {
    const SPECIAL: [f64; 16] = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        2.0,
        1e-300,
        -1e-300,
        1e300,
        -1e300,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::EPSILON,
    ];
    match (rng.random_range(0..4), old) {
        (0, _) | (_, None) => *SPECIAL.choose(rng).unwrap_or(&0.0),
        (1, Some(v)) => v * 10f64.powi(rng.random_range(-6..=6)),
        (2, Some(v)) => v * (1.0 + rng.random_range(-0.5..0.5)) - rng.random_range(0.0..1.0),
        _ => {
            let sign = if rng.random_bool(0.3) { -1.0 } else { 1.0 };
            sign * 10f64.powf(rng.random_range(-12.0..12.0))
        }
    }
}

/// An integer worth trying in place of `old`.
fn integer(rng: &mut StdRng, old: Option<i64>) -> i64 {
    const SPECIAL: [i64; 10] = [0, 1, -1, 2, 3, 7, 25, 1000, i64::MAX, i64::MIN];
    match (rng.random_range(0..3), old) {
        (0, _) | (_, None) => *SPECIAL.choose(rng).unwrap_or(&0),
        (1, Some(v)) => v.saturating_add(rng.random_range(-3..=3)),
        _ => v_scaled(rng, old.unwrap_or(1)),
    }
}

fn v_scaled(rng: &mut StdRng, v: i64) -> i64 {
    v.saturating_mul(rng.random_range(-2..=1000))
}

/// A random TOML value, typed like `old` most of the time.
fn toml_value(rng: &mut StdRng, old: Option<&toml::Value>) -> toml::Value {
    use toml::Value;
    const WORDS: [&str; 15] = [
        "",
        "x",
        "wuhan_guangzhou",
        "en50318_2002",
        "benchmark_55m",
        "sss400plus",
        "dsa380",
        "en50318",
        "III",
        "I",
        "networked",
        "random",
        "time_varying",
        "kalman",
        "reject",
    ];
    let same_type = rng.random_bool(0.75);
    match (same_type, old) {
        (true, Some(Value::Float(f))) => Value::Float(number(rng, Some(*f))),
        (true, Some(Value::Integer(i))) => Value::Integer(integer(rng, Some(*i))),
        (true, Some(Value::String(_))) => Value::String((*WORDS.choose(rng).unwrap_or(&"")).into()),
        (true, Some(Value::Boolean(b))) => Value::Boolean(!b),
        (true, Some(Value::Array(a))) => {
            let mut a = a.clone();
            match rng.random_range(0..3) {
                0 => a.clear(),
                1 if !a.is_empty() => {
                    let i = rng.random_range(0..a.len());
                    let v = toml_value(rng, a.get(i));
                    a[i] = v;
                }
                _ => {
                    let v = toml_value(rng, a.first());
                    a.push(v);
                }
            }
            Value::Array(a)
        }
        _ => match rng.random_range(0..6) {
            0 => Value::Float(number(rng, None)),
            1 => Value::Integer(integer(rng, None)),
            2 => Value::String((*WORDS.choose(rng).unwrap_or(&"")).into()),
            3 => Value::Boolean(rng.random_bool(0.5)),
            4 => Value::Array(
                (0..rng.random_range(0..8))
                    .map(|_| Value::Float(number(rng, None)))
                    .collect(),
            ),
            _ => Value::Table(toml::Table::new()),
        },
    }
}

/// Paths (`a.b[2].c`) of every value in `t`, tables and arrays included.
fn paths(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                out.push(p.clone());
                paths(&p, v, out);
            }
        }
        toml::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                let p = format!("{prefix}[{i}]");
                out.push(p.clone());
                paths(&p, v, out);
            }
        }
        _ => {}
    }
}

/// Splits `a.b[2].c` into its steps.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

fn steps(path: &str) -> Vec<Step<'_>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, rest) = part.split_once('[').map_or((part, ""), |(k, r)| (k, r));
        out.push(Step::Key(key));
        for idx in rest.split('[') {
            if let Some(n) = idx
                .trim_end_matches(']')
                .parse()
                .ok()
                .filter(|_| !idx.is_empty())
            {
                out.push(Step::Index(n));
            }
        }
    }
    out
}

fn get<'v>(root: &'v toml::Value, path: &str) -> Option<&'v toml::Value> {
    let mut v = root;
    for s in steps(path) {
        v = match s {
            Step::Key(k) => v.as_table()?.get(k)?,
            Step::Index(i) => v.as_array()?.get(i)?,
        };
    }
    Some(v)
}

fn get_mut<'v>(root: &'v mut toml::Value, path: &str) -> Option<&'v mut toml::Value> {
    let mut v = root;
    for s in steps(path) {
        v = match s {
            Step::Key(k) => v.as_table_mut()?.get_mut(k)?,
            Step::Index(i) => v.as_array_mut()?.get_mut(i)?,
        };
    }
    Some(v)
}

/// One structured mutation of `doc`: change, delete, insert (from the full table) or duplicate
/// a value.
fn mutate_value(rng: &mut StdRng, doc: &mut toml::Value, full: &toml::Value) {
    let mut here = Vec::new();
    paths("", doc, &mut here);
    match rng.random_range(0..10) {
        0..=4 if !here.is_empty() => {
            let p = here.choose(rng).cloned().unwrap_or_default();
            let new = toml_value(rng, get(doc, &p));
            if let Some(slot) = get_mut(doc, &p) {
                *slot = new;
            }
        }
        5 if !here.is_empty() => {
            let p = here.choose(rng).cloned().unwrap_or_default();
            let (parent, last) = match p.rfind(['.', '[']) {
                Some(i) => (&p[..i], &p[i..]),
                None => ("", p.as_str()),
            };
            let parent_v = if parent.is_empty() {
                Some(&mut *doc)
            } else {
                get_mut(doc, parent)
            };
            match parent_v {
                Some(toml::Value::Table(t)) => {
                    t.remove(last.trim_start_matches('.'));
                }
                Some(toml::Value::Array(a)) => {
                    if let Ok(i) = last.trim_matches(['[', ']']).parse::<usize>() {
                        if i < a.len() {
                            a.remove(i);
                        }
                    }
                }
                _ => {}
            }
        }
        6 => {
            // Duplicate or add a pantograph (spacings, coincident offsets).
            if let Some(toml::Value::Array(a)) =
                doc.as_table_mut().and_then(|t| t.get_mut("pantographs"))
            {
                if let Some(last) = a.last().cloned() {
                    a.push(last);
                }
            } else if let Some(t) = doc.as_table_mut() {
                if let Some(p) = full.get("pantographs") {
                    t.insert("pantographs".into(), p.clone());
                }
            }
        }
        _ => {
            // Insert a key of the full scenario, valid or mutated.
            let mut all = Vec::new();
            paths("", full, &mut all);
            let Some(p) = all.choose(rng).cloned() else {
                return;
            };
            let Some(v) = get(full, &p).cloned() else {
                return;
            };
            let v = if rng.random_bool(0.5) {
                v
            } else {
                toml_value(rng, Some(&v))
            };
            insert(doc, &p, v);
        }
    }
}

/// Sets `path` in `doc`, creating tables on the way (arrays are not created).
fn insert(doc: &mut toml::Value, path: &str, v: toml::Value) {
    let s = steps(path);
    let mut cur = doc;
    for (i, st) in s.iter().enumerate() {
        let last = i + 1 == s.len();
        cur = match st {
            Step::Key(k) => {
                let Some(t) = cur.as_table_mut() else { return };
                if last {
                    t.insert((*k).to_string(), v);
                    return;
                }
                t.entry(*k)
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            Step::Index(j) => {
                let Some(a) = cur.as_array_mut() else { return };
                let Some(slot) = a.get_mut(*j) else { return };
                if last {
                    *slot = v;
                    return;
                }
                slot
            }
        };
    }
}

/// Byte-level mutations of `text` (bit flips, token bytes, splices from `other`, cuts).
fn mutate_bytes(rng: &mut StdRng, text: &str, other: &str) -> String {
    const TOKENS: &[u8] = b"=[]{}\"'\n.,-+e0123456789#:";
    let mut b = text.as_bytes().to_vec();
    for _ in 0..rng.random_range(1..8) {
        if b.is_empty() {
            b.push(b'=');
        }
        let i = rng.random_range(0..b.len());
        match rng.random_range(0..6) {
            0 => b[i] ^= 1 << rng.random_range(0..8),
            1 => b[i] = *TOKENS.choose(rng).unwrap_or(&b'='),
            2 => b.insert(i, *TOKENS.choose(rng).unwrap_or(&b'9')),
            3 => {
                let j = (i + rng.random_range(1..32)).min(b.len());
                b.drain(i..j);
            }
            4 => {
                let o = other.as_bytes();
                if !o.is_empty() {
                    let a = rng.random_range(0..o.len());
                    let e = (a + rng.random_range(1..64)).min(o.len());
                    let piece = o[a..e].to_vec();
                    b.splice(i..i, piece);
                }
            }
            _ => {
                let j = (i + rng.random_range(1..16)).min(b.len());
                let piece = b[i..j].to_vec();
                b.splice(i..i, piece);
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

fn toml_input(rng: &mut StdRng, seeds: &Seeds) -> String {
    let base = seeds.toml.choose(rng).cloned().unwrap_or_default();
    let mut doc = toml::from_str::<toml::Table>(&base)
        .map(toml::Value::Table)
        .unwrap_or_else(|_| toml::Value::Table(toml::Table::new()));
    let full = toml::Value::Table(seeds.full.clone());
    for _ in 0..rng.random_range(1..5) {
        mutate_value(rng, &mut doc, &full);
    }
    toml::to_string(&doc).unwrap_or(base)
}

fn json_input(rng: &mut StdRng, seeds: &Seeds) -> String {
    let base = seeds.json.choose(rng).cloned().unwrap_or_default();
    // Mutate as TOML values (the same shapes), then write JSON; non-finite numbers become null.
    let parsed: serde_json::Value = serde_json::from_str(&base).unwrap_or_default();
    let mut doc = toml::Value::try_from(&parsed).unwrap_or(toml::Value::Table(toml::Table::new()));
    let full = toml::Value::Table(seeds.full.clone());
    for _ in 0..rng.random_range(1..5) {
        mutate_value(rng, &mut doc, &full);
    }
    serde_json::to_string(&doc).unwrap_or(base)
}

/// A random constant matrix: random shape near `n`, sometimes non-finite or asymmetric.
fn matrix(rng: &mut StdRng, n: usize) -> DMatrix<f64> {
    let r = if rng.random_bool(0.8) {
        n
    } else {
        rng.random_range(0..=n + 1)
    };
    let c = if rng.random_bool(0.8) {
        r
    } else {
        rng.random_range(0..=n + 1)
    };
    let mut m = DMatrix::from_fn(r, c, |_, _| rng.random_range(-2.0..2.0));
    if rng.random_bool(0.7) && r == c {
        m = &m + m.transpose();
    }
    if rng.random_bool(0.1) && r * c > 0 {
        let (i, j) = (rng.random_range(0..r), rng.random_range(0..c));
        m[(i, j)] = number(rng, None);
    }
    m
}

/// A random LMI problem or plant through the builder's input checks (no solve).
fn lmi_case(rng: &mut StdRng) -> (Result<(), LmiError>, String) {
    let n = rng.random_range(0..4);
    if rng.random_bool(0.3) {
        let nv = rng.random_range(0..3);
        let a: Vec<_> = (0..nv).map(|_| matrix(rng, n)).collect();
        let b1: Vec<_> = (0..rng.random_range(0..=nv.max(1)))
            .map(|_| matrix(rng, n))
            .collect();
        let c1: Vec<_> = (0..rng.random_range(0..=nv.max(1)))
            .map(|_| matrix(rng, n))
            .collect();
        let (b2, d11, d12) = (matrix(rng, n), matrix(rng, 1), matrix(rng, 1));
        let input =
            format!("plant n = {n}: A {a:?} B1 {b1:?} C1 {c1:?} B2 {b2:?} D11 {d11:?} D12 {d12:?}");
        let r = dpcs::lmi::synth::PolytopicPlant::new(a, b1, c1, b2, d11, d12).map(|_| ());
        return (r, input);
    }
    let mut p = Problem::new();
    let mut other = Problem::new();
    let vars = [
        p.symmetric("P", n),
        p.full("Y", n, rng.random_range(0..3)),
        p.scalar("g"),
        other.symmetric("Q", n),
    ];
    let mut e = vars
        .choose(rng)
        .map(|v| v.expr())
        .unwrap_or_else(|| Expr::zeros(n, n));
    let mut trace = String::from("v");
    for _ in 0..rng.random_range(1..6) {
        let op = rng.random_range(0..9);
        trace.push_str(&format!(" op{op}"));
        e = match op {
            0 => e.plus(&Expr::constant(matrix(rng, n))),
            1 => e.plus(
                &vars
                    .choose(rng)
                    .map(|v| v.expr())
                    .unwrap_or_else(|| Expr::zeros(0, 0)),
            ),
            2 => e.left_mul(&matrix(rng, n)),
            3 => e.right_mul(&matrix(rng, n)),
            4 => e.t(),
            5 => e.he(),
            6 => e.scale(number(rng, Some(1.0))),
            7 => {
                let (i, j) = (rng.random_range(0..=n + 1), rng.random_range(0..=n + 1));
                trace.push_str(&format!("({i},{j})"));
                e.entry(i, j)
            }
            _ => {
                let sizes = [n, rng.random_range(0..3)];
                let mut blocks = SymBlocks::new(&sizes);
                blocks.set(rng.random_range(0..3), rng.random_range(0..3), e.clone());
                blocks.build()
            }
        };
    }
    let kind = rng.random_range(0..6);
    let r = match kind {
        0 => p.negative_definite("F", &e),
        1 => p.negative_semidefinite("F", &e),
        2 => p.positive_definite("G", &e),
        3 => p.positive_semidefinite("G", &e),
        4 => p.scalar_constraint("s", &e, dpcs::lmi::Sense::LessEqual),
        _ => p.minimise(&e),
    };
    (r, format!("problem n = {n}: {trace} -> constraint {kind}"))
}

/// Runs `iterations` inputs from `seed`; `progress(done)` is called every 10 000.
pub fn fuzz(
    seeds: &Seeds,
    iterations: u64,
    seed: u64,
    progress: &mut dyn FnMut(u64, &Tally),
) -> Tally {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut tally = Tally::default();
    for k in 0..iterations {
        let pick = rng.random_range(0..100);
        let t0 = Instant::now();
        if pick < 15 {
            let mut case_rng = StdRng::seed_from_u64(rng.random());
            let out = catch_unwind(AssertUnwindSafe(|| lmi_case(&mut case_rng)));
            let (kind, input) = match out {
                Ok((r, input)) => (lmi_kind(&r), input),
                Err(p) => (
                    format!("PANIC lmi: {}", panic_text(&p)),
                    "lmi case (seeded)".into(),
                ),
            };
            tally.add(kind, &input, t0.elapsed().as_secs_f64());
        } else {
            let (input, json) = match pick {
                15..=54 => (toml_input(&mut rng, seeds), false),
                55..=69 => (json_input(&mut rng, seeds), true),
                _ => {
                    let json = rng.random_bool(0.3);
                    let pool = if json { &seeds.json } else { &seeds.toml };
                    let a = pool.choose(&mut rng).cloned().unwrap_or_default();
                    let b = pool.choose(&mut rng).cloned().unwrap_or_default();
                    (mutate_bytes(&mut rng, &a, &b), json)
                }
            };
            let out = catch_unwind(AssertUnwindSafe(|| {
                let parsed = if json {
                    Scenario::from_json_str(&input)
                } else {
                    Scenario::from_toml_str(&input)
                };
                parsed.and_then(|s| s.check().map_err(ScenarioError::from))
            }));
            let (kind, named) = match &out {
                Ok(r) => scenario_kind(r),
                Err(p) => (format!("PANIC scenario: {}", panic_text(p)), true),
            };
            if !named && tally.unnamed.len() < 20 {
                tally.unnamed.push((kind.clone(), input.clone()));
            }
            tally.add(kind, &input, t0.elapsed().as_secs_f64());
        }
        if (k + 1) % 10_000 == 0 {
            progress(k + 1, &tally);
        }
    }
    tally
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic".into())
}
