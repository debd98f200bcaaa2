//! The forward–backward speed profile along a fixed path (the reference's point-mass model and
//! g-g-g-v feasibility test; see ARCHITECTURE.md, References).
//!
//! The path is given by its lateral offsets n_k at the nodes of [`grid`]. Its heading follows
//! from `dn/ds = tan χ (1 − nΩ_z)` (fourth-order central differences, periodic) and its curvature from
//! `a_y = V ṡ (dχ/ds + Ω_z) = κ_k V²` with `κ_k = cos χ_k (χ'_k + Ω_z,k) / (1 − n_kΩ_z,k)`.
//! Along the path, `d(V²)/dσ = 2 a_x` with the path length `dσ = ds (1 − nΩ_z)/cos χ`
//! (trapezoidal between nodes), so the node accelerations are
//! `a_x,k = (V_{k+1}² − V_k²) / (2 Δσ_k)` (periodic forward differences).
//!
//! At every node the apparent accelerations of [`apparent_accelerations`] must satisfy the
//! θ-scaled diamond (θ = `gripmap.lookup_smooth(s, n)`, 1 without a map):
//! `|ã_y| ≤ θ a_y,max`, `|ã_x| ≤ a_x,avail(θ-scaled limits, ã_y)` and
//! `ã_x ≤ θ·a_x,max` (θ scales every limit, as in `griprace_env_core::gg::utilisation`).
//! The margin is the one the [`GgLookup`] was built with.
//!
//! Method: (1) the cornering speed of every node (the lowest speed from below at which the
//! lateral row fails, by a scan and bisection, capped at v_max), (2) a forward pass limited by
//! the largest feasible a_x at the node the step starts from, (3) a backward pass limited by the
//! most negative feasible a_x at the node the step starts from (an implicit step, solved by
//! bisection), both around the closed lap starting at the slowest node, repeated until nothing
//! changes (periodic).

use std::time::Instant;

use super::{Raceline, RacelineOptions, SolveStatus};
use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::{GgLookup, Limits, apparent_accelerations};
use griprace_env_core::gripmap::GripMap;
use griprace_env_core::track::{Track, TrackSample};
use griprace_env_core::vehicle::VehicleParams;

/// Lowest speed of a profile [m/s] (the profile never stops).
const V_FLOOR: f64 = 0.5;
/// Speed step of the cornering-speed scan [m/s].
const V_SCAN: f64 = 2.0;
/// Bisection steps (enough for f64 resolution on [0, 200] m/s).
const BISECT: usize = 60;
/// Pass limit of the forward–backward iteration.
const MAX_PASSES: usize = 40;

/// Node arc lengths of the raceline grid: `s_k = k·L/N`, `N = ceil(L/ds)` (at least 3), no
/// closing node. Empty when `ds` is not finite and positive. The OCP uses the same grid.
pub fn grid(track: &Track, ds: f64) -> Vec<f64> {
    if check_grid(track, ds).is_err() {
        return Vec::new();
    }
    let l = track.length();
    let n = ((l / ds).ceil() as usize).max(3);
    (0..n).map(|k| k as f64 * l / n as f64).collect()
}

/// The most nodes of a raceline grid (a 100 km lap at 0.1 m).
pub const MAX_NODES: usize = 1_000_000;

/// Checks that `ds` is finite, > 0 and gives at most [`MAX_NODES`] nodes on `track` (before
/// anything is allocated by it).
pub fn check_grid(track: &Track, ds: f64) -> Result<()> {
    if !(ds.is_finite() && ds > 0.0) {
        return Err(Error::invalid(format!(
            "raceline ds = {ds} must be finite and > 0 m"
        )));
    }
    let n = (track.length() / ds).ceil();
    if n > MAX_NODES as f64 {
        return Err(Error::invalid(format!(
            "raceline ds = {ds} m gives {n:.0} nodes on a {:.0} m track, more than {MAX_NODES}",
            track.length()
        )));
    }
    Ok(())
}

/// d f/ds at node k of a periodic uniform grid of step h: the fourth-order central difference
/// (`(f_{k−2} − 8f_{k−1} + 8f_{k+1} − f_{k+2}) / 12h`; second order on grids of < 5 nodes).
fn deriv(f: &[f64], k: usize, h: f64) -> f64 {
    let nn = f.len();
    let at = |d: isize| f[(k as isize + d).rem_euclid(nn as isize) as usize];
    if nn < 5 {
        return (at(1) - at(-1)) / (2.0 * h);
    }
    (at(-2) - 8.0 * at(-1) + 8.0 * at(1) - at(2)) / (12.0 * h)
}

/// The fixed path at one node.
struct Node {
    tr: TrackSample,
    n: f64,
    chi: f64,
    /// a_y = κ V².
    kappa: f64,
    theta: f64,
    /// Path length to the next node [m].
    dsig: f64,
}

/// Limits at (V, g̃) scaled by θ.
#[inline]
fn scaled(gg: &GgLookup, v: f64, g: f64, theta: f64) -> Limits {
    let l = gg.diamond(v, g);
    Limits {
        ax_min: l.ax_min * theta,
        ax_max: l.ax_max * theta,
        ay_max: l.ay_max * theta,
        p: l.p,
    }
}

