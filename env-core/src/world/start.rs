//! Starts: grid or rolling, given or sampled (seeded) positions, start speeds.
//!
//! Grid and rolling starts line the cars up in a column behind `first_s`: car `k` at
//! `s = first_s − k·spacing` (wrapped onto the track), alternating left (`+stagger`, even `k`) and
//! right (`−stagger`, odd `k`). Positions are arc lengths on the track, independent of the race's
//! start/finish line: the defaults (`first_s = −20`, i.e. 20 m behind s = 0) suit the default line
//! at s = 0. Every placement is checked against the track edges at its `s` (the car's centre must
//! lie within `[w_right, w_left]`).

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::{Car, CarState};
use crate::error::{Error, Result};
use crate::track::Track;
use crate::vehicle::point_mass::PointMassState;
use crate::vehicle::single_track::SingleTrackState;

/// Tries per car of a sampled start before it gives up.
pub const SAMPLE_TRIES: usize = 10_000;

/// How cars are placed on reset.
#[derive(Debug, Clone, PartialEq)]
pub enum StartConfig {
    /// A standing grid start (see the module docs).
    Grid {
        /// Arc length of the first car [m]; negative values wrap (default −20).
        first_s: f64,
        /// Distance between consecutive cars along s [m] (default 15).
        spacing: f64,
        /// Lateral offset, alternating left/right [m] (default 3).
        stagger: f64,
        /// Start speed [m/s] (default 0).
        speed: f64,
    },
    /// A rolling start: like the grid, at speed.
    Rolling {
        /// Arc length of the first car [m]; negative values wrap (default −20).
        first_s: f64,
        /// Distance between consecutive cars along s [m] (default 15).
        spacing: f64,
        /// Lateral offset, alternating left/right [m] (default 3).
        stagger: f64,
        /// Start speed [m/s] (default 40).
        speed: f64,
    },
    /// One placement per car, as given.
    Given(Vec<Placement>),
    /// Placements drawn uniformly from ranges with the world's seeded generator; cars at least
    /// `min_gap` apart (Euclidean in (s, n), seam-aware), resampled up to [`SAMPLE_TRIES`] times
    /// per car; samples outside the track edges are resampled too.
    Sampled {
        /// Range of s [m] (`lo ≤ hi`, `hi − lo ≤ L`; wrapped onto the track).
        s_range: (f64, f64),
        /// Range of n [m].
        n_range: (f64, f64),
        /// Range of the start speed [m/s] (≥ 0).
        speed_range: (f64, f64),
        /// Minimum distance between two cars [m].
        min_gap: f64,
    },
}

impl Default for StartConfig {
    fn default() -> Self {
        StartConfig::grid()
    }
}

impl StartConfig {
    /// A standing grid start with the default options.
    pub fn grid() -> Self {
        StartConfig::Grid {
            first_s: -20.0,
            spacing: 15.0,
            stagger: 3.0,
            speed: 0.0,
        }
    }

    /// A rolling start with the default options.
    pub fn rolling() -> Self {
        StartConfig::Rolling {
            first_s: -20.0,
            spacing: 15.0,
            stagger: 3.0,
            speed: 40.0,
        }
    }

    /// Checks the options that do not depend on the track (the rest is checked by [`place`]).
    pub fn validate(&self) -> Result<()> {
        match self {
            StartConfig::Grid {
                first_s,
                spacing,
                stagger,
                speed,
            }
            | StartConfig::Rolling {
                first_s,
                spacing,
                stagger,
                speed,
            } => {
                let kind = if matches!(self, StartConfig::Grid { .. }) {
                    "grid"
                } else {
                    "rolling"
                };
                finite(&format!("start.{kind}.first_s"), *first_s)?;
                non_negative(&format!("start.{kind}.spacing"), *spacing)?;
                non_negative(&format!("start.{kind}.stagger"), *stagger)?;
                non_negative(&format!("start.{kind}.speed"), *speed)?;
                Ok(())
            }
            StartConfig::Given(ps) => {
                for (k, p) in ps.iter().enumerate() {
                    finite(&format!("start.given: car {k}: s"), p.s)?;
                    finite(&format!("start.given: car {k}: n"), p.n)?;
                    non_negative(&format!("start.given: car {k}: speed"), p.speed)?;
                }
                Ok(())
            }
            StartConfig::Sampled {
                s_range,
                n_range,
                speed_range,
                min_gap,
            } => {
                range("start.sampled.s_range", *s_range)?;
                range("start.sampled.n_range", *n_range)?;
                range("start.sampled.speed_range", *speed_range)?;
                non_negative("start.sampled.speed_range.0", speed_range.0)?;
                non_negative("start.sampled.min_gap", *min_gap)?;
                Ok(())
            }
        }
    }
}

fn finite(what: &str, x: f64) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(format!("{what} must be finite, got {x}")))
    }
}

fn non_negative(what: &str, x: f64) -> Result<()> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "{what} must be finite and ≥ 0, got {x}"
        )))
    }
}

fn range(what: &str, (lo, hi): (f64, f64)) -> Result<()> {
    if lo.is_finite() && hi.is_finite() && lo <= hi {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "{what} must be finite with lo ≤ hi, got ({lo}, {hi})"
        )))
    }
}

/// A seeded perturbation of grid and rolling starts: each car's `s`, `n` and speed move by
/// uniform draws in `±s`, `±n`, `±speed` from the world's generator, so that the seed of a
/// reset changes where the cars start (a car that the lateral draw would put off the track
/// keeps its `n`; speeds stay ≥ 0). All zero (the default): no draws, the plain start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jitter {
    /// Half-range along s [m].
    pub s: f64,
    /// Half-range across the track [m].
    pub n: f64,
    /// Half-range of the start speed [m/s].
    pub speed: f64,
}

