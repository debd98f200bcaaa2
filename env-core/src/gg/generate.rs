//! Generation of the g-g-g-v tables from vehicle parameters (quasi-steady double track),
//! after the reference's g-g-g-v generation (TUM's AV21 parameters, one NLP per (V, g̃, α); see
//! ARCHITECTURE.md, References), with a reduced solver that computes the full 20 × 20 × 250 grid
//! in seconds instead of core-hours.
//!
//! # Model (our restatement of the reference's quasi-steady double-track NLP)
//!
//! For one speed V and apparent gravity g̃, and a ray at vehicle-frame angle α (measured from
//! the +a_y axis, α = +π/2 pure acceleration), the acceleration is `a_x = ρ sin α`,
//! `a_y = ρ cos α`. The quasi-steady double-track car (body velocities u, v with
//! `u² + v² = V²`, yaw rate `ω = a_y / u`, steer δ) must then balance:
//!
//! * wheel loads — four *linear* equations, solved explicitly: total load
//!   `ΣN = m g̃ + F_Lf + F_Lr`; pitch `a N_f − b N_r = −m a_x h + a F_Lf − b F_Lr`; total roll
//!   `(N_fl − N_fr) + (N_rl − N_rr) = 2 m a_y h / T`; front roll share
//!   `N_fl − N_fr = 2 ε m a_y h / T`. Aero at the axles, `F_L· = ½ ρ_air C_L·A u²`, drag
//!   `F_D = ½ ρ_air C_D A u²`;
//! * the drive/brake split: a total longitudinal force F_x is shared by
//!   `k_t(a_x) = (1 − k_d) + k_d (½ + ½ tanh(10 a_x))`, `k_d = γ/(1+γ)`, as
//!   `F_x,f· = ½ (1 − k_t) F_x`, `F_x,r· = ½ k_t F_x` (open differentials);
//! * slip angles from the wheel-centre velocities (left wheels at `u + Tω/2`):
//!   `λ_f· = δ − (v + aω)/(u ± Tω/2)`, `λ_r· = −(v − bω)/(u ± Tω/2)`;
//! * each tyre must deliver its longitudinal share at its own longitudinal slip κ under
//!   combined slip (`TireState::forces`, option A, σ_x = κ/(1+κ), σ_y = tan λ/(1+κ));
//! * body balances (small steer angle, as in the reference):
//!   `m a_x = F_x − (F_y,fl + F_y,fr) δ − F_D`, `m a_y = ΣF_y + (F_x,fl + F_x,fr) δ`, and
//!   the yaw moment `−a (F_y,f + F_x,f δ) + b F_y,r + (T/2)(F_y,fl − F_y,fr) δ = 0` (the F_x
//!   terms of the open differential cancel).
//!
//! With ρ fixed this leaves a square system of 7 equations (4 tyre shares, 3 balances) in 7
//! unknowns `(v, δ, F_x, κ_fl, κ_fr, κ_rl, κ_rr)`, solved by a damped Newton method with a
//! finite-difference Jacobian. A solution is *feasible* when every inequality of the
//! reference NLP holds: `|κ| ≤ κ*(N)` and `|λ| ≤ λ*(N)` (the pure-slip force peaks at the
//! wheel's load, our exact replacement of the reference's B-spline slip map), `|δ| ≤ δ_max`,
//! `F_x u ≤ P_max`, `u ≤ v_max`, `0 ≤ N ≤ N_max`. The largest feasible ρ along the ray is the
//! reference's maximum of `a_x² + a_y²`: we find it by a bracketing search (geometric
//! expansion, then regula falsi on the largest normalised constraint value when both ends
//! converged, bisection when Newton failed, e.g. past a combined-slip fold), warm-started from
//! the previous ray's solution. Rays are swept over α ∈ [−π/2, π/2] (the a_y ≥ 0 half).
//!
//! Lateral tyre sign: the reference script combines its slip-angle definition with the
//! negative ISO `p_Ky1`, so its lateral force is `F_y = −F(λ)` where `F` is our (odd,
//! positive-slope) tyre curve. That is not a pure mirror: it flips the sign of the slip-angle
//! difference `λ_f − λ_r` in the steering requirement `δ ≈ L ω/u ± (λ_f − λ_r)`, which matters
//! wherever δ_max binds (low speed). [`GenerateOptions::tum_lateral_sign`] (default `true`)
//! reproduces the shipped tables; `false` gives the physically signed tyre.
//!
//! # Frames, mirroring, resampling (as the reference's generation)
//!
//! With the body slip `β = atan(|v|/|u|)` each ray's vehicle-frame point becomes
//! `a_x^vel = cos β a_x + sin β a_y`, `a_y^vel = −sin β a_x + cos β a_y`. The half diagram is
//! mirrored (`a_y → −a_y`), every point gets its angle `atan2(a_x, a_y)`, and a_x, a_y are
//! resampled separately by periodic linear interpolation onto `n_alpha` angles
//! `linspace(−π, π, n_alpha)`; `ρ = √(a_x² + a_y²)`. Rays that did not converge are dropped
//! (counted in [`GeneratedTables::failed`]).
//!
//! # Diamond (the reference's diamond representation, Rowold et al. 2023)
//!
//! [`fit_diamond`] fits `(p, a_x,min, a_x,max, a_y,max)` to the polar ρ(α) as an inner
//! approximation, see its documentation.
//!
//! # Parallelism and determinism
//!
//! The (V, g̃) pairs are independent and computed in parallel with rayon; each pair is a
//! fixed sequential sweep, so the output is bit-identical for any number of threads.

// Dense index loops read like the equations; `!(x > 0)` deliberately rejects NaN too.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::time::Instant;

use rayon::prelude::*;

use super::{GgTables, Limits};
use crate::error::{Error, Result};
use crate::vehicle::params::{G, TireParams, VehicleParams};
use crate::vehicle::tire::TireState;

