//! The offline raceline as the planner sees it (the reference's racing-line window): periodic
//! functions of the arc length (n, n′, n″, χ, V, ṡ, s̈) and the raceline's time law, so that
//! `s_rl(t)` can be read from any start point.
//!
//! As in the reference's global-raceline provider, the line's own columns — n, χ, V and
//! the velocity-frame accelerations a_x, a_y — are interpolated linearly at the queried arc
//! length, and the Frenet quantities ṡ, s̈, ṅ, n̈ are derived there with the point-mass
//! kinematics (Rowold et al. 2023) from the track's Ω_z and Ω_z′ *at that arc length* (the same
//! values the planner's kinematics use). A candidate that follows the line therefore has exactly
//! the line's V, χ, a_x and a_y wherever it is sampled. Differencing ṡ and n′ between the line's
//! nodes instead (and interpolating them linearly) does not: where the reference line's curvature
//! changes within a node interval (tight corners of a centre line on a coarse grid) the recovered
//! accelerations were off by several m/s², up to 100× the limits, and the planner found every
//! candidate near the line over the grip limits.

use std::sync::Arc;

use griprace_env_core::error::{Error, Result};
use griprace_env_core::track::{Track, TrackSample};

use crate::raceline::Raceline;

/// Racing-line quantities at one arc length.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RlPoint {
    /// Lateral offset n [m].
    pub n: f64,
    /// dn/ds [-].
    pub dn: f64,
    /// d²n/ds² [1/m].
    pub ddn: f64,
    /// Velocity heading relative to the track [rad].
    pub chi: f64,
    /// Speed [m/s].
    pub v: f64,
    /// ṡ [m/s].
    pub s_dot: f64,
    /// s̈ [m/s²].
    pub s_ddot: f64,
}

/// Sub-steps of the time law per node interval: at most this spacing [m].
const TIME_STEP_M: f64 = 0.5;

/// The raceline on its uniform, closed s grid, with the derived columns the planner needs.
#[derive(Debug, Clone)]
pub struct RacingLine {
    track: Arc<Track>,
    length: f64,
    ds: f64,
    lap_time: f64,
    /// Per node: n, χ, V, a_x, a_y, n′ = tan χ (1 − nΩ_z), side by side (one look-up reads
    /// two adjacent rows).
    rows: Vec<[f64; 6]>,
    /// Sub-steps of the time law per node interval.
    sub: usize,
    /// Time at each sub-step `k·ds/sub`, `t[0] = 0`, increasing; `t(s + L) = t(s) + lap_time`.
    t: Vec<f64>,
    /// For each bucket of width `lap_time / t_buckets.len()`, the last sub-step at or before
    /// its start (where [`RacingLine::s_at_time`]'s search begins: O(1) instead of a binary
    /// search).
    t_buckets: Vec<u32>,
    /// Buckets per second of the time law.
    buckets_per_s: f64,
    /// The time law's sub-step `ds / sub` [m].
    h: f64,
}

