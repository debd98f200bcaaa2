//! The sampling-based local planner (the reference's sampling planner, Ögretmen et al. 2024, see
//! ARCHITECTURE.md, References) with the paper's GripMap extension: the apparent accelerations
//! of every sample are checked against the g-g-g-v limits scaled by θ from the planner's
//! *belief*; grip overuse is a soft cost with its own weight, and the reference's friction
//! filter is an option.
//!
//! What the reference lacks and this planner adds: a collision check of every candidate
//! against the predicted opponent footprints, the lap seam wrapped everywhere (racing-line
//! window, widths, opponent distances), three opponent prediction modes, and no allocation per
//! cycle once the buffers have grown to the configured sampling.
//!
//! One cycle, [`Planner::plan`], runs the reference planner's steps, one submodule each:
//!
//! * `longitudinal`: Steps 0–2, the time grid, the racing-line window and the longitudinal
//!   profiles (the end speeds), sampled with the track and the racing line there;
//! * `opponents`: the opponents' predicted footprints at the planner's times;
//! * `candidates`: Step 3, the lateral end states and profiles (absolute and raceline-relative);
//! * `evaluate`: Steps 4–5 in one fused pass per longitudinal profile (kinematics, curvature,
//!   track band, costs, proximity, collisions, friction), with `fast` (the kinematics without
//!   trigonometry) and `friction` (the θ-scaled friction check and grip cost);
//! * `select`: Steps 5–6, the soft checks, the choice of the plan and its trajectory.
//!
//! `config` holds [`PlannerConfig`], `inputs` the cycle's inputs ([`EgoState`], [`Opponent`],
//! [`Prediction`], [`GripSource`]).

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::GgLookup;
use griprace_env_core::track::Track;

use super::poly::{Quartic, Quintic};
use super::racing_line::RacingLine;
use super::trajectory::{TrajPoint, Trajectory};

mod candidates;
mod config;
mod evaluate;
mod fast;
mod friction;
mod inputs;
mod longitudinal;
mod opponents;
mod select;
#[cfg(test)]
mod tests;

pub use config::PlannerConfig;
pub use inputs::{EgoState, GripSource, Opponent, Prediction};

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
    /// Whether `friction` and `j_grip` cover the whole candidate (the fused pass stops
    /// evaluating friction once a candidate fails the curvature or band check).
    friction_done: bool,
}

impl CandStat {
    /// The cost parts `[total, speed, lateral, proximity, grip]`.
    #[inline]
    fn parts(&self) -> [f64; 5] {
        [self.total(), self.j_v, self.j_n, self.j_p, self.j_grip]
    }

    /// The total cost.
    #[inline]
    fn total(&self) -> f64 {
        self.j_v + self.j_n + self.j_p + self.j_grip
    }
}

/// One longitudinal profile's per-time data: everything the candidates sharing the profile
/// need at that time, in one place (the track's geometry there included).
#[derive(Debug, Clone, Copy, Default)]
struct LongPoint {
    s: f64,
    s_dot: f64,
    s_ddot: f64,
    n_rl: f64,
    n_dot_rl: f64,
    n_ddot_rl: f64,
    v_rl: f64,
    /// `1 / max(v_rl, 1)`.
    inv_v_rl: f64,
    /// The wrapped arc length (look-ups, opponent distances).
    s_wrapped: f64,
    omega_z: f64,
    domega_z: f64,
    /// `Ω_x ṡ`, `Ω'_x ṡ² + Ω_x s̈`, `Ω_y ṡ²` (the apparent vertical acceleration).
    ox_sd: f64,
    ox_n: f64,
    oy_sd2: f64,
    /// Band edges for the car's centre: `w_right + half width`, `w_left − half width`.
    band_lo: f64,
    band_hi: f64,
    /// Gravity's components: `−g sin μ`, `g cos μ sin φ`, `g sin μ`, `g cos μ cos φ` (filled
    /// per profile only where a friction test needs them, see
    /// [`Planner::ensure_friction_terms`]).
    grav: [f64; 4],
    /// Offset of the belief map's row at `s_wrapped` (0 for a uniform θ; filled as `grav`).
    row: usize,
}

/// What the steps of one cycle share: the start state and the racing-line window's ends.
#[derive(Debug, Clone, Copy)]
struct Cycle {
    /// The wrapped start arc length s_0.
    s0: f64,
    /// ṡ_0, at least `s_dot_min`.
    sd0: f64,
    /// The racing line's time at s_0.
    t0: f64,
    /// ṡ_rl and s̈_rl at the start of the window.
    sd_rl0: f64,
    sdd_rl0: f64,
    /// ṡ_rl and s̈_rl at its end (t = T).
    sd_rl_t: f64,
    sdd_rl_t: f64,
    /// Whether the longitudinal profiles are time warps of the racing line.
    relative_long: bool,
    /// Half the car's width plus the safety distance.
    half_w: f64,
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
    long_polys: Vec<(Quartic, bool)>,
    /// Per profile: whether its points' `grav` and `row` are filled this cycle.
    friction_ready: Vec<bool>,
    lat_polys: Vec<Quintic>,
    stats: Vec<CandStat>,
    block: Vec<CandStat>,
    /// The valid candidates by cost without the grip term (the bounded choice's buffer).
    order: Vec<(f64, usize)>,
    valid: Vec<bool>,
    preds: Vec<(f64, f64, f64, f64)>,
    out: Trajectory,
    last: PlanStats,
    target: Option<(f64, f64)>,
}

