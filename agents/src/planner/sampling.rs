//! The sampling-based local planner (`tum-methods.md` §5.3, Ögretmen et al. 2024) with the
//! paper's GripMap extension: the apparent accelerations of every sample are checked against
//! the g-g-g-v limits scaled by θ from the planner's *belief*; grip overuse is a soft cost
//! with its own weight, and the reference's friction filter is an option.
//!
//! What the reference lacks and this planner adds: a collision check of every candidate
//! against the predicted opponent footprints, the lap seam wrapped everywhere (racing-line
//! window, widths, opponent distances), three opponent prediction modes, and no allocation per
//! cycle once the buffers have grown to the configured sampling.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::{GgLookup, apparent_accelerations, utilisation_diamond};
use griprace_env_core::gripmap::GripMap;
use griprace_env_core::track::{Track, TrackSample};
use griprace_env_core::vehicle::G;

use super::kinematics::frenet_to_velocity;
use super::poly::{Quartic, Quintic};
use super::racing_line::RacingLine;
use super::trajectory::{TrajPoint, Trajectory};

/// Every parameter of the planner; the defaults are the reference's (all shipped experiments,
/// `tum-methods.md` §5.3) plus our GripMap, collision and seam extensions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Planning horizon T [s].
    pub horizon: f64,
    /// Time points per candidate (including t = 0 and t = T).
    pub num_samples: usize,
    /// Longitudinal end speeds (the last one is the racing line's).
    pub v_samples: usize,
    /// Lateral end offsets (the last one is the racing line's).
    pub n_samples: usize,
    /// Also generate the raceline-relative set (doubling the candidates).
    pub relative_generation: bool,
    /// Relative longitudinal mode only when |ṡ_rl(0) − ṡ_0| / ṡ_rl(0) is below this.
    pub relative_threshold: f64,
    /// Distance kept between the car's side and the track edge [m].
    pub safety_distance: f64,
    /// Absolute margin added to the limits in the friction filter [m/s²].
    pub gg_abs_margin: f64,
    /// Curvature limit [1/m].
    pub kappa_max: f64,
    /// Lower bound of ṡ at the start of a cycle [m/s].
    pub s_dot_min: f64,
    /// Upper bound of the end speeds [m/s].
    pub v_max: f64,
    /// The largest end speed is `v_end_factor · max(ṡ_0, ṡ_rl(T))` (capped by `v_max`).
    pub v_end_factor: f64,
    /// Weight of the speed deviation from the racing line.
    pub w_v: f64,
    /// Weight of the lateral deviation from the racing line [1/m²].
    pub w_n: f64,
    /// Weight of the opponent proximity cost.
    pub w_p: f64,
    /// Longitudinal decay of the proximity cost [1/m²].
    pub k_s: f64,
    /// Lateral decay of the proximity cost [1/m²].
    pub k_n: f64,
    /// Weight of the grip-overuse cost `Σ max(0, u − 1)² Δt` (u: the θ-scaled diamond norm
    /// `((|ã_x|/θ|a_x,min|)^p + (|ã_y|/θ a_y,max)^p)^{1/p}`; the power-limited a_x,max is left
    /// to the friction filter).
    pub w_grip: f64,
    /// Drop candidates that exceed the θ-scaled limits plus `gg_abs_margin` anywhere (the
    /// reference's friction check; soft: the least-violating one survives).
    pub friction_filter: bool,
    /// The reference's 2D friction check (ã = a, g̃ = g) instead of the 3D apparent accelerations.
    pub friction_2d: bool,
    /// Drop candidates whose footprint overlaps a predicted opponent's (soft: the one with the
    /// fewest overlapping samples survives).
    pub collision_check: bool,
    /// Extra clearance of the collision check, per direction [m].
    pub collision_margin: f64,
    /// Evaluate the candidates on rayon's pool (for larger samplings; off: one thread).
    pub parallel: bool,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            horizon: 3.0,
            num_samples: 30,
            v_samples: 40,
            n_samples: 15,
            relative_generation: true,
            relative_threshold: 0.3,
            safety_distance: 0.2,
            gg_abs_margin: 0.8,
            kappa_max: 0.1,
            s_dot_min: 1.0,
            v_max: 90.0,
            v_end_factor: 1.2,
            w_v: 100.0,
            w_n: 0.1,
            w_p: 5000.0,
            k_s: 0.015,
            k_n: 0.5,
            w_grip: 1000.0,
            friction_filter: true,
            friction_2d: false,
            collision_check: true,
            collision_margin: 0.3,
            parallel: false,
        }
    }
}

