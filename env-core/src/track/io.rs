//! Track file formats: TUM 3D track data, TUM 3D boundary pairs, racetrack-database 2D centre
//! lines and our own procedural TOML (`tracks/`).
//!
//! Every reader reports problems as `file:line: problem`, naming the column and the expected
//! range.

use std::path::Path;

use super::spline::PeriodicSpline;
use super::{COLUMNS, Origin, Track, TrackNodes, omega, plausible, unwrap_angles};
use crate::error::{Error, Result, read_to_string};

/// The track file formats GripRace reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackFormat {
    /// TUM 3D track data: 15 columns `s_m, x_m, …, omega_z_radpm` (the reference's track files).
    Tum3d,
    /// TUM 3D boundary pairs: `right_bound_x, …, left_bound_z`, first row repeated at the end.
    TumBounds,
    /// racetrack-database 2D centre line: `x_m, y_m, w_tr_right_m, w_tr_left_m` (widths positive).
    RacetrackDb,
    /// GripRace procedural track (TOML segments, see `tracks/`).
    Procedural,
}

impl TrackFormat {
    /// Parses a format name: `tum3d`, `tum_bounds`, `racetrack_db`, `procedural`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "tum3d" => Ok(TrackFormat::Tum3d),
            "tum_bounds" => Ok(TrackFormat::TumBounds),
            "racetrack_db" => Ok(TrackFormat::RacetrackDb),
            "procedural" => Ok(TrackFormat::Procedural),
            other => Err(Error::invalid(format!(
                "unknown track format {other:?}; expected one of tum3d, tum_bounds, racetrack_db, procedural"
            ))),
        }
    }

    /// The format's name, as accepted by [`TrackFormat::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            TrackFormat::Tum3d => "tum3d",
            TrackFormat::TumBounds => "tum_bounds",
            TrackFormat::RacetrackDb => "racetrack_db",
            TrackFormat::Procedural => "procedural",
        }
    }
}

/// Column names of the TUM boundary-pair format.
pub const BOUNDS_COLUMNS: [&str; 6] = [
    "right_bound_x",
    "right_bound_y",
    "right_bound_z",
    "left_bound_x",
    "left_bound_y",
    "left_bound_z",
];

/// Column names of the racetrack-database format.
pub const RACETRACK_DB_COLUMNS: [&str; 4] = ["x_m", "y_m", "w_tr_right_m", "w_tr_left_m"];

/// Lateral resolution of the resampled racetrack-database centre line: every spline piece is
/// cut into equal parts no longer than this [m]; the file's own points stay nodes.
pub const RACETRACK_DB_SPACING_M: f64 = 1.0;

/// Loads a track file, detecting the format from its extension and header unless given.
/// The track is named after the file stem.
pub fn load(path: &Path, format: Option<TrackFormat>) -> Result<Track> {
    let text = read_to_string(path)?;
    let shown = path.display().to_string();
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "track".into());
    let format = match format {
        Some(f) => f,
        None => detect(path, &text)?,
    };
    let track = match format {
        TrackFormat::Tum3d => parse_tum3d(&text, &shown, &name)?,
        TrackFormat::TumBounds => parse_bounds(&text, &shown, &name)?,
        TrackFormat::RacetrackDb => parse_racetrack_db(&text, &shown, &name)?,
        TrackFormat::Procedural => super::procedural::from_toml(&text, &shown)?,
    };
    Ok(track)
}

/// Detects the format from the extension (`.toml`) or the header line.
pub fn detect(path: &Path, text: &str) -> Result<TrackFormat> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
    {
        return Ok(TrackFormat::Procedural);
    }
    let header = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    let names = header_names(header);
    let has = |c: &str| names.iter().any(|n| n == c);
    if has("s_m") && has("theta_rad") {
        Ok(TrackFormat::Tum3d)
    } else if has("right_bound_x") {
        Ok(TrackFormat::TumBounds)
    } else if has("x_m") && has("w_tr_right_m") {
        Ok(TrackFormat::RacetrackDb)
    } else {
        Err(Error::parse(
            path.display(),
            1,
            format!(
                "cannot tell the track format from the header {header:?}; expected TUM 3D columns (s_m, x_m, …), TUM bounds (right_bound_x, …) or racetrack-database (x_m, y_m, w_tr_right_m, w_tr_left_m), or a .toml procedural track"
            ),
        ))
    }
}

fn header_names(line: &str) -> Vec<String> {
    line.trim()
        .trim_start_matches('#')
        .split(',')
        .map(|s| s.trim().to_string())
        .collect()
}

/// A parsed CSV table: the columns asked for, each with the line number of every row.
struct Table {
    cols: Vec<Vec<f64>>,
    lines: Vec<usize>,
}

