//! The offline raceline as the planner sees it (`tum-methods.md` §5.2–5.3 Step 0): periodic
//! functions of the arc length (n, n′, n″, χ, V, ṡ, s̈) and the raceline's time law, so that
//! `s_rl(t)` can be read from any start point.

use griprace_env_core::error::{Error, Result};
use griprace_env_core::track::Track;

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

/// The raceline on its uniform, closed s grid, with the derived columns the planner needs.
#[derive(Debug, Clone)]
pub struct RacingLine {
    length: f64,
    ds: f64,
    lap_time: f64,
    /// Per node: n, dn, ddn, χ, V, ṡ, s̈.
    cols: [Vec<f64>; 7],
    /// Time at each node, `t[0] = 0`, increasing; `t(s + L) = t(s) + lap_time`.
    t: Vec<f64>,
}

impl RacingLine {
    /// Builds the planner's view of `line` (computed on `track`): n′ = tan χ (1 − nΩ_z) exactly,
    /// n″ and s̈ = ṡ dṡ/ds by periodic central differences. A line off the uniform grid
    /// `k·L/N` (a reference CSV on its own track grid) is resampled onto it. Errors: fewer than 3
    /// nodes, s not strictly increasing within [0, L), non-finite or non-positive ṡ.
    pub fn new(track: &Track, line: &Raceline) -> Result<RacingLine> {
        let nn = line.s.len();
        let length = track.length();
        if nn < 3 {
            return Err(Error::invalid("racing line: fewer than 3 nodes"));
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
        let mut n = Vec::with_capacity(nn);
        let mut dn = Vec::with_capacity(nn);
        let mut sd = Vec::with_capacity(nn);
        for k in 0..nn {
            let oz = track.sample(line.s[k]).omega_z;
            let q = 1.0 - line.n[k] * oz;
            let sdk = line.v[k] * line.chi[k].cos() / q;
            if !(sdk.is_finite() && sdk > 0.0) {
                return Err(Error::invalid(format!(
                    "racing line: ṡ = {sdk} at s = {} m must be finite and > 0",
                    line.s[k]
                )));
            }
            n.push(line.n[k]);
            dn.push(line.chi[k].tan() * q);
            sd.push(sdk);
        }
        let cd = |x: &[f64], k: usize| (x[(k + 1) % nn] - x[(k + nn - 1) % nn]) / (2.0 * ds);
        let ddn: Vec<f64> = (0..nn).map(|k| cd(&dn, k)).collect();
        let sdd: Vec<f64> = (0..nn).map(|k| sd[k] * cd(&sd, k)).collect();
        // Time law: the trapezoid of 1/ṡ (as the raceline's own t and lap time).
        let mut t = vec![0.0; nn];
        for k in 1..nn {
            t[k] = t[k - 1] + 0.5 * ds * (1.0 / sd[k - 1] + 1.0 / sd[k]);
        }
        let lap_time = t[nn - 1] + 0.5 * ds * (1.0 / sd[nn - 1] + 1.0 / sd[0]);
        Ok(RacingLine {
            length,
            ds,
            lap_time,
            cols: [n, dn, ddn, line.chi.clone(), line.v.clone(), sd, sdd],
            t,
        })
    }

    /// Lap length [m].
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Lap time of the line [s].
    pub fn lap_time(&self) -> f64 {
        self.lap_time
    }

    /// Node index and weight of arc length `s` (any real; wrapped).
    #[inline]
    fn locate(&self, s: f64) -> (usize, usize, f64) {
        let nn = self.t.len();
        let x = s.rem_euclid(self.length) / self.ds;
        let i = (x.floor() as usize).min(nn - 1);
        (i, (i + 1) % nn, (x - i as f64).clamp(0.0, 1.0))
    }

    /// The racing line at arc length `s` (periodic, linear between nodes).
    #[inline]
    pub fn at(&self, s: f64) -> RlPoint {
        let (i, j, w) = self.locate(s);
        let c = &self.cols;
        let f = |k: usize| c[k][i] + w * (c[k][j] - c[k][i]);
        RlPoint {
            n: f(0),
            dn: f(1),
            ddn: f(2),
            chi: f(3),
            v: f(4),
            s_dot: f(5),
            s_ddot: f(6),
        }
    }

    /// Time of the line at arc length `s`, unwrapped: `time_at(s + L) = time_at(s) + lap_time`.
    #[inline]
    pub fn time_at(&self, s: f64) -> f64 {
        let laps = (s / self.length).floor();
        let (i, j, w) = self.locate(s);
        let tj = if j == 0 { self.lap_time } else { self.t[j] };
        laps * self.lap_time + self.t[i] + w * (tj - self.t[i])
    }

    /// Arc length (unwrapped) at which the line's time law reaches `time` (inverse of
    /// [`RacingLine::time_at`]).
    pub fn s_at_time(&self, time: f64) -> f64 {
        let laps = (time / self.lap_time).floor();
        let r = time - laps * self.lap_time;
        let nn = self.t.len();
        let i = self.t.partition_point(|&x| x <= r).clamp(1, nn) - 1;
        let (t0, t1) = (
            self.t[i],
            if i + 1 < nn {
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
        laps * self.length + (i as f64 + w) * self.ds
    }
}

/// `line`'s columns n, χ, V linearly interpolated (periodically) onto the uniform grid of `nn`
/// nodes over `length`.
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
    }
    Ok(out)
}