impl PlannerConfig {
    /// Checks every field; the message names it and its range.
    pub fn validate(&self) -> Result<()> {
        let checks: [(&str, f64, f64, f64); 15] = [
            ("planner.horizon", self.horizon, 0.1, 30.0),
            (
                "planner.relative_threshold",
                self.relative_threshold,
                0.0,
                10.0,
            ),
            ("planner.safety_distance", self.safety_distance, 0.0, 10.0),
            ("planner.gg_abs_margin", self.gg_abs_margin, 0.0, 50.0),
            ("planner.kappa_max", self.kappa_max, 1e-4, 10.0),
            ("planner.s_dot_min", self.s_dot_min, 0.01, 100.0),
            ("planner.v_max", self.v_max, 1.0, 200.0),
            ("planner.v_end_factor", self.v_end_factor, 1.0, 3.0),
            ("planner.w_v", self.w_v, 0.0, 1e9),
            ("planner.w_n", self.w_n, 0.0, 1e9),
            ("planner.w_p", self.w_p, 0.0, 1e9),
            ("planner.k_s", self.k_s, 0.0, 1e3),
            ("planner.k_n", self.k_n, 0.0, 1e3),
            ("planner.w_grip", self.w_grip, 0.0, 1e12),
            ("planner.collision_margin", self.collision_margin, 0.0, 20.0),
        ];
        for (name, v, lo, hi) in checks {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must lie in [{lo}, {hi}]"
                )));
            }
        }
        let counts = [
            ("planner.num_samples", self.num_samples, 2, 1000),
            ("planner.v_samples", self.v_samples, 2, 1000),
            ("planner.n_samples", self.n_samples, 2, 1000),
        ];
        for (name, v, lo, hi) in counts {
            if !(lo..=hi).contains(&v) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must lie in [{lo}, {hi}]"
                )));
            }
        }
        Ok(())
    }

    /// Number of candidates per cycle.
    pub fn candidates(&self) -> usize {
        let sets = if self.relative_generation { 2 } else { 1 };
        sets * self.v_samples * self.n_samples
    }
}

/// The ego state in Frenet terms at the start of a cycle (`tum-methods.md` §5.3 inputs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EgoState {
    /// Arc length [m] (any real; wrapped internally).
    pub s: f64,
    /// ṡ [m/s].
    pub s_dot: f64,
    /// s̈ [m/s²].
    pub s_ddot: f64,
    /// Lateral offset [m].
    pub n: f64,
    /// ṅ [m/s].
    pub n_dot: f64,
    /// n̈ [m/s²].
    pub n_ddot: f64,
}

impl EgoState {
    /// From the velocity-frame state (V, χ, a_x, a_y) at (s, n) on `track` (`tum-methods.md`
    /// §2.1, planar terms): ṡ = V cos χ/(1 − nΩ_z), ṅ = V sin χ, and their derivatives.
    pub fn from_velocity_frame(
        track: &Track,
        s: f64,
        n: f64,
        v: f64,
        chi: f64,
        ax: f64,
        ay: f64,
    ) -> EgoState {
        let tr = track.sample(s);
        let q = 1.0 - n * tr.omega_z;
        let (sc, cc) = chi.sin_cos();
        let s_dot = v * cc / q;
        let n_dot = v * sc;
        // V χ̇ = a_y − V Ω_z ṡ (χ relative to the track tangent).
        let chi_dot = if v > 1e-9 {
            (ay - v * tr.omega_z * s_dot) / v
        } else {
            0.0
        };
        let s_ddot = ((ax * cc - v * sc * chi_dot) * q
            + v * cc * (n_dot * tr.omega_z + n * tr.domega_z * s_dot))
            / (q * q);
        let n_ddot = ax * sc + v * cc * chi_dot;
        EgoState {
            s,
            s_dot,
            s_ddot,
            n,
            n_dot,
            n_ddot,
        }
    }
}

/// How an opponent's motion over the horizon is predicted (`tum-methods.md` §5.4, plus a
/// given trajectory).
#[derive(Debug, Clone, PartialEq)]
pub enum Prediction {
    /// `s_o(t) = s + v t`, `n_o(t) = n`.
    ConstantSpeed {
        /// Arc length now [m].
        s: f64,
        /// Lateral offset [m].
        n: f64,
        /// Speed along s [m/s].
        v: f64,
    },
    /// Along the racing line's time law scaled by `speed_scale`, at a constant offset from it.
    Raceline {
        /// Arc length now [m].
        s: f64,
        /// Offset from the racing line [m].
        n_offset: f64,
        /// Scale of the racing line's progress (1: the line's speed).
        speed_scale: f64,
    },
    /// A given trajectory (its `s`, `n` at the planner's times, clamped at its end).
    Given(Trajectory),
}

/// An opponent: its prediction and footprint.
#[derive(Debug, Clone, PartialEq)]
pub struct Opponent {
    /// The prediction over the horizon.
    pub prediction: Prediction,
    /// Footprint length [m].
    pub length: f64,
    /// Footprint width [m].
    pub width: f64,
}

/// Where the planner's θ comes from.
#[derive(Debug, Clone, Copy)]
pub enum GripSource<'a> {
    /// One θ for the whole track: 1.0 is the reference (no GripMap); another value is the
    /// paper's "global model" baseline.
    Uniform(f64),
    /// The planner's belief GripMap (θ at each sample's (s, n), O(1) cell look-up).
    Map(&'a GripMap),
}

/// What one planning cycle found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanStats {
    /// Candidates generated.
    pub candidates: usize,
    /// Candidates valid after the curvature, track-band, friction and collision checks (a
    /// skipped check keeps the count).
    pub valid: [usize; 4],
    /// Whether a check fell back to its least-violating candidate.
    pub fallback: bool,
    /// Index of the chosen candidate.
    pub chosen: usize,
    /// Its total cost and the parts (speed, lateral, proximity, grip).
    pub cost: [f64; 5],
    /// Its peak θ-scaled utilisation (planner's belief).
    pub peak_utilisation: f64,
    /// Whether the longitudinal profiles were generated relative to the racing line.
    pub relative_longitudinal: bool,
}

