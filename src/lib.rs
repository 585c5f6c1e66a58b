//! dpcs: double-pantograph–catenary simulation and active pantograph control.
//!
//! This facade re-exports the simulator (`dpcs-core`) and the LMI synthesis layer (`dpcs-lmi`)
//! and glues them: control-oriented model → controller design → closed loop.
#![warn(missing_docs)]

pub use dpcs_core as core;
pub use dpcs_lmi as lmi;

pub mod assess;
pub mod assess_plot;
pub mod cases;
pub mod control_setup;
pub mod csv_table;
pub mod design;
pub mod height_profile;
pub mod identify;
pub mod line_file;
pub mod measured_trace;
pub mod presets;
pub mod run;
pub mod run_error;
pub mod run_log;
pub mod scenario;
pub mod scenario_catenary;
pub mod scenario_control;
pub mod scenario_postprocess;
pub mod series_export;
pub mod sweep;
mod text_position;
pub mod validation;
