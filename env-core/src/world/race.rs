//! Race bookkeeping: laps, lap and sector times, positions, gaps, distance.

use super::{Event, Pose};
use crate::error::Result;
use crate::track::Track;

/// Options of the race bookkeeping.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RaceConfig {}

impl RaceConfig {
    /// Checks the options.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}

/// The race state of all cars.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Race {}

impl Race {
    /// Bookkeeping for `n` cars on `track`.
    pub fn new(track: &Track, cfg: &RaceConfig, n: usize) -> Result<Self> {
        let _ = (track, cfg, n);
        Ok(Race {})
    }

    /// Registers car `i` at its start pose.
    pub fn start(&mut self, i: usize, pose: &Pose) {
        let _ = (i, pose);
    }

    /// Updates car `i` after a step from `prev` (time `t_prev`) to `new` (time `t_new`).
    pub fn update(
        &mut self,
        i: usize,
        prev: &Pose,
        new: &Pose,
        t_prev: f64,
        t_new: f64,
        events: &mut Vec<Event>,
    ) {
        let _ = (i, prev, new, t_prev, t_new, events);
    }
}