/// Options of [`generate`]. `Default` is the reference's shipped AV21 grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerateOptions {
    /// Speeds V [m/s], strictly increasing, finite, > 0 (default `linspace(10, 90, 20)`).
    pub v: Vec<f64>,
    /// Apparent gravities g̃ [m/s²], strictly increasing, finite, > 0
    /// (default `linspace(0.5 g, 3.5 g, 20)`, g = 9.81).
    pub g: Vec<f64>,
    /// Number of output polar angles `linspace(−π, π, n_alpha)`, ≥ 8 (default 250).
    pub n_alpha: usize,
    /// Number of rays solved on the a_y ≥ 0 half, `linspace(−π/2, π/2, n_half)`, ≥ 8
    /// (default 250, as the reference).
    pub n_half: usize,
    /// Grip factor θ applied to both tyre axes (LMUX, LMUY), finite, in (0, 3] (default 1).
    pub theta: f64,
    /// Worker threads; `None` uses rayon's global pool (default `None`).
    pub threads: Option<usize>,
    /// Relative tolerance of the radius search along each ray, in [1e-8, 1e-2]
    /// (default 1e-4).
    pub tol: f64,
    /// Use the reference script's lateral tyre sign (`F_y = −F(λ)`, see the module docs);
    /// `true` reproduces the shipped tables (default `true`).
    pub tum_lateral_sign: bool,
}

/// `n` evenly spaced values from `a` to `b` inclusive (numpy `linspace`).
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![a],
        _ => {
            let d = (b - a) / (n - 1) as f64;
            (0..n)
                .map(|i| if i + 1 == n { b } else { a + d * i as f64 })
                .collect()
        }
    }
}

impl Default for GenerateOptions {
    fn default() -> Self {
        GenerateOptions {
            v: linspace(10.0, 90.0, 20),
            g: linspace(0.5 * G, 3.5 * G, 20),
            n_alpha: 250,
            n_half: 250,
            theta: 1.0,
            threads: None,
            tol: 1e-4,
            tum_lateral_sign: true,
        }
    }
}

impl GenerateOptions {
    /// Checks every option; the error names the option and its valid range.
    pub fn validate(&self) -> Result<()> {
        for (name, axis) in [("v", &self.v), ("g", &self.g)] {
            if axis.is_empty() {
                return Err(Error::invalid(format!(
                    "GenerateOptions.{name} is empty: needs at least 1 value"
                )));
            }
            for (i, &x) in axis.iter().enumerate() {
                if !(x.is_finite() && x > 0.0) {
                    return Err(Error::invalid(format!(
                        "GenerateOptions.{name}[{i}] = {x} must be finite and > 0"
                    )));
                }
                if i > 0 && x <= axis[i - 1] {
                    return Err(Error::invalid(format!(
                        "GenerateOptions.{name} must be strictly increasing ({name}[{}] = {} ≥ \
                         {name}[{i}] = {x})",
                        i - 1,
                        axis[i - 1]
                    )));
                }
            }
        }
        if !(8..=100_000).contains(&self.n_alpha) {
            return Err(Error::invalid(format!(
                "GenerateOptions.n_alpha = {} must lie in [8, 100000]",
                self.n_alpha
            )));
        }
        if !(8..=100_000).contains(&self.n_half) {
            return Err(Error::invalid(format!(
                "GenerateOptions.n_half = {} must lie in [8, 100000]",
                self.n_half
            )));
        }
        if !(self.theta.is_finite() && self.theta > 0.0 && self.theta <= 3.0) {
            return Err(Error::invalid(format!(
                "GenerateOptions.theta = {} must be finite and lie in (0, 3]",
                self.theta
            )));
        }
        if !(self.tol.is_finite() && (1e-8..=1e-2).contains(&self.tol)) {
            return Err(Error::invalid(format!(
                "GenerateOptions.tol = {} must lie in [1e-8, 1e-2]",
                self.tol
            )));
        }
        if let Some(t) = self.threads
            && !(1..=1024).contains(&t)
        {
            return Err(Error::invalid(format!(
                "GenerateOptions.threads = {t} must lie in [1, 1024] (or be None)"
            )));
        }
        Ok(())
    }
}

/// The generated velocity-frame tables (the layout of the reference's shipped tables).
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratedTables {
    /// Speeds V [m/s].
    pub v: Vec<f64>,
    /// Apparent gravities g̃ [m/s²].
    pub g: Vec<f64>,
    /// Polar angles `linspace(−π, π, n_alpha)` [rad].
    pub alpha: Vec<f64>,
    /// Polar radius ρ [m/s²], flat `[iv][ig][ia]`, velocity frame.
    pub rho: Vec<f64>,
    /// Diamond a_x,max [m/s²], flat `[iv][ig]`.
    pub ax_max: Vec<f64>,
    /// Diamond a_x,min [m/s²] (< 0), flat `[iv][ig]`.
    pub ax_min: Vec<f64>,
    /// Diamond a_y,max [m/s²], flat `[iv][ig]`.
    pub ay_max: Vec<f64>,
    /// Diamond exponent p ∈ [1, 2], flat `[iv][ig]`.
    pub p: Vec<f64>,
    /// Rays (of `nv·ng·n_half`) whose radius search did not converge; they were dropped.
    pub failed: usize,
    /// Wall-clock time of the generation [s].
    pub seconds: f64,
}

impl GeneratedTables {
    /// ρ at grid indices; NaN when out of range.
    pub fn rho_at(&self, iv: usize, ig: usize, ia: usize) -> f64 {
        let (ng, na) = (self.g.len(), self.alpha.len());
        if iv >= self.v.len() || ig >= ng || ia >= na {
            return f64::NAN;
        }
        self.rho[(iv * ng + ig) * na + ia]
    }

    /// The diamond of cell (iv, ig); all NaN when out of range.
    pub fn limits_at(&self, iv: usize, ig: usize) -> Limits {
        let ng = self.g.len();
        if iv >= self.v.len() || ig >= ng {
            let n = f64::NAN;
            return Limits {
                ax_min: n,
                ax_max: n,
                ay_max: n,
                p: n,
            };
        }
        let k = iv * ng + ig;
        Limits {
            ax_min: self.ax_min[k],
            ax_max: self.ax_max[k],
            ay_max: self.ay_max[k],
            p: self.p[k],
        }
    }

