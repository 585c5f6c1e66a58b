//! Helpers shared by the integration tests: small scenarios, a per-test temporary directory and
//! an MCAP reader (messages per topic, metadata records).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dpcs::core::catenary::single_wire::SingleWire;
use dpcs::core::pantograph::PantographParams;
use dpcs::core::StepError;
use dpcs::core::{Model, PantographSetup, SimConfig, State};
use dpcs::run::{build_model, RunError};
use dpcs::scenario::Scenario;
use serde_json::Value;

/// One SSS400+ pantograph from x = 10 m on a 60 m tensioned wire (20 kN, EI 195 N·m², 1.35 kg/m,
/// 0.5 m elements) at `speed_kmh` for `duration_s`: a model of a second to build.
pub fn single_wire_model(speed_kmh: f64, duration_s: f64) -> Model {
    let mesh = SingleWire {
        length: 60.0,
        n_elements: 120,
        ei: 195.0,
        tension: 20e3,
        density: 1.35,
    }
    .build()
    .unwrap();
    let p = PantographSetup {
        params: PantographParams::sss400plus(),
        x0: 10.0,
    };
    Model::build(&SimConfig::new(mesh, vec![p], speed_kmh, duration_s)).unwrap()
}

/// Sets the scenario's divergence limit just above its largest initial displacement: the
/// dynamic uplift crosses it part-way through the run.
pub fn diverge_part_way(scenario: &mut Scenario) {
    let model = build_model(&scenario.build().unwrap()).unwrap();
    let q0 = State::new(&model)
        .q
        .iter()
        .fold(0.0f64, |m, q| m.max(q.abs()));
    scenario.integrator.divergence_limit_m = q0 * 1.02;
}

/// Two pantographs 50 m apart on 6 spans with 1 m elements: a run of about 1.8 s.
pub fn small_scenario() -> Scenario {
    let mut s = Scenario::default();
    s.catenary.n_spans = Some(6);
    s.catenary.element_length_m = Some(1.0);
    s.passage.analysed_spans = 2;
    s.pantographs[1].offset_m = 50.0;
    s
}

/// [`small_scenario`] in closed loop with Controller I (a design of about a second) against an
/// undelayed actuator.
pub fn small_controlled_scenario() -> Scenario {
    let mut s = small_scenario();
    let mut c = dpcs::scenario::control::ControlSection {
        controller: dpcs::scenario::control::ControllerKind::I,
        ..Default::default()
    };
    c.delay.kind = dpcs::scenario::control::DelayKind::None;
    s.control = Some(c);
    s
}

/// A fresh directory under the system's temporary directory, unique per test and process.
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpcs-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Messages per topic: (log time ns, JSON), plus the metadata records by name.
pub struct Log {
    /// Messages per topic.
    pub messages: BTreeMap<String, Vec<(u64, Value)>>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// Reads a whole MCAP file (it must have a summary: a finished or cleanly aborted log).
pub fn read_log(path: &Path) -> Log {
    let bytes = std::fs::read(path).unwrap();
    let mut messages: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        messages
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, serde_json::from_slice(&m.data).unwrap()));
    }
    let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
    let mut metadata = BTreeMap::new();
    for idx in &summary.metadata_indexes {
        let md = mcap::read::metadata(&bytes, idx).unwrap();
        metadata.insert(md.name.clone(), md.metadata.clone());
    }
    Log { messages, metadata }
}

/// The step and the partial log of a run that diverged (any other error fails the test).
pub fn divergence(err: RunError) -> (u64, Option<PathBuf>) {
    match err {
        RunError::Step {
            source: StepError::Diverged { step, .. },
            log,
        } => (step, log),
        other => panic!("expected a divergence, got {other}"),
    }
}
