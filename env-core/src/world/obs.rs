//! Observations written into caller-provided buffers.
//!
//! An [`ObsLayout`] fixes, once, which floats an observation holds and in which order; then
//! [`World::observe`] fills a `&mut [f32]` of [`ObsLayout::len`] floats for one car (and
//! [`World::observe_all`] for every car) without allocating. The ground truth a learner may train
//! against but must not observe (true θ, true utilisation, …) is written separately by
//! [`World::ground_truth`], in the order of [`GROUND_TRUTH_NAMES`].
//!
//! # Order of the observation
//!
//! 1. The ego block, [`EGO_NAMES`] (`ego.*`): Frenet pose and velocity, body-frame velocity,
//!    accelerations of the last step, distances to the edges, the track under the car and the
//!    θ the car's *belief* map gives at `(s, n)`.
//! 2. `lookahead` look-ahead points `k = 1..=K` at arc length `s + d_k` ahead of the car
//!    (`d_k = k·spacing` for [`Spacing::Distance`], `d_k = k·seconds·max(speed, min_speed)` for
//!    [`Spacing::Time`]), each with [`LOOKAHEAD_FIELDS`] (`look{k}.ds`, `.curvature`, `.banking`,
//!    `.left`, `.right`) followed by the belief θ at `n + offset` for every entry of
//!    `lateral_offsets` (`look{k}.theta@{offset:+}`, e.g. `look3.theta@-4`). `left` / `right`
//!    are the edges relative to the car's lateral offset (`w_left − n` ≥ 0 and `w_right − n` ≤ 0
//!    while the car is on the track).
//! 3. `opponents` opponent slots `j = 0..M`, nearest first by |wrapped Δs| (ties: lower car
//!    index), each with [`OPPONENT_FIELDS`] (`opp{j}.present`, `.ds`, `.dn`, `.dv`,
//!    `.dheading`). Only other cars within `opponent_range` metres of arc length (ahead or
//!    behind) count. An empty slot holds the sentinel `present = 0, ds = opponent_range,
//!    dn = dv = dheading = 0`.

use super::World;
use crate::error::{Error, Result};
use crate::gripmap::GripMap;

/// How the look-ahead points are spaced along the track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spacing {
    /// A fixed arc-length step [m] (> 0).
    Distance(f64),
    /// A fixed time step at the car's current speed: `d_k = k·seconds·max(speed, min_speed)`.
    Time {
        /// Time between points [s] (> 0).
        seconds: f64,
        /// Speed floor [m/s] (> 0), so a standing car still looks ahead.
        min_speed: f64,
    },
}

/// What an observation contains (see the [module docs](self) for the order).
#[derive(Debug, Clone, PartialEq)]
pub struct ObsConfig {
    /// Number of look-ahead points K (default 10, at most 10 000).
    pub lookahead: usize,
    /// Spacing of the look-ahead points (default 10 m).
    pub spacing: Spacing,
    /// Lateral offsets [m], relative to the car, at which the look-ahead reports belief θ
    /// (default `[-4, 0, 4]`; at most 64, each finite).
    pub lateral_offsets: Vec<f64>,
    /// Number of opponent slots (default 2, at most 1024).
    pub opponents: usize,
    /// Opponents farther than this in |wrapped Δs| are not observed [m] (default 100, > 0).
    pub opponent_range: f64,
}

impl Default for ObsConfig {
    fn default() -> Self {
        ObsConfig {
            lookahead: 10,
            spacing: Spacing::Distance(10.0),
            lateral_offsets: vec![-4.0, 0.0, 4.0],
            opponents: 2,
            opponent_range: 100.0,
        }
    }
}