/// `linspace(a, b, m)` into the first `m` slots of `out` (`m ≥ 2`).
#[inline]
fn linspace_into(a: f64, b: f64, m: usize, out: &mut [f64]) {
    for (k, o) in out.iter_mut().enumerate().take(m) {
        *o = a + (b - a) * k as f64 / (m - 1) as f64;
    }
}

/// The errors of a cycle's inputs: a non-finite ego state or a non-positive uniform θ.
fn check_inputs(ego: &EgoState, grip: &GripSource<'_>) -> Result<()> {
    let vals = [ego.s, ego.s_dot, ego.s_ddot, ego.n, ego.n_dot, ego.n_ddot];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "planner: ego state must be finite, got {ego:?}"
        )));
    }
    if let GripSource::Uniform(t) = *grip
        && !(t.is_finite() && t > 0.0)
    {
        return Err(Error::invalid(format!(
            "planner: uniform θ = {t} must be finite and > 0"
        )));
    }
    Ok(())
}

fn check_line_length(track: &Track, line: &RacingLine) -> Result<()> {
    if (line.length() - track.length()).abs() > 1e-6 * track.length() {
        return Err(Error::invalid(format!(
            "planner: racing line length {} m differs from the track's {} m",
            line.length(),
            track.length()
        )));
    }
    Ok(())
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
        check_line_length(track, &line)?;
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
            long_polys: Vec::new(),
            friction_ready: Vec::new(),
            lat_polys: Vec::new(),
            stats: Vec::new(),
            block: Vec::new(),
            order: Vec::new(),
            valid: Vec::new(),
            preds: Vec::new(),
            out: Trajectory::default(),
            last: PlanStats::default(),
            target: None,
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
        self.long_polys.resize(nl, (Quartic { c: [0.0; 5] }, false));
        self.friction_ready.resize(nl, false);
        self.lat_polys
            .resize(c.candidates(), Quintic { c: [0.0; 6] });
        self.stats.resize(c.candidates(), CandStat::default());
        self.block.resize(c.candidates(), CandStat::default());
        self.valid.resize(c.candidates(), false);
        self.order.reserve(c.candidates());
        self.preds.reserve(nt * 8);
        self.out.points.reserve(nt);
    }

    /// Replaces the racing line (e.g. its speed profile recomputed on an updated belief map);
    /// the next cycle follows it. Errors (nothing changes): a line of another length than the
    /// track.
    pub fn set_racing_line(&mut self, line: RacingLine) -> Result<()> {
        check_line_length(&self.track, &line)?;
        self.line = line;
        Ok(())
    }

    /// Sets (or clears) a target end state `(n_end [m], speed_end [m/s])`: while set, each cycle
    /// chooses, among the candidates valid after the checks, the one whose end point is nearest
    /// to it (`Δn² + (ΔV / 5 m/s)²` plus the candidate's grip cost `J_grip`, so that the belief's
    /// grip still bounds what a target can ask; ties: the lower cost) instead of the cheapest.
    /// Errors: a non-finite target.
    pub fn set_target(&mut self, target: Option<(f64, f64)>) -> Result<()> {
        if let Some((n, v)) = target
            && !(n.is_finite() && v.is_finite())
        {
            return Err(Error::invalid(format!(
                "planner: target (n = {n}, speed = {v}) must be finite"
            )));
        }
        self.target = target;
        Ok(())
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
        self.stats.get(c).map(CandStat::parts)
    }

    /// Peak θ-scaled utilisation of candidate `c` of the last cycle under `grip` (recomputed
    /// exactly; the cycle itself skips it wherever the point is well inside the limits).
    pub fn candidate_utilisation(&self, c: usize, grip: GripSource<'_>) -> Option<f64> {
        (c < self.cfg.candidates()).then(|| self.peak_utilisation(c, &grip))
    }

    /// The end point (its last sample) of candidate `c` of the last cycle.
    pub fn candidate_end(&self, c: usize) -> Option<TrajPoint> {
        (c < self.cfg.candidates()).then(|| {
            let (i, relative) = self.candidate(c);
            self.point(i, self.cfg.num_samples - 1, &self.lat_polys[c], relative)
        })
    }

    /// Candidate `c`'s longitudinal profile and whether it is raceline-relative (see
    /// [`Planner::candidate_cost`] for the numbering).
    #[inline]
    fn candidate(&self, c: usize) -> (usize, bool) {
        let (nl, nlat) = (self.cfg.v_samples, self.cfg.n_samples);
        ((c / nlat) % nl, c >= nl * nlat)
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
        check_inputs(ego, &grip)?;
        self.reserve();
        let cycle = self.horizon(ego);
        self.longitudinal_profiles(ego, &cycle, &grip);
        self.predict_opponents(opponents);
        self.lateral_profiles(ego, &cycle);
        self.evaluate_candidates(&grip);
        let mut last = PlanStats {
            candidates: self.cfg.candidates(),
            relative_longitudinal: cycle.relative_long,
            ..PlanStats::default()
        };
        self.apply_checks(&grip, !opponents.is_empty(), &mut last);
        let c = self.choose(&grip);
        self.record(c, &grip, last);
        self.emit(c);
        Ok(&self.out)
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
