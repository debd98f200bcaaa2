//! The baseline online grip estimator: per GripMap cell a belief over θ — the prior
//! `N(θ₀, σ₀²)` of the prior map, truncated to the interval `[lo, hi]` the car's experience
//! leaves open — updated once per visit of the car to the cell, with a forgetting factor.
//!
//! What a visit tells: the car's achieved apparent acceleration, measured against the g-g-g-v
//! limits at θ = 1 (the base utilisation `u`, see [`Sample::util_base`]), is a lower bound on the
//! cell's θ when the car stayed in grip (the road delivered `u`: `lo ← max(lo, u − r)`), and an
//! upper bound when it slid (the road could not deliver more: `hi ← min(hi, u + r)`, for the
//! cell and its eight neighbours unless they showed more grip themselves: grip varies smoothly,
//! and a slide is costly), r being the measurement noise. The posterior is then the prior truncated to `[lo, hi]`, whose mean
//! μ and standard deviation σ are closed-form (the truncated normal's moments): exact for
//! bounded observations, and — unlike a Gaussian filter fed the same bound again and again —
//! not overconfident. Visits far below the limit carry no information about it and are
//! skipped: a visit is evidence when its peak `u` reaches `evidence_min` × the cell's published
//! θ, or when the car slid. Forgetting: before each evidence update the bounds relax towards
//! `[theta_min, theta_max]` by the factor λ_f (`lo ← θ_min + λ_f (lo − θ_min)`, likewise `hi`),
//! so old evidence fades and the estimate follows a road that changes.
//!
//! The map the planner gets starts conservative, at the prior's lower confidence bound
//! `θ₀ − κσ₀`, and moves only with evidence: an evidence visit in grip lets the cell grow to
//! `(1 + probe)` × the highest utilisation the car has held there (one probing step above the
//! grip it has shown), never above the posterior's upper confidence bound `μ + κσ` nor above
//! a slide's bound; a slide drops it to at most the utilisation the slide began at. So where the
//! car holds its line near the believed limit the planner may ask a little more next time, and a
//! slide, when it comes, overshoots the road by a few per cent. After a slide the cells of the
//! approach (`slide_reach` before it) fall back to the grip they have shown: the car will brake
//! there for the lowered cells. The iterative refinement of a GripMap over test laps, automated.

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gripmap::{Grid, GripMap, THETA_DRIVE_MIN};

use super::{GripLearner, Sample};

/// Options of the [`BaselineEstimator`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Standard deviation σ₀ of the prior around the prior map (default 0.1).
    pub prior_sigma: f64,
    /// Measurement noise r of one visit's peak utilisation as a bound on θ (default 0.01).
    pub noise: f64,
    /// Forgetting factor λ_f of the bounds per evidence visit, in (0, 1] (1: never forget;
    /// default 0.995).
    pub forgetting: f64,
    /// A visit in grip is evidence when its peak base utilisation reaches this fraction of the
    /// cell's published θ (default 0.8).
    pub evidence_min: f64,
    /// κ of the confidence bounds: the first map is `θ₀ − κσ₀`, no map exceeds `μ + κσ`
    /// (default 1).
    pub confidence: f64,
    /// Probing step: a cell's published θ stays within `(1 + probe)` × the highest utilisation
    /// the car has held there in grip (default 0.15). It must exceed the planner's and the
    /// racing line's margins on the limits (the car drives at about 90 % of its map), or the
    /// map cannot grow; the car then asks for at most about `0.9 (1 + probe)` × the grip it has
    /// shown, so a slide overshoots the road by a few per cent.
    pub probe: f64,
    /// How far before a slide the cells' probing step is withdrawn [m] (default 30): the car
    /// now brakes there for the lowered cells, in cells whose θ it has shown only in other
    /// manoeuvres.
    pub slide_reach: f64,
    /// Lower clip of θ (default 0.3).
    pub theta_min: f64,
    /// Upper clip of θ (default 1.5).
    pub theta_max: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            prior_sigma: 0.1,
            noise: 0.01,
            forgetting: 0.995,
            evidence_min: 0.8,
            confidence: 1.0,
            probe: 0.15,
            slide_reach: 30.0,
            theta_min: 0.3,
            theta_max: 1.5,
        }
    }
}

