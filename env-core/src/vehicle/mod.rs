//! Vehicle models on the 3D ribbon: parameters ([`params`]), the Pacejka tyre ([`tire`]).
//! The cars step in Frenet coordinates under the ground-truth GripMap.

pub mod params;
pub mod tire;

pub use params::{G, VehicleParams};
