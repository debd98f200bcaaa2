//! Aggregates of a suite's episodes: per situation and overall, with percentile-bootstrap
//! confidence intervals (episodes resampled within each situation, a seeded generator: the
//! same results give the same intervals), and the paired comparison of two drivers.
//!
//! The headline score of a driver is the mean over the situations of its mean episode score
//! ([`score_of`](super::score_of)): every situation weighs the same, however many episodes
//! it has. A failed episode (the driver raised, returned NaN or the wrong shape) scores 0.

use std::collections::BTreeMap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};

use super::EpisodeResult;

/// A mean and its confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// The mean.
    pub mean: f64,
    /// The interval's lower end.
    pub lo: f64,
    /// The interval's upper end.
    pub hi: f64,
}

/// One situation's aggregate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SituationStats {
    /// The situation.
    pub situation: String,
    /// Its episodes.
    pub episodes: usize,
    /// Of them, failed.
    pub errors: usize,
    /// The mean score with its interval.
    pub score: Interval,
    /// Share of episodes with a completed pass.
    pub pass_rate: f64,
    /// Share of episodes with a spin.
    pub spin_rate: f64,
    /// Share of episodes with a contact.
    pub contact_rate: f64,
    /// Mean time to pass over the completed passes [s].
    pub mean_time_to_pass_s: Option<f64>,
    /// Mean closest approach [m].
    pub mean_closest_approach_m: Option<f64>,
    /// Mean grip overuse time [s].
    pub mean_overuse_s: f64,
    /// Mean time lost against the solo reference, over the episodes that have one [s].
    pub mean_time_lost_s: Option<f64>,
    /// Highest planned true utilisation of its episodes.
    pub peak_planned_true_utilisation: f64,
    /// Highest delivered true utilisation of its episodes.
    pub peak_true_utilisation: f64,
}

/// A driver's aggregate over a suite's episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// The suite's id.
    pub suite: String,
    /// The driver.
    pub driver: String,
    /// Episodes.
    pub episodes: usize,
    /// Failed episodes.
    pub errors: usize,
    /// The headline score (mean of the situations' means) with its interval.
    pub score: Interval,
    /// The interval's confidence level.
    pub level: f64,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Per situation, in the order of the results.
    pub situations: Vec<SituationStats>,
}

/// The paired difference of two drivers in one situation (`b − a`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SituationDiff {
    /// The situation.
    pub situation: String,
    /// Paired episodes (the same index in both).
    pub pairs: usize,
    /// Mean score difference with its interval.
    pub diff: Interval,
}

/// Two drivers compared on the episodes both ran (`b − a`, paired by situation and index).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The suite's id.
    pub suite: String,
    /// The first driver.
    pub a: String,
    /// The second driver.
    pub b: String,
    /// Headline score difference (mean over situations) with its interval.
    pub diff: Interval,
    /// `"b better"`, `"a better"` or `"no clear difference"` (the interval contains 0).
    pub verdict: String,
    /// The interval's confidence level.
    pub level: f64,
    /// Per situation.
    pub situations: Vec<SituationDiff>,
    /// Episodes only one of the two has.
    pub unpaired: usize,
}

/// The `q` quantile of sorted `v` (linear between ranks).
fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let x = q * (v.len() - 1) as f64;
    let (i, w) = (x.floor() as usize, x - x.floor());
    if i + 1 < v.len() {
        v[i] * (1.0 - w) + v[i + 1] * w
    } else {
        v[i]
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn mean_opt(v: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let xs: Vec<f64> = v.flatten().collect();
    (!xs.is_empty()).then(|| mean(&xs))
}

/// The bootstrap of `groups` (values per situation): the headline (mean of the groups' means)
/// and every group's mean, each with its interval.
fn bootstrap(
    groups: &[Vec<f64>],
    resamples: usize,
    level: f64,
    seed: u64,
) -> (Interval, Vec<Interval>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut heads = Vec::with_capacity(resamples);
    let mut per: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); groups.len()];
    for _ in 0..resamples {
        let mut h = 0.0;
        for (g, vals) in groups.iter().enumerate() {
            let n = vals.len();
            let m = (0..n).map(|_| vals[rng.random_range(0..n)]).sum::<f64>() / n as f64;
            per[g].push(m);
            h += m;
        }
        heads.push(h / groups.len() as f64);
    }
    let a = (1.0 - level) / 2.0;
    let interval = |mut v: Vec<f64>, m: f64| {
        v.sort_by(f64::total_cmp);
        Interval {
            mean: m,
            lo: quantile(&v, a),
            hi: quantile(&v, 1.0 - a),
        }
    };
    let means: Vec<f64> = groups.iter().map(|g| mean(g)).collect();
    let head = interval(heads, mean(&means));
    let groups = per
        .into_iter()
        .zip(&means)
        .map(|(v, &m)| interval(v, m))
        .collect();
    (head, groups)
}

fn check_opts(resamples: usize, level: f64) -> Result<()> {
    if !(100..=1_000_000).contains(&resamples) {
        return Err(Error::invalid(format!(
            "resamples = {resamples} must lie in [100, 1000000]"
        )));
    }
    if !(level > 0.5 && level < 1.0) {
        return Err(Error::invalid(format!(
            "level = {level} must lie in (0.5, 1)"
        )));
    }
    Ok(())
}