    /// Converts into validated [`GgTables`] (fails when a table has fewer than 2 speeds or
    /// gravities, see [`GgTables::from_raw`]).
    pub fn to_tables(&self) -> Result<GgTables> {
        GgTables::from_raw(
            self.v.clone(),
            self.g.clone(),
            self.alpha.clone(),
            self.rho.clone(),
            self.ax_max.clone(),
            self.ax_min.clone(),
            self.ay_max.clone(),
            self.p.clone(),
        )
    }
}

// ------------------------------------------------------------------------------------------
// The quasi-steady double-track car.

/// Force scale of the residuals [N].
const FS: f64 = 1000.0;
/// Scale of the F_x unknown [N].
const FX_SCALE: f64 = 1.0e4;
/// Number of unknowns / equations of the reduced system.
const NX: usize = 7;

/// The parameters the solver needs, flattened.
struct Car {
    m: f64,
    h: f64,
    a: f64,
    b: f64,
    l: f64,
    t: f64,
    eps: f64,
    kd: f64,
    p_max: f64,
    delta_max: f64,
    v_max: f64,
    q_d: f64,
    q_lf: f64,
    q_lr: f64,
    tire: TireParams,
    theta: f64,
    fy_sign: f64,
    /// `z*` of the longitudinal and lateral axes (see [`z_peak`]).
    z_peak: (f64, f64),
}

/// Operating condition of one ray.
#[derive(Clone, Copy)]
struct Cond {
    /// Speed V.
    vv: f64,
    /// Apparent gravity g̃.
    g: f64,
    ax: f64,
    ay: f64,
}

/// Everything the feasibility test needs at a point of the reduced system.
struct Eval {
    r: [f64; NX],
    u: f64,
    loads: [f64; 4],
    lam: [f64; 4],
    fx_total: f64,
}

impl Car {
    fn new(params: &VehicleParams, opts: &GenerateOptions) -> Car {
        let c = &params.chassis;
        let mut tire = params.tire.clone();
        tire.slide_floor = 0.0;
        let half_rho = 0.5 * c.rho_air;
        Car {
            m: c.m,
            h: c.h,
            a: c.a,
            b: c.b,
            l: c.a + c.b,
            t: c.track_width,
            eps: c.epsilon,
            kd: 1.0 - 1.0 / (1.0 + c.gamma),
            p_max: c.p_max,
            delta_max: c.delta_max,
            v_max: c.v_max,
            q_d: half_rho * c.c_d_a,
            q_lf: half_rho * c.c_lf_a,
            q_lr: half_rho * c.c_lr_a,
            theta: opts.theta,
            fy_sign: if opts.tum_lateral_sign { -1.0 } else { 1.0 },
            z_peak: (
                z_peak(tire.p_cx1, tire.p_ex1),
                z_peak(tire.p_cy1, tire.p_ey1),
            ),
            tire,
        }
    }

    /// Wheel loads (fl, fr, rl, rr) at body speed u.
    fn loads(&self, c: &Cond, u: f64) -> [f64; 4] {
        let u2 = u * u;
        let (flf, flr) = (self.q_lf * u2, self.q_lr * u2);
        let sum = self.m * c.g + flf + flr;
        let nf = (self.b * sum - self.m * c.ax * self.h + self.a * flf - self.b * flr) / self.l;
        let nr = sum - nf;
        let d = 2.0 * self.m * c.ay * self.h / self.t;
        let df = self.eps * d;
        let dr = d - df;
        [
            0.5 * (nf + df),
            0.5 * (nf - df),
            0.5 * (nr + dr),
            0.5 * (nr - dr),
        ]
    }

    /// Rear share k_t of the longitudinal force.
    fn kt(&self, ax: f64) -> f64 {
        (1.0 - self.kd) + self.kd * (0.5 + 0.5 * (10.0 * ax).tanh())
    }

    /// The residuals of the reduced system; `None` when the point is outside the domain
    /// (|v| ≥ V or a wheel moving backwards).
    fn eval(&self, c: &Cond, x: &[f64; NX], states: Option<&[TireState; 4]>) -> Option<Eval> {
        let (v, delta, fx) = (x[0], x[1], x[2] * FX_SCALE);
        let u2 = c.vv * c.vv - v * v;
        if !(u2 > 0.0) {
            return None;
        }
        let u = u2.sqrt();
        let om = c.ay / u;
        let half = 0.5 * self.t * om;
        let (ul, ur) = (u + half, u - half);
        if !(ul > 0.0 && ur > 0.0) {
            return None;
        }
        let loads = self.loads(c, u);
        let lam = [
            delta - (v + self.a * om) / ul,
            delta - (v + self.a * om) / ur,
            -(v - self.b * om) / ul,
            -(v - self.b * om) / ur,
        ];
        let kt = self.kt(c.ax);
        let sf = 0.5 * (1.0 - kt) * fx;
        let sr = 0.5 * kt * fx;
        let shares = [sf, sf, sr, sr];
        let mut fy = [0.0; 4];
        let mut r = [0.0; NX];
        for i in 0..4 {
            let st = match states {
                Some(s) => s[i],
                None => self.tire.state(loads[i], self.theta, self.theta),
            };
            let k = x[3 + i];
            let d = 1.0 + k;
            if !(d > 0.0) || lam[i].abs() >= FRAC_PI_2 {
                return None;
            }
            let f = st.forces(k / d, lam[i].tan() / d);
            fy[i] = self.fy_sign * f.fy;
            r[i] = (f.fx - shares[i]) / FS;
        }
        let fd = self.q_d * u2;
        let fyf = fy[0] + fy[1];
        let fyr = fy[2] + fy[3];
        r[4] = (fx - fyf * delta - fd - self.m * c.ax) / FS;
        r[5] = (fyf + fyr + 2.0 * sf * delta - self.m * c.ay) / FS;
        r[6] = (0.5 * self.t * (fy[0] - fy[1]) * delta - self.a * (2.0 * sf * delta + fyf)
            + self.b * fyr)
            / FS;
        Some(Eval {
            r,
            u,
            loads,
            lam,
            fx_total: fx,
        })
    }

