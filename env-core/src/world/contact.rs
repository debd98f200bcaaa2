//! Contact: car–car collisions on oriented footprints and leaving the track.

use super::World;
use crate::error::Result;

/// Options of contact handling.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactConfig {}

impl ContactConfig {
    /// Checks the options.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}

/// Per-car contact bookkeeping.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactState {}

impl ContactState {
    /// Bookkeeping for `n` cars.
    pub fn new(n: usize) -> Self {
        let _ = n;
        ContactState {}
    }
}

/// Detects and resolves contact after all cars stepped; pushes events at time `t`.
pub(crate) fn resolve(world: &mut World, t: f64) {
    let _ = (world, t);
}
