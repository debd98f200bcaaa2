//! The 3D ribbon track: a reference line with yaw θ, pitch μ and banking φ, signed edge offsets
//! and Frenet coordinates (s along the line, n to the left, h along the surface normal).
//!
//! Conventions follow the reference's 3D track model (Perantoni & Limebeer 2015; see
//! ARCHITECTURE.md, References): `R = R_z(θ) R_y(μ) R_x(φ)`, columns (t, n̂, b);
//! μ > 0 is nose down; φ < 0 lowers the left edge; `w_right < 0 < w_left`.

pub mod builtin;
mod frenet;
pub mod io;
pub mod plausible;
pub mod procedural;
mod smooth;
mod spline;

pub use frenet::Frenet;

use crate::error::{Error, Result};

/// The track of `name`: a built-in name ([`builtin::names`]), else a track file
/// ([`io::load`]).
pub fn load_track(name: &str) -> Result<Track> {
    if builtin::names().contains(&name) {
        return builtin::get(name);
    }
    let p = std::path::Path::new(name);
    if !p.exists() {
        return Err(Error::NotFound {
            path: format!(
                "{name} (no such track file, and not a built-in track: {:?})",
                builtin::names()
            ),
        });
    }
    io::load(p, None)
}

/// The per-node columns of a track, in the layout of the reference's TUM 3D track files.
///
/// Rows `0..=N`: the last row closes the ribbon (same point as row 0, `s[N]` = length,
/// `theta[N] = theta[0] + 2πk`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrackNodes {
    /// Arc length of the reference line [m], strictly increasing from 0.
    pub s: Vec<f64>,
    /// Reference-line x [m].
    pub x: Vec<f64>,
    /// Reference-line y [m].
    pub y: Vec<f64>,
    /// Reference-line z [m] (up).
    pub z: Vec<f64>,
    /// Yaw θ [rad], unwrapped (continuous).
    pub theta: Vec<f64>,
    /// Pitch μ [rad], positive nose down.
    pub mu: Vec<f64>,
    /// Banking φ [rad], negative lowers the left edge.
    pub phi: Vec<f64>,
    /// dθ/ds [rad/m].
    pub dtheta: Vec<f64>,
    /// dμ/ds [rad/m].
    pub dmu: Vec<f64>,
    /// dφ/ds [rad/m].
    pub dphi: Vec<f64>,
    /// Signed lateral coordinate of the right edge [m] (negative).
    pub w_right: Vec<f64>,
    /// Signed lateral coordinate of the left edge [m] (positive).
    pub w_left: Vec<f64>,
    /// Road-frame angular velocity about t per metre [rad/m].
    pub omega_x: Vec<f64>,
    /// Road-frame angular velocity about n̂ per metre [rad/m].
    pub omega_y: Vec<f64>,
    /// Road-frame angular velocity about b per metre (geodesic curvature) [rad/m].
    pub omega_z: Vec<f64>,
}

/// Names of the 15 node columns, in the TUM file order.
pub const COLUMNS: [&str; 15] = [
    "s_m",
    "x_m",
    "y_m",
    "z_m",
    "theta_rad",
    "mu_rad",
    "phi_rad",
    "dtheta_radpm",
    "dmu_radpm",
    "dphi_radpm",
    "w_tr_right_m",
    "w_tr_left_m",
    "omega_x_radpm",
    "omega_y_radpm",
    "omega_z_radpm",
];

impl TrackNodes {
    /// `rows` rows of zeros.
    pub fn with_rows(rows: usize) -> Self {
        let z = vec![0.0; rows];
        TrackNodes {
            s: z.clone(),
            x: z.clone(),
            y: z.clone(),
            z: z.clone(),
            theta: z.clone(),
            mu: z.clone(),
            phi: z.clone(),
            dtheta: z.clone(),
            dmu: z.clone(),
            dphi: z.clone(),
            w_right: z.clone(),
            w_left: z.clone(),
            omega_x: z.clone(),
            omega_y: z.clone(),
            omega_z: z,
        }
    }

    /// Number of rows (including the closing row).
    pub fn len(&self) -> usize {
        self.s.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.s.is_empty()
    }

    /// The columns in [`COLUMNS`] order.
    pub fn columns(&self) -> [&Vec<f64>; 15] {
        [
            &self.s,
            &self.x,
            &self.y,
            &self.z,
            &self.theta,
            &self.mu,
            &self.phi,
            &self.dtheta,
            &self.dmu,
            &self.dphi,
            &self.w_right,
            &self.w_left,
            &self.omega_x,
            &self.omega_y,
            &self.omega_z,
        ]
    }