impl ObsConfig {
    /// Checks every option; the message names it and its range.
    pub fn validate(&self) -> Result<()> {
        if self.lookahead > 10_000 {
            return Err(Error::invalid(format!(
                "obs.lookahead must be at most 10000, got {}",
                self.lookahead
            )));
        }
        match self.spacing {
            Spacing::Distance(d) => {
                if !(d.is_finite() && d > 0.0) {
                    return Err(Error::invalid(format!(
                        "obs.spacing distance must be finite and > 0 m, got {d}"
                    )));
                }
            }
            Spacing::Time { seconds, min_speed } => {
                if !(seconds.is_finite() && seconds > 0.0) {
                    return Err(Error::invalid(format!(
                        "obs.spacing seconds must be finite and > 0 s, got {seconds}"
                    )));
                }
                if !(min_speed.is_finite() && min_speed > 0.0) {
                    return Err(Error::invalid(format!(
                        "obs.spacing min_speed must be finite and > 0 m/s, got {min_speed}"
                    )));
                }
            }
        }
        if self.lateral_offsets.len() > 64 {
            return Err(Error::invalid(format!(
                "obs.lateral_offsets may hold at most 64 offsets, got {}",
                self.lateral_offsets.len()
            )));
        }
        if let Some(o) = self.lateral_offsets.iter().find(|o| !o.is_finite()) {
            return Err(Error::invalid(format!(
                "obs.lateral_offsets must be finite, got {o}"
            )));
        }
        if self.opponents > 1024 {
            return Err(Error::invalid(format!(
                "obs.opponents must be at most 1024, got {}",
                self.opponents
            )));
        }
        if !(self.opponent_range.is_finite() && self.opponent_range > 0.0) {
            return Err(Error::invalid(format!(
                "obs.opponent_range must be finite and > 0 m, got {}",
                self.opponent_range
            )));
        }
        Ok(())
    }
}

/// The ego block of an observation, in order. Velocities and positions come from the car's
/// current state; accelerations and the believed utilisation are those of the last step.
pub const EGO_NAMES: [&str; 23] = [
    "ego.progress",           // s / track length, in [0, 1)
    "ego.s",                  // arc length [m]
    "ego.n",                  // lateral offset, positive left [m]
    "ego.heading",            // body heading relative to the track tangent [rad]
    "ego.v_t",                // velocity along the tangent [m/s]
    "ego.v_n",                // velocity along the track normal, positive left [m/s]
    "ego.speed",              // speed [m/s]
    "ego.vx",                 // body-frame longitudinal velocity [m/s]
    "ego.vy",                 // body-frame lateral velocity, positive left [m/s]
    "ego.yaw_rate",           // [rad/s]
    "ego.beta",               // side slip atan2(vy, vx) [rad] (0 below 0.1 m/s)
    "ego.ax",                 // kinematic acceleration along the velocity [m/s²]
    "ego.ay",                 // kinematic acceleration normal to the velocity [m/s²]
    "ego.ax_tilde",           // apparent acceleration ã_x [m/s²]
    "ego.ay_tilde",           // apparent acceleration ã_y [m/s²]
    "ego.g_tilde",            // apparent normal acceleration g̃ [m/s²]
    "ego.dist_left",          // w_left(s) − n [m]
    "ego.dist_right",         // n − w_right(s) [m]
    "ego.curvature",          // Ω_z(s) [1/m]
    "ego.banking",            // φ(s) [rad]
    "ego.theta_belief",       // belief θ at (s, n)
    "ego.utilisation_belief", // utilisation the belief map predicts (last step)
    "ego.active",             // 1 while the car takes part, else 0
];

/// Fields of every look-ahead point before its belief-θ entries, in order: distance ahead [m],
/// curvature Ω_z [1/m], banking φ [rad], left edge `w_left − n` [m], right edge `w_right − n` [m].
pub const LOOKAHEAD_FIELDS: [&str; 5] = ["ds", "curvature", "banking", "left", "right"];

/// Fields of every opponent slot, in order: presence flag (1/0), wrapped arc-length distance
/// `s_opp − s_ego` in `[−L/2, L/2)` [m], `n_opp − n_ego` [m], `speed_opp − speed_ego` [m/s] and
/// the body heading difference wrapped into `[−π, π)` [rad].
pub const OPPONENT_FIELDS: [&str; 5] = ["present", "ds", "dn", "dv", "dheading"];