impl EstimatorConfig {
    /// Checks every option; the message names it and its range.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: f64, lo: f64, hi: f64, lo_open: bool| {
            let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                let l = if lo_open { "(" } else { "[" };
                Err(Error::invalid(format!(
                    "estimator.{name} = {v} must lie in {l}{lo}, {hi}]"
                )))
            }
        };
        check("prior_sigma", self.prior_sigma, 0.0, 1.0, true)?;
        check("noise", self.noise, 0.0, 1.0, true)?;
        check("forgetting", self.forgetting, 0.0, 1.0, true)?;
        check("evidence_min", self.evidence_min, 0.0, 1.0, false)?;
        check("confidence", self.confidence, 0.0, 5.0, false)?;
        check("probe", self.probe, 0.0, 1.0, false)?;
        check("slide_reach", self.slide_reach, 0.0, 500.0, false)?;
        check("theta_min", self.theta_min, THETA_DRIVE_MIN, 1.0, true)?;
        check("theta_max", self.theta_max, 1.0, 3.0, false)?;
        Ok(())
    }
}

/// One cell visit being accumulated.
#[derive(Debug, Clone, Copy)]
struct Visit {
    cell: usize,
    peak: f64,
    slid: bool,
}

/// The baseline online estimator (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct BaselineEstimator {
    cfg: EstimatorConfig,
    grid: Grid,
    track_name: String,
    /// The prior mean θ₀ per cell.
    prior: Vec<f64>,
    /// The interval the evidence leaves open, per cell.
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Posterior mean and standard deviation per cell.
    mean: Vec<f64>,
    sigma: Vec<f64>,
    /// The published θ per cell.
    published: Vec<f64>,
    /// Evidence visits per cell.
    evidence: Vec<u32>,
    visit: Option<Visit>,
    /// Evidence visits in grip / with a slide.
    raised: u64,
    lowered: u64,
}

