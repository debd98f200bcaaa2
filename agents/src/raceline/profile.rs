//! The forward–backward speed profile along a fixed path.

use super::{Raceline, RacelineOptions};
use griprace_env_core::error::Result;
use griprace_env_core::gg::GgLookup;
use griprace_env_core::gripmap::GripMap;
use griprace_env_core::track::Track;
use griprace_env_core::vehicle::VehicleParams;

/// The fastest speed profile along the path `n(s)` (lateral offsets at the option grid's nodes)
/// under the θ-scaled limits.
pub fn speed_profile(
    track: &Track,
    gg: &GgLookup,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    n_path: &[f64],
    opts: &RacelineOptions,
) -> Result<Raceline> {
    let _ = (track, gg, gripmap, params, n_path, opts);
    Err(griprace_env_core::Error::invalid("speed_profile: not implemented yet"))
}