    /// Damped Newton on the reduced system from `x`; `Some` on convergence.
    fn newton(&self, c: &Cond, mut x: [f64; NX]) -> Option<([f64; NX], Eval)> {
        // The tyre coefficients depend on the loads, i.e. on v through the aero only: cache
        // them per iterate (exact, because `eval` recomputes them when v changes).
        let mut e = self.eval(c, &x, None)?;
        let mut norm = inf_norm(&e.r);
        for _ in 0..30 {
            if norm < 1e-8 {
                return Some((x, e));
            }
            let mut jac = [[0.0; NX]; NX];
            let states = self.states(c, &x);
            for j in 0..NX {
                let h = if j == 0 {
                    1e-7 * c.vv.max(1.0)
                } else {
                    1e-7 * (1.0 + x[j].abs())
                };
                let mut xp = x;
                xp[j] += h;
                // v changes the loads (aero); the other unknowns do not.
                let ep = if j == 0 {
                    self.eval(c, &xp, None)
                } else {
                    self.eval(c, &xp, states.as_ref())
                };
                let ep = ep?;
                for i in 0..NX {
                    jac[i][j] = (ep.r[i] - e.r[i]) / h;
                }
            }
            let mut dx = e.r.map(|r| -r);
            if !solve(&mut jac, &mut dx) {
                return None;
            }
            // Limit the step to keep slips and angles in a sane range.
            let big = dx[1]
                .abs()
                .max(dx[3..].iter().fold(0.0, |m: f64, d| m.max(d.abs())));
            let mut s = if big > 0.2 { 0.2 / big } else { 1.0 };
            let mut accepted = false;
            for _ in 0..12 {
                let mut xn = x;
                for j in 0..NX {
                    xn[j] += s * dx[j];
                }
                if let Some(en) = self.eval(c, &xn, None) {
                    let nn = inf_norm(&en.r);
                    if nn < norm || nn < 1e-8 {
                        x = xn;
                        e = en;
                        norm = nn;
                        accepted = true;
                        break;
                    }
                }
                s *= 0.5;
            }
            if !accepted {
                return None;
            }
        }
        (norm < 1e-8).then_some((x, e))
    }

    fn states(&self, c: &Cond, x: &[f64; NX]) -> Option<[TireState; 4]> {
        let u2 = c.vv * c.vv - x[0] * x[0];
        if !(u2 > 0.0) {
            return None;
        }
        let loads = self.loads(c, u2.sqrt());
        Some(loads.map(|n| self.tire.state(n, self.theta, self.theta)))
    }

    /// The largest normalised constraint value (≤ 0 ⇔ feasible).
    fn violation(&self, x: &[f64; NX], e: &Eval) -> f64 {
        let mut g = x[1].abs() / self.delta_max - 1.0;
        if e.fx_total > 0.0 {
            g = g.max(e.fx_total * e.u / self.p_max - 1.0);
        }
        g = g.max(e.u / self.v_max - 1.0);
        for i in 0..4 {
            let n = e.loads[i];
            g = g.max(-n / self.tire.n0).max(n / self.tire.n_max - 1.0);
            let st = self.tire.state(n, self.theta, self.theta);
            let (kmax, lmax) = self.slip_limits(&st);
            g = g.max(x[3 + i].abs() / kmax - 1.0);
            g = g.max(e.lam[i].abs() / lmax - 1.0);
        }
        g
    }

    /// The load-dependent slip limits κ*(N), λ*(N): the pure-slip force peaks, bounded by the
    /// parameter file's search bounds. The peak theoretical slip is `z*/B` with `z*` depending
    /// on (C, E) only, so it is precomputed.
    fn slip_limits(&self, st: &TireState) -> (f64, f64) {
        let kmax = if st.x.b > 0.0 && self.z_peak.0.is_finite() {
            let sx = self.z_peak.0 / st.x.b;
            if sx < 1.0 {
                (sx / (1.0 - sx)).min(self.tire.kappa_max)
            } else {
                self.tire.kappa_max
            }
        } else {
            self.tire.kappa_max
        };
        let lmax = if st.y.b > 0.0 && self.z_peak.1.is_finite() {
            (self.z_peak.1 / st.y.b).atan().min(self.tire.lambda_max)
        } else {
            self.tire.lambda_max
        };
        (kmax, lmax)
    }
}

