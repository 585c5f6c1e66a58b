//! Helpers shared by the core's integration tests: scratch directories for the recorder tests,
//! the default double-pantograph model for the step tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use dpcs_core::analysis::passage::train_on_catenary;
use dpcs_core::catenary::CatenaryParams;
use dpcs_core::model::collector::{CollectorBox, CollectorSchedule};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::SimConfig;

/// A fresh empty directory per test under the system temp dir (`tag` names the test file).
pub fn scratch(tag: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpcs-{tag}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Names of the entries in `dir`, sorted.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Two SSS400+ 150 m apart on the Wuhan–Guangzhou preset, 8 spans analysed, at `speed_kmh`.
pub fn default_pair(speed_kmh: f64) -> SimConfig {
    let cat = CatenaryParams::wuhan_guangzhou()
        .build()
        .expect("preset builds");
    let (cfg, _) = train_on_catenary(
        &cat,
        &PantographParams::sss400plus(),
        &[0.0, 150.0],
        8,
        speed_kmh,
    )
    .expect("valid passage");
    cfg
}

/// Both collectors redrawn at every step in the ±5 % box around SSS400+ (seeds 0 and 1).
pub fn redraw_collectors(cfg: &mut SimConfig) {
    let bounds = CollectorBox::relative(&PantographParams::sss400plus(), 0.05).expect("box");
    cfg.collector_variation = (0..2)
        .map(|seed| Some(CollectorSchedule::Uniform { bounds, seed }))
        .collect();
}