/// Reads a comma-separated table with a header line, extracting `wanted` columns by name.
fn read_table(text: &str, path: &str, wanted: &[&str]) -> Result<Table> {
    let mut it = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((hline, header)) = it.next() else {
        return Err(Error::parse(path, 0, "the file is empty"));
    };
    let names = header_names(header);
    let mut idx = Vec::with_capacity(wanted.len());
    for w in wanted {
        match names.iter().position(|n| n == w) {
            Some(k) => idx.push(k),
            None => {
                return Err(Error::parse(
                    path,
                    hline + 1,
                    format!("missing column {w:?} in the header (found {names:?})"),
                ));
            }
        }
    }
    let mut cols = vec![Vec::new(); wanted.len()];
    let mut lines = Vec::new();
    for (ln, line) in it {
        let ln = ln + 1;
        if line.trim_start().starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(Error::parse(
                path,
                ln,
                format!("expected {} fields, found {}", names.len(), fields.len()),
            ));
        }
        for (c, &k) in idx.iter().enumerate() {
            let v: f64 = fields[k].parse().map_err(|_| {
                Error::parse(
                    path,
                    ln,
                    format!("column {}: {:?} is not a number", wanted[c], fields[k]),
                )
            })?;
            if !v.is_finite() {
                return Err(Error::parse(
                    path,
                    ln,
                    format!("column {}: value {v} is not finite", wanted[c]),
                ));
            }
            cols[c].push(v);
        }
        lines.push(ln);
    }
    if lines.len() < 4 {
        return Err(Error::parse(
            path,
            0,
            format!("a track needs at least 4 data rows, found {}", lines.len()),
        ));
    }
    Ok(Table { cols, lines })
}

/// Checks that rows map to consecutive lines (so that `Origin::first_line + row` is exact).
fn origin_for(path: &str, t: &Table) -> Origin {
    let consecutive = t.lines.windows(2).all(|w| w[1] == w[0] + 1);
    Origin {
        path: path.to_string(),
        first_line: if consecutive { t.lines[0] } else { 0 },
    }
}

