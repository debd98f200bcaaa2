//! A 2D range sensor (lidar): the distances along a fan of beams to the first track edge or car,
//! as in the laser-scan simulator of f1tenth_gym (its 1080-beam, 270° scan of the car's
//! surroundings; O'Kelly et al., "F1TENTH: An Open-source Evaluation Environment for Continuous
//! Control and Reinforcement Learning", NeurIPS 2019 competition track).
//!
//! # The 3D simplification
//!
//! Our tracks are 3D ribbons; the lidar is 2D. Its beams lie in the horizontal (x, y) plane
//! through the sensor, and the track's left and right edges are projected onto that plane:
//! the edge point of node i is [`Track::to_world`]`(s_i, w_left(s_i))` (resp. `w_right`) with
//! its height dropped, and an edge is the closed polyline through these points. The edges act
//! as walls of unlimited height, whatever the pitch and banking: a beam never leaves the road
//! over a crest or into a dip, and on a track that crosses itself on a bridge both levels' edges
//! are walls. Cars are rectangles in the same plane ([`Obstacle`]).
//!
//! # Beams
//!
//! Beam `k` (0-based, of `B = beams`) points at `heading + β_k`, counter-clockwise positive
//! (beam 0 is the rightmost one):
//!
//! - `B = 1`: `β_0 = 0`, straight ahead;
//! - `fov < 2π`: `β_k = −fov/2 + k·fov/(B − 1)`, the first and the last beam on the edges of the
//!   field of view;
//! - `fov = 2π` (within [`FULL_CIRCLE_TOL`]): `β_k = −fov/2 + k·fov/B`, so that the first beam
//!   (straight back) and the last one do not coincide; for an even `B`, beam `B/2` points
//!   straight ahead.
//!
//! A beam reads the distance from the sensor to its first hit among both edges of the whole
//! track and the cars given, or `range` when nothing lies within `range`.
//!
//! The edges are simplified (Ramer–Douglas–Peucker): of the polyline through the nodes, only
//! the vertices needed to keep every point of it within [`EDGE_TOLERANCE`] (1 cm) of the
//! sensor's edge, with segments of at most 8 m (a straight of the oval is then a few segments,
//! not one per metre of node spacing). `Lidar::with_edge_tolerance(track, cfg, 0.0)` keeps
//! every node.
//!
//! # Algorithm
//!
//! A ray–segment intersection per beam and segment (the textbook one: for a segment `q + u·e`,
//! `u ∈ [0, 1]`, and a beam `t·d`, `t ≥ 0`, from the sensor, `t = (q × e)/(d × e)` and
//! `u = (q × d)/(d × e)`), but only for the pairs that can hit:
//!
//! - [`Lidar::new`] projects the edges, stores the beams' unit directions relative to the
//!   heading, builds a uniform grid over the edges' bounding box whose cells list, as runs of
//!   consecutive segment ids, every edge segment within `range` of any point of the cell (so
//!   that a road course that folds back is seen whole), and a bounding circle per chunk of 16
//!   consecutive segments;
//! - [`Lidar::scan`] looks up the sensor's cell, drops the chunks whose circle is out of range
//!   or out of the field of view (most of the edges behind the car), moves the remaining
//!   segments' vertices into the car's frame in vectorised blocks with a polynomial arctangent
//!   per vertex (its error bound [`ATAN_MAX_ERR`] widens each interval below), skips the
//!   segments beyond `range`, and tests each other segment and each car side only against the
//!   contiguous range of beams between its two ends' directions, 8 beams at a time in a
//!   branch-free kernel that the compiler vectorises (AVX-512 or AVX2 when the CPU has them,
//!   chosen at run time). Each beam keeps the minimum. The arctangent is evaluated once per
//!   vertex, never per beam.
//!
//! Every beam–segment pair that is tested uses the same arithmetic as the exhaustive scan over
//! every pair, and every pair that can hit is tested, so the result is bit-identical to it
//! (property-tested), whatever the vector unit. A scan allocates nothing; [`Lidar`] is immutable
//! during scans (`Send + Sync`), so one sensor serves every car and thread. Timings: `cargo
//! bench -p griprace-env-core --bench core -- lidar`.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::track::Track;

/// The largest number of beams [`LidarConfig::validate`] accepts.
pub const MAX_BEAMS: usize = 4096;
/// The largest range [`LidarConfig::validate`] accepts [m].
pub const MAX_RANGE_M: f64 = 1000.0;
/// A field of view at least `2π − FULL_CIRCLE_TOL` is a full circle (the beams spaced by
/// `fov/B`, see the [module docs](self)) [rad].
pub const FULL_CIRCLE_TOL: f64 = 1e-9;
/// The bound on the error of the arctangent with which a scan finds each segment's beams [rad]
/// (the polynomial's error is below 1.2e-5 rad; a unit test checks it). Beam intervals are
/// widened by it, so it costs no accuracy.
pub const ATAN_MAX_ERR: f64 = 2e-5;