    /// Mutable columns in [`COLUMNS`] order.
    pub fn columns_mut(&mut self) -> [&mut Vec<f64>; 15] {
        [
            &mut self.s,
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.theta,
            &mut self.mu,
            &mut self.phi,
            &mut self.dtheta,
            &mut self.dmu,
            &mut self.dphi,
            &mut self.w_right,
            &mut self.w_left,
            &mut self.omega_x,
            &mut self.omega_y,
            &mut self.omega_z,
        ]
    }

    /// Fills Ω from (μ, φ, θ', μ', φ') with the road frame's angular-velocity matrix (the
    /// reference's z–y–x Euler convention).
    pub fn omega_from_euler(&mut self) {
        for i in 0..self.len() {
            let [ox, oy, oz] = omega(
                self.mu[i],
                self.phi[i],
                self.dtheta[i],
                self.dmu[i],
                self.dphi[i],
            );
            self.omega_x[i] = ox;
            self.omega_y[i] = oy;
            self.omega_z[i] = oz;
        }
    }
}

/// Road-frame angular velocity per metre from Euler angles and their s-derivatives.
pub fn omega(mu: f64, phi: f64, dtheta: f64, dmu: f64, dphi: f64) -> [f64; 3] {
    let (smu, cmu) = mu.sin_cos();
    let (sphi, cphi) = phi.sin_cos();
    [
        dphi - smu * dtheta,
        cphi * dmu + cmu * sphi * dtheta,
        -sphi * dmu + cmu * cphi * dtheta,
    ]
}

/// Removes 2π jumps between consecutive angles (like `numpy.unwrap`), in place.
pub fn unwrap_angles(a: &mut [f64]) {
    let mut offset = 0.0;
    for r in 1..a.len() {
        let d = a[r] + offset - a[r - 1];
        offset -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        a[r] += offset;
    }
}

/// Rotation matrix `R_z(θ) R_y(μ) R_x(φ)` as its three columns (t, n̂, b).
pub fn frame(theta: f64, mu: f64, phi: f64) -> [[f64; 3]; 3] {
    let (st, ct) = theta.sin_cos();
    let (sm, cm) = mu.sin_cos();
    let (sp, cp) = phi.sin_cos();
    [
        [ct * cm, st * cm, -sm],
        [ct * sm * sp - st * cp, st * sm * sp + ct * cp, cm * sp],
        [ct * sm * cp + st * sp, st * sm * cp - ct * sp, cm * cp],
    ]
}

/// Where the rows of a track came from, for error messages: row `r` was read from line
/// `first_line + r` of `path` (`first_line == 0`: rows do not map to lines).
#[derive(Debug, Clone)]
pub struct Origin {
    /// File path or a name such as `builtin:lvms_oval`.
    pub path: String,
    /// Line of row 0 (1-based), or 0 when rows do not map to lines.
    pub first_line: usize,
}

impl Origin {
    /// An origin whose rows do not map to lines.
    pub fn named(path: impl Into<String>) -> Self {
        Origin {
            path: path.into(),
            first_line: 0,
        }
    }

    fn line(&self, row: usize) -> usize {
        if self.first_line == 0 {
            0
        } else {
            self.first_line + row
        }
    }
}

/// Every interpolated quantity of the track at one s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackSample {
    /// Arc length, wrapped into `[0, length)` [m].
    pub s: f64,
    /// Reference-line x [m].
    pub x: f64,
    /// Reference-line y [m].
    pub y: f64,
    /// Reference-line z [m].
    pub z: f64,
    /// Yaw θ [rad] (unwrapped as in the node table).
    pub theta: f64,
    /// Pitch μ [rad].
    pub mu: f64,
    /// Banking φ [rad].
    pub phi: f64,
    /// dθ/ds [rad/m].
    pub dtheta: f64,
    /// dμ/ds [rad/m].
    pub dmu: f64,
    /// dφ/ds [rad/m].
    pub dphi: f64,
    /// Right edge (negative) [m].
    pub w_right: f64,
    /// Left edge (positive) [m].
    pub w_left: f64,
    /// Ω_x [rad/m].
    pub omega_x: f64,
    /// Ω_y [rad/m].
    pub omega_y: f64,
    /// Ω_z, the curvature of the reference line in the road plane [rad/m].
    pub omega_z: f64,
    /// dΩ_x/ds [rad/m²] (forward differences at load time).
    pub domega_x: f64,
    /// dΩ_y/ds [rad/m²].
    pub domega_y: f64,
    /// dΩ_z/ds [rad/m²].
    pub domega_z: f64,
}

