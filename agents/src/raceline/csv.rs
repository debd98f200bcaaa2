//! The reference CSV layout of racelines (the reference's shipped global racing lines): a header
//! `,s_opt,v_opt,n_opt,chi_opt,ax_opt,ay_opt,jx_opt,jy_opt,t_opt`, then one row per node, the
//! first column an unnamed integer index, every value `%.6f`, and a closing row (the state of
//! node 0 at s = L, t = lap time, zero jerks) as in the shipped racing lines.

use std::fmt::Write as _;
use std::path::Path;

use super::{Raceline, SolveStatus};
use griprace_env_core::error::{Error, Result};
use griprace_env_core::track::Track;

/// The named columns, in file order.
pub const COLUMNS: [&str; 9] = [
    "s_opt", "v_opt", "n_opt", "chi_opt", "ax_opt", "ay_opt", "jx_opt", "jy_opt", "t_opt",
];

/// Agreement of a closing row with row 0 (the printed precision plus rounding).
const CLOSE_TOL: f64 = 2.5e-6;

impl Raceline {
    /// The reference CSV text. A closing row is appended (s = s_0 + (s_{N−1} − s_0)·N/(N−1),
    /// i.e. L on the uniform grid; the state of node 0; jerks 0; t = lap time), so that the
    /// lap time survives the round trip; [`Raceline::from_csv`] removes it again.
    pub fn to_csv(&self) -> String {
        let nn = self.s.len();
        let mut out = String::with_capacity(100 * (nn + 2));
        out.push(',');
        out.push_str(&COLUMNS.join(","));
        out.push('\n');
        let row = |out: &mut String, i: usize, vals: [f64; 9]| {
            let _ = write!(out, "{i}");
            for x in vals {
                let _ = write!(out, ",{x:.6}");
            }
            out.push('\n');
        };
        for k in 0..nn {
            row(
                &mut out,
                k,
                [
                    self.s[k],
                    self.v[k],
                    self.n[k],
                    self.chi[k],
                    self.ax[k],
                    self.ay[k],
                    self.jx[k],
                    self.jy[k],
                    self.t[k],
                ],
            );
        }
        if nn >= 2 {
            let l = self.s[0] + (self.s[nn - 1] - self.s[0]) * nn as f64 / (nn - 1) as f64;
            row(
                &mut out,
                nn,
                [
                    l,
                    self.v[0],
                    self.n[0],
                    self.chi[0],
                    self.ax[0],
                    self.ay[0],
                    0.0,
                    0.0,
                    self.lap_time,
                ],
            );
        }
        out
    }

    /// Writes [`Raceline::to_csv`] to `path`.
    pub fn save_csv(&self, path: &Path) -> Result<()> {
        griprace_env_core::error::write_file(path, self.to_csv().as_bytes())
    }

