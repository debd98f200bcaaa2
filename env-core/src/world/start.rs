//! Starts: grid or rolling, given or sampled (seeded) positions, start speeds.

use rand_chacha::ChaCha8Rng;

use super::Car;
use crate::error::Result;
use crate::track::Track;

/// How cars are placed on reset.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StartConfig {}

impl StartConfig {
    /// Checks the options.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}

/// Where one car starts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Placement {
    /// Arc length [m].
    pub s: f64,
    /// Lateral offset [m].
    pub n: f64,
    /// Speed [m/s].
    pub speed: f64,
}

/// The placements of `n` cars.
pub fn place(
    track: &Track,
    cfg: &StartConfig,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Placement>> {
    let _ = (cfg, rng);
    Ok((0..n)
        .map(|i| Placement {
            s: track.wrap_s(-10.0 * i as f64),
            n: 0.0,
            speed: 0.0,
        })
        .collect())
}

/// Puts `car` at `p`, aligned with the track.
pub fn apply(car: &mut Car, p: &Placement, track: &Track) {
    let _ = track;
    car.set_motion(p.s, p.n, p.speed, 0.0);
}