fn phi(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Φ(b) − Φ(a) for a ≤ b, accurate in both tails.
fn mass(a: f64, b: f64) -> f64 {
    let q = |z: f64| 0.5 * libm::erfc(z / std::f64::consts::SQRT_2); // 1 − Φ(z)
    if a > 0.0 { q(a) - q(b) } else { q(-b) - q(-a) }
}

/// Mean and standard deviation of `N(m, s²)` truncated to `[lo, hi]` (lo ≤ hi).
pub fn truncated_normal(m: f64, s: f64, lo: f64, hi: f64) -> (f64, f64) {
    let (a, b) = ((lo - m) / s, (hi - m) / s);
    let z = mass(a, b);
    if z.is_nan() || z <= 1e-12 || (b - a) < 1e-6 {
        // Numerically a sliver (or no overlap with the prior's body): the interval itself.
        let (l, h) = (lo.max(m - 40.0 * s), hi.min(m + 40.0 * s));
        let (l, h) = if l <= h {
            (l, h)
        } else if lo > m {
            (lo, lo)
        } else {
            (hi, hi)
        };
        return (0.5 * (l + h), (h - l) / 12f64.sqrt());
    }
    let (pa, pb) = (
        if a.is_finite() { phi(a) } else { 0.0 },
        if b.is_finite() { phi(b) } else { 0.0 },
    );
    let (apa, bpb) = (
        if a.is_finite() { a * pa } else { 0.0 },
        if b.is_finite() { b * pb } else { 0.0 },
    );
    let d = (pa - pb) / z;
    let var = (1.0 + (apa - bpb) / z - d * d).max(0.0);
    ((m + s * d).clamp(lo, hi), s * var.sqrt())
}

impl BaselineEstimator {
    /// An estimator starting at `prior` (its first channel; the grid of the published maps)
    /// with the options `cfg`. Errors: invalid options, a prior outside `[theta_min, theta_max]`.
    pub fn new(prior: &GripMap, cfg: EstimatorConfig) -> Result<BaselineEstimator> {
        cfg.validate()?;
        let grid = *prior.grid();
        let n = grid.n_cells();
        let prior_theta = prior.channel(0)[..n].to_vec();
        if let Some((k, v)) = prior_theta
            .iter()
            .enumerate()
            .find(|(_, v)| !(cfg.theta_min..=cfg.theta_max).contains(*v))
        {
            return Err(Error::invalid(format!(
                "estimator prior: θ = {v} in cell {k} lies outside [theta_min, theta_max] = [{}, {}]",
                cfg.theta_min, cfg.theta_max
            )));
        }
        let kappa_s = cfg.confidence * cfg.prior_sigma;
        let published = prior_theta
            .iter()
            .map(|t| (t - kappa_s).clamp(cfg.theta_min, cfg.theta_max))
            .collect();
        Ok(BaselineEstimator {
            lo: vec![cfg.theta_min; n],
            hi: vec![cfg.theta_max; n],
            mean: prior_theta.clone(),
            sigma: vec![cfg.prior_sigma; n],
            prior: prior_theta,
            published,
            evidence: vec![0; n],
            cfg,
            grid,
            track_name: prior.track_name().to_string(),
            visit: None,
            raised: 0,
            lowered: 0,
        })
    }

    /// The options.
    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    /// Posterior means μ per cell (row-major `s_dim × 2·n_dim`).
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Posterior standard deviations σ per cell.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// The interval `[lo, hi]` the evidence leaves open per cell.
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lo, &self.hi)
    }

    /// Evidence per cell (visits, and slides in the neighbourhood).
    pub fn evidence(&self) -> &[u32] {
        &self.evidence
    }

    /// Evidence visits in grip and with a slide.
    pub fn updates(&self) -> (u64, u64) {
        (self.raised, self.lowered)
    }

    /// The published θ of cell `k` (see the [module docs](self)).
    pub fn published(&self, k: usize) -> f64 {
        self.published[k]
    }

    /// Takes one visit to cell `k` with peak base utilisation `peak`, `slid` when the car slid
    /// during it (see the [module docs](self)); a slide bounds the 3 × 3 cells around `k` and
    /// withdraws the probing step of the cells `slide_reach` before them.
    /// Visits that are no evidence change nothing.
    /// Errors: a cell out of range or a non-finite utilisation.
    pub fn update_cell(&mut self, k: usize, peak: f64, slid: bool) -> Result<()> {
        if k >= self.mean.len() {
            return Err(Error::invalid(format!(
                "estimator: cell {k} out of range (the grid has {} cells)",
                self.mean.len()
            )));
        }
        if !(peak.is_finite() && peak >= 0.0) {
            return Err(Error::invalid(format!(
                "estimator: utilisation {peak} must be finite and ≥ 0"
            )));
        }
        if !slid && peak < self.cfg.evidence_min * self.published[k] {
            return Ok(());
        }
        if slid {
            self.lowered += 1;
            self.bound(k, peak, true);
            // A slide is evidence for its neighbourhood too (grip varies smoothly): the cells
            // around it, along s (wrapping) and across, take the same upper bound unless their
            // own visits showed more grip.
            let (sd, nl) = (self.grid.s_dim, self.grid.n_lat());
            let (i, j) = (k / nl, k % nl);
            let reach = (self.cfg.slide_reach / self.grid.ds()).ceil() as usize;
            for dj in [-1i64, 0, 1] {
                let jj = j as i64 + dj;
                if !(0..nl as i64).contains(&jj) {
                    continue;
                }
                let jj = jj as usize;
                for di in [sd - 1, 0, 1] {
                    let kk = (i + di) % sd * nl + jj;
                    if kk != k && self.lo[kk] <= peak + self.cfg.noise {
                        self.bound(kk, peak, true);
                    }
                }
                // The approach: the car will brake there for the lowered cells, so their map
                // falls back to the grip they have shown (their probing step is withdrawn).
                for back in 2..=reach.max(1).min(sd - 1) {
                    let kk = (i + sd - back) % sd * nl + jj;
                    if self.lo[kk] > self.cfg.theta_min {
                        let shown = (self.lo[kk] + self.cfg.noise).min(self.cfg.theta_max);
                        self.published[kk] = self.published[kk].min(shown);
                    }
                }
            }
        } else {
            self.raised += 1;
            self.bound(k, peak, false);
        }
        Ok(())
    }

    /// One bound on cell `k` (see [`update_cell`](Self::update_cell)).
    fn bound(&mut self, k: usize, peak: f64, slid: bool) {
        let c = &self.cfg;
        let (tmin, tmax) = (c.theta_min, c.theta_max);
        let lf = c.forgetting;
        let mut lo = tmin + lf * (self.lo[k] - tmin);
        let mut hi = tmax - lf * (tmax - self.hi[k]);
        if slid {
            hi = hi.min((peak + c.noise).clamp(tmin, tmax));
            // A slide below a level once held: the road changed; the newer bound wins.
            lo = lo.min(hi);
        } else {
            lo = lo.max((peak - c.noise).clamp(tmin, tmax));
            hi = hi.max(lo);
        }
        let (mu, sd) = truncated_normal(self.prior[k], c.prior_sigma, lo, hi);
        let ucb = mu + c.confidence * sd;
        let before = self.published[k];
        let next = if slid {
            before.min(peak).min(ucb)
        } else {
            // Grow towards (1 + probe) × the grip the car has shown here, within the
            // posterior's confidence bound and below any slide; a visit in grip never lowers.
            ((1.0 + c.probe) * (lo + c.noise))
                .min(ucb)
                .min(hi)
                .max(before)
        };
        self.lo[k] = lo;
        self.hi[k] = hi;
        self.mean[k] = mu;
        self.sigma[k] = sd;
        self.published[k] = next.clamp(tmin, tmax);
        self.evidence[k] += 1;
    }

    /// Commits the visit in progress (if any).
    fn commit(&mut self) -> Result<()> {
        if let Some(v) = self.visit.take() {
            self.update_cell(v.cell, v.peak, v.slid)?;
        }
        Ok(())
    }

    /// The published map now (without committing the visit in progress).
    pub fn map(&self) -> Result<GripMap> {
        let mut m = GripMap::from_array(self.grid, vec!["theta".into()], self.published.clone())?;
        m.set_track_name(&self.track_name);
        Ok(m)
    }
}

