//! dpcs: double-pantograph–catenary simulation and active pantograph control.
//!
//! This facade re-exports the simulator (`dpcs-core`) and the LMI synthesis layer (`dpcs-lmi`)
//! and glues them: control-oriented model → controller design → closed loop.
//!
//! - [`scenario`]: scenario files and their sections, with the inputs they name (line files,
//!   height profiles, CSV tables, presets);
//! - [`design`]: the controller design front-end (COM → LMI gains) and the identification of
//!   the catenary at the contact point;
//! - [`run`]: the run engine ([`run::Run`], [`run::ScenarioRun`]), its error, its MCAP log and
//!   CSV series, the `[control]` section built onto a scenario, and the seed's cases;
//! - [`study`]: sweeps, assessments and their plots, the EN 50318 validation, the comparison
//!   with a measured trace.
#![warn(missing_docs)]

pub use dpcs_core as core;
pub use dpcs_lmi as lmi;

pub mod design;
pub mod run;
pub mod scenario;
pub mod study;