/// The ground truth of [`World::ground_truth`], in order: θ under the car from the last step
/// (mean over the contact points), the true θ at the car's `(s, n)` now, the believed θ at the
/// same point, their difference (belief − truth), the true and the believed utilisation of the
/// last step, and the flags sliding, spun and active (1/0).
pub const GROUND_TRUTH_NAMES: [&str; 9] = [
    "theta_true",
    "theta_true_center",
    "theta_belief_center",
    "theta_error",
    "utilisation_true",
    "utilisation_belief",
    "sliding",
    "spun",
    "active",
];

/// What a float of the observation is divided by in the normalised observation: a fixed
/// scale, or one of the track's or the layout's own lengths (see [`ObsLayout::scales`]). The
/// scales are typical magnitudes, so that the values of a car racing normally lie within ±1 and
/// rare ones (a spin's slip angle, a hairpin's curvature) within a few units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// A fixed scale in the field's own unit.
    Fixed(f64),
    /// The track's length [m].
    TrackLength,
    /// The track's largest half width [m] (lateral offsets).
    HalfWidth,
    /// Twice that, the widest track's width [m] (distances to the edges).
    Width,
    /// The look-ahead's reach, `lookahead × spacing` [m] (distance-spaced look-ahead; the time
    /// spacing's reach at 100 m/s).
    Reach,
    /// The opponent range [m].
    OpponentRange,
}

/// Speeds [m/s], accelerations [m/s²], angles [rad], rates [rad/s], curvatures [1/m] and
/// bankings [rad] are divided by these in the normalised observation.
pub mod scales {
    /// Speeds and velocity components [m/s].
    pub const SPEED: f64 = 100.0;
    /// Speed differences to an opponent [m/s].
    pub const SPEED_DIFFERENCE: f64 = 20.0;
    /// Accelerations [m/s²] (about 2 g).
    pub const ACCELERATION: f64 = 20.0;
    /// Curvature Ω_z [1/m] (a 50 m radius).
    pub const CURVATURE: f64 = 0.02;
    /// Banking φ [rad] (20°).
    pub const BANKING: f64 = 0.35;
    /// Headings, slip and heading differences [rad].
    pub const ANGLE: f64 = 1.0;
    /// Yaw rate [rad/s].
    pub const YAW_RATE: f64 = 1.0;
}

/// The [`Scale`] of every ego float, in [`EGO_NAMES`]' order.
pub const EGO_SCALES: [Scale; 23] = {
    use Scale::*;
    use scales::*;
    [
        Fixed(1.0),          // progress
        TrackLength,         // s
        HalfWidth,           // n
        Fixed(ANGLE),        // heading
        Fixed(SPEED),        // v_t
        Fixed(SPEED),        // v_n
        Fixed(SPEED),        // speed
        Fixed(SPEED),        // vx
        Fixed(SPEED),        // vy
        Fixed(YAW_RATE),     // yaw_rate
        Fixed(ANGLE),        // beta
        Fixed(ACCELERATION), // ax
        Fixed(ACCELERATION), // ay
        Fixed(ACCELERATION), // ax_tilde
        Fixed(ACCELERATION), // ay_tilde
        Fixed(ACCELERATION), // g_tilde
        Width,               // dist_left
        Width,               // dist_right
        Fixed(CURVATURE),    // curvature
        Fixed(BANKING),      // banking
        Fixed(1.0),          // theta_belief
        Fixed(1.0),          // utilisation_belief
        Fixed(1.0),          // active
    ]
};

/// The [`Scale`] of the look-ahead fields, in [`LOOKAHEAD_FIELDS`]' order (the belief θ
/// entries after them: 1).
pub const LOOKAHEAD_SCALES: [Scale; 5] = [
    Scale::Reach,
    Scale::Fixed(scales::CURVATURE),
    Scale::Fixed(scales::BANKING),
    Scale::Width,
    Scale::Width,
];