impl Node {
    /// (ã_x, ã_y, limits) at speed v and acceleration ax.
    #[inline]
    fn eval(&self, gg: &GgLookup, v: f64, ax: f64) -> (f64, f64, Limits) {
        let ay = self.kappa * v * v;
        let a = apparent_accelerations(&self.tr, self.n, self.chi, v, ax, ay, false);
        (a.ax, a.ay, scaled(gg, v, a.g, self.theta))
    }

    /// Largest (`upper`) or most negative feasible a_x at speed v (g̃ refined at that a_x).
    fn ax_bound(&self, gg: &GgLookup, v: f64, upper: bool) -> f64 {
        let mut ax = 0.0;
        for _ in 0..3 {
            let (axt, ayt, l) = self.eval(gg, v, ax);
            let grav = axt - ax;
            let avail = GgLookup::ax_available(&l, ayt);
            ax = if upper {
                avail.min(l.ax_max) - grav
            } else {
                -avail - grav
            };
        }
        ax
    }

    /// Whether the lateral row holds at speed v (a_x = 0 for g̃).
    fn lateral_ok(&self, gg: &GgLookup, v: f64) -> bool {
        let (_, ayt, l) = self.eval(gg, v, 0.0);
        ayt.abs() <= l.ay_max
    }

    /// The cornering speed: v_max when feasible there, else the first failure of the lateral
    /// row from below (scan, then bisection).
    fn cornering_speed(&self, gg: &GgLookup, v_max: f64) -> f64 {
        if self.lateral_ok(gg, v_max) {
            return v_max;
        }
        if !self.lateral_ok(gg, V_FLOOR) {
            return V_FLOOR;
        }
        let mut lo = V_FLOOR;
        let mut hi = v_max;
        let mut v = V_FLOOR + V_SCAN;
        while v < v_max {
            if !self.lateral_ok(gg, v) {
                hi = v;
                break;
            }
            lo = v;
            v += V_SCAN;
        }
        for _ in 0..BISECT {
            let m = 0.5 * (lo + hi);
            if self.lateral_ok(gg, m) {
                lo = m;
            } else {
                hi = m;
            }
        }
        lo
    }

    /// Worst excess of the three diamond rows at (v, ax) [m/s²].
    fn violation(&self, gg: &GgLookup, v: f64, ax: f64) -> f64 {
        let (axt, ayt, l) = self.eval(gg, v, ax);
        let avail = GgLookup::ax_available(&l, ayt);
        (ayt.abs() - l.ay_max)
            .max(axt.abs() - avail)
            .max(axt - l.ax_max)
            .max(0.0)
    }
}