/// Parses the TUM 3D track-data format (all 15 columns).
pub fn parse_tum3d(text: &str, path: &str, name: &str) -> Result<Track> {
    let t = read_table(text, path, &COLUMNS)?;
    let mut nodes = TrackNodes::default();
    for (dst, src) in nodes.columns_mut().into_iter().zip(t.cols.iter()) {
        *dst = src.clone();
    }
    Track::from_nodes(name, nodes, origin_for(path, &t))
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Builds the ribbon from 3D left/right boundary pairs (as the reference's track generation does):
/// the reference line is the midpoint, n̂ points from it to the left bound (kept exact, so the
/// edges pass through the bounds), the tangent is the forward difference made orthogonal to n̂,
/// b = t × n̂; s is the cumulative chord length and the Euler derivatives forward differences.
pub fn parse_bounds(text: &str, path: &str, name: &str) -> Result<Track> {
    let t = read_table(text, path, &BOUNDS_COLUMNS)?;
    let rows = t.lines.len();
    let right: Vec<[f64; 3]> = (0..rows)
        .map(|r| [t.cols[0][r], t.cols[1][r], t.cols[2][r]])
        .collect();
    let left: Vec<[f64; 3]> = (0..rows)
        .map(|r| [t.cols[3][r], t.cols[4][r], t.cols[5][r]])
        .collect();
    let last = rows - 1;
    let gap = norm(sub(left[last], left[0])).max(norm(sub(right[last], right[0])));
    if gap > super::CLOSURE_TOL_M {
        return Err(Error::parse(
            path,
            t.lines[last],
            format!(
                "bounds are not closed: the last pair is {gap:.4} m from the first (the first row must be repeated at the end)"
            ),
        ));
    }
    let mut p = Vec::with_capacity(rows);
    let mut nh = Vec::with_capacity(rows);
    let mut half = Vec::with_capacity(rows);
    for r in 0..rows {
        let mid = scale(
            [
                left[r][0] + right[r][0],
                left[r][1] + right[r][1],
                left[r][2] + right[r][2],
            ],
            0.5,
        );
        let d = sub(left[r], mid);
        let w = norm(d);
        if w <= 1e-6 {
            return Err(Error::parse(
                path,
                t.lines[r],
                "zero track width: left and right bounds coincide",
            ));
        }
        p.push(mid);
        nh.push(scale(d, 1.0 / w));
        half.push(w);
    }
    let mut nodes = TrackNodes::with_rows(rows);
    let mut s = 0.0;
    for r in 0..rows {
        let nxt = if r == last { 1 } else { r + 1 };
        let cur = if r == last { 0 } else { r };
        let seg = sub(p[nxt], p[cur]);
        let len = norm(seg);
        if len <= 1e-9 {
            return Err(Error::parse(
                path,
                t.lines[nxt],
                "duplicate point: the reference line does not advance (zero-length segment)",
            ));
        }
        let tan = scale(seg, 1.0 / len);
        let n_r = nh[r];
        let tp = sub(tan, scale(n_r, dot(tan, n_r)));
        let tn = norm(tp);
        if tn < 1e-6 {
            return Err(Error::parse(
                path,
                t.lines[r],
                "the boundary pair is parallel to the direction of travel",
            ));
        }
        let tp = scale(tp, 1.0 / tn);
        let b = cross(tp, n_r);
        nodes.s[r] = s;
        if r < last {
            s += len;
        }
        nodes.x[r] = p[r][0];
        nodes.y[r] = p[r][1];
        nodes.z[r] = p[r][2];
        nodes.theta[r] = tp[1].atan2(tp[0]);
        nodes.mu[r] = (-tp[2]).clamp(-1.0, 1.0).asin();
        nodes.phi[r] = n_r[2].atan2(b[2]);
        nodes.w_left[r] = half[r];
        nodes.w_right[r] = -half[r];
    }
    unwrap_angles(&mut nodes.theta);
    for r in 0..last {
        let ds = nodes.s[r + 1] - nodes.s[r];
        nodes.dtheta[r] = (nodes.theta[r + 1] - nodes.theta[r]) / ds;
        nodes.dmu[r] = (nodes.mu[r + 1] - nodes.mu[r]) / ds;
        nodes.dphi[r] = (nodes.phi[r + 1] - nodes.phi[r]) / ds;
    }
    nodes.dtheta[last] = nodes.dtheta[0];
    nodes.dmu[last] = nodes.dmu[0];
    nodes.dphi[last] = nodes.dphi[0];
    // The closing row repeats row 0 exactly (same pair), θ one turn on.
    nodes.x[last] = nodes.x[0];
    nodes.y[last] = nodes.y[0];
    nodes.z[last] = nodes.z[0];
    nodes.mu[last] = nodes.mu[0];
    nodes.phi[last] = nodes.phi[0];
    nodes.omega_from_euler();
    Track::from_nodes(name, nodes, origin_for(path, &t))
}

/// Builds a flat, closed ribbon from a racetrack-database centre line: a periodic cubic spline
/// through the points (chord-length parameter) gives a C2 line, smooth heading and curvature;
/// every spline piece is cut into equal parts of at most [`RACETRACK_DB_SPACING_M`], so the
/// file's own points remain nodes. Widths are interpolated linearly between the file's points.
pub fn parse_racetrack_db(text: &str, path: &str, name: &str) -> Result<Track> {
    let t = read_table(text, path, &RACETRACK_DB_COLUMNS)?;
    let (mut xs, mut ys, mut wr, mut wl) = (
        t.cols[0].clone(),
        t.cols[1].clone(),
        t.cols[2].clone(),
        t.cols[3].clone(),
    );
    for r in 0..xs.len() {
        for (col, v) in [("w_tr_right_m", wr[r]), ("w_tr_left_m", wl[r])] {
            if v <= 0.0 || v > plausible::MAX_HALF_WIDTH_M {
                return Err(Error::parse(
                    path,
                    t.lines[r],
                    format!(
                        "column {col}: width {v} must be > 0 and ≤ {} m",
                        plausible::MAX_HALF_WIDTH_M
                    ),
                ));
            }
        }
        for (col, v) in [("x_m", xs[r]), ("y_m", ys[r])] {
            if !plausible::coordinate_ok(v) {
                return Err(Error::parse(
                    path,
                    t.lines[r],
                    format!(
                        "column {col}: value {v:e} is implausible (expected |value| ≤ {:e} m)",
                        plausible::MAX_COORD_M
                    ),
                ));
            }
        }
    }
    // An explicitly closed file repeats its first point: drop the repeat.
    let n0 = xs.len();
    if ((xs[n0 - 1] - xs[0]).powi(2) + (ys[n0 - 1] - ys[0]).powi(2)).sqrt() < 1e-3 {
        xs.pop();
        ys.pop();
        wr.pop();
        wl.pop();
    }
    let n = xs.len();
    let mut u = vec![0.0; n];
    for i in 1..=n {
        let j = i % n;
        let d = ((xs[j] - xs[i - 1]).powi(2) + (ys[j] - ys[i - 1]).powi(2)).sqrt();
        if d <= 1e-6 {
            return Err(Error::parse(
                path,
                t.lines[j],
                "duplicate point: the centre line does not advance",
            ));
        }
        if i < n {
            u[i] = u[i - 1] + d;
        } else {
            u.push(u[n - 1] + d);
        }
    }
    let u_end = u.pop().expect("closing parameter");
    // Checked before the resampling (a node per metre) allocates by it.
    if u_end > plausible::MAX_LENGTH_M {
        return Err(Error::parse(
            path,
            0,
            format!(
                "the centre line is {u_end:.0} m long, more than the {} m a track may have \
                 (rows out of order, or not in metres?)",
                plausible::MAX_LENGTH_M
            ),
        ));
    }
    let sx = PeriodicSpline::new(&u, &xs, u_end);
    let sy = PeriodicSpline::new(&u, &ys, u_end);
    // Arc length of each piece by 8-point Gauss–Legendre on sub-intervals.
    const GL: [(f64, f64); 4] = [
        (0.183_434_642_495_649_8, 0.362_683_783_378_362),
        (0.525_532_409_916_329, 0.313_706_645_877_887_3),
        (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
        (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
    ];
    let speed = |i: usize, tt: f64| {
        let (_, dx, _) = sx.eval_piece(i, tt);
        let (_, dy, _) = sy.eval_piece(i, tt);
        (dx * dx + dy * dy).sqrt()
    };
    let arc = |i: usize, a: f64, b: f64| {
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        GL.iter()
            .map(|(x, w)| w * (speed(i, c - h * x) + speed(i, c + h * x)))
            .sum::<f64>()
            * h
    };
    let mut nodes = TrackNodes::default();
    let mut s_acc = 0.0;
    for i in 0..sx.pieces() {
        let h = sx.piece_len(i);
        let len = arc(i, 0.0, h);
        let k = (len / RACETRACK_DB_SPACING_M).ceil().max(1.0) as usize;
        let mut t_prev = 0.0;
        let mut s_prev = 0.0;
        for q in 0..k {
            // Parameter whose arc length from the piece start is q·len/k (Newton on arc length).
            let target = len * q as f64 / k as f64;
            let mut tt = if q == 0 {
                0.0
            } else {
                t_prev + (target - s_prev) / speed(i, t_prev)
            };
            if q > 0 {
                for _ in 0..8 {
                    let f = s_prev + arc(i, t_prev, tt) - target;
                    tt -= f / speed(i, tt);
                    if f.abs() < 1e-10 {
                        break;
                    }
                }
            }
            let (x, dx, ddx) = sx.eval_piece(i, tt);
            let (y, dy, ddy) = sy.eval_piece(i, tt);
            let sp2 = dx * dx + dy * dy;
            let kappa = (dx * ddy - dy * ddx) / (sp2 * sp2.sqrt());
            let frac = tt / h;
            let j = (i + 1) % n;
            nodes.s.push(s_acc + target);
            nodes.x.push(if q == 0 { xs[i] } else { x });
            nodes.y.push(if q == 0 { ys[i] } else { y });
            nodes.z.push(0.0);
            nodes.theta.push(dy.atan2(dx));
            nodes.mu.push(0.0);
            nodes.phi.push(0.0);
            nodes.dtheta.push(kappa);
            nodes.dmu.push(0.0);
            nodes.dphi.push(0.0);
            nodes.w_right.push(-(wr[i] + frac * (wr[j] - wr[i])));
            nodes.w_left.push(wl[i] + frac * (wl[j] - wl[i]));
            t_prev = tt;
            s_prev = target;
        }
        s_acc += len;
    }
    // Closing row = row 0.
    let first = |c: &Vec<f64>| c[0];
    nodes.s.push(s_acc);
    nodes.x.push(first(&nodes.x));
    nodes.y.push(first(&nodes.y));
    nodes.z.push(0.0);
    let th0 = nodes.theta[0];
    nodes.theta.push(th0);
    nodes.mu.push(0.0);
    nodes.phi.push(0.0);
    let k0 = nodes.dtheta[0];
    nodes.dtheta.push(k0);
    nodes.dmu.push(0.0);
    nodes.dphi.push(0.0);
    let (r0, l0) = (nodes.w_right[0], nodes.w_left[0]);
    nodes.w_right.push(r0);
    nodes.w_left.push(l0);
    let rows = nodes.s.len();
    nodes.omega_x = vec![0.0; rows];
    nodes.omega_y = vec![0.0; rows];
    nodes.omega_z = vec![0.0; rows];
    // The closing row becomes one full turn on.
    unwrap_angles(&mut nodes.theta);
    for r in 0..rows {
        let [ox, oy, oz] = omega(0.0, 0.0, nodes.dtheta[r], 0.0, 0.0);
        nodes.omega_x[r] = ox;
        nodes.omega_y[r] = oy;
        nodes.omega_z[r] = oz;
    }
    Track::from_nodes(name, nodes, Origin::named(path))
}