/// The sensor's options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LidarConfig {
    /// Number of beams, in `1..=4096` (default 1080).
    pub beams: usize,
    /// Field of view centred on the heading [rad], in `(0, 2π]` (default 3π/2, 270°).
    pub fov: f64,
    /// Largest distance reported [m], in `(0, 1000]` (default 100).
    pub range: f64,
}

impl Default for LidarConfig {
    fn default() -> Self {
        LidarConfig {
            beams: 1080,
            fov: 1.5 * PI,
            range: 100.0,
        }
    }
}

impl LidarConfig {
    /// Checks every field; the message names the field (`lidar.beams`, `lidar.fov`,
    /// `lidar.range`) and the expected range.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_BEAMS).contains(&self.beams) {
            return Err(Error::invalid(format!(
                "lidar.beams must be in 1..={MAX_BEAMS}, got {}",
                self.beams
            )));
        }
        if !(self.fov.is_finite() && self.fov > 0.0 && self.fov <= TAU) {
            return Err(Error::invalid(format!(
                "lidar.fov must be finite and in (0, 2π] rad, got {}",
                self.fov
            )));
        }
        if !(self.range.is_finite() && self.range > 0.0 && self.range <= MAX_RANGE_M) {
            return Err(Error::invalid(format!(
                "lidar.range must be finite and in (0, {MAX_RANGE_M}] m, got {}",
                self.range
            )));
        }
        Ok(())
    }

    /// Whether the field of view is a full circle (see [`FULL_CIRCLE_TOL`]).
    pub fn is_full_circle(&self) -> bool {
        self.fov >= TAU - FULL_CIRCLE_TOL
    }

    /// The angle of beam 0 relative to the heading and the spacing of the beams [rad] (see the
    /// [module docs](self); for one beam the spacing is 0).
    pub fn first_and_spacing(&self) -> (f64, f64) {
        if self.beams <= 1 {
            (0.0, 0.0)
        } else if self.is_full_circle() {
            (-0.5 * self.fov, self.fov / self.beams as f64)
        } else {
            (-0.5 * self.fov, self.fov / (self.beams - 1) as f64)
        }
    }

    /// The angle of beam `k` relative to the heading, counter-clockwise positive [rad].
    pub fn beam_angle(&self, k: usize) -> f64 {
        let (first, spacing) = self.first_and_spacing();
        first + k as f64 * spacing
    }
}

/// A car's rectangular footprint in the horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Obstacle {
    /// Centre x [m].
    pub x: f64,
    /// Centre y [m].
    pub y: f64,
    /// Heading, counter-clockwise from +x [rad].
    pub yaw: f64,
    /// Length along the heading [m] (≥ 0).
    pub length: f64,
    /// Width across the heading [m] (≥ 0).
    pub width: f64,
}

impl Obstacle {
    /// The four corners, in order around the rectangle (front left, rear left, rear right,
    /// front right).
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.yaw.sin_cos();
        let (hl, hw) = (0.5 * self.length, 0.5 * self.width);
        let (lx, ly) = (hl * c, hl * s);
        let (wx, wy) = (-hw * s, hw * c);
        [
            [self.x + lx + wx, self.y + ly + wy],
            [self.x - lx + wx, self.y - ly + wy],
            [self.x - lx - wx, self.y - ly - wy],
            [self.x + lx - wx, self.y + ly - wy],
        ]
    }
}

/// The vector unit a scan runs on (chosen once in [`Lidar::new`]; every kind gives bit-identical
/// results).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Simd {
    #[cfg(target_arch = "x86_64")]
    Avx512,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    Baseline,
}

impl Simd {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx2")
            {
                return Simd::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Simd::Avx2;
            }
        }
        Simd::Baseline
    }
}

/// The default tolerance of the edges' simplification [m]: every point of a track edge's
/// polyline through the nodes is within it of the sensor's edge (see the [module docs](self)).
pub const EDGE_TOLERANCE: f64 = 0.01;

/// The longest segment the simplification of the edges makes [m] (a long one would widen
/// the range cull and the chunks' bounding circles).
const MAX_EDGE_SEGMENT: f64 = 8.0;