/// The [`Scale`] of the opponent fields, in [`OPPONENT_FIELDS`]' order.
pub const OPPONENT_SCALES: [Scale; 5] = [
    Scale::Fixed(1.0),
    Scale::OpponentRange,
    Scale::HalfWidth,
    Scale::Fixed(scales::SPEED_DIFFERENCE),
    Scale::Fixed(scales::ANGLE),
];

/// A validated observation layout: the configuration plus the offsets of its blocks.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsLayout {
    cfg: ObsConfig,
    look_stride: usize,
    look_start: usize,
    opp_start: usize,
    len: usize,
}

impl ObsLayout {
    /// The layout of `cfg` (validated, see [`ObsConfig::validate`]).
    pub fn new(cfg: ObsConfig) -> Result<ObsLayout> {
        cfg.validate()?;
        let look_stride = LOOKAHEAD_FIELDS.len() + cfg.lateral_offsets.len();
        let look_start = EGO_NAMES.len();
        let opp_start = look_start + cfg.lookahead * look_stride;
        let len = opp_start + cfg.opponents * OPPONENT_FIELDS.len();
        Ok(ObsLayout {
            cfg,
            look_stride,
            look_start,
            opp_start,
            len,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ObsConfig {
        &self.cfg
    }

    /// Number of floats of one car's observation.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: the ego block is never empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Index of the first look-ahead float.
    pub fn lookahead_start(&self) -> usize {
        self.look_start
    }

    /// Floats per look-ahead point.
    pub fn lookahead_stride(&self) -> usize {
        self.look_stride
    }

    /// Index of the first opponent float.
    pub fn opponents_start(&self) -> usize {
        self.opp_start
    }

    /// One name per float, in order (see the [module docs](self)).
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = EGO_NAMES.iter().map(|s| s.to_string()).collect();
        for k in 1..=self.cfg.lookahead {
            for f in LOOKAHEAD_FIELDS {
                v.push(format!("look{k}.{f}"));
            }
            for o in &self.cfg.lateral_offsets {
                v.push(format!("look{k}.theta@{o:+}"));
            }
        }
        for j in 0..self.cfg.opponents {
            for f in OPPONENT_FIELDS {
                v.push(format!("opp{j}.{f}"));
            }
        }
        v
    }

    /// The normalising scale of every float, in order ([`EGO_SCALES`], [`LOOKAHEAD_SCALES`]
    /// and 1 for the belief θ entries, [`OPPONENT_SCALES`]) on a track of `track_length` and
    /// largest half width `half_width` [m] (both > 0). Every scale is finite and > 0.
    pub fn scales(&self, track_length: f64, half_width: f64) -> Vec<f64> {
        let reach = match self.cfg.spacing {
            Spacing::Distance(d) => d,
            Spacing::Time { seconds, .. } => seconds * scales::SPEED,
        } * self.cfg.lookahead.max(1) as f64;
        let value = |s: Scale| match s {
            Scale::Fixed(x) => x,
            Scale::TrackLength => track_length,
            Scale::HalfWidth => half_width,
            Scale::Width => 2.0 * half_width,
            Scale::Reach => reach,
            Scale::OpponentRange => self.cfg.opponent_range,
        };
        let mut v: Vec<f64> = EGO_SCALES.iter().map(|&s| value(s)).collect();
        for _ in 0..self.cfg.lookahead {
            v.extend(LOOKAHEAD_SCALES.iter().map(|&s| value(s)));
            v.extend(self.cfg.lateral_offsets.iter().map(|_| 1.0));
        }
        for _ in 0..self.cfg.opponents {
            v.extend(OPPONENT_SCALES.iter().map(|&s| value(s)));
        }
        v
    }

    /// Index of the float called `name`, if any.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names().iter().position(|n| n == name)
    }
}

/// `a` wrapped into `[−π, π)`.
fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

impl World {
    fn map_of(&self, car: usize) -> &GripMap {
        self.slots[car].belief.as_deref().unwrap_or(&self.truth)
    }

