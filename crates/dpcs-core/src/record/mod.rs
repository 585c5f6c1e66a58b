//! MCAP run logs: JSON messages with JSON schemas (Foxglove's Plot panel plots them), one channel
//! per signal group and pantograph, zstd chunks, the scenario JSON as metadata, written under a
//! temporary name and renamed at the end (see [`Recorder`] for the exact naming rule).
//!
//! ```
//! use dpcs_core::record::{ContactForce, Recorder, RunMetrics};
//!
//! let dir = std::env::temp_dir().join(format!("dpcs-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("run.mcap");
//! let mut rec = Recorder::create(&path, r#"{"speed_kmh": 300}"#).unwrap();
//! let lp = rec.pantograph_channels("/lp").unwrap();
//! for k in 0..100 {
//!     let t = k as f64 * 1e-3;
//!     rec.write(lp.contact_force, t, &ContactForce { force_n: 120.0, x_m: 83.3 * t }).unwrap();
//! }
//! let metrics = RunMetrics { sim_s: 0.1, wall_s: 0.01, steps: 100, pantographs: vec![] };
//! rec.write_run_metrics(0.1, &metrics).unwrap();
//! assert_eq!(rec.finish().unwrap(), path);
//! assert!(path.exists());
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod error;
mod messages;
mod recorder;

pub use error::RecordError;
pub use messages::{
    CatenaryUplift, ContactForce, Control, Estimate, Measurement, PantographMetrics,
    PantographState, RecordMessage, RunMetrics, LEADING_PREFIX, METRICS_TOPIC, TRAILING_PREFIX,
    UPLIFT_TOPIC,
};
pub use recorder::{
    ChannelId, PantographChannels, Recorder, RecorderOptions, SCENARIO_METADATA, STATUS_METADATA,
};