/// A closed 3D ribbon track. Cheap to query at any s (O(1) segment search).
#[derive(Debug, Clone)]
pub struct Track {
    name: String,
    nodes: TrackNodes,
    /// Every node's interpolated quantities side by side, in [`TrackSample`]'s order after
    /// `s` (the columns above, copied): a sample reads two adjacent rows instead of one value
    /// from each of 17 columns.
    rows: Vec<[f64; SAMPLE_COLUMNS]>,
    length: f64,
    /// Segment index for each bucket of width `1 / buckets_per_m`.
    buckets: Vec<u32>,
    buckets_per_m: f64,
    max_half_width: f64,
    /// Unit tangent at every node.
    node_t: Vec<[f64; 3]>,
    /// Segments by xy cell, for the global projection.
    hash: frenet::SegmentHash,
}

/// The interpolated quantities of a [`TrackSample`] besides `s`: the node columns after `s`
/// and the three Ω′.
const SAMPLE_COLUMNS: usize = 17;
const _: () = assert!(COLUMNS.len() - 1 + 3 == SAMPLE_COLUMNS);

/// Tolerance on the closure of a track file: last point vs first point [m].
pub const CLOSURE_TOL_M: f64 = 0.01;

impl Track {
    /// Builds a track from node columns, validating them.
    ///
    /// Checks: at least 4 rows, equal column lengths, every value finite, `s` strictly
    /// increasing, the last row closing the ribbon (point within [`CLOSURE_TOL_M`], θ within
    /// 1e-3 rad of a multiple of 2π, μ and φ within 1e-3 rad), and a positive width with
    /// `w_right < 0 < w_left`. Errors name `origin`, the line and the column. `s` is shifted to
    /// start at 0 and θ is unwrapped.
    pub fn from_nodes(name: &str, mut nodes: TrackNodes, origin: Origin) -> Result<Track> {
        let rows = nodes.len();
        let err = |row: Option<usize>, msg: String| match row {
            Some(r) => Error::parse(&origin.path, origin.line(r), msg),
            None => Error::parse(&origin.path, 0, msg),
        };
        if rows < 4 {
            return Err(err(
                None,
                format!("a track needs at least 4 rows, found {rows}"),
            ));
        }
        for (k, col) in nodes.columns().iter().enumerate() {
            if col.len() != rows {
                return Err(err(
                    None,
                    format!(
                        "column {} has {} rows, expected {rows}",
                        COLUMNS[k],
                        col.len()
                    ),
                ));
            }
            if let Some(r) = col.iter().position(|v| !v.is_finite()) {
                return Err(err(
                    Some(r),
                    format!("column {}: value {} is not finite", COLUMNS[k], col[r]),
                ));
            }
        }
        // Plausibility (module `plausible`): coordinates, widths and rates bounded.
        for (k, col) in nodes.columns().iter().enumerate() {
            let (limit, unit) = match COLUMNS[k] {
                "x_m" | "y_m" | "z_m" => (plausible::MAX_COORD_M, "m"),
                "s_m" => (plausible::MAX_NODE_LENGTH_M, "m"),
                "w_tr_left_m" | "w_tr_right_m" => (plausible::MAX_HALF_WIDTH_M, "m"),
                c if c.ends_with("_radpm") => (plausible::MAX_RATE_RAD_M, "rad/m"),
                _ => continue,
            };
            if let Some(r) = col.iter().position(|v| v.abs() > limit) {
                return Err(err(
                    Some(r),
                    format!(
                        "column {}: value {:e} is implausible (expected |value| ≤ {limit:e} {unit})",
                        COLUMNS[k], col[r]
                    ),
                ));
            }
        }
        for r in 1..rows {
            if nodes.s[r] <= nodes.s[r - 1] {
                return Err(err(
                    Some(r),
                    format!(
                        "column s_m: not strictly increasing ({} after {})",
                        nodes.s[r],
                        nodes.s[r - 1]
                    ),
                ));
            }
        }
        for r in 0..rows {
            let (wl, wr) = (nodes.w_left[r], nodes.w_right[r]);
            if wl - wr <= 0.0 {
                return Err(err(
                    Some(r),
                    format!(
                        "zero or negative track width (w_tr_left_m = {wl}, w_tr_right_m = {wr})"
                    ),
                ));
            }
            if wl <= 0.0 || wr >= 0.0 {
                return Err(err(
                    Some(r),
                    format!(
                        "the reference line must lie inside the track: expected w_tr_right_m < 0 < w_tr_left_m, found {wr} and {wl}"
                    ),
                ));
            }
        }
        let last = rows - 1;
        let gap = ((nodes.x[last] - nodes.x[0]).powi(2)
            + (nodes.y[last] - nodes.y[0]).powi(2)
            + (nodes.z[last] - nodes.z[0]).powi(2))
        .sqrt();
        if gap > CLOSURE_TOL_M {
            return Err(err(
                Some(last),
                format!(
                    "track is not closed: the last point is {gap:.4} m from the first (expected ≤ {CLOSURE_TOL_M} m; the last row must repeat the first)"
                ),
            ));
        }
        // Raw files hold θ in (−π, π].
        unwrap_angles(&mut nodes.theta);
        let turns = (nodes.theta[last] - nodes.theta[0]) / std::f64::consts::TAU;
        if (turns - turns.round()).abs() * std::f64::consts::TAU > 1e-2 {
            return Err(err(
                Some(last),
                format!(
                    "track is not closed: heading changes by {:.5} rad over the lap, expected a multiple of 2π",
                    nodes.theta[last] - nodes.theta[0]
                ),
            ));
        }
        for (name_c, col) in [("mu_rad", &nodes.mu), ("phi_rad", &nodes.phi)] {
            if (col[last] - col[0]).abs() > 1e-3 {
                return Err(err(
                    Some(last),
                    format!(
                        "track is not closed: {name_c} is {} on the last row and {} on the first",
                        col[last], col[0]
                    ),
                ));
            }
        }
        let s0 = nodes.s[0];
        for v in &mut nodes.s {
            *v -= s0;
        }
        let length = nodes.s[last];
        if !(plausible::MIN_LENGTH_M..=plausible::MAX_NODE_LENGTH_M).contains(&length) {
            return Err(err(
                Some(last),
                format!(
                    "lap length {length} m is implausible (expected {} m to {:e} m)",
                    plausible::MIN_LENGTH_M,
                    plausible::MAX_NODE_LENGTH_M
                ),
            ));
        }
        if let Some((i, j)) = plausible::self_crossing(&nodes.x, &nodes.y, &nodes.z) {
            return Err(err(
                Some(j),
                format!(
                    "the reference line crosses itself: its segments after nodes {i} and {j} \
                     (s = {:.1} m and {:.1} m) meet at nearly the same height (rows out of \
                     order?)",
                    nodes.s[i], nodes.s[j]
                ),
            ));
        }
        if let Some((r, radius, inner)) =
            plausible::folded_node(&nodes.omega_z, &nodes.w_left, &nodes.w_right)
        {
            return Err(err(
                Some(r),
                format!(
                    "the reference line turns tighter than the road is wide at s = {:.1} m: \
                     radius {radius:.2} m with the inner edge {inner:.2} m away (expected the \
                     radius above the inner half-width less {} m: the Frenet frame folds \
                     there; smooth the reference line in the file)",
                    nodes.s[r],
                    plausible::EDGE_CLEARANCE_M
                ),
            ));
        }
        // Ω' by forward differences over the mean spacing, last entry copied from the first.
        let mean_ds = length / last as f64;
        let fd = |c: &Vec<f64>| {
            let mut d: Vec<f64> = (0..rows)
                .map(|i| {
                    if i + 1 < rows {
                        (c[i + 1] - c[i]) / mean_ds
                    } else {
                        0.0
                    }
                })
                .collect();
            d[last] = d[0];
            d
        };
        let domega = [fd(&nodes.omega_x), fd(&nodes.omega_y), fd(&nodes.omega_z)];
        let n_buckets = (2 * last).max(1);
        let bucket_ds = length / n_buckets as f64;
        let mut buckets = Vec::with_capacity(n_buckets + 1);
        let mut seg = 0usize;
        for b in 0..=n_buckets {
            let sb = b as f64 * bucket_ds;
            while seg + 1 < last && nodes.s[seg + 1] <= sb {
                seg += 1;
            }
            buckets.push(seg as u32);
        }
        let max_half_width = nodes
            .w_left
            .iter()
            .zip(&nodes.w_right)
            .map(|(l, r)| l.max(-r))
            .fold(0.0, f64::max);
        let node_t = (0..rows)
            .map(|r| frame(nodes.theta[r], nodes.mu[r], nodes.phi[r])[0])
            .collect();
        let hash = frenet::SegmentHash::new(&nodes.x, &nodes.y, max_half_width);
        // The node columns after s (`TrackNodes::columns`, TrackSample's order), then Ω′.
        let cols = nodes.columns();
        let rows = (0..rows)
            .map(|r| {
                let mut row = [0.0; SAMPLE_COLUMNS];
                for (v, c) in row.iter_mut().zip(cols[1..].iter().copied().chain(&domega)) {
                    *v = c[r];
                }
                row
            })
            .collect();
        Ok(Track {
            hash,
            node_t,
            rows,
            name: name.to_string(),
            nodes,
            length,
            buckets,
            buckets_per_m: 1.0 / bucket_ds,
            max_half_width,
        })
    }