/// The results grouped by situation, in order of first appearance.
fn by_situation(results: &[EpisodeResult]) -> Vec<(String, Vec<&EpisodeResult>)> {
    let mut out: Vec<(String, Vec<&EpisodeResult>)> = Vec::new();
    for r in results {
        match out.iter_mut().find(|(s, _)| *s == r.situation) {
            Some((_, v)) => v.push(r),
            None => out.push((r.situation.clone(), vec![r])),
        }
    }
    out
}

/// Checks that the results are of one suite and one driver; returns both.
fn one_run(results: &[EpisodeResult]) -> Result<(String, String)> {
    let first = results
        .first()
        .ok_or_else(|| Error::invalid("no episodes to aggregate"))?;
    for r in results {
        if r.suite != first.suite || r.driver != first.driver {
            return Err(Error::invalid(format!(
                "the results mix suites or drivers: {}/{} and {}/{}",
                first.suite, first.driver, r.suite, r.driver
            )));
        }
    }
    Ok((first.suite.clone(), first.driver.clone()))
}

/// The aggregate of one driver's episodes (see the [module docs](self)); `resamples` bootstrap
/// resamples, `level` the intervals' confidence (0.95), `seed` the resampling's.
pub fn aggregate(
    results: &[EpisodeResult],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Result<Aggregate> {
    check_opts(resamples, level)?;
    let (suite, driver) = one_run(results)?;
    let groups = by_situation(results);
    let scores: Vec<Vec<f64>> = groups
        .iter()
        .map(|(_, v)| v.iter().map(|r| r.score).collect())
        .collect();
    let (head, per) = bootstrap(&scores, resamples, level, seed);
    let situations = groups
        .iter()
        .zip(per)
        .map(|((name, v), score)| {
            let n = v.len() as f64;
            let share =
                |f: &dyn Fn(&EpisodeResult) -> bool| v.iter().filter(|r| f(r)).count() as f64 / n;
            SituationStats {
                situation: name.clone(),
                episodes: v.len(),
                errors: v.iter().filter(|r| !r.ok).count(),
                score,
                pass_rate: share(&|r| r.pass_completed),
                spin_rate: share(&|r| r.spun),
                contact_rate: share(&|r| r.contacts > 0),
                mean_time_to_pass_s: mean_opt(v.iter().map(|r| r.time_to_pass_s)),
                mean_closest_approach_m: mean_opt(v.iter().map(|r| r.closest_approach_m)),
                mean_overuse_s: mean(&v.iter().map(|r| r.overuse_s).collect::<Vec<_>>()),
                mean_time_lost_s: mean_opt(v.iter().map(|r| r.time_lost_s)),
                peak_planned_true_utilisation: v
                    .iter()
                    .map(|r| r.peak_planned_true_utilisation)
                    .fold(0.0, f64::max),
                peak_true_utilisation: v
                    .iter()
                    .map(|r| r.peak_true_utilisation)
                    .fold(0.0, f64::max),
            }
        })
        .collect();
    Ok(Aggregate {
        suite,
        driver,
        episodes: results.len(),
        errors: results.iter().filter(|r| !r.ok).count(),
        score: head,
        level,
        resamples,
        situations,
    })
}

/// Compares driver `b` with driver `a` on the episodes both ran (paired by situation and
/// index: the same seeds, so the same situations), `b − a`, with bootstrap intervals.
pub fn compare(
    a: &[EpisodeResult],
    b: &[EpisodeResult],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Result<Comparison> {
    check_opts(resamples, level)?;
    let (sa, da) = one_run(a)?;
    let (sb, db) = one_run(b)?;
    if sa != sb {
        return Err(Error::invalid(format!(
            "the results are of different suites: {sa} and {sb}"
        ))
        .into_config());
    }
    let bmap: BTreeMap<(&str, usize), &EpisodeResult> = b
        .iter()
        .map(|r| ((r.situation.as_str(), r.index), r))
        .collect();
    let mut groups: Vec<(String, Vec<f64>)> = Vec::new();
    let mut paired = 0;
    for (name, v) in by_situation(a) {
        let d: Vec<f64> = v
            .iter()
            .filter_map(|r| {
                bmap.get(&(r.situation.as_str(), r.index))
                    .map(|q| q.score - r.score)
            })
            .collect();
        paired += d.len();
        if !d.is_empty() {
            groups.push((name, d));
        }
    }
    if groups.is_empty() {
        return Err(Error::invalid(
            "the two results share no episode (same situation and index)",
        ));
    }
    let vals: Vec<Vec<f64>> = groups.iter().map(|(_, d)| d.clone()).collect();
    let (head, per) = bootstrap(&vals, resamples, level, seed);
    let verdict = if head.lo > 0.0 {
        "b better"
    } else if head.hi < 0.0 {
        "a better"
    } else {
        "no clear difference"
    };
    Ok(Comparison {
        suite: sa,
        a: da,
        b: db,
        diff: head,
        verdict: verdict.into(),
        level,
        situations: groups
            .iter()
            .zip(per)
            .map(|((name, d), diff)| SituationDiff {
                situation: name.clone(),
                pairs: d.len(),
                diff,
            })
            .collect(),
        unpaired: a.len() + b.len() - 2 * paired,
    })
}