impl RacingLine {
    /// Builds the planner's view of `line` (computed on `track`): at any arc length, χ, V, a_x
    /// and a_y linearly interpolated between the nodes, n by the cubic Hermite through the
    /// nodes' n and n′, and ṡ = V cos χ/(1 − nΩ_z),
    /// n′ = tan χ (1 − nΩ_z), s̈ and n″ from the accelerations by the point-mass kinematics with
    /// the track's Ω_z, Ω_z′ there (see the [module docs](self)); the time law is the trapezoid of
    /// 1/ṡ on sub-steps of at most 0.5 m. A line off the uniform grid `k·L/N` (a reference CSV
    /// on its own track grid) is resampled onto it. Errors: fewer than 3 nodes, s not strictly
    /// increasing within [0, L), columns of other lengths than s, non-finite or non-positive ṡ.
    pub fn new(track: &Track, line: &Raceline) -> Result<RacingLine> {
        let nn = line.s.len();
        let length = track.length();
        if nn < 3 {
            return Err(Error::invalid("racing line: fewer than 3 nodes"));
        }
        let cols_ok = [&line.n, &line.chi, &line.v, &line.ax, &line.ay]
            .iter()
            .all(|c| c.len() == nn);
        if !cols_ok {
            return Err(Error::invalid(format!(
                "racing line: the n, χ, V, a_x and a_y columns must have {nn} entries (as s)"
            )));
        }
        let ds = length / nn as f64;
        // Off the uniform grid k·L/N (a reference CSV on its track's own grid): resample.
        let uniform = line
            .s
            .iter()
            .enumerate()
            .all(|(k, &s)| (s - k as f64 * ds).abs() <= 1e-6 * length.max(1.0));
        let resampled;
        let line = if uniform {
            line
        } else {
            resampled = resample(line, length, nn)?;
            &resampled
        };
        let sub = ((ds / TIME_STEP_M).ceil() as usize).max(1);
        let dn: Vec<f64> = (0..nn)
            .map(|k| line.chi[k].tan() * (1.0 - line.n[k] * track.sample(line.s[k]).omega_z))
            .collect();
        let mut rl = RacingLine {
            track: Arc::new(track.clone()),
            length,
            ds,
            lap_time: 0.0,
            rows: (0..nn)
                .map(|k| {
                    [
                        line.n[k],
                        line.chi[k],
                        line.v[k],
                        line.ax[k],
                        line.ay[k],
                        dn[k],
                    ]
                })
                .collect(),
            sub,
            t: Vec::new(),
            t_buckets: Vec::new(),
            buckets_per_s: 0.0,
            h: ds / sub as f64,
        };
        // Time law: the trapezoid of 1/ṡ on the sub-steps.
        let m = nn * sub;
        let h = ds / sub as f64;
        let mut inv = Vec::with_capacity(m + 1);
        for k in 0..=m {
            let s = (k % m) as f64 * h;
            let sd = rl.at(s).s_dot;
            if !(sd.is_finite() && sd > 0.0) {
                return Err(Error::invalid(format!(
                    "racing line: ṡ = {sd} at s = {s} m must be finite and > 0"
                )));
            }
            inv.push(1.0 / sd);
        }
        let mut t = vec![0.0; m];
        for k in 1..m {
            t[k] = t[k - 1] + 0.5 * h * (inv[k - 1] + inv[k]);
        }
        rl.lap_time = t[m - 1] + 0.5 * h * (inv[m - 1] + inv[m]);
        let width = rl.lap_time / m as f64;
        let mut k = 0usize;
        rl.t_buckets = (0..m)
            .map(|b| {
                let tb = b as f64 * width;
                while k + 1 < m && t[k + 1] <= tb {
                    k += 1;
                }
                k as u32
            })
            .collect();
        rl.buckets_per_s = m as f64 / rl.lap_time;
        rl.t = t;
        Ok(rl)
    }

    /// Lap length [m].
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Lap time of the line's time law [s] (within the trapezoid's error of the line's own).
    pub fn lap_time(&self) -> f64 {
        self.lap_time
    }

    /// Node index and weight of arc length `s` (any real; wrapped).
    #[inline]
    fn locate(&self, s: f64) -> (usize, usize, f64) {
        let nn = self.rows.len();
        // Within the lap already (the planner's wrapped s): the remainder is s (fmod is exact).
        let s = if s >= 0.0 && s < self.length {
            s
        } else {
            s.rem_euclid(self.length)
        };
        let x = s / self.ds;
        // x ≥ 0 (or NaN): truncation is the floor, without its call.
        let i = (x as usize).min(nn - 1);
        (i, (i + 1) % nn, (x - i as f64).clamp(0.0, 1.0))
    }

    /// The racing line at arc length `s` (periodic; see [`RacingLine::new`]).
    #[inline]
    pub fn at(&self, s: f64) -> RlPoint {
        self.at_sample(s, &self.track.sample(s))
    }