    /// The track's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Lap length [m].
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The node table (rows `0..=N`, the last one closing).
    pub fn nodes(&self) -> &TrackNodes {
        &self.nodes
    }

    /// Number of segments N (rows − 1).
    pub fn n_segments(&self) -> usize {
        self.nodes.len() - 1
    }

    /// The largest of `w_left` and `−w_right` over all nodes [m].
    pub fn max_half_width(&self) -> f64 {
        self.max_half_width
    }

    /// `s` reduced into `[0, length)`.
    #[inline]
    pub fn wrap_s(&self, s: f64) -> f64 {
        // Already within the lap: the remainder is `s` itself (fmod is exact), without its cost.
        if s >= 0.0 && s < self.length {
            return s;
        }
        let w = s.rem_euclid(self.length);
        if w >= self.length { 0.0 } else { w }
    }

    /// Segment index and interpolation weight for an already wrapped s.
    #[inline]
    pub(crate) fn locate(&self, s: f64) -> (usize, f64) {
        let ns = &self.nodes.s;
        let last = ns.len() - 1;
        // Any bucket near s will do (the walks below find the segment exactly): by the
        // inverse width, without a division.
        let b = ((s * self.buckets_per_m) as usize).min(self.buckets.len() - 1);
        let mut i = self.buckets[b] as usize;
        while i + 1 < last && ns[i + 1] <= s {
            i += 1;
        }
        while i > 0 && ns[i] > s {
            i -= 1;
        }
        let w = (s - ns[i]) / (ns[i + 1] - ns[i]);
        (i, w)
    }