/// `z*` with `z − E (z − atan z) = tan(π / 2C)`: the peak of `sin(C atan(·))` in units of
/// 1/B; infinite when C ≤ 1 (no peak).
fn z_peak(c: f64, e: f64) -> f64 {
    if c <= 1.0 {
        return f64::INFINITY;
    }
    let target = (FRAC_PI_2 / c).tan();
    let f = |z: f64| z - e * (z - z.atan()) - target;
    // Increasing for E ≤ 1: bracket and bisect (once per generation).
    let (mut lo, mut hi) = (0.0, 1.0);
    while f(hi) < 0.0 && hi < 1e12 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn inf_norm(r: &[f64; NX]) -> f64 {
    r.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

/// Gaussian elimination with partial pivoting; `false` when singular.
fn solve(a: &mut [[f64; NX]; NX], b: &mut [f64; NX]) -> bool {
    for k in 0..NX {
        let mut p = k;
        for i in k + 1..NX {
            if a[i][k].abs() > a[p][k].abs() {
                p = i;
            }
        }
        if !(a[p][k].abs() > 1e-14) {
            return false;
        }
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..NX {
            let f = a[i][k] / a[k][k];
            if f != 0.0 {
                for j in k..NX {
                    a[i][j] -= f * a[k][j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..NX).rev() {
        let mut s = b[k];
        for j in k + 1..NX {
            s -= a[k][j] * b[j];
        }
        b[k] = s / a[k][k];
    }
    b.iter().all(|v| v.is_finite())
}

/// One solved ray: the radius, the unknowns and the body speeds.
#[derive(Clone, Copy)]
struct Ray {
    rho: f64,
    x: [f64; NX],
    u: f64,
}

/// Largest radius ever tried [m/s²] (a sanity cap far above any tyre limit).
const RHO_CAP: f64 = 400.0;

impl Car {
    /// Solves at radius `rho` along `alpha` from `x0`; returns the solution and its
    /// constraint value.
    fn try_at(&self, vv: f64, g: f64, alpha: f64, rho: f64, x0: [f64; NX]) -> Option<(Ray, f64)> {
        let c = Cond {
            vv,
            g,
            ax: rho * alpha.sin(),
            ay: rho * alpha.cos(),
        };
        let (x, e) = self.newton(&c, x0)?;
        let viol = self.violation(&x, &e);
        Some((Ray { rho, x, u: e.u }, viol))
    }

    /// The largest feasible radius along `alpha`, warm-started from `prev`.
    fn solve_ray(&self, vv: f64, g: f64, alpha: f64, prev: Option<Ray>, tol: f64) -> Option<Ray> {
        // Lower end: the previous ray's optimum scaled down a little, else ρ = 0.
        let mut lo: Option<(Ray, f64)> = None;
        if let Some(p) = prev {
            for f in [0.995, 0.95] {
                if let Some((r, gv)) = self.try_at(vv, g, alpha, f * p.rho, p.x)
                    && gv <= 0.0
                {
                    lo = Some((r, gv));
                    break;
                }
            }
        }
        let (mut lo, mut g_lo) = match lo {
            Some(l) => l,
            None => {
                let kt = self.kt(0.0);
                let fd = self.q_d * vv * vv;
                let share = |s: f64| s * fd / (self.tire.p_kx1 * self.tire.n0 * 1.5);
                let x0 = [
                    0.0,
                    0.0,
                    fd / FX_SCALE,
                    share(0.5 * (1.0 - kt)),
                    share(0.5 * (1.0 - kt)),
                    share(0.5 * kt),
                    share(0.5 * kt),
                ];
                let (r, gv) = self.try_at(vv, g, alpha, 0.0, x0)?;
                if gv > 0.0 {
                    return None;
                }
                (r, gv)
            }
        };
        let mut prev_lo: Option<Ray> = None;
        // Expansion.
        let mut step = (0.01 * lo.rho).max(0.5);
        let mut hi: (f64, Option<f64>);
        loop {
            let rho = lo.rho + step;
            if rho > RHO_CAP {
                return Some(lo);
            }
            let x0 = predict(&lo, prev_lo.as_ref(), rho);
            match self.try_at(vv, g, alpha, rho, x0) {
                Some((r, gv)) if gv <= 0.0 => {
                    prev_lo = Some(lo);
                    lo = r;
                    g_lo = gv;
                    step *= 2.0;
                }
                Some((_, gv)) => {
                    hi = (rho, Some(gv));
                    break;
                }
                None => {
                    hi = (rho, None);
                    break;
                }
            }
        }
        // Refinement: regula falsi (Illinois) on the constraint value, else bisection.
        let mut side = 0i32;
        let mut g_lo_w = g_lo;
        for _ in 0..80 {
            let w = hi.0 - lo.rho;
            if w <= tol * hi.0.max(1.0) {
                break;
            }
            let mut rho = 0.5 * (lo.rho + hi.0);
            if let Some(gh) = hi.1 {
                let denom = gh - g_lo_w;
                if denom > 0.0 {
                    let t = (-g_lo_w / denom).clamp(0.05, 0.95);
                    rho = lo.rho + t * w;
                }
            }
            let x0 = predict(&lo, prev_lo.as_ref(), rho);
            match self.try_at(vv, g, alpha, rho, x0) {
                Some((r, gv)) if gv <= 0.0 => {
                    prev_lo = Some(lo);
                    lo = r;
                    g_lo = gv;
                    g_lo_w = gv;
                    if side == -1
                        && let Some(gh) = hi.1.as_mut()
                    {
                        *gh *= 0.5;
                    }
                    side = -1;
                }
                Some((_, gv)) => {
                    hi = (rho, Some(gv));
                    if side == 1 {
                        g_lo_w *= 0.5;
                    } else {
                        g_lo_w = g_lo;
                    }
                    side = 1;
                }
                None => {
                    hi = (rho, None);
                    side = 0;
                }
            }
        }
        Some(lo)
    }
}

/// Linear extrapolation of the unknowns to radius `rho` from the last two accepted points.
fn predict(lo: &Ray, prev: Option<&Ray>, rho: f64) -> [f64; NX] {
    match prev {
        Some(p) if lo.rho - p.rho > 1e-12 => {
            let t = ((rho - lo.rho) / (lo.rho - p.rho)).min(2.0);
            let mut x = lo.x;
            for j in 0..NX {
                x[j] += t * (lo.x[j] - p.x[j]);
            }
            x
        }
        _ => lo.x,
    }
}

/// Velocity-frame (a_x, a_y) of every converged ray of one (V, g̃) pair and the number of
/// failed rays; an interrupt stops it between rays.
fn solve_pair(
    car: &Car,
    vv: f64,
    g: f64,
    opts: &GenerateOptions,
) -> Result<(Vec<(f64, f64)>, usize)> {
    let angles = linspace(-FRAC_PI_2, FRAC_PI_2, opts.n_half);
    let mut pts = Vec::with_capacity(angles.len());
    let mut failed = 0;
    let mut prev: Option<Ray> = None;
    for &al in &angles {
        // Once per ray: a pair takes up to a second on a loaded machine, too long to wait for
        // an interrupt.
        crate::cancel::check("the g-g-g-v generation")?;
        match car.solve_ray(vv, g, al, prev, opts.tol) {
            Some(r) => {
                let (ax, ay) = (r.rho * al.sin(), r.rho * al.cos());
                let beta = (r.x[0].abs() / r.u.abs()).atan();
                let (sb, cb) = beta.sin_cos();
                pts.push((cb * ax + sb * ay, -sb * ax + cb * ay));
                prev = Some(r);
            }
            None => {
                failed += 1;
                prev = None;
            }
        }
    }
    Ok((pts, failed))
}

/// Mirrors the half diagram and resamples a_x, a_y onto `alpha` (periodic linear
/// interpolation in the polar angle); returns ρ per angle.
fn resample(pts: &[(f64, f64)], alpha: &[f64]) -> Vec<f64> {
    let mut all: Vec<(f64, f64, f64)> = Vec::with_capacity(2 * pts.len());
    for &(ax, ay) in pts {
        for (x, y) in [(ax, ay), (ax, -ay)] {
            all.push((x.atan2(y).rem_euclid(TAU), x, y));
        }
    }
    if all.is_empty() {
        return vec![f64::NAN; alpha.len()];
    }
    all.sort_by(|p, q| p.0.total_cmp(&q.0));
    let n = all.len();
    alpha
        .iter()
        .map(|&a| {
            let a = a.rem_euclid(TAU);
            // First point with angle > a.
            let k = all.partition_point(|p| p.0 <= a);
            let (p0, p1, span) = if k == 0 || k == n {
                let p0 = all[n - 1];
                (p0, all[0], all[0].0 + TAU - p0.0)
            } else {
                (all[k - 1], all[k], all[k].0 - all[k - 1].0)
            };
            let mut d = a - p0.0;
            if d < 0.0 {
                d += TAU;
            }
            let t = if span > 1e-15 { d / span } else { 0.0 };
            let x = p0.1 + t * (p1.1 - p0.1);
            let y = p0.2 + t * (p1.2 - p0.2);
            (x * x + y * y).sqrt()
        })
        .collect()
}

/// Generates the velocity-frame polar tables and their diamonds for every (V, g̃) of `opts`,
/// in parallel over the pairs. See the module docs for the method.
pub fn generate(params: &VehicleParams, opts: &GenerateOptions) -> Result<GeneratedTables> {
    let t0 = Instant::now();
    params
        .validate()
        .map_err(|e| Error::invalid(format!("vehicle parameters: {e}")))?;
    opts.validate()?;
    let car = Car::new(params, opts);
    let alpha = linspace(-PI, PI, opts.n_alpha);
    let pairs: Vec<(f64, f64)> = opts
        .v
        .iter()
        .flat_map(|&v| opts.g.iter().map(move |&g| (v, g)))
        .collect();
    let work = || -> Vec<Result<(Vec<f64>, Limits, usize)>> {
        pairs
            .par_iter()
            .map(|&(v, g)| {
                let (pts, failed) = solve_pair(&car, v, g, opts)?;
                if pts.len() < 3 {
                    return Err(Error::invalid(format!(
                        "g-g-g-v generation failed at V = {v}, g̃ = {g}: only {} of {} rays \
                         converged",
                        pts.len(),
                        opts.n_half
                    )));
                }
                let rho = resample(&pts, &alpha);
                let lim = fit_diamond(&alpha, &rho)?;
                Ok((rho, lim, failed))
            })
            .collect()
    };
    let results = match opts.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Error::invalid(format!("GenerateOptions.threads = {n}: {e}")))?
            .install(work),
        None => work(),
    };
    let np = pairs.len();
    let mut out = GeneratedTables {
        v: opts.v.clone(),
        g: opts.g.clone(),
        alpha,
        rho: Vec::with_capacity(np * opts.n_alpha),
        ax_max: Vec::with_capacity(np),
        ax_min: Vec::with_capacity(np),
        ay_max: Vec::with_capacity(np),
        p: Vec::with_capacity(np),
        failed: 0,
        seconds: 0.0,
    };
    for r in results {
        let (rho, lim, failed) = r?;
        out.rho.extend_from_slice(&rho);
        out.ax_max.push(lim.ax_max);
        out.ax_min.push(lim.ax_min);
        out.ay_max.push(lim.ay_max);
        out.p.push(lim.p);
        out.failed += failed;
    }
    out.seconds = t0.elapsed().as_secs_f64();
    Ok(out)
}

// ------------------------------------------------------------------------------------------
// Diamond fit.

/// One constraint/objective point of the diamond fit, folded onto [−π/2, π/2].
struct FitPoint {
    ln_s: f64,
    ln_c: f64,
    s: f64,
    rho: f64,
    ln_rho: f64,
    /// a_x > 0 side (subject to the a_x,max cap).
    accel: bool,
    /// Counts in the objective (the table angle lies on the a_y ≥ 0 half; the folded
    /// a_y < 0 half only constrains).
    obj: bool,
}

/// Fits the reference's diamond `(p, a_x,min, a_x,max, a_y,max)` (Rowold et al. 2023) to one
/// polar table ρ(α) (α from +a_y, velocity frame) as an **inner** approximation.
///
/// In polar form the diamond boundary is `ρ_d(α) = ((|sin α|/|a_x,min|)^p +
/// (|cos α|/a_y,max)^p)^{−1/p}`, capped by `a_x,max / sin α` for α > 0. Every table angle is
/// folded onto the a_y ≥ 0 half (`α → ±π − α` for |α| > π/2, the diamond being symmetric in
/// a_y) and must satisfy `ρ_d ≤ ρ`; the fit maximises `Σ ρ_d²` over these points within the
/// bounds `p ∈ [1, 2]`, `|a_x,min| ≤ ρ(−π/2)`, `a_x,max ≤ ρ(π/2)`, `a_y,max ≤ ρ(0)`. Our
/// solver: for fixed (p, |a_x,min|, a_y,max) the best a_x,max is explicit (the smallest
/// `ρ sin α` over the accelerating points that the uncapped shape would violate); the three
/// remaining parameters are found by nested coarse grids refined by golden-section search,
/// where a_y,max is restricted to the values keeping the braking half inside.
///
/// Errors when the slices differ in length, have fewer than 8 angles, or hold non-finite or
/// non-positive radii.
pub fn fit_diamond(alpha: &[f64], rho: &[f64]) -> Result<Limits> {
    if alpha.len() != rho.len() {
        return Err(Error::invalid(format!(
            "fit_diamond: alpha has {} values but rho has {}",
            alpha.len(),
            rho.len()
        )));
    }
    if alpha.len() < 8 {
        return Err(Error::invalid(format!(
            "fit_diamond: needs at least 8 angles, got {}",
            alpha.len()
        )));
    }
    for (i, (&a, &r)) in alpha.iter().zip(rho).enumerate() {
        if !(a.is_finite() && r.is_finite() && r > 0.0) {
            return Err(Error::invalid(format!(
                "fit_diamond: alpha[{i}] = {a}, rho[{i}] = {r}: angles must be finite and radii \
                 finite and > 0"
            )));
        }
    }
    let pts: Vec<FitPoint> = alpha
        .iter()
        .zip(rho)
        .map(|(&a, &r)| {
            let mut a = (a + PI).rem_euclid(TAU) - PI;
            let obj = a.abs() <= FRAC_PI_2 + 1e-12;
            if a > FRAC_PI_2 {
                a = PI - a;
            } else if a < -FRAC_PI_2 {
                a = -PI - a;
            }
            let (s, c) = a.sin_cos();
            let (s, c) = (s.abs(), c.abs());
            FitPoint {
                ln_s: s.max(1e-300).ln(),
                ln_c: c.max(1e-300).ln(),
                s,
                rho: r,
                ln_rho: r.ln(),
                accel: a > 0.0,
                obj,
            }
        })
        .collect();
    let interp = |target: f64| -> f64 { interp_periodic(alpha, rho, target) };
    let (rb, r0, ra) = (interp(-FRAC_PI_2), interp(0.0), interp(FRAC_PI_2));
    let fit = DiamondFit {
        pts: &pts,
        ra_bound: ra,
    };
    // Nested search: p → |a_x,min| → a_y,max (a_x,max explicit).
    let best_y = |c: &PowCache, am: f64| -> (f64, f64, f64) {
        let yb = fit.y_bound(c, am, r0);
        let (y, j) = maximise(|y| fit.objective(c, am, y).0, 0.3 * yb, yb, 5, 8);
        (y, j, fit.objective(c, am, y).1)
    };
    let best_a =
        |c: &PowCache| -> (f64, f64) { maximise(|am| best_y(c, am).1, 0.3 * rb, rb, 5, 7) };
    let (p, _) = maximise(|p| best_a(&fit.cache(p)).1, 1.0, 2.0, 6, 7);
    let c = fit.cache(p);
    let (am, _) = best_a(&c);
    let (y, _, x) = best_y(&c, am);
    Ok(Limits {
        ax_min: -am,
        ax_max: x,
        ay_max: y,
        p,
    })
}

struct DiamondFit<'a> {
    pts: &'a [FitPoint],
    ra_bound: f64,
}

/// Per-exponent powers of the fit points: `|sin α|^p`, `|cos α|^p`, `ρ^−p`.
struct PowCache {
    p: f64,
    sp: Vec<f64>,
    cp: Vec<f64>,
    rinv: Vec<f64>,
}

impl DiamondFit<'_> {
    fn cache(&self, p: f64) -> PowCache {
        PowCache {
            p,
            sp: self.pts.iter().map(|q| (p * q.ln_s).exp()).collect(),
            cp: self.pts.iter().map(|q| (p * q.ln_c).exp()).collect(),
            rinv: self.pts.iter().map(|q| (-p * q.ln_rho).exp()).collect(),
        }
    }

    /// The largest a_y,max keeping the braking half (α ≤ 0) inside, capped by ρ(0).
    fn y_bound(&self, c: &PowCache, am: f64, r0: f64) -> f64 {
        let ia = am.powf(-c.p);
        let mut worst = 0.0f64;
        for (k, q) in self.pts.iter().enumerate() {
            if q.accel {
                continue;
            }
            // (c/Y)^p ≥ ρ^−p − (s/A)^p =: r  ⇔  Y^−p ≥ r / c^p
            let r = c.rinv[k] - c.sp[k] * ia;
            if r > 0.0 {
                worst = worst.max(r / c.cp[k].max(1e-300));
            }
        }
        let yb = if worst > 0.0 {
            worst.powf(-1.0 / c.p).min(r0)
        } else {
            r0
        };
        // Shrink by a hair so that rounding keeps the shape inside.
        yb * (1.0 - 1e-12)
    }

    /// Objective Σ ρ_d² and the a_x,max it implies; −∞ when the braking half is violated.
    fn objective(&self, c: &PowCache, am: f64, y: f64) -> (f64, f64) {
        let (ia, iy) = (am.powf(-c.p), y.powf(-c.p));
        let mut x = self.ra_bound;
        for (k, q) in self.pts.iter().enumerate() {
            let sum = c.sp[k] * ia + c.cp[k] * iy;
            if sum < c.rinv[k] * (1.0 - 1e-12) {
                if !q.accel || q.s <= 0.0 {
                    return (f64::NEG_INFINITY, 0.0);
                }
                x = x.min(q.rho * q.s);
            }
        }
        let x = x.max(0.0);
        let e = -2.0 / c.p;
        let mut j = 0.0;
        for (k, q) in self.pts.iter().enumerate().filter(|(_, q)| q.obj) {
            let r2 = (c.sp[k] * ia + c.cp[k] * iy).powf(e);
            let cap = x / q.s;
            j += if q.accel && q.s > 0.0 {
                r2.min(cap * cap)
            } else {
                r2
            };
        }
        (j, x)
    }
}

/// Maximises `f` on [lo, hi]: a grid of `n_grid` points, then golden-section refinement
/// (`n_golden` steps) around the best grid point. Returns (argmax, max).
fn maximise(
    f: impl Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    n_grid: usize,
    n_golden: usize,
) -> (f64, f64) {
    let grid = linspace(lo, hi, n_grid);
    let vals: Vec<f64> = grid.iter().map(|&x| f(x)).collect();
    let mut k = 0;
    for i in 1..vals.len() {
        if vals[i] > vals[k] {
            k = i;
        }
    }
    let (mut best_x, mut best_f) = (grid[k], vals[k]);
    let mut a = grid[k.saturating_sub(1)];
    let mut b = grid[(k + 1).min(grid.len() - 1)];
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b - phi * (b - a);
    let mut x2 = a + phi * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..n_golden {
        if f1 > best_f {
            (best_x, best_f) = (x1, f1);
        }
        if f2 > best_f {
            (best_x, best_f) = (x2, f2);
        }
        if f1 >= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - phi * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + phi * (b - a);
            f2 = f(x2);
        }
    }
    for (x, fx) in [(x1, f1), (x2, f2)] {
        if fx > best_f {
            (best_x, best_f) = (x, fx);
        }
    }
    (best_x, best_f)
}

/// Periodic linear interpolation of ρ(α) at `target` (α sorted ascending, period 2π).
fn interp_periodic(alpha: &[f64], rho: &[f64], target: f64) -> f64 {
    let mut pts: Vec<(f64, f64)> = alpha
        .iter()
        .zip(rho)
        .map(|(&a, &r)| (a.rem_euclid(TAU), r))
        .collect();
    pts.sort_by(|p, q| p.0.total_cmp(&q.0));
    let a = target.rem_euclid(TAU);
    let n = pts.len();
    let k = pts.partition_point(|p| p.0 <= a);
    let (p0, p1) = if k == 0 || k == n {
        (pts[n - 1], pts[0])
    } else {
        (pts[k - 1], pts[k])
    };
    let span = (p1.0 - p0.0).rem_euclid(TAU);
    let d = (a - p0.0).rem_euclid(TAU);
    if span > 1e-15 {
        p0.1 + d / span * (p1.1 - p0.1)
    } else {
        p0.1
    }
}

// ------------------------------------------------------------------------------------------
// Comparison.

/// Accuracy of generated ρ against a reference table of the same layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// RMS of `(ours − ref) / ref` over all cells.
    pub rms_rel: f64,
    /// Largest `|ours − ref| / ref`.
    pub worst_rel: f64,
    /// Indices (iv, ig, ia) of the worst cell.
    pub worst_cell: (usize, usize, usize),
    /// Our ρ at the worst cell [m/s²].
    pub worst_ours: f64,
    /// The reference ρ at the worst cell [m/s²].
    pub worst_ref: f64,
    /// RMS of `ours − ref` [m/s²].
    pub rms_abs: f64,
    /// Largest `|ours − ref|` [m/s²].
    pub max_abs: f64,
    /// Number of compared cells.
    pub cells: usize,
}