    /// [`RacingLine::at`] with the track's sample `tr` at `s` already at hand.
    #[inline]
    pub(crate) fn at_sample(&self, s: f64, tr: &TrackSample) -> RlPoint {
        let (i, j, w) = self.locate(s);
        let (a, b) = (&self.rows[i], &self.rows[j]);
        let f = |k: usize| a[k] + w * (b[k] - a[k]);
        let (chi, v, ax, ay) = (f(1), f(2), f(3), f(4));
        // n: the cubic Hermite through the nodes' n and n′ (a chord of the curved line would
        // lie centimetres off the n′ given below, a lateral error for the tracker).
        let (w2, w3) = (w * w, w * w * w);
        let n = (2.0 * w3 - 3.0 * w2 + 1.0) * a[0]
            + (w3 - 2.0 * w2 + w) * self.ds * a[5]
            + (3.0 * w2 - 2.0 * w3) * b[0]
            + (w3 - w2) * self.ds * b[5];
        // The point-mass kinematics (as `EgoState::from_velocity_frame`).
        let (oz, doz) = (tr.omega_z, tr.domega_z);
        let q = 1.0 - n * oz;
        let (sc, cc) = chi.sin_cos();
        let s_dot = v * cc / q;
        let n_dot = v * sc;
        let chi_dot = if v > 1e-9 {
            (ay - v * oz * s_dot) / v
        } else {
            0.0
        };
        let s_ddot =
            ((ax * cc - v * sc * chi_dot) * q + v * cc * (n_dot * oz + n * doz * s_dot)) / (q * q);
        let n_ddot = ax * sc + v * cc * chi_dot;
        let dn = n_dot / s_dot;
        RlPoint {
            n,
            dn,
            ddn: (n_ddot - dn * s_ddot) / (s_dot * s_dot),
            chi,
            v,
            s_dot,
            s_ddot,
        }
    }

    /// Time of the line at arc length `s`, unwrapped: `time_at(s + L) = time_at(s) + lap_time`.
    #[inline]
    pub fn time_at(&self, s: f64) -> f64 {
        let laps = (s / self.length).floor();
        let m = self.t.len();
        let x = s.rem_euclid(self.length) / (self.ds / self.sub as f64);
        let i = (x.floor() as usize).min(m - 1);
        let w = (x - i as f64).clamp(0.0, 1.0);
        let tj = if i + 1 == m {
            self.lap_time
        } else {
            self.t[i + 1]
        };
        laps * self.lap_time + self.t[i] + w * (tj - self.t[i])
    }