    #[inline]
    fn lerp(col: &[f64], i: usize, w: f64) -> f64 {
        col[i] + w * (col[i + 1] - col[i])
    }

    /// Every quantity at `s` (any real s; wrapped), linearly interpolated as in the reference.
    #[inline]
    pub fn sample(&self, s: f64) -> TrackSample {
        let s = self.wrap_s(s);
        let (i, w) = self.locate(s);
        let (a, b) = (&self.rows[i], &self.rows[i + 1]);
        // The same lerp as [`Self::lerp`] on each column, from the two rows.
        let mut v = [0.0; SAMPLE_COLUMNS];
        for k in 0..SAMPLE_COLUMNS {
            v[k] = a[k] + w * (b[k] - a[k]);
        }
        TrackSample {
            s,
            x: v[0],
            y: v[1],
            z: v[2],
            theta: v[3],
            mu: v[4],
            phi: v[5],
            dtheta: v[6],
            dmu: v[7],
            dphi: v[8],
            w_right: v[9],
            w_left: v[10],
            omega_x: v[11],
            omega_y: v[12],
            omega_z: v[13],
            domega_x: v[14],
            domega_y: v[15],
            domega_z: v[16],
        }
    }

    /// Reference point and frame (t, n̂, b) at `s`.
    #[inline]
    pub fn point_frame(&self, s: f64) -> ([f64; 3], [[f64; 3]; 3]) {
        let s = self.wrap_s(s);
        let (i, w) = self.locate(s);
        self.point_frame_at(i, w)
    }

    #[inline]
    pub(crate) fn point_frame_at(&self, i: usize, w: f64) -> ([f64; 3], [[f64; 3]; 3]) {
        let n = &self.nodes;
        let p = [
            Self::lerp(&n.x, i, w),
            Self::lerp(&n.y, i, w),
            Self::lerp(&n.z, i, w),
        ];
        let f = frame(
            Self::lerp(&n.theta, i, w),
            Self::lerp(&n.mu, i, w),
            Self::lerp(&n.phi, i, w),
        );
        (p, f)
    }

