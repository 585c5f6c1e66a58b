//! What is computed from a model or a run besides the step: a passage's start positions and
//! analysed windows with their EN 50318 metrics ([`passage`]), the post-processing beyond them
//! ([`postprocess`]) and the static design report of a catenary ([`design_report`]).

pub mod design_report;
pub mod passage;
pub mod postprocess;
