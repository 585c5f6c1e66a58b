//! Active pantograph control on the simulator: everything between the plant's states and the
//! actuator force of each pantograph.
//!
//! * [`plant`]: the control-oriented model of one pantograph on a spring catenary (§A.3–§A.5 of
//!   `docs/control-estimation.md`, where every § cited in this crate is), its vertices for robust designs;
//! * [`oriented_model`]: the catenary side of that model, the contact-wire stiffness sampled on
//!   the FEM catenary and fitted, and the stiffness polytope the designs cover;
//! * [`estimation`]: sensors with randomly missing measurements and the estimators;
//! * [`actuator`]: saturation and actuator delay (constant, time-varying, networked);
//! * [`command_history`]: what the loop knows of the applied force — its own commands and the
//!   delay range of its design, the estimator's input;
//! * [`feedforward`]: the position-indexed learning feedforward;
//! * [`closed_loop`]: per pantograph sensor → estimator → gain (+ feedforward) → actuator,
//!   plugged into [`crate::advance`] as a [`crate::Driver`].
//!
//! Gains come from outside (the LMI designs of `dpcs-lmi`); the loop needs of a design only its
//! gain and the delay range it was certified for, passed as numbers ([`closed_loop::GainDesign`]).

pub mod actuator;
pub mod closed_loop;
pub mod command_history;
pub mod estimation;
pub mod feedforward;
pub mod oriented_model;
pub mod plant;