/// Per-candidate summary of one cycle.
#[derive(Debug, Clone, Copy, Default)]
struct CandStat {
    kappa: f64,
    band: f64,
    friction: f64,
    collisions: u32,
    j_v: f64,
    j_n: f64,
    j_p: f64,
    j_grip: f64,
}

/// A feasibility check: (enabled, violation measure of a candidate, largest valid measure).
type Check = (bool, fn(&CandStat) -> f64, f64);

/// One longitudinal profile's per-time data.
#[derive(Debug, Clone, Copy, Default)]
struct LongPoint {
    s: f64,
    s_dot: f64,
    s_ddot: f64,
    n_rl: f64,
    n_dot_rl: f64,
    n_ddot_rl: f64,
    v_rl: f64,
    /// sin μ, cos μ, sin φ, cos φ of the track there (the apparent accelerations).
    trig: [f64; 4],
}

/// The sampling planner for one car on one track and racing line.
#[derive(Debug, Clone)]
pub struct Planner {
    cfg: PlannerConfig,
    track: Track,
    line: RacingLine,
    gg: GgLookup,
    car_width: f64,
    car_length: f64,
    // Buffers, reused every cycle.
    times: Vec<f64>,
    rl_t: Vec<(f64, f64, f64)>,
    long: Vec<LongPoint>,
    samples: Vec<TrackSample>,
    long_polys: Vec<(Quartic, bool)>,
    lat_polys: Vec<Quintic>,
    stats: Vec<CandStat>,
    valid: Vec<bool>,
    preds: Vec<(f64, f64, f64, f64)>,
    out: Trajectory,
    last: PlanStats,
}

/// `linspace(a, b, m)` into the first `m` slots of `out` (`m ≥ 2`).
fn linspace_into(a: f64, b: f64, m: usize, out: &mut [f64]) {
    for (k, o) in out.iter_mut().enumerate().take(m) {
        *o = a + (b - a) * k as f64 / (m - 1) as f64;
    }
}

/// Piecewise-linear through (x0, y0), (x1, y1), (x2, y2) (x0 < x2; clamped outside).
fn three_knots(x: f64, k: [(f64, f64); 3]) -> f64 {
    let seg = |(xa, ya): (f64, f64), (xb, yb): (f64, f64)| {
        if (xb - xa).abs() < 1e-12 {
            ya
        } else {
            ya + (yb - ya) * ((x - xa) / (xb - xa)).clamp(0.0, 1.0)
        }
    };
    if x <= k[1].0 {
        seg(k[0], k[1])
    } else {
        seg(k[1], k[2])
    }
}

impl Planner {
    /// A planner on `track` following `line` (see [`RacingLine::new`]) under the g-g-g-v
    /// limits `gg` (the reference uses margin 0), for a car of `car_width` × `car_length`.
    pub fn new(
        track: &Track,
        line: RacingLine,
        gg: GgLookup,
        car_width: f64,
        car_length: f64,
        cfg: PlannerConfig,
    ) -> Result<Planner> {
        cfg.validate()?;
        if (line.length() - track.length()).abs() > 1e-6 * track.length() {
            return Err(Error::invalid(format!(
                "planner: racing line length {} m differs from the track's {} m",
                line.length(),
                track.length()
            )));
        }
        for (name, v) in [("car_width", car_width), ("car_length", car_length)] {
            if !(v.is_finite() && v > 0.0 && v < 50.0) {
                return Err(Error::invalid(format!(
                    "planner.{name} = {v} must lie in (0, 50) m"
                )));
            }
        }
        let mut p = Planner {
            cfg,
            track: track.clone(),
            line,
            gg,
            car_width,
            car_length,
            times: Vec::new(),
            rl_t: Vec::new(),
            long: Vec::new(),
            samples: Vec::new(),
            long_polys: Vec::new(),
            lat_polys: Vec::new(),
            stats: Vec::new(),
            valid: Vec::new(),
            preds: Vec::new(),
            out: Trajectory::default(),
            last: PlanStats::default(),
        };
        p.reserve();
        Ok(p)
    }

    /// Grows every buffer to the configured sampling (once).
    fn reserve(&mut self) {
        let c = &self.cfg;
        let (nt, nl) = (c.num_samples, c.v_samples);
        self.times.resize(nt, 0.0);
        self.rl_t.resize(nt, (0.0, 0.0, 0.0));
        self.long.resize(nl * nt, LongPoint::default());
        self.samples.resize(nl * nt, self.track.sample(0.0));
        self.long_polys.resize(nl, (Quartic { c: [0.0; 5] }, false));
        self.lat_polys
            .resize(c.candidates(), Quintic { c: [0.0; 6] });
        self.stats.resize(c.candidates(), CandStat::default());
        self.valid.resize(c.candidates(), false);
        self.preds.reserve(nt * 8);
        self.out.points.reserve(nt);
    }

    /// The configuration.
    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// The racing line followed.
    pub fn racing_line(&self) -> &RacingLine {
        &self.line
    }

    /// The statistics of the last cycle.
    pub fn stats(&self) -> &PlanStats {
        &self.last
    }

    /// The last chosen trajectory.
    pub fn trajectory(&self) -> &Trajectory {
        &self.out
    }