    fn check_car(&self, car: usize) -> Result<()> {
        if car >= self.slots.len() {
            return Err(Error::invalid(format!(
                "car index {car} out of range (the world has {} cars)",
                self.slots.len()
            )));
        }
        Ok(())
    }

    /// Writes car `car`'s observation under `layout` into `out` (exactly [`ObsLayout::len`]
    /// floats; see the [module docs](self) for the order). Allocation-free.
    pub fn observe(&self, car: usize, layout: &ObsLayout, out: &mut [f32]) -> Result<()> {
        self.check_car(car)?;
        if out.len() != layout.len {
            return Err(Error::invalid(format!(
                "observe: buffer holds {} floats, the layout needs {}",
                out.len(),
                layout.len
            )));
        }
        self.observe_unchecked(car, layout, out);
        Ok(())
    }

    /// Writes every car's observation into `out` (`n_cars × layout.len()` floats, car-major).
    pub fn observe_all(&self, layout: &ObsLayout, out: &mut [f32]) -> Result<()> {
        let need = self.slots.len() * layout.len;
        if out.len() != need {
            return Err(Error::invalid(format!(
                "observe_all: buffer holds {} floats, {} cars × {} need {need}",
                out.len(),
                self.slots.len(),
                layout.len
            )));
        }
        for (car, chunk) in out.chunks_exact_mut(layout.len.max(1)).enumerate() {
            self.observe_unchecked(car, layout, chunk);
        }
        Ok(())
    }

    pub(crate) fn observe_unchecked(&self, car: usize, layout: &ObsLayout, out: &mut [f32]) {
        let cfg = &layout.cfg;
        let slot = &self.slots[car];
        let sig = slot.car.signals();
        let pose = slot.car.pose();
        let map = self.map_of(car);
        let track = &*self.track;
        let len = track.length();
        let (s, n) = (pose.s, pose.n);
        let speed = pose.v_t.hypot(pose.v_n);
        let (sh, ch) = pose.heading.sin_cos();
        let vx = pose.v_t * ch + pose.v_n * sh;
        let vy = -pose.v_t * sh + pose.v_n * ch;
        let beta = if speed > 0.1 { vy.atan2(vx) } else { 0.0 };
        let here = track.sample(s);
        let ego: [f64; EGO_NAMES.len()] = [
            s / len,
            s,
            n,
            pose.heading,
            pose.v_t,
            pose.v_n,
            speed,
            vx,
            vy,
            pose.yaw_rate,
            beta,
            sig.ax,
            sig.ay,
            sig.ax_tilde,
            sig.ay_tilde,
            sig.g_tilde,
            here.w_left - n,
            n - here.w_right,
            here.omega_z,
            here.phi,
            map.lookup(s, n),
            sig.utilisation_belief,
            f64::from(u8::from(slot.active)),
        ];
        for (o, v) in out.iter_mut().zip(ego) {
            *o = v as f32;
        }

        let step = match cfg.spacing {
            Spacing::Distance(d) => d,
            Spacing::Time { seconds, min_speed } => seconds * speed.max(min_speed),
        };
        let look = &mut out[layout.look_start..layout.opp_start];
        for (k, chunk) in look.chunks_exact_mut(layout.look_stride).enumerate() {
            let ds = (k + 1) as f64 * step;
            let sk = s + ds;
            let t = track.sample(sk);
            chunk[0] = ds as f32;
            chunk[1] = t.omega_z as f32;
            chunk[2] = t.phi as f32;
            chunk[3] = (t.w_left - n) as f32;
            chunk[4] = (t.w_right - n) as f32;
            for (c, off) in chunk[LOOKAHEAD_FIELDS.len()..]
                .iter_mut()
                .zip(&cfg.lateral_offsets)
            {
                *c = map.lookup(t.s, n + off) as f32;
            }
        }

        // Opponents: repeated selection of the next nearest (|Δs|, index) — O(M·N), no buffer.
        let opp = &mut out[layout.opp_start..];
        let half = 0.5 * len;
        let ds_of = |j: usize| {
            let d = self.slots[j].car.pose().s - s;
            (d + half).rem_euclid(len) - half
        };
        let mut prev: Option<(f64, usize)> = None;
        for chunk in opp.chunks_exact_mut(OPPONENT_FIELDS.len()) {
            let mut best: Option<(f64, usize, f64)> = None;
            for j in 0..self.slots.len() {
                if j == car {
                    continue;
                }
                let d = ds_of(j);
                let key = (d.abs(), j);
                if key.0 > cfg.opponent_range {
                    continue;
                }
                if let Some(p) = prev
                    && !(key.0 > p.0 || (key.0 == p.0 && key.1 > p.1))
                {
                    continue;
                }
                if best.is_none_or(|b| key.0 < b.0 || (key.0 == b.0 && key.1 < b.1)) {
                    best = Some((key.0, j, d));
                }
            }
            match best {
                Some((a, j, d)) => {
                    let p = self.slots[j].car.pose();
                    chunk[0] = 1.0;
                    chunk[1] = d as f32;
                    chunk[2] = (p.n - n) as f32;
                    chunk[3] = (p.v_t.hypot(p.v_n) - speed) as f32;
                    chunk[4] = wrap_angle(p.heading - pose.heading) as f32;
                    prev = Some((a, j));
                }
                None => {
                    chunk[0] = 0.0;
                    chunk[1] = cfg.opponent_range as f32;
                    chunk[2] = 0.0;
                    chunk[3] = 0.0;
                    chunk[4] = 0.0;
                    prev = Some((f64::INFINITY, usize::MAX));
                }
            }
        }
    }