    /// Parses the reference layout (`path` names the text in errors, which give the line and the
    /// column). The columns are found by name (any order, extra columns ignored); the first
    /// column may be the unnamed index. A closing row (s spaced like the others and the state
    /// v, n, χ, a_x, a_y of row 0 to the printed precision) is removed and its t becomes the lap
    /// time; without one the lap time is t_{N−1} plus a closing interval estimated with
    /// ṡ ≈ V cos χ (use [`Raceline::lap_time_on`] for the exact value). The result has status
    /// [`SolveStatus::FixedPath`], no iterations, no solve time and an unknown (NaN)
    /// `max_violation`.
    pub fn from_csv(text: &str, path: &str) -> Result<Raceline> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines
            .next()
            .ok_or_else(|| Error::parse(path, 0, "empty file: no header row"))?;
        let names: Vec<&str> = header.split(',').map(|f| f.trim()).collect();
        let mut idx = [0usize; 9];
        for (c, want) in COLUMNS.iter().enumerate() {
            idx[c] = names.iter().position(|n| n == want).ok_or_else(|| {
                Error::parse(
                    path,
                    1,
                    format!(
                        "missing column {want:?}; the header has {:?} (expected ,{})",
                        names,
                        COLUMNS.join(",")
                    ),
                )
            })?;
        }
        let mut cols: [Vec<f64>; 9] = Default::default();
        for (li, line) in lines {
            let lno = li + 1;
            let fields: Vec<&str> = line.split(',').map(|f| f.trim()).collect();
            if fields.len() != names.len() {
                return Err(Error::parse(
                    path,
                    lno,
                    format!(
                        "{} fields, the header has {} columns",
                        fields.len(),
                        names.len()
                    ),
                ));
            }
            for (c, &j) in idx.iter().enumerate() {
                let f = fields[j];
                let x: f64 = f.parse().map_err(|_| {
                    Error::parse(
                        path,
                        lno,
                        format!(
                            "column {:?} (field {}): cannot parse {f:?} as a number",
                            COLUMNS[c],
                            j + 1
                        ),
                    )
                })?;
                if !x.is_finite() {
                    return Err(Error::parse(
                        path,
                        lno,
                        format!(
                            "column {:?} (field {}): {x} is not finite",
                            COLUMNS[c],
                            j + 1
                        ),
                    ));
                }
                cols[c].push(x);
            }
            let s = &cols[0];
            if s.len() >= 2 && s[s.len() - 1] <= s[s.len() - 2] {
                return Err(Error::parse(
                    path,
                    lno,
                    format!(
                        "column \"s_opt\": {} does not increase (previous row {})",
                        s[s.len() - 1],
                        s[s.len() - 2]
                    ),
                ));
            }
            if cols[1][cols[1].len() - 1] <= 0.0 {
                return Err(Error::parse(
                    path,
                    lno,
                    format!(
                        "column \"v_opt\": {} must be > 0",
                        cols[1][cols[1].len() - 1]
                    ),
                ));
            }
        }
        let [
            mut s,
            mut v,
            mut n,
            mut chi,
            mut ax,
            mut ay,
            mut jx,
            mut jy,
            mut t,
        ] = cols;
        if s.len() < 2 {
            return Err(Error::parse(
                path,
                0,
                format!("{} data rows; a raceline needs at least 2", s.len()),
            ));
        }
        let nn = s.len();
        let closing = nn >= 3 && {
            let mean = (s[nn - 2] - s[0]) / (nn - 2) as f64;
            let last = s[nn - 1] - s[nn - 2];
            (last - mean).abs() <= 1e-3 * mean + CLOSE_TOL
                && [&v, &n, &chi, &ax, &ay]
                    .iter()
                    .all(|c| (c[nn - 1] - c[0]).abs() <= CLOSE_TOL)
        };
        let lap_time = if closing {
            let lt = t[nn - 1];
            for c in [
                &mut s, &mut v, &mut n, &mut chi, &mut ax, &mut ay, &mut jx, &mut jy, &mut t,
            ] {
                c.pop();
            }
            lt
        } else {
            let m = nn - 1;
            let ds = (s[m] - s[0]) / m as f64;
            t[m] + ds * 0.5 * (1.0 / (v[m] * chi[m].cos()) + 1.0 / (v[0] * chi[0].cos()))
        };
        Ok(Raceline {
            s,
            v,
            n,
            chi,
            ax,
            ay,
            jx,
            jy,
            t,
            lap_time,
            status: SolveStatus::FixedPath,
            iterations: 0,
            solve_time_s: 0.0,
            max_violation: f64::NAN,
        })
    }

    /// Reads a raceline CSV file (see [`Raceline::from_csv`]).
    pub fn load_csv(path: &Path) -> Result<Raceline> {
        let text = griprace_env_core::error::read_to_string(path)?;
        Raceline::from_csv(&text, &path.display().to_string())
    }

    /// The lap time on `track` \[s\]: `Σ Δs · ½(1/ṡ_k + 1/ṡ_{k+1})` over the closed lap with
    /// `ṡ = V cos χ / (1 − nΩ_z(s))` (as the reference measures lap times); the closing interval
    /// runs from the last node to s_0 + L (skipped when the last node already lies there). NaN
    /// for fewer than two nodes.
    pub fn lap_time_on(&self, track: &Track) -> f64 {
        let nn = self.s.len();
        if nn < 2 {
            return f64::NAN;
        }
        let inv = |k: usize| {
            let oz = track.sample(self.s[k]).omega_z;
            (1.0 - self.n[k] * oz) / (self.v[k] * self.chi[k].cos())
        };
        let inv_s: Vec<f64> = (0..nn).map(inv).collect();
        let mut total = 0.0;
        for k in 0..nn - 1 {
            total += (self.s[k + 1] - self.s[k]) * 0.5 * (inv_s[k] + inv_s[k + 1]);
        }
        let gap = self.s[0] + track.length() - self.s[nn - 1];
        if gap > 1e-6 {
            total += gap * 0.5 * (inv_s[nn - 1] + inv_s[0]);
        }
        total
    }
}