    /// Cost parts `[total, speed, lateral, proximity, grip]` of candidate `c` in the last cycle
    /// (candidates are numbered `(set·v_samples + i)·n_samples + k`: set 0 absolute, 1 relative;
    /// i the end speed, the racing line's last; k the end offset, the racing line's last).
    pub fn candidate_cost(&self, c: usize) -> Option<[f64; 5]> {
        let st = self.stats.get(c)?;
        Some([
            st.j_v + st.j_n + st.j_p + st.j_grip,
            st.j_v,
            st.j_n,
            st.j_p,
            st.j_grip,
        ])
    }

    /// Peak θ-scaled utilisation of candidate `c` of the last cycle under `grip` (recomputed
    /// exactly; the cycle itself skips it wherever the point is well inside the limits).
    pub fn candidate_utilisation(&self, c: usize, grip: GripSource<'_>) -> Option<f64> {
        (c < self.cfg.candidates()).then(|| self.peak_utilisation(c, &grip))
    }

    /// θ at (s, n) from `grip`.
    #[inline]
    fn theta(grip: &GripSource<'_>, s: f64, n: f64) -> f64 {
        match grip {
            GripSource::Uniform(t) => *t,
            GripSource::Map(m) => m.lookup(s, n),
        }
    }

    /// One planning cycle from `ego` with `opponents` (their predictions) under `grip`;
    /// returns the chosen trajectory (also kept in [`Planner::trajectory`]). Errors: a
    /// non-finite ego state or a non-positive uniform θ.
    pub fn plan(
        &mut self,
        ego: &EgoState,
        opponents: &[Opponent],
        grip: GripSource<'_>,
    ) -> Result<&Trajectory> {
        let vals = [ego.s, ego.s_dot, ego.s_ddot, ego.n, ego.n_dot, ego.n_ddot];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(format!(
                "planner: ego state must be finite, got {ego:?}"
            )));
        }
        if let GripSource::Uniform(t) = grip
            && !(t.is_finite() && t > 0.0)
        {
            return Err(Error::invalid(format!(
                "planner: uniform θ = {t} must be finite and > 0"
            )));
        }
        self.reserve();
        let cfg = self.cfg.clone();
        let (nt, nl, nlat) = (cfg.num_samples, cfg.v_samples, cfg.n_samples);
        let big_t = cfg.horizon;
        let length = self.track.length();
        let s0 = self.track.wrap_s(ego.s);
        let sd0 = ego.s_dot.max(cfg.s_dot_min);

        // Step 0–1: time grid and racing-line window s_rl(t).
        linspace_into(0.0, big_t, nt, &mut self.times);
        let t0 = self.line.time_at(s0);
        for j in 0..nt {
            let s_rl = if j == 0 {
                s0
            } else {
                self.line.s_at_time(t0 + self.times[j]).max(s0)
            };
            let p = self.line.at(s_rl);
            self.rl_t[j] = (s_rl, p.s_dot, p.s_ddot);
        }
        let (_, sd_rl0, sdd_rl0) = self.rl_t[0];
        let (_, sd_rl_t, sdd_rl_t) = self.rl_t[nt - 1];
        let relative_long =
            cfg.relative_generation && ((sd_rl0 - sd0) / sd_rl0).abs() < cfg.relative_threshold;

        // Step 2: longitudinal profiles.
        let sd_max = (cfg.v_end_factor * sd0.max(sd_rl_t)).min(cfg.v_max);
        let sd_min = cfg.s_dot_min.min(sd_max);
        for i in 0..nl {
            let sd_e = if i + 1 == nl {
                sd_rl_t
            } else {
                sd_min + (sd_max - sd_min) * i as f64 / (nl - 2).max(1) as f64
            };
            let sdd_e =
                sdd_rl_t * (sd_e / sd_rl_t).clamp(0.0, 1.0) * (sd0 / sd_rl0).clamp(0.0, 1.0);
            let poly = if relative_long {
                Quartic::from_bc(
                    0.0,
                    sd0 - sd_rl0,
                    ego.s_ddot - sdd_rl0,
                    sd_e - sd_rl_t,
                    sdd_e - sdd_rl_t,
                    big_t,
                )
            } else {
                Quartic::from_bc(s0, sd0, ego.s_ddot, sd_e, sdd_e, big_t)
            };
            self.long_polys[i] = (poly, relative_long);
            for j in 0..nt {
                let [x, v, a, _] = poly.eval(self.times[j]);
                let (s, sd, sdd) = if relative_long {
                    let (sr, sdr, sddr) = self.rl_t[j];
                    (x + sr, v + sdr, a + sddr)
                } else {
                    (x, v, a)
                };
                let sw = self.track.wrap_s(s);
                let tr = self.track.sample(sw);
                let rl = self.line.at(sw);
                self.samples[i * nt + j] = tr;
                self.long[i * nt + j] = LongPoint {
                    s,
                    s_dot: sd,
                    s_ddot: sdd,
                    n_rl: rl.n,
                    n_dot_rl: rl.dn * sd,
                    n_ddot_rl: rl.ddn * sd * sd + rl.dn * sdd,
                    v_rl: rl.v,
                    trig: {
                        let ((sm, cm), (sp, cp)) = (tr.mu.sin_cos(), tr.phi.sin_cos());
                        [sm, cm, sp, cp]
                    },
                };
            }
        }

        // Opponent predictions at the planner's times: (s_o, n_o, half length, half width).
        self.preds.clear();
        for o in opponents {
            for j in 0..nt {
                let t = self.times[j];
                let (s, n) = match &o.prediction {
                    Prediction::ConstantSpeed { s, n, v } => (s + v * t, *n),
                    Prediction::Raceline {
                        s,
                        n_offset,
                        speed_scale,
                    } => {
                        let so = self.track.wrap_s(*s);
                        let tt = self.line.time_at(so) + t;
                        let s1 = so + speed_scale * (self.line.s_at_time(tt) - so).max(0.0);
                        (s1, n_offset + self.line.at(s1).n)
                    }
                    Prediction::Given(tr) => match tr.sample(t) {
                        Some(p) => (p.s, p.n),
                        None => (f64::NAN, f64::NAN),
                    },
                };
                self.preds
                    .push((self.track.wrap_s(s), n, 0.5 * o.length, 0.5 * o.width));
            }
        }

        // Step 3–6 per candidate.
        let half_w = 0.5 * self.car_width + cfg.safety_distance;
        let n_sets = if cfg.relative_generation { 2 } else { 1 };
        let mut n_end = vec_stack::<64>(nlat);
        for i in 0..nl {
            let last = &self.long[i * nt + nt - 1];
            let tr_e = &self.samples[i * nt + nt - 1];
            let s_e = self.track.wrap_s(last.s);
            let (lo, hi) = (tr_e.w_right + half_w, tr_e.w_left - half_w);
            let (lo, hi) = if lo < hi {
                (lo, hi)
            } else {
                (0.5 * (lo + hi), 0.5 * (lo + hi))
            };
            // Boundary headings relative to the reference line: tan χ_b = w′/(1 − wΩ_z).
            let h = 0.5;
            let (tp, tm) = (self.track.sample(s_e + h), self.track.sample(s_e - h));
            let chi_lb =
                ((tp.w_left - tm.w_left) / (2.0 * h) / (1.0 - tr_e.w_left * tr_e.omega_z)).atan();
            let chi_rb =
                ((tp.w_right - tm.w_right) / (2.0 * h) / (1.0 - tr_e.w_right * tr_e.omega_z))
                    .atan();
            let chi_rl = self.line.at(s_e).chi;
            linspace_into(lo, hi, nlat - 1, n_end.as_mut_slice());
            n_end.as_mut_slice()[nlat - 1] = last.n_rl;
            for set in 0..n_sets {
                let relative = set == 1;
                for k in 0..nlat {
                    let c = (set * nl + i) * nlat + k;
                    let n_e = n_end.as_slice()[k];
                    let chi_e = three_knots(
                        n_e,
                        [
                            (tr_e.w_right, chi_rb),
                            (last.n_rl, chi_rl),
                            (tr_e.w_left, chi_lb),
                        ],
                    );
                    let nd_e = last.s_dot * chi_e.tan() * (1.0 - tr_e.omega_z * n_e);
                    let ndd_e = three_knots(
                        n_e,
                        [
                            (tr_e.w_right, 0.0),
                            (last.n_rl, last.n_ddot_rl),
                            (tr_e.w_left, 0.0),
                        ],
                    );
                    let first = &self.long[i * nt];
                    let poly = if relative {
                        Quintic::from_bc(
                            ego.n - first.n_rl,
                            ego.n_dot - first.n_dot_rl,
                            ego.n_ddot - first.n_ddot_rl,
                            n_e - last.n_rl,
                            nd_e - last.n_dot_rl,
                            ndd_e - last.n_ddot_rl,
                            big_t,
                        )
                    } else {
                        Quintic::from_bc(ego.n, ego.n_dot, ego.n_ddot, n_e, nd_e, ndd_e, big_t)
                    };
                    self.lat_polys[c] = poly;
                }
            }
        }
        let nc = cfg.candidates();
        let mut stats = std::mem::take(&mut self.stats);
        {
            let geometry = |(c, st): (usize, &mut CandStat)| {
                let (i, relative) = ((c / nlat) % nl, c >= nl * nlat);
                *st = self.evaluate_geometry(i, &self.lat_polys[c], relative, half_w, length);
            };
            if cfg.parallel {
                stats[..nc].par_iter_mut().enumerate().for_each(geometry);
            } else {
                stats[..nc].iter_mut().enumerate().for_each(geometry);
            }
        }
        self.stats = stats;

        // Step 5: the checks, each soft; then Step 6: the cheapest valid candidate.
        self.valid[..nc].fill(true);
        let mut last = PlanStats {
            candidates: nc,
            relative_longitudinal: relative_long,
            ..PlanStats::default()
        };
        let kmax = cfg.kappa_max;
        let checks: [Check; 4] = [
            (true, |c| c.kappa, kmax),
            (true, |c| c.band, 0.0),
            (cfg.friction_filter, |c| c.friction, 0.0),
            (
                cfg.collision_check && !opponents.is_empty(),
                |c| c.collisions as f64,
                0.0,
            ),
        ];
        for (q, (on, measure, limit)) in checks.iter().enumerate() {
            if q == 2 {
                // Friction and grip cost, only for the candidates still valid; a candidate
                // that fails the filter stops at its first failing point (its measure is then
                // a lower bound, made exact below if every candidate fails).
                let early = cfg.friction_filter;
                self.friction_phase(nc, &grip, early);
                let any_pass = (0..nc).any(|c| self.valid[c] && self.stats[c].friction <= 0.0);
                if early && !any_pass {
                    self.friction_phase(nc, &grip, false);
                }
            }
            if *on {
                let mut any = false;
                let mut best = (f64::INFINITY, usize::MAX);
                for c in 0..nc {
                    if !self.valid[c] {
                        continue;
                    }
                    let m = measure(&self.stats[c]);
                    if m < best.0 || best.1 == usize::MAX {
                        best = (m, c);
                    }
                    if m <= *limit {
                        any = true;
                    }
                }
                if any {
                    for c in 0..nc {
                        if self.valid[c] && measure(&self.stats[c]) > *limit {
                            self.valid[c] = false;
                        }
                    }
                } else {
                    last.fallback = true;
                    for c in 0..nc {
                        self.valid[c] = c == best.1;
                    }
                }
            }
            last.valid[q] = self.valid[..nc].iter().filter(|v| **v).count();
        }
        let mut chosen = (f64::INFINITY, 0usize);
        for c in 0..nc {
            if self.valid[c] {
                let s = &self.stats[c];
                let j = s.j_v + s.j_n + s.j_p + s.j_grip;
                if j < chosen.0 || chosen.0.is_infinite() {
                    chosen = (j, c);
                }
            }
        }
        let c = chosen.1;
        let st = self.stats[c];
        last.chosen = c;
        last.cost = [
            st.j_v + st.j_n + st.j_p + st.j_grip,
            st.j_v,
            st.j_n,
            st.j_p,
            st.j_grip,
        ];
        last.peak_utilisation = self.peak_utilisation(c, &grip);
        self.last = last;

        // Output: the chosen candidate's samples.
        let i = (c / nlat) % nl;
        let relative = c >= nl * nlat;
        let poly = self.lat_polys[c];
        self.out.points.clear();
        for j in 0..nt {
            let p = self.point(i, j, &poly, relative);
            self.out.points.push(p);
        }
        Ok(&self.out)
    }

    /// Sample `j` of candidate (longitudinal profile `i`, lateral `poly`).
    #[inline]
    fn point(&self, i: usize, j: usize, poly: &Quintic, relative: bool) -> TrajPoint {
        let nt = self.cfg.num_samples;
        let lp = &self.long[i * nt + j];
        let tr = &self.samples[i * nt + j];
        let [mut n, mut nd, mut ndd, _] = poly.eval(self.times[j]);
        if relative {
            n += lp.n_rl;
            nd += lp.n_dot_rl;
            ndd += lp.n_ddot_rl;
        }
        let k = frenet_to_velocity(lp.s_dot, lp.s_ddot, n, nd, ndd, tr.omega_z, tr.domega_z);
        TrajPoint {
            t: self.times[j],
            s: lp.s,
            s_dot: lp.s_dot,
            s_ddot: lp.s_ddot,
            n,
            n_dot: nd,
            n_ddot: ndd,
            v: k.v,
            chi: k.chi,
            ax: k.ax,
            ay: k.ay,
            kappa: k.kappa,
        }
    }

    /// Friction measures and grip costs of the candidates still valid (rayon-parallel with
    /// `parallel`).
    fn friction_phase(&mut self, nc: usize, grip: &GripSource<'_>, early_exit: bool) {
        let mut stats = std::mem::take(&mut self.stats);
        {
            let this = &*self;
            let f = |(c, st): (usize, &mut CandStat)| {
                if this.valid[c] {
                    let (fr, jg) = this.evaluate_friction(c, grip, early_exit);
                    st.friction = fr;
                    st.j_grip = jg;
                }
            };
            if self.cfg.parallel {
                stats[..nc].par_iter_mut().enumerate().for_each(f);
            } else {
                stats[..nc].iter_mut().enumerate().for_each(f);
            }
        }
        self.stats = stats;
    }

    /// Lateral sample `j` of candidate (profile `i`, `poly`, `relative`): (n, ṅ, n̈).
    #[inline(always)]
    fn lateral(&self, i: usize, j: usize, poly: &Quintic, relative: bool) -> (f64, f64, f64) {
        let lp = &self.long[i * self.cfg.num_samples + j];
        let [mut n, mut nd, mut ndd, _] = poly.eval(self.times[j]);
        if relative {
            n += lp.n_rl;
            nd += lp.n_dot_rl;
            ndd += lp.n_ddot_rl;
        }
        (n, nd, ndd)
    }

    /// Geometry and the cheap costs of one candidate: curvature, track band, speed and lateral
    /// deviation, opponent proximity and collisions (friction and grip: [`Self::evaluate_friction`]).
    fn evaluate_geometry(
        &self,
        i: usize,
        poly: &Quintic,
        relative: bool,
        half_w: f64,
        length: f64,
    ) -> CandStat {
        let cfg = &self.cfg;
        let nt = cfg.num_samples;
        let mut st = CandStat {
            kappa: 0.0,
            band: f64::NEG_INFINITY,
            friction: f64::INFINITY,
            ..CandStat::default()
        };
        let n_opp = self.preds.len() / nt.max(1);
        let reach_s = 0.5 * self.car_length + cfg.collision_margin;
        let reach_n = 0.5 * self.car_width + cfg.collision_margin;
        for j in 0..nt {
            let tr = &self.samples[i * nt + j];
            let lp = &self.long[i * nt + j];
            let (n, nd, ndd) = self.lateral(i, j, poly, relative);
            let f = fast_kinematics(lp.s_dot, lp.s_ddot, n, nd, ndd, tr.omega_z, tr.domega_z);
            st.kappa = st.kappa.max((f.ay / f.v2).abs());
            let band = (tr.w_right + half_w - n).max(n - (tr.w_left - half_w));
            st.band = st.band.max(band);
            if j + 1 < nt {
                let dt = self.times[j + 1] - self.times[j];
                let dv = (f.v - lp.v_rl) / lp.v_rl.max(1.0);
                st.j_v += cfg.w_v * dv * dv * dt;
                let dn = lp.n_rl - n;
                st.j_n += cfg.w_n * dn * dn * dt;
                for o in 0..n_opp {
                    let (so, no, _, _) = self.preds[o * nt + j];
                    let ds = wrap_half(tr.s - so, length);
                    let dn = n - no;
                    let arg = -cfg.k_s * ds * ds - cfg.k_n * dn * dn;
                    if arg > -60.0 {
                        st.j_p += cfg.w_p * arg.exp() * dt;
                    }
                }
            }
            for o in 0..n_opp {
                let (so, no, hl, hw) = self.preds[o * nt + j];
                let ds = wrap_half(tr.s - so, length);
                if ds.abs() < hl + reach_s && (n - no).abs() < hw + reach_n {
                    st.collisions += 1;
                }
            }
        }
        st
    }

    /// The friction filter's measure (largest excess over the θ-scaled limits plus the
    /// absolute margin, ≤ 0: passes) and the grip-overuse cost of candidate `c`; with
    /// `early_exit` it stops at the first failing point. The hot loop: no trigonometry, and
    /// the diamond's powers only outside the inscribed L1 diamond.
    fn evaluate_friction(&self, c: usize, grip: &GripSource<'_>, early_exit: bool) -> (f64, f64) {
        let cfg = &self.cfg;
        let (nt, nl, nlat) = (cfg.num_samples, cfg.v_samples, cfg.n_samples);
        let i = (c / nlat) % nl;
        let relative = c >= nl * nlat;
        let poly = self.lat_polys[c];
        let m = cfg.gg_abs_margin;
        let theta_lo = match grip {
            GripSource::Uniform(t) => *t,
            GripSource::Map(g) => g.theta_bounds().0,
        };
        let (mut friction, mut j_grip) = (f64::NEG_INFINITY, 0.0);
        for j in 0..nt {
            let tr = &self.samples[i * nt + j];
            let lp = &self.long[i * nt + j];
            let (n, nd, ndd) = self.lateral(i, j, &poly, relative);
            let (sd, sdd) = (lp.s_dot, lp.s_ddot);
            let f = fast_kinematics(sd, sdd, n, nd, ndd, tr.omega_z, tr.domega_z);
            // Apparent accelerations (env-core's `apparent_accelerations`, with sin/cos of χ
            // from the kinematics and the track's trigonometry precomputed).
            let (axt, ayt, g) = if cfg.friction_2d {
                (f.ax, f.ay, G)
            } else {
                let [sm, cm, sp, cp] = lp.trig;
                let w_dot = nd * tr.omega_x * sd + n * tr.domega_x * sd * sd + n * tr.omega_x * sdd;
                let v_omega = f.v * sd * (-tr.omega_x * f.sc + tr.omega_y * f.cc);
                (
                    f.ax + G * (-sm * f.cc + cm * sp * f.sc),
                    f.ay + G * (sm * f.sc + cm * sp * f.cc),
                    (w_dot - v_omega + G * cm * cp).max(0.0),
                )
            };
            let base = self.gg.diamond(f.v, g);
            let (x, y) = (axt.abs(), ayt.abs());
            let (l1, drive1) = (x / base.ax_min.abs() + y / base.ay_max, axt / base.ax_max);
            // Inside the inscribed L1 diamond (p ≥ 1) of the limits scaled by the map's
            // smallest θ and under its a_x,max: u ≤ 1 wherever the car is, no look-up needed.
            if l1 <= theta_lo && drive1 <= theta_lo {
                friction = friction.max(-m);
                continue;
            }
            let theta = Self::theta(grip, tr.s, n);
            let (a, b, cx) = (
                theta * base.ax_min.abs(),
                theta * base.ay_max,
                theta * base.ax_max,
            );
            let mut over = 0.0;
            if l1 <= theta && drive1 <= theta {
                // The same test at the local θ.
                friction = friction.max(-m);
            } else {
                let (xp, yp) = ((x / a).powf(base.p), (y / b).powf(base.p));
                let drive = if axt > 0.0 { axt / cx } else { 0.0 };
                if xp + yp <= 1.0 && drive <= 1.0 {
                    // u ≤ 1: inside the limits, so inside them plus the margin too.
                    friction = friction.max(-m);
                } else {
                    // Grip overuse is the tyres' diamond only: a_x,max is power-limited at
                    // speed, and asking for more power than there is uses no grip.
                    if xp + yp > 1.0 {
                        over = (xp + yp).powf(1.0 / base.p) - 1.0;
                    }
                    // The reference's test with the absolute margin.
                    let ry_p = if y >= b { 1.0 } else { yp };
                    let avail = a * (1.0 - ry_p).max(1e-3).powf(1.0 / base.p);
                    let excess = (y - b - m).max(x - avail - m).max(axt - cx - m);
                    friction = friction.max(excess);
                    if early_exit && excess > 0.0 {
                        return (friction, f64::INFINITY);
                    }
                }
            }
            if j + 1 < nt {
                let dt = self.times[j + 1] - self.times[j];
                j_grip += cfg.w_grip * over * over * dt;
            }
        }
        (friction, j_grip)
    }

    /// Exact peak θ-scaled utilisation (`utilisation_diamond`) of candidate `c` of the last
    /// cycle under `grip`.
    fn peak_utilisation(&self, c: usize, grip: &GripSource<'_>) -> f64 {
        let cfg = &self.cfg;
        let (nt, nl, nlat) = (cfg.num_samples, cfg.v_samples, cfg.n_samples);
        let i = (c / nlat) % nl;
        let relative = c >= nl * nlat;
        let poly = self.lat_polys[c];
        let mut u_peak: f64 = 0.0;
        for j in 0..nt {
            let p = self.point(i, j, &poly, relative);
            let tr = &self.samples[i * nt + j];
            let (axt, ayt, g) = if cfg.friction_2d {
                (p.ax, p.ay, G)
            } else {
                let a = apparent_accelerations(tr, p.n, p.chi, p.v, p.ax, p.ay, false);
                (a.ax, a.ay, a.g)
            };
            let base = self.gg.diamond(p.v, g);
            let theta = Self::theta(grip, tr.s, p.n);
            u_peak = u_peak.max(utilisation_diamond(&base, theta, axt, ayt));
        }
        u_peak
    }
}

