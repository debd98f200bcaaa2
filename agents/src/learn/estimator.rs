//! The baseline online grip estimator: per GripMap cell a Gaussian belief over θ (mean μ,
//! variance P) that starts at a prior map, updated once per visit of the car to the cell from
//! what the car experienced there, with a forgetting factor.
//!
//! What a visit tells: the car's achieved apparent acceleration, measured against the g-g-g-v
//! limits at θ = 1 (the base utilisation `u`, see [`Sample::util_base`]), is a lower bound on the
//! cell's θ when the car stayed in grip (the road delivered `u`), and an upper bound when it
//! slid (the road could not deliver more than `u`). Both are censored measurements; with a
//! measurement noise `r` their likelihoods are probit terms, `Φ((θ − u)/r)` and `Φ((u − θ)/r)`,
//! and each visit's update is the moment-matched Gaussian (assumed-density filtering):
//!
//! `c = √(P + r²)`, `z = ±(μ − u)/c`, `λ = φ(z)/Φ(z)`, `μ ← μ ± P/c·λ`,
//! `P ← P·(1 − P/c²·λ(λ + z))` (+ for a visit in grip, − for a slide).
//!
//! A visit in grip therefore only raises μ, a slide only lowers it. Visits far below the limit
//! carry no information about the limit and are skipped: a visit is evidence only when its peak
//! `u` reaches `evidence_min` × the published θ of the cell, or when the car slid. Before each
//! update the variance is divided by the forgetting factor (`P ← min(P/λ_f, σ₀²)`: after k newer
//! visits an old one weighs `λ_f^k`), so the estimate follows a road that changes. The map the
//! planner gets is the lower confidence bound `μ − κ·√P`, clipped to `[theta_min, theta_max]`:
//! the estimator starts conservative (the prior minus κσ₀) and a cell moves only with evidence.

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gripmap::{Grid, GripMap};

use super::{GripLearner, Sample};

/// Options of the [`BaselineEstimator`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Standard deviation σ₀ of the prior around the prior map (default 0.1).
    pub prior_sigma: f64,
    /// Measurement noise r of one visit's peak utilisation as a bound on θ (default 0.03).
    pub noise: f64,
    /// Forgetting factor λ_f per evidence visit, in (0, 1] (1: never forget; default 0.9).
    pub forgetting: f64,
    /// A visit in grip is evidence when its peak base utilisation reaches this fraction of the
    /// cell's published θ (default 0.9).
    pub evidence_min: f64,
    /// κ: the published map is `μ − κ·σ` (default 1).
    pub confidence: f64,
    /// Lower clip of the published θ (default 0.3).
    pub theta_min: f64,
    /// Upper clip of the published θ (default 1.5).
    pub theta_max: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            prior_sigma: 0.1,
            noise: 0.03,
            forgetting: 0.9,
            evidence_min: 0.9,
            confidence: 1.0,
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
        check("theta_min", self.theta_min, 0.0, 1.0, true)?;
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
    mean: Vec<f64>,
    var: Vec<f64>,
    /// Evidence visits per cell.
    evidence: Vec<u32>,
    visit: Option<Visit>,
    /// Evidence visits that raised / lowered a cell.
    raised: u64,
    lowered: u64,
}

fn phi(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// φ(z)/Φ(z), stable for very negative z (the asymptote −z).
fn mills(z: f64) -> f64 {
    if z < -30.0 {
        return -z;
    }
    let cdf = 0.5 * libm::erfc(-z / std::f64::consts::SQRT_2);
    phi(z) / cdf
}

impl BaselineEstimator {
    /// An estimator starting at `prior` (its first channel; the grid of the published maps)
    /// with the options `cfg`. Errors: invalid options, a prior outside `[theta_min, theta_max]`.
    pub fn new(prior: &GripMap, cfg: EstimatorConfig) -> Result<BaselineEstimator> {
        cfg.validate()?;
        let grid = *prior.grid();
        let n = grid.n_cells();
        let mean = prior.channel(0)[..n].to_vec();
        if let Some((k, v)) = mean
            .iter()
            .enumerate()
            .find(|(_, v)| !(cfg.theta_min..=cfg.theta_max).contains(*v))
        {
            return Err(Error::invalid(format!(
                "estimator prior: θ = {v} in cell {k} lies outside [theta_min, theta_max] = [{}, {}]",
                cfg.theta_min, cfg.theta_max
            )));
        }
        Ok(BaselineEstimator {
            var: vec![cfg.prior_sigma * cfg.prior_sigma; n],
            evidence: vec![0; n],
            cfg,
            grid,
            track_name: prior.track_name().to_string(),
            mean,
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
    pub fn sigma(&self) -> Vec<f64> {
        self.var.iter().map(|v| v.sqrt()).collect()
    }

    /// Evidence visits per cell.
    pub fn evidence(&self) -> &[u32] {
        &self.evidence
    }

    /// Evidence visits that raised (in grip) and lowered (slides) a cell.
    pub fn updates(&self) -> (u64, u64) {
        (self.raised, self.lowered)
    }

    /// The published θ of cell `k`: `μ − κσ`, clipped.
    pub fn published(&self, k: usize) -> f64 {
        (self.mean[k] - self.cfg.confidence * self.var[k].sqrt())
            .clamp(self.cfg.theta_min, self.cfg.theta_max)
    }

    /// Takes one visit to cell `k` with peak base utilisation `peak`, `slid` when the car slid
    /// during it (the bounds of the module docs). Visits that are no evidence change nothing.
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
        if !slid && peak < self.cfg.evidence_min * self.published(k) {
            return Ok(());
        }
        let p0 = self.cfg.prior_sigma * self.cfg.prior_sigma;
        let p = (self.var[k] / self.cfg.forgetting).min(p0);
        let mu = self.mean[k];
        let v = p + self.cfg.noise * self.cfg.noise;
        let c = v.sqrt();
        let sign = if slid { -1.0 } else { 1.0 };
        let z = sign * (mu - peak) / c;
        let l = mills(z);
        let new_mu = mu + sign * p / c * l;
        let shrink = (1.0 - p / v * l * (l + z)).clamp(1e-6, 1.0);
        self.mean[k] = new_mu.clamp(self.cfg.theta_min, self.cfg.theta_max);
        self.var[k] = p * shrink;
        self.evidence[k] += 1;
        if slid {
            self.lowered += 1;
        } else {
            self.raised += 1;
        }
        Ok(())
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
        let theta = (0..self.mean.len()).map(|k| self.published(k)).collect();
        let mut m = GripMap::from_array(self.grid, vec!["theta".into()], theta)?;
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
    fn mills_ratio_matches_known_values() {
        assert!((mills(0.0) - 0.797_884_56).abs() < 1e-6);
        assert!((mills(-40.0) - 40.0).abs() < 1e-9);
    }
}
