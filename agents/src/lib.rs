//! GripRace agents: the offline raceline optimizer ([`raceline`]), the sampling planner
//! ([`planner`]) and the tracking controllers ([`control`]). They depend on
//! `griprace-env-core` and never on the bindings.
#![warn(missing_docs)]

pub use griprace_env_core as core;

pub mod agent;
pub mod control;
pub mod env;
pub mod learn;
pub mod planner;
pub mod raceline;
pub mod scenario;