/// Velocity-frame kinematics without trigonometry: V², V, cos χ, sin χ, a_x, a_y
/// (`tum-methods.md` §5.3 Step 4; equal to [`frenet_to_velocity`]).
#[derive(Debug, Clone, Copy)]
struct Fast {
    v2: f64,
    v: f64,
    cc: f64,
    sc: f64,
    ax: f64,
    ay: f64,
}

#[inline(always)]
fn fast_kinematics(sd: f64, sdd: f64, n: f64, nd: f64, ndd: f64, oz: f64, doz: f64) -> Fast {
    let q = 1.0 - n * oz;
    let qsd = q * sd;
    let v2 = (qsd * qsd + nd * nd).max(1e-18);
    let v = v2.sqrt();
    let iv = 1.0 / v;
    let w = doz * sd * n + oz * nd;
    let ax = (sd * sdd * q * q - sd * sd * q * w + nd * ndd) * iv;
    let ay =
        (sd * nd * (w + oz * nd) - sdd * nd * q + sd * sd * sd * oz * q * q + sd * ndd * q) * iv;
    Fast {
        v2,
        v,
        cc: qsd * iv,
        sc: nd * iv,
        ax,
        ay,
    }
}

/// `x` wrapped to `[−L/2, L/2)` (a signed arc-length difference across the seam).
#[inline]
pub(crate) fn wrap_half(x: f64, length: f64) -> f64 {
    let h = 0.5 * length;
    if x >= -h && x < h {
        x
    } else if x >= h && x < 3.0 * h {
        x - length
    } else if x < -h && x >= -3.0 * h {
        x + length
    } else {
        (x + h).rem_euclid(length) - h
    }
}