impl Jitter {
    /// Checks that every half-range is finite and ≥ 0 (s at most 50 m, n at most 5 m, the
    /// speed at most 20 m/s: a perturbation, not another start).
    pub fn validate(&self) -> Result<()> {
        for (what, v, hi) in [
            ("start_jitter.s", self.s, 50.0),
            ("start_jitter.n", self.n, 5.0),
            ("start_jitter.speed", self.speed, 20.0),
        ] {
            if !(v.is_finite() && (0.0..=hi).contains(&v)) {
                return Err(Error::invalid(format!(
                    "{what} = {v} must lie in [0, {hi}]"
                )));
            }
        }
        Ok(())
    }

    /// Whether it changes nothing.
    pub fn is_zero(&self) -> bool {
        self.s == 0.0 && self.n == 0.0 && self.speed == 0.0
    }

    /// Moves `placements` by draws from `rng` (three per car, in car order; none when zero).
    pub fn apply(&self, track: &Track, placements: &mut [Placement], rng: &mut ChaCha8Rng) {
        if self.is_zero() {
            return;
        }
        let mut draw = |h: f64| {
            let u: f64 = rng.random();
            (2.0 * u - 1.0) * h
        };
        for p in placements {
            let (ds, dn, dv) = (draw(self.s), draw(self.n), draw(self.speed));
            p.s = track.wrap_s(p.s + ds);
            if on_track(track, p.s, p.n + dn) {
                p.n += dn;
            }
            p.speed = (p.speed + dv).max(0.0);
        }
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

fn on_track(track: &Track, s: f64, n: f64) -> bool {
    n <= track.w_left(s) && n >= track.w_right(s)
}

/// The placements of `n` cars (arc lengths wrapped into `[0, L)`); errors name the car and the
/// field.
pub fn place(
    track: &Track,
    cfg: &StartConfig,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Placement>> {
    cfg.validate()?;
    let placements: Vec<Placement> = match cfg {
        StartConfig::Grid {
            first_s,
            spacing,
            stagger,
            speed,
        }
        | StartConfig::Rolling {
            first_s,
            spacing,
            stagger,
            speed,
        } => {
            if n > 1 && *spacing * (n - 1) as f64 >= track.length() {
                return Err(Error::invalid(format!(
                    "start: {n} cars spaced {spacing} m do not fit on a track of {} m",
                    track.length()
                )));
            }
            (0..n)
                .map(|k| Placement {
                    s: track.wrap_s(first_s - k as f64 * spacing),
                    n: if k % 2 == 0 { *stagger } else { -*stagger },
                    speed: *speed,
                })
                .collect()
        }
        StartConfig::Given(ps) => {
            if ps.len() != n {
                return Err(Error::invalid(format!(
                    "start.given has {} placements for {n} cars",
                    ps.len()
                )));
            }
            ps.iter()
                .map(|p| Placement {
                    s: track.wrap_s(p.s),
                    ..*p
                })
                .collect()
        }
        StartConfig::Sampled {
            s_range,
            n_range,
            speed_range,
            min_gap,
        } => {
            let length = track.length();
            if s_range.1 - s_range.0 > length {
                return Err(Error::invalid(format!(
                    "start.sampled.s_range ({}, {}) spans more than the track length {length} m",
                    s_range.0, s_range.1
                )));
            }
            let draw = |rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)| {
                let u: f64 = rng.random();
                lo + u * (hi - lo)
            };
            let mut out: Vec<Placement> = Vec::with_capacity(n);
            for k in 0..n {
                let mut placed = None;
                for _ in 0..SAMPLE_TRIES {
                    let s = track.wrap_s(draw(rng, *s_range));
                    let nn = draw(rng, *n_range);
                    let speed = draw(rng, *speed_range);
                    if !on_track(track, s, nn) {
                        continue;
                    }
                    let clear = out.iter().all(|q| {
                        let ds = (s - q.s).abs();
                        let ds = ds.min(length - ds);
                        let dn = nn - q.n;
                        (ds * ds + dn * dn).sqrt() >= *min_gap
                    });
                    if clear {
                        placed = Some(Placement { s, n: nn, speed });
                        break;
                    }
                }
                match placed {
                    Some(p) => out.push(p),
                    None => {
                        return Err(Error::invalid(format!(
                            "start.sampled: car {k}: no position on the track at least \
                             min_gap = {min_gap} m from the others after {SAMPLE_TRIES} tries"
                        )));
                    }
                }
            }
            out
        }
    };
    for (k, p) in placements.iter().enumerate() {
        if !on_track(track, p.s, p.n) {
            return Err(Error::invalid(format!(
                "start: car {k}: n = {} lies outside the track [{}, {}] m at s = {}",
                p.n,
                track.w_right(p.s),
                track.w_left(p.s),
                p.s
            )));
        }
    }
    Ok(placements)
}

/// Puts `car` at `p`, aligned with the track (heading 0, velocity along the tangent at
/// `p.speed`), resetting its dynamic state.
pub fn apply(car: &mut Car, p: &Placement, track: &Track) {
    let s = track.wrap_s(p.s);
    let st = match car {
        Car::PointMass(_) => CarState::PointMass(PointMassState::new(s, p.n, 0.0, p.speed)),
        Car::SingleTrack(c) => {
            let r_e = c.params().chassis.r_e;
            CarState::SingleTrack(SingleTrackState::rolling(s, p.n, p.speed, r_e))
        }
    };
    car.set_state(st).expect("state of the car's own model");
}
