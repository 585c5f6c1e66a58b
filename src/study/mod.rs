//! Studies and tools over many runs or against references: sweeps of scenario keys
//! ([`sweep`], `dpcs sweep`), assessments against criteria with their plots ([`assess`],
//! [`assess_plot`], `dpcs assess`), the EN 50318 reference case ([`validation`],
//! `dpcs validate en50318`) and the comparison with a measured force trace ([`measured_trace`],
//! `dpcs compare`).

pub mod assess;
pub mod assess_plot;
pub mod measured_trace;
pub mod sweep;
pub mod validation;
