//! GripRace agents: what drives — the offline raceline optimizer ([`raceline`]), the sampling
//! planner ([`planner`]), the tracking controllers ([`control`]), the grip estimators
//! ([`learn`]) and the drivers built from them ([`driver`]) — and what runs the drivers on the
//! core's race loop: the Gymnasium env's logic ([`env`]) and the scenarios ([`scenario`]: spec,
//! variants, runs, metrics, learning sessions). Depends on `griprace-env-core`, never on the
//! bindings.
//!
//! ```
//! use griprace_agents::scenario;
//! let sc = scenario::builtin("lvms-outside-pass").unwrap();
//! assert_eq!(sc.runs.len(), 2);
//! ```
#![warn(missing_docs)]

pub use griprace_env_core as core;

pub mod control;
pub mod driver;
pub mod env;
pub mod learn;
pub mod planner;
pub mod raceline;
pub mod scenario;
pub mod suite;
