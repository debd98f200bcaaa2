//! GripRace core: the 3D ribbon [`track`], the spatially resolved grip map ([`gripmap`]) and,
//! in later modules, the vehicle models and the multi-car world.
//!
//! Everything here is pure Rust; the Python bindings live in the `bindings` crate and only
//! translate.
#![warn(missing_docs)]

pub mod error;
pub mod gg;
pub mod gripmap;
pub mod render;
pub mod track;
pub mod vehicle;
pub mod world;

pub use error::{Error, Result};
pub use gripmap::GripMap;
pub use track::Track;