impl GripLearner for BaselineEstimator {
    fn name(&self) -> &str {
        "baseline"
    }

    fn observe(&mut self, x: &Sample) -> Result<()> {
        let (i, j) = self.grid.index(x.s, x.n);
        let cell = i * self.grid.n_lat() + j;
        match &mut self.visit {
            Some(v) if v.cell == cell => {
                if !v.slid {
                    // A slide's bound is the utilisation reached up to its onset.
                    v.peak = v.peak.max(x.util_base);
                }
                v.slid |= x.sliding;
            }
            _ => {
                self.commit()?;
                self.visit = Some(Visit {
                    cell,
                    peak: x.util_base,
                    slid: x.sliding,
                });
            }
        }
        Ok(())
    }

    fn end_visit(&mut self) -> Result<()> {
        self.commit()
    }

    fn publish(&mut self) -> Result<GripMap> {
        self.commit()?;
        self.map()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_normal_moments() {
        // Untruncated: the prior itself.
        let (m, s) = truncated_normal(0.8, 0.1, -10.0, 10.0);
        assert!((m - 0.8).abs() < 1e-12 && (s - 0.1).abs() < 1e-9, "{m} {s}");
        // Half-normal above the mean: m + σ√(2/π), σ√(1 − 2/π).
        let (m, s) = truncated_normal(0.8, 0.1, 0.8, 10.0);
        assert!((m - (0.8 + 0.1 * (2.0 / std::f64::consts::PI).sqrt())).abs() < 1e-9);
        assert!((s - 0.1 * (1.0 - 2.0 / std::f64::consts::PI).sqrt()).abs() < 1e-9);
        // Far in the tail: just above the bound, never outside the interval.
        let (m, s) = truncated_normal(0.5, 0.1, 1.4, 1.5);
        assert!((1.4..=1.5).contains(&m) && s < 0.04, "{m} {s}");
        // A sliver: its midpoint.
        let (m, _) = truncated_normal(0.8, 0.1, 0.9, 0.9);
        assert!((m - 0.9).abs() < 1e-12);
    }
}
