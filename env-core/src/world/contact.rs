//! Contact: car–car collisions on oriented footprints and leaving the track.
//!
//! # Geometry
//!
//! A car's footprint is a rectangle of the car's `total_length × total_width`, centred at its
//! `(s, n)` and turned by its body heading relative to the track tangent. Its corners are built
//! in 3D in the road plane at the car: `p = x(s, n) ± L/2·f ± W/2·l` with the body axes
//! `f = cos ψ·t + sin ψ·n̂` and `l = −sin ψ·t + cos ψ·n̂` of the road frame at `s`.
//!
//! For a pair of cars the two footprints are projected onto the road plane at the pair's
//! midpoint (`s` halfway along the wrapped difference, `n` the mean): 2D coordinates along the
//! tangent `t₀` and the normal `n̂₀` there, relative to `x(s_mid, n_mid)`. The projection uses the
//! exact world positions, so banked and pitched 3D ribbons and the lap seam (`to_world` is
//! periodic in `s`) need no special care; the only approximation is the flatness of the road
//! over one pair (a few metres).
//!
//! The separating-axis test on the two rectangles (their four edge normals) gives either a gap
//! or the minimum-translation vector: the contact normal (from the first car to the second) and
//! the penetration depth. Footprints that exactly touch do not overlap.
//!
//! For leaving the track the footprint corners are mapped back to Frenet coordinates
//! ([`Track::to_frenet_near`]) and compared with the edges at their own arc length.
//!
//! # Responses
//!
//! * [`CollisionResponse::EndBoth`]: both cars stop taking part (inactive, frozen in place).
//! * [`CollisionResponse::Momentum`]: an impulse along the contact normal between the two
//!   road-plane velocities (masses of the cars, coefficient of restitution), and a positional
//!   separation of the depth split by mass (the lighter car moves more). Both go through
//!   [`Car::set_motion`], so headings and yaw rates are kept. No friction impulse.
//!
//! A Collision event is reported to each car of a pair when a contact starts (not while it
//! persists), with the closing speed along the normal before the response (positive when the
//! cars approach). Only active cars collide; inactive cars are not obstacles.
//!
//! Leaving the track is reported as `OffTrack { left }` when a footprint corner first crosses an
//! edge, at that corner's `(s, n)`, and `BackOnTrack` when all corners are back between the
//! edges. [`OffTrackResponse::Wall`] keeps the car inside (see there); with
//! [`OffTrackResponse::Runoff`] the car may leave.
//!
//! `resolve` allocates nothing once the buffers in [`ContactState`] exist; pairs are tested in
//! O(N²) behind a cheap broad phase on the wrapped arc-length distance.

use super::{Car, Event, EventKind, Pose, World};
use crate::error::{Error, Result};
use crate::track::Track;

/// What happens when two footprints overlap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CollisionResponse {
    /// Both cars become inactive (their episodes end); a Collision event for each.
    EndBoth,
    /// An impulse along the contact normal plus a positional separation.
    Momentum {
        /// Coefficient of restitution along the normal, in [0, 1] (0: the cars move on
        /// together, 1: elastic).
        restitution: f64,
    },
}

impl Default for CollisionResponse {
    fn default() -> Self {
        CollisionResponse::Momentum { restitution: 0.3 }
    }
}

/// What happens when a footprint crosses a track edge.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum OffTrackResponse {
    /// A wall at the edge: the car is pushed back laterally until its footprint touches the edge,
    /// and the lateral velocity component towards the wall is reflected with `restitution`.
    /// The OffTrack event marks the hit; BackOnTrack follows when the footprint is clear again.
    Wall {
        /// Coefficient of restitution of the lateral velocity, in [0, 1].
        restitution: f64,
    },
    /// Run-off area: the car may leave the track; only the events are reported.
    #[default]
    Runoff,
}

/// Options of contact handling.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactConfig {
    /// Car–car response (default: momentum exchange with restitution 0.3).
    pub response: CollisionResponse,
    /// Track-edge response (default: run-off).
    pub offtrack: OffTrackResponse,
    /// Deactivate a car when its footprint crosses an edge (default false).
    pub end_on_offtrack: bool,
    /// Extra distance of the broad phase [m] (default 1): pairs farther apart along the track
    /// than the sum of their half-diagonals plus this are not tested.
    pub margin: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            response: CollisionResponse::default(),
            offtrack: OffTrackResponse::default(),
            end_on_offtrack: false,
            margin: 1.0,
        }
    }
}