    /// Road frame columns (t, n̂, b) at `s`.
    pub fn frame(&self, s: f64) -> [[f64; 3]; 3] {
        self.point_frame(s).1
    }

    /// Frenet (s, n) → world: `p(s) + n·n̂(s)`.
    #[inline]
    pub fn to_world(&self, s: f64, n: f64) -> [f64; 3] {
        self.to_world_h(s, n, 0.0)
    }

    /// Frenet (s, n, h) → world: `p(s) + n·n̂(s) + h·b(s)`.
    #[inline]
    pub fn to_world_h(&self, s: f64, n: f64, h: f64) -> [f64; 3] {
        let (p, [_, nh, b]) = self.point_frame(s);
        [
            p[0] + n * nh[0] + h * b[0],
            p[1] + n * nh[1] + h * b[1],
            p[2] + n * nh[2] + h * b[2],
        ]
    }

    /// Signed lateral coordinate of the left edge at `s` [m] (positive).
    pub fn w_left(&self, s: f64) -> f64 {
        let (i, w) = self.locate(self.wrap_s(s));
        Self::lerp(&self.nodes.w_left, i, w)
    }

    /// Signed lateral coordinate of the right edge at `s` [m] (negative).
    pub fn w_right(&self, s: f64) -> f64 {
        let (i, w) = self.locate(self.wrap_s(s));
        Self::lerp(&self.nodes.w_right, i, w)
    }

    /// Track width `w_left − w_right` at `s` [m].
    pub fn width(&self, s: f64) -> f64 {
        self.w_left(s) - self.w_right(s)
    }

    /// Curvature of the reference line in the road plane, Ω_z, at `s` [1/m].
    pub fn curvature(&self, s: f64) -> f64 {
        self.sample(s).omega_z
    }

    /// Banking φ at `s` [rad].
    pub fn banking(&self, s: f64) -> f64 {
        self.sample(s).phi
    }

    /// Ω = (Ω_x, Ω_y, Ω_z) at `s` [rad/m].
    pub fn omega(&self, s: f64) -> [f64; 3] {
        let t = self.sample(s);
        [t.omega_x, t.omega_y, t.omega_z]
    }

    /// World points of the left and right edges at `s`, optionally moved inwards by `margin`.
    pub fn edges(&self, s: f64, margin: f64) -> ([f64; 3], [f64; 3]) {
        let (p, [_, nh, _]) = self.point_frame(s);
        let (i, w) = self.locate(self.wrap_s(s));
        let wl = Self::lerp(&self.nodes.w_left, i, w) - margin;
        let wr = Self::lerp(&self.nodes.w_right, i, w) + margin;
        let at = |n: f64| [p[0] + n * nh[0], p[1] + n * nh[1], p[2] + n * nh[2]];
        (at(wl), at(wr))
    }

    /// A flat circle of `radius` m, counter-clockwise, centred on the origin and starting at
    /// (radius, 0), with `segments` segments and edges at ±`half_width` m: the analytic test track.
    pub fn circle(radius: f64, segments: usize, half_width: f64) -> Result<Track> {
        if !(radius.is_finite() && radius > 0.0) || segments < 3 {
            return Err(Error::invalid(format!(
                "circle needs radius > 0 and at least 3 segments, got radius {radius} and {segments} segments"
            )));
        }
        if !(half_width.is_finite() && half_width > 0.0 && half_width < radius) {
            return Err(Error::invalid(format!(
                "circle half_width must lie in (0, radius = {radius}), got {half_width}"
            )));
        }
        let mut t = TrackNodes::with_rows(segments + 1);
        for k in 0..=segments {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            t.s[k] = radius * a;
            (t.y[k], t.x[k]) = (radius * a.sin(), radius * a.cos());
            t.theta[k] = a + std::f64::consts::FRAC_PI_2;
            t.dtheta[k] = 1.0 / radius;
            t.w_left[k] = half_width;
            t.w_right[k] = -half_width;
        }
        (t.x[segments], t.y[segments]) = (t.x[0], t.y[0]);
        t.omega_from_euler();
        Track::from_nodes("circle", t, Origin::named("circle"))
    }

    /// Returns a copy renamed.
    pub fn with_name(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }
}
