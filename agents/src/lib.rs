//! GripRace agents: the offline raceline optimizer ([`raceline`]), and later the sampling
//! planner and the tracking controllers. They depend on `griprace-env-core` and never on the
//! bindings.
#![warn(missing_docs)]

pub use griprace_env_core as core;

pub mod raceline;