impl ContactConfig {
    /// Checks the options: restitutions in [0, 1], a finite margin ≥ 0.
    pub fn validate(&self) -> Result<()> {
        let unit = |name: &str, e: f64| {
            if (0.0..=1.0).contains(&e) {
                Ok(())
            } else {
                Err(Error::invalid(format!(
                    "{name} must lie in [0, 1], got {e}"
                )))
            }
        };
        if let CollisionResponse::Momentum { restitution } = self.response {
            unit("contact.response.restitution", restitution)?;
        }
        if let OffTrackResponse::Wall { restitution } = self.offtrack {
            unit("contact.offtrack.restitution", restitution)?;
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(Error::invalid(format!(
                "contact.margin must be finite and ≥ 0 m, got {}",
                self.margin
            )));
        }
        Ok(())
    }
}

/// Where a car's footprint is relative to the edges.
const ON: u8 = 0;
const OFF_LEFT: u8 = 1;
const OFF_RIGHT: u8 = 2;

/// A corner counts as outside when it is more than this beyond an edge [m].
const EDGE_TOL: f64 = 1e-6;

/// Per-car contact bookkeeping: which pairs touch, which cars are off the track, and the reused
/// buffers of `resolve`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactState {
    n: usize,
    /// `pair[i * n + j]` (i < j): the footprints of i and j overlapped after the last step.
    pair: Vec<bool>,
    /// Per car: ON, OFF_LEFT or OFF_RIGHT after the last step.
    edge: Vec<u8>,
    /// Per car: the footprint geometry of the current step.
    geo: Vec<Geo>,
}

impl ContactState {
    /// Bookkeeping for `n` cars.
    pub fn new(n: usize) -> Self {
        ContactState {
            n,
            pair: vec![false; n * n],
            edge: vec![ON; n],
            geo: Vec::with_capacity(n),
        }
    }

    /// Whether the footprints of cars `i` and `j` overlapped after the last step.
    pub fn in_contact(&self, i: usize, j: usize) -> bool {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        a != b && b < self.n && self.pair[a * self.n + b]
    }

    /// Whether car `i`'s footprint was outside an edge after the last step.
    pub fn off_track(&self, i: usize) -> bool {
        self.edge.get(i).is_some_and(|&e| e != ON)
    }
}

/// The result of an overlap test: contact normal and depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Unit normal of the minimum translation, pointing from the first rectangle to the second.
    pub normal: [f64; 2],
    /// Penetration depth along `normal` [m] (> 0).
    pub depth: f64,
}

/// The corners of a rectangle of `length × width` centred at `centre` with its length along
/// `heading` [rad], counter-clockwise from the front-left one.
pub fn rect_corners(centre: [f64; 2], heading: f64, length: f64, width: f64) -> [[f64; 2]; 4] {
    let (sh, ch) = heading.sin_cos();
    let (a, b) = (0.5 * length, 0.5 * width);
    let f = [a * ch, a * sh];
    let l = [-b * sh, b * ch];
    let c = centre;
    [
        [c[0] + f[0] + l[0], c[1] + f[1] + l[1]],
        [c[0] - f[0] + l[0], c[1] - f[1] + l[1]],
        [c[0] - f[0] - l[0], c[1] - f[1] - l[1]],
        [c[0] + f[0] - l[0], c[1] + f[1] - l[1]],
    ]
}

