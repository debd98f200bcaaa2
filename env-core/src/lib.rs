//! GripRace core: the 3D ribbon [`track`], the spatially resolved grip map ([`gripmap`], with
//! its recipes in [`gripmap::spec`]), the g-g-g-v limits ([`gg`]), the vehicle models
//! ([`vehicle`]), the multi-car [`world`] and the one [`race_loop`] that steps it with a driver
//! per car and observers; [`render`] draws it.
//!
//! Everything here is pure Rust; the Python bindings live in the `bindings` crate and only
//! translate.
#![warn(missing_docs)]

pub mod cancel;
pub mod error;
pub mod gg;
pub mod gripmap;
pub mod lidar;
pub mod race_loop;
pub mod render;
pub mod track;
pub mod vehicle;
pub mod world;

pub use error::{Error, Result};
pub use gripmap::GripMap;
pub use track::Track;