/// The fastest periodic speed profile along the path `n(s)` (lateral offsets at the nodes of
/// [`grid`]`(track, opts.ds)`) under the θ-scaled g-g-g-v limits of `gg` (its margin applies;
/// θ = `gripmap.lookup_smooth(s, n)`, 1 without a map) and `V ≤ opts.v_max` (default
/// `params.chassis.v_max`). See the [module docs](self) for the model and the method.
///
/// Every column of the [`Raceline`] is filled: χ from the path, a_x from consecutive speeds,
/// a_y = κV², t by the trapezoidal rule on 1/ṡ, jerks from forward differences of a over t
/// (periodic); `status` is [`SolveStatus::FixedPath`], `iterations` the number of passes and
/// `max_violation` the worst excess of the diamond rows and the speed cap over the nodes.
///
/// Errors: invalid options, `n_path` of the wrong length, non-finite offsets, a path outside the
/// track edges or beyond the curvature singularity (1 − nΩ_z ≤ 0), non-positive θ.
pub fn speed_profile(
    track: &Track,
    gg: &GgLookup,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    n_path: &[f64],
    opts: &RacelineOptions,
) -> Result<Raceline> {
    let t0 = Instant::now();
    opts.validate()?;
    check_grid(track, opts.ds)?;
    let v_max = opts.v_max.unwrap_or(params.chassis.v_max);
    if !(v_max.is_finite() && v_max > V_FLOOR) {
        return Err(Error::invalid(format!(
            "speed_profile: v_max = {v_max} must be finite and > {V_FLOOR} m/s"
        )));
    }
    let s = grid(track, opts.ds);
    let nn = s.len();
    if n_path.len() != nn {
        return Err(Error::invalid(format!(
            "speed_profile: n_path has {} values but the grid of track {:?} with ds = {} has {} nodes",
            n_path.len(),
            track.name(),
            opts.ds,
            nn
        )));
    }
    let h = track.length() / nn as f64;
    let samples: Vec<TrackSample> = s.iter().map(|&sk| track.sample(sk)).collect();
    for (k, (&n, tr)) in n_path.iter().zip(&samples).enumerate() {
        if !n.is_finite() {
            return Err(Error::invalid(format!(
                "speed_profile: n_path[{k}] = {n} (s = {:.3} m) is not finite",
                s[k]
            )));
        }
        if n < tr.w_right || n > tr.w_left {
            return Err(Error::invalid(format!(
                "speed_profile: n_path[{k}] = {n} m at s = {:.3} m lies outside the track [{}, {}] m",
                s[k], tr.w_right, tr.w_left
            )));
        }
        if 1.0 - n * tr.omega_z <= 1e-6 {
            return Err(Error::invalid(format!(
                "speed_profile: n_path[{k}] = {n} m at s = {:.3} m is at or beyond the centre of curvature (1 − nΩ_z = {})",
                s[k],
                1.0 - n * tr.omega_z
            )));
        }
    }
    // Heading and curvature of the path.
    let next = |k: usize| (k + 1) % nn;
    let chi: Vec<f64> = (0..nn)
        .map(|k| {
            let dn = deriv(n_path, k, h);
            (dn / (1.0 - n_path[k] * samples[k].omega_z)).atan()
        })
        .collect();
    let mut nodes = Vec::with_capacity(nn);
    for k in 0..nn {
        let tr = samples[k];
        let n = n_path[k];
        let q = 1.0 - n * tr.omega_z;
        let dchi = deriv(&chi, k, h);
        let theta = match gripmap {
            Some(m) => m.lookup_smooth(s[k], n),
            None => 1.0,
        };
        if !(theta.is_finite() && theta > 0.0) {
            return Err(Error::invalid(format!(
                "speed_profile: θ = {theta} at s = {:.3} m, n = {n} m must be finite and > 0",
                s[k]
            )));
        }
        let f = |j: usize| (1.0 - n_path[j] * samples[j].omega_z) / chi[j].cos();
        nodes.push(Node {
            tr,
            n,
            chi: chi[k],
            kappa: chi[k].cos() * (dchi + tr.omega_z) / q,
            theta,
            dsig: h * 0.5 * (f(k) + f(next(k))),
        });
    }
    // (1) cornering speeds.
    let mut v: Vec<f64> = nodes
        .iter()
        .map(|nd| nd.cornering_speed(gg, v_max))
        .collect();
    let k0 = (0..nn).min_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
    // (2)+(3) forward and backward passes around the closed lap until periodic.
    let mut passes = 0;
    loop {
        griprace_env_core::cancel::check("the speed profile")?;
        let mut change: f64 = 0.0;
        for i in 0..nn {
            let k = (k0 + i) % nn;
            let k1 = next(k);
            let hi = nodes[k].ax_bound(gg, v[k], true);
            let cap = (v[k] * v[k] + 2.0 * hi * nodes[k].dsig)
                .max(V_FLOOR * V_FLOOR)
                .sqrt();
            if cap < v[k1] {
                change = change.max(v[k1] - cap);
                v[k1] = cap;
            }
        }
        passes += 1;
        for i in 0..nn {
            let k = (k0 + 2 * nn - 1 - i) % nn;
            let v1 = v[next(k)];
            let nd = &nodes[k];
            let excess = |vk: f64| vk * vk + 2.0 * nd.ax_bound(gg, vk, false) * nd.dsig - v1 * v1;
            if excess(v[k]) > 0.0 {
                let (mut lo, mut hi) = (0.0, v[k]);
                for _ in 0..BISECT {
                    let m = 0.5 * (lo + hi);
                    if excess(m) <= 0.0 {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                let nv = lo.max(V_FLOOR);
                change = change.max(v[k] - nv);
                v[k] = nv;
            }
        }
        passes += 1;
        if change <= 1e-12 || passes >= MAX_PASSES {
            break;
        }
    }
    // Columns.
    let ax: Vec<f64> = (0..nn)
        .map(|k| {
            let v1 = v[next(k)];
            (v1 * v1 - v[k] * v[k]) / (2.0 * nodes[k].dsig)
        })
        .collect();
    let ay: Vec<f64> = (0..nn).map(|k| nodes[k].kappa * v[k] * v[k]).collect();
    let inv_sdot: Vec<f64> = (0..nn)
        .map(|k| (1.0 - nodes[k].n * nodes[k].tr.omega_z) / (v[k] * nodes[k].chi.cos()))
        .collect();
    let dt: Vec<f64> = (0..nn)
        .map(|k| h * 0.5 * (inv_sdot[k] + inv_sdot[next(k)]))
        .collect();
    let mut t = vec![0.0; nn];
    for k in 1..nn {
        t[k] = t[k - 1] + dt[k - 1];
    }
    let lap_time = t[nn - 1] + dt[nn - 1];
    let jx: Vec<f64> = (0..nn).map(|k| (ax[next(k)] - ax[k]) / dt[k]).collect();
    let jy: Vec<f64> = (0..nn).map(|k| (ay[next(k)] - ay[k]) / dt[k]).collect();
    let max_violation = (0..nn)
        .map(|k| nodes[k].violation(gg, v[k], ax[k]).max(v[k] - v_max))
        .fold(0.0, f64::max);
    Ok(Raceline {
        s,
        v,
        n: n_path.to_vec(),
        chi,
        ax,
        ay,
        jx,
        jy,
        t,
        lap_time,
        status: SolveStatus::FixedPath,
        iterations: passes,
        solve_time_s: t0.elapsed().as_secs_f64(),
        max_violation,
    })
}