fn project(r: &[[f64; 2]; 4], ax: [f64; 2]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in r {
        let d = p[0] * ax[0] + p[1] * ax[1];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    (lo, hi)
}

/// Separating-axis test of two rectangles (corners in order around each, as from
/// [`rect_corners`]). `None` when an axis separates them or they only touch; otherwise the
/// minimum-translation vector as a [`Contact`] whose normal points from `a` to `b`.
pub fn overlap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> Option<Contact> {
    let mut best: Option<Contact> = None;
    let ca = centroid(a);
    let cb = centroid(b);
    for r in [a, b] {
        for k in 0..2 {
            let e = [r[k + 1][0] - r[k][0], r[k + 1][1] - r[k][1]];
            let len = (e[0] * e[0] + e[1] * e[1]).sqrt();
            if len <= 0.0 {
                continue;
            }
            let ax = [-e[1] / len, e[0] / len];
            let (alo, ahi) = project(a, ax);
            let (blo, bhi) = project(b, ax);
            let depth = ahi.min(bhi) - alo.max(blo);
            if depth <= 0.0 {
                return None;
            }
            if best.is_none_or(|c| depth < c.depth) {
                let toward = (cb[0] - ca[0]) * ax[0] + (cb[1] - ca[1]) * ax[1];
                let normal = if toward < 0.0 { [-ax[0], -ax[1]] } else { ax };
                best = Some(Contact { normal, depth });
            }
        }
    }
    best
}

fn centroid(r: &[[f64; 2]; 4]) -> [f64; 2] {
    [
        0.25 * (r[0][0] + r[1][0] + r[2][0] + r[3][0]),
        0.25 * (r[0][1] + r[1][1] + r[2][1] + r[3][1]),
    ]
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn axpy(y: [f64; 3], a: f64, x: [f64; 3]) -> [f64; 3] {
    [y[0] + a * x[0], y[1] + a * x[1], y[2] + a * x[2]]
}

/// The world corners of a footprint of `length × width` at `pose` (its `s`, `n` and `heading`),
/// in the road plane at the car, counter-clockwise seen from above the road from the
/// front-left one.
pub fn footprint_corners(track: &Track, pose: &Pose, length: f64, width: f64) -> [[f64; 3]; 4] {
    let (p, [t, nh, _]) = track.point_frame(pose.s);
    let c = axpy(p, pose.n, nh);
    let (sh, ch) = pose.heading.sin_cos();
    let (a, b) = (0.5 * length, 0.5 * width);
    let f = [
        ch * t[0] + sh * nh[0],
        ch * t[1] + sh * nh[1],
        ch * t[2] + sh * nh[2],
    ];
    let l = [
        -sh * t[0] + ch * nh[0],
        -sh * t[1] + ch * nh[1],
        -sh * t[2] + ch * nh[2],
    ];
    let corner = |u: f64, v: f64| axpy(axpy(c, u * a, f), v * b, l);
    [
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
    ]
}

/// The footprint corners of [`footprint_corners`] in Frenet coordinates `(s, n)`.
pub fn footprint_frenet(track: &Track, pose: &Pose, length: f64, width: f64) -> [[f64; 2]; 4] {
    let w = footprint_corners(track, pose, length, width);
    w.map(|p| {
        let f = track.to_frenet_near(p, pose.s);
        [f.s, f.n]
    })
}

/// Signed wrapped difference `s_b − s_a` in `[−L/2, L/2)`.
fn wrapped_ds(track: &Track, s_a: f64, s_b: f64) -> f64 {
    let l = track.length();
    (s_b - s_a + 0.5 * l).rem_euclid(l) - 0.5 * l
}

/// The road plane of a pair: origin and in-plane axes (t₀, n̂₀).
#[derive(Debug, Clone, Copy)]
struct Plane {
    o: [f64; 3],
    t: [f64; 3],
    n: [f64; 3],
}

impl Plane {
    fn at_pair(track: &Track, a: (f64, f64), b: (f64, f64)) -> Plane {
        let s_mid = track.wrap_s(a.0 + 0.5 * wrapped_ds(track, a.0, b.0));
        let n_mid = 0.5 * (a.1 + b.1);
        let (p, [t, nh, _]) = track.point_frame(s_mid);
        Plane {
            o: axpy(p, n_mid, nh),
            t,
            n: nh,
        }
    }

    fn project(self, p: [f64; 3]) -> [f64; 2] {
        let d = [p[0] - self.o[0], p[1] - self.o[1], p[2] - self.o[2]];
        [dot(d, self.t), dot(d, self.n)]
    }

    fn vec_3d(self, v: [f64; 2]) -> [f64; 3] {
        axpy(
            [v[0] * self.t[0], v[0] * self.t[1], v[0] * self.t[2]],
            v[1],
            self.n,
        )
    }
}

/// The two footprints `a` and `b` (pose, length and width each) projected onto the road plane at
/// the pair's midpoint (2D coordinates along t₀ and n̂₀ there), ready for [`overlap`].
pub fn pair_footprints(
    track: &Track,
    a: (&Pose, f64, f64),
    b: (&Pose, f64, f64),
) -> ([[f64; 2]; 4], [[f64; 2]; 4]) {
    let plane = Plane::at_pair(track, (a.0.s, a.0.n), (b.0.s, b.0.n));
    let ca = footprint_corners(track, a.0, a.1, a.2).map(|p| plane.project(p));
    let cb = footprint_corners(track, b.0, b.1, b.2).map(|p| plane.project(p));
    (ca, cb)
}

/// A car's geometry for one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Geo {
    pose: Pose,
    length: f64,
    width: f64,
    mass: f64,
    /// Half-diagonal of the footprint [m].
    reach: f64,
}

impl Geo {
    fn of(car: &Car) -> Geo {
        let (length, width) = car.footprint();
        Geo {
            pose: car.pose(),
            length,
            width,
            mass: car.mass(),
            reach: 0.5 * length.hypot(width),
        }
    }
}

/// Moves car `car` by the road-plane displacement `dp` and changes its road-plane velocity by
/// `dv` (both 3D vectors in the plane of the pair).
fn shift(track: &Track, car: &mut Car, pose: &Pose, dp: [f64; 3], dv: [f64; 3]) {
    let (p, [t, nh, _]) = track.point_frame(pose.s);
    let c = axpy(axpy(p, pose.n, nh), 1.0, dp);
    let f = track.to_frenet_near(c, pose.s);
    let v_t = pose.v_t + dot(dv, t);
    let v_n = pose.v_n + dot(dv, nh);
    car.set_motion(f.s, f.n, v_t, v_n);
}

impl World {
    /// Car `i`, mutably: to place cars (e.g. with [`Car::set_motion`]) for scenarios and tests.
    /// Contact and race bookkeeping see the new state from the next step on.
    pub fn car_mut(&mut self, i: usize) -> &mut Car {
        &mut self.slots[i].car
    }

    /// Whether the footprints of cars `i` and `j` overlapped after the last step.
    pub fn in_contact(&self, i: usize, j: usize) -> bool {
        self.contact.in_contact(i, j)
    }

    /// Whether car `i`'s footprint was outside a track edge after the last step.
    pub fn off_track(&self, i: usize) -> bool {
        self.contact.off_track(i)
    }
}

/// Detects and resolves contact after all cars stepped; pushes events at time `t`.
pub(crate) fn resolve(world: &mut World, t: f64) {
    let World {
        track,
        cfg,
        slots,
        events,
        contact: st,
        ..
    } = world;
    let track: &Track = track;
    let cc = &cfg.contact;
    let n = slots.len();
    if st.n != n {
        *st = ContactState::new(n);
    }
    st.geo.clear();
    st.geo.extend(slots.iter().map(|s| Geo::of(&s.car)));

    // Car–car contact, pairs in index order (deterministic, sequential resolution).
    for i in 0..n {
        for j in i + 1..n {
            let key = i * n + j;
            if !(slots[i].active && slots[j].active) {
                st.pair[key] = false;
                continue;
            }
            let (ga, gb) = (st.geo[i], st.geo[j]);
            let (pa, pb) = (&ga.pose, &gb.pose);
            // Broad phase: the wrapped distance along the reference line, shortened on the
            // inside of a bend (where a metre of s is less than a metre of road).
            let ds = wrapped_ds(track, pa.s, pb.s).abs();
            let kappa = track.sample(pa.s).omega_z.abs();
            let shrink = (1.0 - pa.n.abs().max(pb.n.abs()) * kappa).max(0.0);
            let reach = ga.reach + gb.reach + cc.margin;
            if ds * shrink > reach || (pa.n - pb.n).abs() > reach {
                st.pair[key] = false;
                continue;
            }
            let plane = Plane::at_pair(track, (pa.s, pa.n), (pb.s, pb.n));
            let ra = footprint_corners(track, pa, ga.length, ga.width).map(|p| plane.project(p));
            let rb = footprint_corners(track, pb, gb.length, gb.width).map(|p| plane.project(p));
            let Some(c) = overlap(&ra, &rb) else {
                st.pair[key] = false;
                continue;
            };
            let started = !st.pair[key];
            st.pair[key] = true;
            let nrm = plane.vec_3d(c.normal);
            let vel = |p: &Pose| {
                let [tt, nh, _] = track.frame(p.s);
                axpy([p.v_t * tt[0], p.v_t * tt[1], p.v_t * tt[2]], p.v_n, nh)
            };
            let closing = dot(vel(pa), nrm) - dot(vel(pb), nrm);
            if started {
                for (me, other, p) in [(i, j, pa), (j, i, pb)] {
                    events.push(Event {
                        t,
                        car: me,
                        s: p.s,
                        n: p.n,
                        kind: EventKind::Collision {
                            other,
                            closing_speed: closing,
                        },
                    });
                }
            }
            match cc.response {
                CollisionResponse::EndBoth => {
                    slots[i].active = false;
                    slots[j].active = false;
                }
                CollisionResponse::Momentum { restitution } => {
                    let (ma, mb) = (ga.mass, gb.mass);
                    let imp = if closing > 0.0 {
                        (1.0 + restitution) * closing / (1.0 / ma + 1.0 / mb)
                    } else {
                        0.0
                    };
                    let wa = mb / (ma + mb);
                    let wb = ma / (ma + mb);
                    let scale = |k: f64| [k * nrm[0], k * nrm[1], k * nrm[2]];
                    shift(
                        track,
                        &mut slots[i].car,
                        pa,
                        scale(-c.depth * wa),
                        scale(-imp / ma),
                    );
                    shift(
                        track,
                        &mut slots[j].car,
                        pb,
                        scale(c.depth * wb),
                        scale(imp / mb),
                    );
                    st.geo[i] = Geo::of(&slots[i].car);
                    st.geo[j] = Geo::of(&slots[j].car);
                }
            }
        }
    }

    // Leaving the track.
    for (i, slot) in slots.iter_mut().enumerate() {
        if !slot.active {
            continue;
        }
        let g = Geo::of(&slot.car);
        let (state, place) = edge_excess(track, &g);
        let mut now = if state.0 > EDGE_TOL {
            OFF_LEFT
        } else if state.1 > EDGE_TOL {
            OFF_RIGHT
        } else {
            ON
        };
        if now != ON
            && let OffTrackResponse::Wall { restitution } = cc.offtrack
        {
            let mut pose = g.pose;
            if now == OFF_LEFT && pose.v_n > 0.0 || now == OFF_RIGHT && pose.v_n < 0.0 {
                pose.v_n *= -restitution;
            }
            let mut ex = state;
            // The corners move almost one-to-one with the centre; a few passes close the rest.
            for _ in 0..4 {
                if ex.0 > EDGE_TOL {
                    pose.n -= ex.0;
                } else if ex.1 > EDGE_TOL {
                    pose.n += ex.1;
                } else {
                    break;
                }
                ex = edge_excess(track, &Geo { pose, ..g }).0;
            }
            slot.car.set_motion(pose.s, pose.n, pose.v_t, pose.v_n);
        }
        let was = st.edge[i];
        if was == ON && now != ON {
            events.push(Event {
                t,
                car: i,
                s: place[0],
                n: place[1],
                kind: EventKind::OffTrack {
                    left: now == OFF_LEFT,
                },
            });
            if cc.end_on_offtrack {
                slot.active = false;
            }
        } else if was != ON && now == ON {
            let p = g.pose;
            events.push(Event {
                t,
                car: i,
                s: p.s,
                n: p.n,
                kind: EventKind::BackOnTrack,
            });
        } else if was != ON && now != ON {
            // Still off: keep the side it left by.
            now = was;
        }
        st.edge[i] = now;
    }
}

/// Beyond this distance past an edge plus its reach [m], a footprint counts as wholly outside
/// without projecting its corners (see [`edge_excess`]).
const FAR_OFF: f64 = 1.0;

/// How far the footprint's corners reach beyond the left and right edges [m] (≤ 0 when inside),
/// and the `(s, n)` of the corner farthest out.
///
/// A car whose centre is more than its reach plus [`FAR_OFF`] beyond an edge has every corner
/// beyond it too: then the excess is the centre's plus the reach (the farthest a corner can be),
/// without projecting the corners (far from the ribbon that projection searches every segment).
fn edge_excess(track: &Track, g: &Geo) -> ((f64, f64), [f64; 2]) {
    let (s, n) = (g.pose.s, g.pose.n);
    let (cl, cr) = (n - track.w_left(s), track.w_right(s) - n);
    if cl.max(cr) > g.reach + FAR_OFF {
        return ((cl + g.reach, cr + g.reach), [s, n]);
    }
    let corners = footprint_frenet(track, &g.pose, g.length, g.width);
    let mut left = f64::NEG_INFINITY;
    let mut right = f64::NEG_INFINITY;
    let mut place = [g.pose.s, g.pose.n];
    let mut worst = f64::NEG_INFINITY;
    for c in corners {
        let el = c[1] - track.w_left(c[0]);
        let er = track.w_right(c[0]) - c[1];
        left = left.max(el);
        right = right.max(er);
        if el.max(er) > worst {
            worst = el.max(er);
            place = c;
        }
    }
    ((left, right), place)
}