/// The closed polyline `p` (the last point repeating the first) simplified by Ramer–Douglas–
/// Peucker (U. Ramer, "An iterative procedure for the polygonal approximation of plane curves",
/// 1972): the points kept are a subsequence of `p` with its first and last point, every
/// dropped point within `tol` of the segment that replaces it, and no segment longer than
/// `max_len` unless its two points were neighbours. `tol = 0` keeps every point. (Written
/// here: a few lines against a geometry crate's whole stack.)
fn simplify(p: &[[f64; 2]], tol: f64, max_len: f64) -> Vec<[f64; 2]> {
    let n = p.len();
    if tol <= 0.0 || n <= 2 {
        return p.to_vec();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    // Split the loop in two at its middle, so no span starts and ends at the same point.
    keep[n / 2] = true;
    let mut stack = vec![(0, n / 2), (n / 2, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (q, e) = (p[a], [p[b][0] - p[a][0], p[b][1] - p[a][1]]);
        let e2 = e[0] * e[0] + e[1] * e[1];
        let mut far = (0.0, a);
        for (i, v) in p.iter().enumerate().take(b).skip(a + 1) {
            // The distance to the segment (not its line).
            let (dx, dy) = (v[0] - q[0], v[1] - q[1]);
            let u = if e2 > 0.0 {
                ((dx * e[0] + dy * e[1]) / e2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (dx - u * e[0]).hypot(dy - u * e[1]);
            if d > far.0 {
                far = (d, i);
            }
        }
        if far.0 > tol || e2 > max_len * max_len {
            let m = if far.0 > tol { far.1 } else { (a + b) / 2 };
            keep[m] = true;
            stack.push((a, m));
            stack.push((m, b));
        }
    }
    p.iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(v, _)| *v)
        .collect()
}

/// Segments per block of a scan's vector passes.
const BLOCK: usize = 64;
/// Segments per chunk, the unit of the scan's culling by bounding circles.
const CHUNK: usize = 16;
/// Beams per group of a sweep (the pair test's vector width).
const LANES: usize = 8;

/// A 2D lidar on one track: the projected edges, their spatial index and the beams (see the
/// [module docs](self)).
#[derive(Debug, Clone)]
pub struct Lidar {
    cfg: LidarConfig,
    /// Unit direction of every beam in the car's frame (x ahead, y to the left).
    dir_x: Vec<f64>,
    dir_y: Vec<f64>,
    /// Angle of beam 0 relative to the heading [rad].
    beta0: f64,
    /// 1 / beam spacing [1/rad] (1 for a single beam).
    inv_delta: f64,
    /// A full turn in beam-index units.
    period: f64,
    /// The widening of every beam interval, in beam-index units.
    pad: f64,
    /// The edge vertices: the left edge's `L + 1` (the last repeats the first), then the right
    /// edge's. Segment `i` runs from vertex `i` to `i + 1`; `i = L` is not a segment.
    vx: Vec<f64>,
    vy: Vec<f64>,
    /// `L`: the left edge's last vertex.
    gap: usize,
    /// `(range + longest edge segment)²`: a segment with an endpoint farther away is out of range.
    cull2: f64,
    /// Grid origin (corner of cell (0, 0)) [m].
    x0: f64,
    y0: f64,
    /// Cell side [m] and its inverse.
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// Runs of cell `c`: `runs[cell_start[c]..cell_start[c + 1]]`.
    cell_start: Vec<u32>,
    /// Runs of consecutive segment ids, `[first, end)`.
    runs: Vec<[u32; 2]>,
    /// Bounding circle (x, y, radius) of each chunk of segments `CHUNK·c..CHUNK·(c + 1)`.
    chunks: Vec<[f64; 3]>,
    simd: Simd,
}

impl Lidar {
    /// A lidar for `track` with the options `cfg` (validated): projects the edges, simplifies
    /// them within [`EDGE_TOLERANCE`], indexes them and precomputes the beams.
    pub fn new(track: &Track, cfg: LidarConfig) -> Result<Lidar> {
        Lidar::with_edge_tolerance(track, cfg, EDGE_TOLERANCE)
    }

    /// [`Lidar::new`] with the edges simplified within `tolerance` [m] instead (0: an edge vertex
    /// at every track node). Errors: a bad config, a tolerance that is not finite and in
    /// `[0, 1]`.
    pub fn with_edge_tolerance(track: &Track, cfg: LidarConfig, tolerance: f64) -> Result<Lidar> {
        cfg.validate()?;
        if !(tolerance.is_finite() && (0.0..=1.0).contains(&tolerance)) {
            return Err(Error::config(
                "lidar",
                format!("edge tolerance = {tolerance} m must be finite and in [0, 1]"),
            ));
        }
        let (beta0, delta) = cfg.first_and_spacing();
        let b = cfg.beams;
        let (dir_x, dir_y): (Vec<f64>, Vec<f64>) = (0..b)
            .map(|k| {
                let (s, c) = cfg.beam_angle(k).sin_cos();
                (c, s)
            })
            .unzip();
        let inv_delta = if b > 1 { 1.0 / delta } else { 1.0 };
        // The arctangent's error, and a margin for the rounding of the pair test (far below).
        let pad = (ATAN_MAX_ERR + 1e-9) * inv_delta;

        // The projected edges, simplified.
        let s = &track.nodes().s;
        let (mut vx, mut vy) = (Vec::new(), Vec::new());
        let mut gap = 0;
        for right in [false, true] {
            let edge: Vec<[f64; 2]> = s
                .iter()
                .map(|&si| {
                    let w = if right {
                        track.w_right(si)
                    } else {
                        track.w_left(si)
                    };
                    let p = track.to_world(si, w);
                    [p[0], p[1]]
                })
                .collect();
            for p in simplify(&edge, tolerance, MAX_EDGE_SEGMENT) {
                vx.push(p[0]);
                vy.push(p[1]);
            }
            if !right {
                gap = vx.len() - 1;
            }
        }
        let n = gap;
        let n_vertices = vx.len();
        let segments = || (0..n).chain(n + 1..n_vertices - 1);
        let mut seg_max = 0.0f64;
        for i in segments() {
            seg_max = seg_max.max((vx[i + 1] - vx[i]).hypot(vy[i + 1] - vy[i]));
        }
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (&x, &y) in vx.iter().zip(&vy) {
            (xmin, xmax) = (xmin.min(x), xmax.max(x));
            (ymin, ymax) = (ymin.min(y), ymax.max(y));
        }
        let range = cfg.range;
        // Covers the rounding of every distance below (coordinates are at most 1e7 m).
        let slack = 1e-6 + 1e-9 * (range + (xmax - xmin).max(ymax - ymin));
        let cull = range + seg_max + slack;
        let is_segment = |i: usize| i + 1 < n_vertices && i != n;
        let n_chunks = (n_vertices - 1).div_ceil(CHUNK);
        let chunks = (0..n_chunks)
            .map(|c| {
                let ids = (c * CHUNK..(c + 1) * CHUNK).filter(|&i| is_segment(i));
                let ends = || ids.clone().flat_map(|i| [i, i + 1]);
                let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                for v in ends() {
                    (x0, x1) = (x0.min(vx[v]), x1.max(vx[v]));
                    (y0, y1) = (y0.min(vy[v]), y1.max(vy[v]));
                }
                let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
                let r = ends()
                    .map(|v| (vx[v] - cx).hypot(vy[v] - cy))
                    .fold(0.0, f64::max);
                [cx, cy, r + slack]
            })
            .collect();

        // The grid: the bounding box grown by the range (outside it nothing is in range), cells
        // of range/8 (at most 1024 along the box's longer side).
        let ext = range + slack;
        let (x0, y0) = (xmin - ext, ymin - ext);
        let (wx, wy) = (xmax - xmin + 2.0 * ext, ymax - ymin + 2.0 * ext);
        let cell = (range / 8.0).max(wx.max(wy) / 1024.0);
        let nx = (wx / cell).ceil() as usize + 1;
        let ny = (wy / cell).ceil() as usize + 1;
        // A segment belongs to every cell whose centre is within `reach` of it: then it is
        // listed for every point of the cell within `range` of it.
        let reach = range + cell * std::f64::consts::FRAC_1_SQRT_2 + slack;
        let reach2 = reach * reach;
        let mut lists: Vec<Vec<[u32; 2]>> = vec![Vec::new(); nx * ny];
        for i in segments() {
            let (ax, ay, bx, by) = (vx[i], vy[i], vx[i + 1], vy[i + 1]);
            let cells = |lo: f64, hi: f64, o: f64, m: usize| {
                let a = ((lo - reach - o) / cell - 0.5).ceil().max(0.0) as usize;
                let b = (((hi + reach - o) / cell - 0.5).floor().max(-1.0) + 1.0) as usize;
                a..b.min(m)
            };
            let (ex, ey) = (bx - ax, by - ay);
            let e2 = ex * ex + ey * ey;
            for iy in cells(ay.min(by), ay.max(by), y0, ny) {
                let cy = y0 + (iy as f64 + 0.5) * cell;
                for ix in cells(ax.min(bx), ax.max(bx), x0, nx) {
                    let cx = x0 + (ix as f64 + 0.5) * cell;
                    let u = if e2 > 0.0 {
                        (((cx - ax) * ex + (cy - ay) * ey) / e2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let (dx, dy) = (ax + u * ex - cx, ay + u * ey - cy);
                    if dx * dx + dy * dy <= reach2 {
                        let list = &mut lists[iy * nx + ix];
                        match list.last_mut() {
                            Some(run) if run[1] as usize == i => run[1] += 1,
                            _ => list.push([i as u32, i as u32 + 1]),
                        }
                    }
                }
            }
        }
        let mut cell_start = Vec::with_capacity(nx * ny + 1);
        let mut runs = Vec::new();
        cell_start.push(0);
        for list in &lists {
            runs.extend_from_slice(list);
            cell_start.push(runs.len() as u32);
        }
        Ok(Lidar {
            cfg,
            dir_x,
            dir_y,
            beta0,
            inv_delta,
            period: TAU * inv_delta,
            pad,
            vx,
            vy,
            gap,
            cull2: cull * cull,
            x0,
            y0,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            cell_start,
            runs,
            chunks,
            simd: Simd::detect(),
        })
    }

    /// The options.
    pub fn config(&self) -> &LidarConfig {
        &self.cfg
    }

    /// The number of beams (the length `out` must have).
    pub fn beams(&self) -> usize {
        self.cfg.beams
    }

    /// The projected edges as the sensor sees them (simplified): the left and the right closed
    /// polyline of (x, y) points in node order, each one's last point repeating its first.
    pub fn edges(&self) -> [Vec<[f64; 2]>; 2] {
        let pts = |r: std::ops::Range<usize>| r.map(|i| [self.vx[i], self.vy[i]]).collect();
        [pts(0..self.gap + 1), pts(self.gap + 1..self.vx.len())]
    }

    /// The grid cell side [m] of the edge index.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Scans from the sensor at (`x`, `y`) with heading `yaw` [rad] among the track edges and
    /// `cars` (the scanning car not among them): `out[k]` is beam k's distance to the first
    /// hit, or `range` (see the [module docs](self)).
    ///
    /// Errors (and leaves `out` unchanged) when `out.len()` is not the number of beams, the pose
    /// is not finite, or a car has a non-finite field or a negative size.
    pub fn scan(&self, x: f64, y: f64, yaw: f64, cars: &[Obstacle], out: &mut [f32]) -> Result<()> {
        self.check(x, y, yaw, cars, out)?;
        match self.simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Simd::detect` found every feature the function is compiled for.
            Simd::Avx512 => unsafe { scan_avx512(self, x, y, yaw, cars, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Simd::detect` found AVX2.
            Simd::Avx2 => unsafe { scan_avx2(self, x, y, yaw, cars, out) },
            Simd::Baseline => self.scan_impl(x, y, yaw, cars, out),
        }
        Ok(())
    }

    /// The exhaustive scan (every beam against every edge segment and every car side), with the
    /// same arithmetic per pair as [`Lidar::scan`]: the reference of its tests and benchmark.
    #[doc(hidden)]
    pub fn scan_reference(
        &self,
        x: f64,
        y: f64,
        yaw: f64,
        cars: &[Obstacle],
        out: &mut [f32],
    ) -> Result<()> {
        self.check(x, y, yaw, cars, out)?;
        let (s, c) = yaw.sin_cos();
        out.fill(self.cfg.range as f32);
        let n = self.gap;
        for i in (0..n).chain(n + 1..self.vx.len() - 1) {
            let q = to_car(self.vx[i] - x, self.vy[i] - y, c, s);
            let p = to_car(self.vx[i + 1] - x, self.vy[i + 1] - y, c, s);
            self.sweep(q, p, 0, self.cfg.beams - 1, out);
        }
        for car in cars {
            let k = car.corners().map(|v| to_car(v[0] - x, v[1] - y, c, s));
            for j in 0..4 {
                self.sweep(k[j], k[(j + 1) % 4], 0, self.cfg.beams - 1, out);
            }
        }
        Ok(())
    }

    fn check(&self, x: f64, y: f64, yaw: f64, cars: &[Obstacle], out: &[f32]) -> Result<()> {
        if out.len() != self.cfg.beams {
            return Err(Error::invalid(format!(
                "lidar scan: out has {} entries, expected one per beam (lidar.beams = {})",
                out.len(),
                self.cfg.beams
            )));
        }
        if !(x.is_finite() && y.is_finite() && yaw.is_finite()) {
            return Err(Error::invalid(format!(
                "lidar scan: the pose must be finite, got x = {x}, y = {y}, yaw = {yaw}"
            )));
        }
        for (k, o) in cars.iter().enumerate() {
            let finite = [o.x, o.y, o.yaw, o.length, o.width]
                .iter()
                .all(|v| v.is_finite());
            if !(finite && o.length >= 0.0 && o.width >= 0.0) {
                return Err(Error::invalid(format!(
                    "lidar scan: cars[{k}] must be finite with length and width ≥ 0, got {o:?}"
                )));
            }
        }
        Ok(())
    }

    /// The body of [`Lidar::scan`] (inlined into each vector unit's copy).
    #[inline(always)]
    fn scan_impl(&self, x: f64, y: f64, yaw: f64, cars: &[Obstacle], out: &mut [f32]) {
        let (s, c) = yaw.sin_cos();
        out.fill(self.cfg.range as f32);
        let fx = ((x - self.x0) * self.inv_cell).floor();
        let fy = ((y - self.y0) * self.inv_cell).floor();
        if fx >= 0.0 && fy >= 0.0 && fx < self.nx as f64 && fy < self.ny as f64 {
            let cell = fy as usize * self.nx + fx as usize;
            let (a, b) = (self.cell_start[cell], self.cell_start[cell + 1]);
            for run in &self.runs[a as usize..b as usize] {
                let (first, end) = (run[0] as usize, run[1] as usize);
                // The visible chunks' segments, as runs of consecutive ones, in blocks.
                let mut open: Option<usize> = None;
                for k in first / CHUNK..end.div_ceil(CHUNK) {
                    let visible = self.chunk_visible(k, x, y, c, s);
                    match (visible, open) {
                        (true, None) => open = Some((k * CHUNK).max(first)),
                        (false, Some(from)) => {
                            self.blocks(x, y, c, s, from, k * CHUNK, out);
                            open = None;
                        }
                        _ => {}
                    }
                }
                if let Some(from) = open {
                    self.blocks(x, y, c, s, from, end, out);
                }
            }
        }
        let reach = self.cfg.range * (1.0 + 1e-9) + 1e-6;
        for car in cars {
            let (dx, dy) = (car.x - x, car.y - y);
            let r = reach + 0.5 * car.length.hypot(car.width);
            if dx * dx + dy * dy > r * r {
                continue;
            }
            let k = car.corners().map(|v| to_car(v[0] - x, v[1] - y, c, s));
            let kf = k.map(|v| self.index_of(v));
            let d2 = k.map(|v| v[0] * v[0] + v[1] * v[1]);
            for j in 0..4 {
                let l = (j + 1) % 4;
                let near = d2[j].min(d2[l]) <= 1e-12 * d2[j].max(d2[l]);
                self.segment(k[j], k[l], kf[j], kf[l], near, out);
            }
        }
    }

    /// Segments `first..end` (consecutive) in blocks.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn blocks(
        &self,
        x: f64,
        y: f64,
        c: f64,
        s: f64,
        mut first: usize,
        end: usize,
        out: &mut [f32],
    ) {
        while first < end {
            let m = (end - first).min(BLOCK);
            self.block(x, y, c, s, first, m, out);
            first += m;
        }
    }

    /// Whether chunk `k` may be in range and in the field of view: its bounding circle against
    /// the range, and the beams within the circle's angular radius (bounded with
    /// `asin x ≤ πx/2`) around its centre's direction.
    #[inline(always)]
    fn chunk_visible(&self, k: usize, x: f64, y: f64, c: f64, s: f64) -> bool {
        let [cx, cy, r] = self.chunks[k];
        let v = to_car(cx - x, cy - y, c, s);
        let d2 = v[0] * v[0] + v[1] * v[1];
        let reach = self.cfg.range * (1.0 + 1e-9) + 1e-6 + r;
        if d2 > reach * reach {
            return false;
        }
        if d2 <= 4.0 * r * r {
            return true;
        }
        let half = (FRAC_PI_2 * r / d2.sqrt() + ATAN_MAX_ERR + 1e-9) * self.inv_delta;
        let mid = self.index_of(v);
        let last = (self.cfg.beams - 1) as f64;
        [0.0, -self.period, self.period]
            .iter()
            .any(|&shift| mid + shift - half <= last && mid + shift + half >= 0.0)
    }

    /// The beam-index coordinate (continuous) of the direction of `v` in the car's frame.
    #[inline(always)]
    fn index_of(&self, v: [f64; 2]) -> f64 {
        (atan2_approx(v[1], v[0]) - self.beta0) * self.inv_delta
    }

    /// Segments `first..first + m` (`m ≤ BLOCK`, consecutive): their vertices into the car's
    /// frame, each segment's beam interval, then the segments in range against their beams.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn block(&self, x: f64, y: f64, c: f64, s: f64, first: usize, m: usize, out: &mut [f32]) {
        let mut rx = [0.0; BLOCK + 1];
        let mut ry = [0.0; BLOCK + 1];
        let mut kf = [0.0; BLOCK + 1];
        let mut d2 = [0.0; BLOCK + 1];
        let vx = &self.vx[first..=first + m];
        let vy = &self.vy[first..=first + m];
        for (((((rx, ry), kf), d2), &px), &py) in rx
            .iter_mut()
            .zip(&mut ry)
            .zip(&mut kf)
            .zip(&mut d2)
            .zip(vx)
            .zip(vy)
        {
            let v = to_car(px - x, py - y, c, s);
            *rx = v[0];
            *ry = v[1];
            *d2 = v[0] * v[0] + v[1] * v[1];
            *kf = self.index_of(v);
        }
        // Each segment's beam interval (vectorised): `lo..=hi` when `what` is 1, the general
        // case (`Lidar::segment`) when it is 2, nothing when 0.
        let mut lo = [0.0; BLOCK];
        let mut hi = [0.0; BLOCK];
        let mut what = [0u8; BLOCK];
        let (period, half, pad) = (self.period, 0.5 * self.period, self.pad);
        let last = (self.cfg.beams - 1) as f64;
        for i in 0..m {
            let (a, b) = (d2[i], d2[i + 1]);
            let (dmin, dmax) = if a < b { (a, b) } else { (b, a) };
            let (ka, kb) = (kf[i], kf[i + 1]);
            let d = kb - ka;
            let d = if d > half {
                d - period
            } else if d < -half {
                d + period
            } else {
                d
            };
            let (start, width) = if d >= 0.0 { (ka, d) } else { (kb, -d) };
            let (l, h) = (start - pad, start + width + pad);
            let (a, b) = (l.ceil().max(0.0), h.floor().min(last));
            lo[i] = a;
            hi[i] = b;
            // |p| ≥ |v| − |e| for every point p of the segment and either end v.
            let in_range = dmax <= self.cull2;
            // An end at the sensor, nearly half a turn, or a part one turn away.
            let general = dmin <= 1e-12 * dmax
                || width >= half - 2.0 * pad
                || h - period >= 0.0
                || l + period <= last;
            what[i] = if !in_range {
                0
            } else if general {
                2
            } else {
                (a <= b) as u8
            };
        }
        let mut todo = [0u8; BLOCK];
        let mut n = 0;
        for (i, &w) in what[..m].iter().enumerate() {
            todo[n] = i as u8;
            n += (w != 0) as usize;
        }
        for &i in &todo[..n] {
            let i = i as usize;
            let (q, p) = ([rx[i], ry[i]], [rx[i + 1], ry[i + 1]]);
            if what[i] == 1 {
                self.sweep(q, p, lo[i] as usize, hi[i] as usize, out);
            } else {
                let near = d2[i].min(d2[i + 1]) <= 1e-12 * d2[i].max(d2[i + 1]);
                self.segment(q, p, kf[i], kf[i + 1], near, out);
            }
        }
    }

    /// The segment from `q` to `p` (car frame; beam-index coordinates `kq`, `kp`) against the
    /// beams between its ends' directions (all of them when an end is at the sensor, or the
    /// segment spans nearly half a turn as seen from it).
    #[inline(always)]
    fn segment(&self, q: [f64; 2], p: [f64; 2], kq: f64, kp: f64, near: bool, out: &mut [f32]) {
        let last = (self.cfg.beams - 1) as f64;
        let half = 0.5 * self.period;
        let mut d = kp - kq;
        if d > half {
            d -= self.period;
        } else if d < -half {
            d += self.period;
        }
        let (start, width) = if d >= 0.0 { (kq, d) } else { (kp, -d) };
        if near || width >= half - 2.0 * self.pad {
            self.sweep(q, p, 0, self.cfg.beams - 1, out);
            return;
        }
        let (lo, hi) = (start - self.pad, start + width + self.pad);
        for shift in [0.0, -self.period, self.period] {
            let a = (lo + shift).ceil().max(0.0);
            let b = (hi + shift).floor().min(last);
            if a <= b {
                self.sweep(q, p, a as usize, b as usize, out);
            }
        }
    }

    /// Beams `lo..=hi` against the segment from `q` to `p` (car frame): the minimum per beam.
    /// The beams are taken in groups of [`LANES`] from `lo` (the last one moved back to end at
    /// the last beam): a few beams more than asked, which changes nothing, as a pair test is
    /// exact.
    #[inline(always)]
    fn sweep(&self, q: [f64; 2], p: [f64; 2], lo: usize, hi: usize, out: &mut [f32]) {
        let e = [p[0] - q[0], p[1] - q[1]];
        let tn = q[0] * e[1] - q[1] * e[0];
        let beams = out.len();
        if beams < LANES {
            let dirs = self.dir_x[lo..=hi].iter().zip(&self.dir_y[lo..=hi]);
            for (o, (&dx, &dy)) in out[lo..=hi].iter_mut().zip(dirs) {
                let t = hit(q, e, tn, dx, dy) as f32;
                *o = if t < *o { t } else { *o };
            }
            return;
        }
        let mut b = lo;
        loop {
            let base = b.min(beams - LANES);
            let dx: &[f64; LANES] = self.dir_x[base..base + LANES].try_into().unwrap();
            let dy: &[f64; LANES] = self.dir_y[base..base + LANES].try_into().unwrap();
            let o: &mut [f32; LANES] = (&mut out[base..base + LANES]).try_into().unwrap();
            group(q, e, tn, dx, dy, o);
            b += LANES;
            if b > hi {
                break;
            }
        }
    }
}

/// [`hit`] for [`LANES`] beams at once, each distance kept when below `o[k]` (the minimum of
/// non-negative floats, taken on their bits: a plain store the compiler does not turn into a
/// masked one).
#[inline(always)]
fn group(
    q: [f64; 2],
    e: [f64; 2],
    tn: f64,
    dx: &[f64; LANES],
    dy: &[f64; LANES],
    o: &mut [f32; LANES],
) {
    const SIGN: u64 = 1 << 63;
    let mut t = [0.0f64; LANES];
    for k in 0..LANES {
        let den = dx[k] * e[1] - dy[k] * e[0];
        let un = q[0] * dy[k] - q[1] * dx[k];
        let sign = den.to_bits() & SIGN;
        let u = f64::from_bits(un.to_bits() ^ sign);
        let tv = f64::from_bits(tn.to_bits() ^ sign);
        let ad = den.abs();
        let ok = (ad > 0.0) & (u >= 0.0) & (u <= ad) & (tv >= 0.0);
        // + 0.0: a hit at −0 reads +0 (and the bits' order is the values').
        let v = tn / den + 0.0;
        t[k] = if ok { v } else { f64::INFINITY };
    }
    let mut m = [0u32; LANES];
    for k in 0..LANES {
        m[k] = (t[k] as f32).to_bits().min(o[k].to_bits());
    }
    *o = m.map(f32::from_bits);
}

/// The world offset (`dx`, `dy`) in the frame of a car whose heading has cosine `c` and sine
/// `s` (x ahead, y to the left).
#[inline(always)]
fn to_car(dx: f64, dy: f64, c: f64, s: f64) -> [f64; 2] {
    [c * dx + s * dy, c * dy - s * dx]
}

/// The distance along the unit beam `(dx, dy)` from the origin to the segment `q + u·e`,
/// `u ∈ [0, 1]` (`tn = q × e`), or +∞ when the beam misses it. Branch-free: the signs of
/// `u = (q × d)/(d × e)` and `t = (q × e)/(d × e)` are tested on the numerators with the
/// denominator's sign moved onto them, so that one division remains.
#[inline(always)]
fn hit(q: [f64; 2], e: [f64; 2], tn: f64, dx: f64, dy: f64) -> f64 {
    const SIGN: u64 = 1 << 63;
    let den = dx * e[1] - dy * e[0];
    let un = q[0] * dy - q[1] * dx;
    let sign = den.to_bits() & SIGN;
    let u = f64::from_bits(un.to_bits() ^ sign);
    let tv = f64::from_bits(tn.to_bits() ^ sign);
    let ad = den.abs();
    // + 0.0: a hit at −0 reads +0, so that the minimum does not depend on the order.
    let t = tn / den + 0.0;
    let ok = ad > 0.0 && u >= 0.0 && u <= ad && tv >= 0.0;
    if ok { t } else { f64::INFINITY }
}

/// Coefficients of the odd polynomial `atan(a) ≈ a·P(a²)` on `[0, 1]` (C. Hastings,
/// "Approximations for Digital Computers", 1955, as tabulated in Abramowitz & Stegun, "Handbook
/// of Mathematical Functions", §4.4: |error| ≤ 1e-5 rad there, 1.15e-5 rad in double precision
/// with these 7-digit coefficients, as a unit test measures).
const ATAN_POLY: [f64; 5] = [
    0.999_866_0,
    -0.330_299_5,
    0.180_141_0,
    -0.085_133_0,
    0.020_835_1,
];

/// `atan2(y, x)` in `[−π, π]` within [`ATAN_MAX_ERR`], branch-free (the octant folded onto
/// `[0, 1]`, then the polynomial); 0 at the origin.
#[inline(always)]
fn atan2_approx(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (mn, mx) = if ax < ay { (ax, ay) } else { (ay, ax) };
    let a = if mx > 0.0 { mn / mx } else { 0.0 };
    let z = a * a;
    let [c1, c3, c5, c7, c9] = ATAN_POLY;
    let r = a * (c1 + z * (c3 + z * (c5 + z * (c7 + z * c9))));
    let r = if ay > ax { FRAC_PI_2 - r } else { r };
    let r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 { -r } else { r }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2")]
fn scan_avx512(l: &Lidar, x: f64, y: f64, yaw: f64, cars: &[Obstacle], out: &mut [f32]) {
    l.scan_impl(x, y, yaw, cars, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn scan_avx2(l: &Lidar, x: f64, y: f64, yaw: f64, cars: &[Obstacle], out: &mut [f32]) {
    l.scan_impl(x, y, yaw, cars, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arctangent_is_within_its_bound() {
        let mut worst = 0.0f64;
        let n = 200_000;
        for k in 0..=n {
            let a = TAU * k as f64 / n as f64 - PI;
            let (s, c) = a.sin_cos();
            for r in [1e-3, 1.0, 7e4] {
                let err = (atan2_approx(r * s, r * c) - (r * s).atan2(r * c)).abs();
                // ±π are the same direction.
                worst = worst.max(err.min((err - TAU).abs()));
            }
        }
        assert!(worst < 1.2e-5, "atan2_approx error {worst}");
        assert!(worst < ATAN_MAX_ERR);
        assert_eq!(atan2_approx(0.0, 0.0), 0.0);
    }

    #[test]
    fn every_vector_unit_gives_the_same_bits() {
        let track = Track::circle(40.0, 300, 6.0).unwrap();
        for cfg in [
            LidarConfig::default(),
            LidarConfig {
                beams: 1001,
                fov: TAU,
                range: 30.0,
            },
        ] {
            let mut lidar = Lidar::new(&track, cfg).unwrap();
            let cars = [Obstacle {
                x: 38.0,
                y: 12.0,
                yaw: 1.7,
                length: 4.8,
                width: 1.9,
            }];
            let mut want = vec![0.0f32; lidar.beams()];
            let mut got = want.clone();
            let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            for k in 0..50 {
                let a = 0.37 * k as f64;
                let (x, y) = (41.0 * a.cos(), 41.0 * a.sin());
                let yaw = a + 1.4 + 0.1 * (k % 3) as f64;
                lidar.simd = Simd::Baseline;
                lidar.scan(x, y, yaw, &cars, &mut want).unwrap();
                lidar.scan_reference(x, y, yaw, &cars, &mut got).unwrap();
                assert_eq!(bits(&got), bits(&want));
                #[cfg(target_arch = "x86_64")]
                for simd in [Simd::Avx2, Simd::Avx512] {
                    let best = Simd::detect();
                    if best == Simd::Baseline || (simd == Simd::Avx512 && best != simd) {
                        continue;
                    }
                    lidar.simd = simd;
                    lidar.scan(x, y, yaw, &cars, &mut got).unwrap();
                    assert_eq!(bits(&got), bits(&want));
                }
            }
        }
    }
}