/// A small fixed-capacity stack buffer (no heap allocation per cycle for the end offsets).
struct StackBuf<const N: usize> {
    buf: [f64; N],
    heap: Vec<f64>,
    len: usize,
}

fn vec_stack<const N: usize>(len: usize) -> StackBuf<N> {
    StackBuf {
        buf: [0.0; N],
        heap: if len > N { vec![0.0; len] } else { Vec::new() },
        len,
    }
}

impl<const N: usize> StackBuf<N> {
    fn as_slice(&self) -> &[f64] {
        if self.len > N {
            &self.heap
        } else {
            &self.buf[..self.len]
        }
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        if self.len > N {
            &mut self.heap
        } else {
            &mut self.buf[..self.len]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hot loop's kinematics equal the reference formulas of [`frenet_to_velocity`].
    #[test]
    fn fast_kinematics_match() {
        let mut seed = 99u64;
        let mut r = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..10_000 {
            let (sd, sdd, n, nd, ndd) = (
                40.0 + 40.0 * r(),
                10.0 * r(),
                8.0 * r(),
                5.0 * r(),
                5.0 * r(),
            );
            let (oz, doz) = (0.02 * r(), 1e-3 * r());
            let a = frenet_to_velocity(sd, sdd, n, nd, ndd, oz, doz);
            let b = fast_kinematics(sd, sdd, n, nd, ndd, oz, doz);
            let tol = |x: f64| 1e-9 * (1.0 + x.abs());
            assert!((a.v - b.v).abs() < tol(a.v));
            assert!((a.ax - b.ax).abs() < tol(a.ax), "{} {}", a.ax, b.ax);
            assert!((a.ay - b.ay).abs() < tol(a.ay), "{} {}", a.ay, b.ay);
            assert!((a.chi.cos() - b.cc).abs() < 1e-9 && (a.chi.sin() - b.sc).abs() < 1e-9);
            assert!((a.kappa - b.ay / b.v2).abs() < tol(a.kappa));
        }
    }
}
