//! The planner benchmark as a library function (used by `griprace bench planner`): one
//! planning cycle with the belief GripMap look-ups and without them, interleaved in one run.

use std::hint::black_box;
use std::time::Instant;

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::GgLookup;
use griprace_env_core::gripmap::{Grid, GripMap, Plateau, RefLine};
use griprace_env_core::track::Track;

use super::{EgoState, GripSource, Opponent, Planner, PlannerConfig, Prediction, RacingLine};
use crate::raceline::Raceline;

/// What [`run`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerBench {
    /// Median time of one cycle with the GripMap look-ups [ms].
    pub cycle_ms_with_gripmap: f64,
    /// Median time of one cycle with θ ≡ 1 (no look-ups) [ms].
    pub cycle_ms_without_gripmap: f64,
    /// Median over the rounds of (time with the look-ups / time without), each round's two
    /// variants run back to back.
    pub overhead_ratio: f64,
    /// Candidates per cycle.
    pub candidates: usize,
    /// Points per candidate.
    pub points: usize,
    /// Cycles timed per variant.
    pub cycles: usize,
}

/// Times the planner on `track` along `line`: the ego on the line at `s = 0.45 L` at the
/// line's speed, one opponent 140 m ahead on the line at 78 % of the ego's speed (the ex2
/// geometry), the belief a plateau GripMap (θ = 1 within 3 m of the centre, 0.65 beyond 7 m,
/// 2 m × 0.25 m cells); `rounds` alternations of `per_round` cycles per variant, medians.
pub fn run(
    track: &Track,
    line: &Raceline,
    gg: GgLookup,
    cfg: PlannerConfig,
    rounds: usize,
    per_round: usize,
) -> Result<PlannerBench> {
    let rl = RacingLine::new(track, line)?;
    let (candidates, points) = (cfg.candidates(), cfg.num_samples);
    let mut p = Planner::new(track, rl, gg, 1.93, 4.88, cfg)?;
    let n_dim = ((track.max_half_width() / 0.25).ceil() as usize).max(1);
    let grid = Grid::for_track(track, ((track.length() / 2.0) as usize).max(1), n_dim, None)?;
    let plateau = Plateau {
        peak: 1.0,
        floor: 0.65,
        half_width: 3.0,
        falloff: 4.0,
    };
    let map = GripMap::plateau(grid, &RefLine::constant(0.0), &plateau)?;
    let s0 = 0.45 * track.length();
    let r = p.racing_line().at(s0);
    let oz = track.sample(s0).omega_z;
    let ego = EgoState::from_velocity_frame(track, s0, r.n, r.v, r.chi, 0.0, r.v * r.v * oz);
    let s_opp = s0 + 140.0;
    let opp = [Opponent {
        prediction: Prediction::ConstantSpeed {
            s: s_opp,
            n: p.racing_line().at(s_opp).n,
            v: 0.78 * r.v,
        },
        length: 4.88,
        width: 1.93,
    }];
    time_cycles(
        &mut p, &map, &ego, &opp, rounds, per_round, candidates, points,
    )
}

/// The largest `rounds` and `per_round` of a planner benchmark.
pub const MAX_ROUNDS: usize = 100_000;

/// Times `planner` from `ego` with `opponents`: `rounds` alternations of `per_round` cycles with
/// the look-ups in `map` and with θ ≡ 1, medians. Errors: `rounds` or `per_round` outside
/// `[1, MAX_ROUNDS]`, a failed cycle, an interrupt (checked every round).
#[allow(clippy::too_many_arguments)]
pub fn time_cycles(
    p: &mut Planner,
    map: &GripMap,
    ego: &EgoState,
    opp: &[Opponent],
    rounds: usize,
    per_round: usize,
    candidates: usize,
    points: usize,
) -> Result<PlannerBench> {
    for (name, v) in [("rounds", rounds), ("per_round", per_round)] {
        if !(1..=MAX_ROUNDS).contains(&v) {
            return Err(Error::invalid(format!(
                "planner benchmark: {name} = {v} must lie in [1, {MAX_ROUNDS}]"
            )));
        }
    }
    let per = per_round;
    let (mut with, mut without) = (Vec::with_capacity(rounds), Vec::with_capacity(rounds));
    for _ in 0..rounds {
        griprace_env_core::cancel::check("the planner benchmark")?;
        for (grip, out) in [
            (GripSource::Map(map), &mut with),
            (GripSource::Uniform(1.0), &mut without),
        ] {
            let t0 = Instant::now();
            for _ in 0..per {
                black_box(p.plan(black_box(ego), opp, grip)?);
            }
            out.push(t0.elapsed().as_secs_f64() * 1e3 / per as f64);
        }
    }
    // The machine's speed drifts between rounds (a shared host): the overhead is the median
    // of the ratios of paired rounds, each pair run back to back.
    let mut ratios: Vec<f64> = with.iter().zip(&without).map(|(a, b)| a / b).collect();
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a, b, r) = (median(&mut with), median(&mut without), median(&mut ratios));
    Ok(PlannerBench {
        cycle_ms_with_gripmap: a,
        cycle_ms_without_gripmap: b,
        overhead_ratio: r,
        candidates,
        points,
        cycles: rounds * per,
    })
}