/// Compares `ours.rho` with `reference_rho` (same `[iv][ig][ia]` layout). Cells where either
/// value is not finite, or the reference is ≤ 0, count as worst (relative error ∞).
pub fn compare(ours: &GeneratedTables, reference_rho: &[f64]) -> Result<Comparison> {
    if ours.rho.len() != reference_rho.len() {
        return Err(Error::invalid(format!(
            "compare: ours has {} ρ values, the reference {}",
            ours.rho.len(),
            reference_rho.len()
        )));
    }
    let (ng, na) = (ours.g.len(), ours.alpha.len());
    let mut c = Comparison {
        rms_rel: 0.0,
        worst_rel: 0.0,
        worst_cell: (0, 0, 0),
        worst_ours: f64::NAN,
        worst_ref: f64::NAN,
        rms_abs: 0.0,
        max_abs: 0.0,
        cells: reference_rho.len(),
    };
    if c.cells == 0 {
        return Ok(c);
    }
    let (mut s_rel, mut s_abs) = (0.0, 0.0);
    for (k, (&o, &r)) in ours.rho.iter().zip(reference_rho).enumerate() {
        let (rel, abs) = if o.is_finite() && r.is_finite() && r > 0.0 {
            ((o - r).abs() / r, (o - r).abs())
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        s_rel += rel * rel;
        s_abs += abs * abs;
        c.max_abs = c.max_abs.max(abs);
        if rel > c.worst_rel || (k == 0 && rel.is_infinite()) {
            c.worst_rel = rel;
            c.worst_cell = (k / (ng * na), (k / na) % ng, k % na);
            c.worst_ours = o;
            c.worst_ref = r;
        }
    }
    c.rms_rel = (s_rel / c.cells as f64).sqrt();
    c.rms_abs = (s_abs / c.cells as f64).sqrt();
    Ok(c)
}

/// RMS differences of the diamond parameters against a reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiamondComparison {
    /// RMS of a_x,min differences [m/s²].
    pub ax_min: f64,
    /// RMS of a_x,max differences [m/s²].
    pub ax_max: f64,
    /// RMS of a_y,max differences [m/s²].
    pub ay_max: f64,
    /// RMS of exponent differences [-].
    pub p: f64,
}

/// Compares our diamonds with a reference (e.g. the shipped tables).
pub fn compare_diamond(ours: &GeneratedTables, reference: &GgTables) -> Result<DiamondComparison> {
    let (nv, ng) = (ours.v.len(), ours.g.len());
    if reference.v().len() != nv || reference.g().len() != ng {
        return Err(Error::invalid(format!(
            "compare_diamond: ours is {nv}×{ng}, the reference {}×{}",
            reference.v().len(),
            reference.g().len()
        )));
    }
    let mut s = [0.0; 4];
    for iv in 0..nv {
        for ig in 0..ng {
            let (o, r) = (ours.limits_at(iv, ig), reference.limits_at(iv, ig));
            s[0] += (o.ax_min - r.ax_min).powi(2);
            s[1] += (o.ax_max - r.ax_max).powi(2);
            s[2] += (o.ay_max - r.ay_max).powi(2);
            s[3] += (o.p - r.p).powi(2);
        }
    }
    let n = (nv * ng).max(1) as f64;
    Ok(DiamondComparison {
        ax_min: (s[0] / n).sqrt(),
        ax_max: (s[1] / n).sqrt(),
        ay_max: (s[2] / n).sqrt(),
        p: (s[3] / n).sqrt(),
    })
}