    /// Arc length (unwrapped) at which the line's time law reaches `time` (inverse of
    /// [`RacingLine::time_at`]).
    pub fn s_at_time(&self, time: f64) -> f64 {
        // Within the first lap (clear of its end, where time / lap_time could round to 1):
        // no lap to take off.
        let (laps, r) = if time >= 0.0 && time < self.lap_time * (1.0 - 1e-12) {
            (0.0, time)
        } else {
            let laps = (time / self.lap_time).floor();
            (laps, time - laps * self.lap_time)
        };
        let m = self.t.len();
        // The last sub-step at or before r (0 if none): the bucket's, walked forward (and back,
        // for rounding at a bucket's edge); the same index as a binary search.
        let nb = self.t_buckets.len();
        let b = ((r * self.buckets_per_s) as usize).min(nb - 1);
        let mut i = self.t_buckets[b] as usize;
        while i + 1 < m && self.t[i + 1] <= r {
            i += 1;
        }
        while i > 0 && self.t[i] > r {
            i -= 1;
        }
        let (t0, t1) = (
            self.t[i],
            if i + 1 < m {
                self.t[i + 1]
            } else {
                self.lap_time
            },
        );
        let w = if t1 > t0 {
            ((r - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        laps * self.length + (i as f64 + w) * self.h
    }
}

/// `line`'s columns n, χ, V, a_x, a_y linearly interpolated (periodically) onto the uniform
/// grid of `nn` nodes over `length`.
fn resample(line: &Raceline, length: f64, nn: usize) -> Result<Raceline> {
    let m = line.s.len();
    if line.s.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan())
        || line.s[m - 1] >= length
        || line.s[0] < 0.0
    {
        return Err(Error::invalid(
            "racing line: s must increase strictly within [0, track length)",
        ));
    }
    let ds = length / nn as f64;
    let mut out = line.clone();
    for k in 0..nn {
        let s = k as f64 * ds;
        let i = line.s.partition_point(|&x| x <= s);
        let (a, b, sa, sb) = if i == 0 {
            (m - 1, 0, line.s[m - 1] - length, line.s[0])
        } else if i == m {
            (m - 1, 0, line.s[m - 1], line.s[0] + length)
        } else {
            (i - 1, i, line.s[i - 1], line.s[i])
        };
        let w = (s - sa) / (sb - sa);
        out.s[k] = s;
        out.n[k] = line.n[a] + w * (line.n[b] - line.n[a]);
        out.chi[k] = line.chi[a] + w * (line.chi[b] - line.chi[a]);
        out.v[k] = line.v[a] + w * (line.v[b] - line.v[a]);
        out.ax[k] = line.ax[a] + w * (line.ax[b] - line.ax[a]);
        out.ay[k] = line.ay[a] + w * (line.ay[b] - line.ay[a]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use griprace_env_core::track::builtin;
    use proptest::prelude::*;

    use super::*;
    use crate::raceline::SolveStatus;

    /// A line on the built-in ring with a speed that varies along the lap (so the time law's
    /// steps are uneven), the planner's view of it, built once for all cases.
    static RING_LINE: std::sync::LazyLock<RacingLine> = std::sync::LazyLock::new(ring_line);

    fn ring_line() -> RacingLine {
        let track = builtin::get("ring").unwrap();
        let nn = 400;
        let ds = track.length() / nn as f64;
        let s: Vec<f64> = (0..nn).map(|k| k as f64 * ds).collect();
        let v: Vec<f64> = s
            .iter()
            .map(|s| 40.0 + 25.0 * (s / track.length() * std::f64::consts::TAU * 3.0).sin())
            .collect();
        let zeros = vec![0.0; nn];
        let line = Raceline {
            s,
            v,
            n: zeros.clone(),
            chi: zeros.clone(),
            ax: zeros.clone(),
            ay: zeros.clone(),
            jx: zeros.clone(),
            jy: zeros.clone(),
            t: zeros,
            lap_time: 0.0,
            status: SolveStatus::FixedPath,
            iterations: 0,
            solve_time_s: 0.0,
            max_violation: 0.0,
        };
        RacingLine::new(&track, &line).unwrap()
    }

    /// `s_at_time` with the binary search its buckets replace.
    fn s_at_time_reference(rl: &RacingLine, time: f64) -> f64 {
        let laps = (time / rl.lap_time).floor();
        let r = time - laps * rl.lap_time;
        let m = rl.t.len();
        let i = rl.t.partition_point(|&x| x <= r).clamp(1, m) - 1;
        let (t0, t1) = (rl.t[i], if i + 1 < m { rl.t[i + 1] } else { rl.lap_time });
        let w = if t1 > t0 {
            ((r - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        laps * rl.length + (i as f64 + w) * (rl.ds / rl.sub as f64)
    }

    proptest! {
        /// The bucketed search finds the binary search's sub-step, bit for bit, at any time,
        /// at the sub-steps' own times and just beside them.
        #[test]
        fn s_at_time_equals_the_binary_search(x in -2.0f64..3.0, k in 0usize..100_000, side in 0usize..3) {
            let rl = &*RING_LINE;
            let time = x * rl.lap_time;
            prop_assert_eq!(rl.s_at_time(time).to_bits(), s_at_time_reference(rl, time).to_bits());
            let tk = rl.t[k % rl.t.len()];
            let at = [tk, tk.next_down(), tk.next_up()][side];
            prop_assert_eq!(rl.s_at_time(at).to_bits(), s_at_time_reference(rl, at).to_bits());
        }
    }
}