    /// Writes car `car`'s ground truth into `out` (exactly [`GROUND_TRUTH_NAMES`]`.len()`
    /// floats, in that order). Allocation-free.
    pub fn ground_truth(&self, car: usize, out: &mut [f32]) -> Result<()> {
        self.check_car(car)?;
        if out.len() != GROUND_TRUTH_NAMES.len() {
            return Err(Error::invalid(format!(
                "ground_truth: buffer holds {} floats, needs {}",
                out.len(),
                GROUND_TRUTH_NAMES.len()
            )));
        }
        self.ground_truth_unchecked(car, out);
        Ok(())
    }

    /// Writes every car's ground truth into `out` (`n_cars × GROUND_TRUTH_NAMES.len()`).
    pub fn ground_truth_all(&self, out: &mut [f32]) -> Result<()> {
        let m = GROUND_TRUTH_NAMES.len();
        if out.len() != self.slots.len() * m {
            return Err(Error::invalid(format!(
                "ground_truth_all: buffer holds {} floats, {} cars × {m} need {}",
                out.len(),
                self.slots.len(),
                self.slots.len() * m
            )));
        }
        for (car, chunk) in out.chunks_exact_mut(m).enumerate() {
            self.ground_truth_unchecked(car, chunk);
        }
        Ok(())
    }

    pub(crate) fn ground_truth_unchecked(&self, car: usize, out: &mut [f32]) {
        let slot = &self.slots[car];
        let sig = slot.car.signals();
        let pose = slot.car.pose();
        let t = self.truth.lookup(pose.s, pose.n);
        let b = self.map_of(car).lookup(pose.s, pose.n);
        let flag = |x: bool| f64::from(u8::from(x));
        let v: [f64; GROUND_TRUTH_NAMES.len()] = [
            sig.theta_true,
            t,
            b,
            b - t,
            sig.utilisation_true,
            sig.utilisation_belief,
            flag(sig.sliding),
            flag(sig.spun),
            flag(slot.active),
        ];
        for (o, x) in out.iter_mut().zip(v) {
            *o = x as f32;
        }
    }
}
