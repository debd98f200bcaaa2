//! One episode of a suite: its scenario prepared for the ego's driver, the run, what it
//! measured ([`EpisodeResult`]) and its score ([`score_of`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gripmap::spec::MapSpec;
use griprace_env_core::race_loop::{Driver, Flow, Observer, StepView};
use griprace_env_core::world::World;

use super::{EPISODE_RUN, Episode, Suite};
use crate::scenario::{BeliefDef, CarDriver, Paths, Prepared, RunDriver, RunResult};

/// Score points lost per second of grip overuse (see [`score_of`]).
pub const OVERUSE_PENALTY: f64 = 20.0;
/// Score points lost per second off the track (see [`score_of`]).
pub const OFF_TRACK_PENALTY: f64 = 20.0;

/// What the built-in planner of a baseline plans on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EgoBelief {
    /// The situation's GripMap belief (an estimate of the truth).
    Gripmap,
    /// One global grip model (θ ≡ 1, the reference planner).
    Global,
    /// A uniform θ (e.g. a cautious 0.8).
    Uniform(f64),
    /// The ground truth itself (an upper bound, not a driver's knowledge).
    Truth,
}

/// The built-in planner agent as the ego's driver: its belief and options over the
/// scenario's (any `PlannerConfig` key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerSpec {
    /// Its name in the results.
    pub name: String,
    /// What it plans on.
    pub belief: EgoBelief,
    /// Planner options over the scenario's ego's.
    #[serde(default)]
    pub planner: toml::Table,
}

/// The names of the built-in baselines ([`PlannerSpec::baseline`]).
pub const BASELINES: [&str; 5] = ["gripmap", "global", "hard", "cautious", "truth"];

impl PlannerSpec {
    /// A built-in baseline: `gripmap` (the soft-cost planner on the situation's GripMap
    /// belief), `global` (the same with one global grip model, θ ≡ 1), `hard` (the reference's
    /// hard friction filter on the GripMap belief), `cautious` (a global θ = 0.8), `truth`
    /// (the soft-cost planner on the ground truth: an upper bound).
    pub fn baseline(name: &str) -> Result<PlannerSpec> {
        let mut planner = toml::Table::new();
        let belief = match name {
            "gripmap" => EgoBelief::Gripmap,
            "global" => EgoBelief::Global,
            "hard" => {
                planner.insert("friction_filter".into(), true.into());
                EgoBelief::Gripmap
            }
            "cautious" => EgoBelief::Uniform(0.8),
            "truth" => EgoBelief::Truth,
            _ => {
                return Err(Error::invalid(format!(
                    "no built-in driver {name:?} (built-in: {BASELINES:?})"
                )));
            }
        };
        Ok(PlannerSpec {
            name: format!("builtin:{name}"),
            belief,
            planner,
        })
    }

    /// The scenario belief of this spec in situation `s`'s terms.
    fn belief_def(&self, situation: &BeliefDef) -> Result<BeliefDef> {
        Ok(match self.belief {
            EgoBelief::Gripmap => situation.clone(),
            EgoBelief::Global => BeliefDef::Named("none".into()),
            EgoBelief::Truth => BeliefDef::Named("truth".into()),
            EgoBelief::Uniform(theta) => {
                if !(theta.is_finite() && (0.05..=3.0).contains(&theta)) {
                    return Err(Error::invalid(format!(
                        "driver {:?}: uniform θ = {theta} must lie in [0.05, 3]",
                        self.name
                    )));
                }
                // The cells of a `kind = "uniform"` table's defaults (2 m × 0.25 m).
                BeliefDef::Map(Box::new(MapSpec::uniform(theta, 2.0, 0.25)))
            }
        })
    }
}

/// The solo reference of an episode: the ego alone (the opponents removed), driven by the
/// built-in planner on the ground truth — the progress the situation allows without traffic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SoloRef {
    /// Time [s].
    pub t: Vec<f64>,
    /// Race distance [m].
    pub distance: Vec<f64>,
    /// Speed [m/s].
    pub speed: Vec<f64>,
}

impl SoloRef {
    /// Its race distance at time `t` (linear between rows, held after the last).
    pub fn distance_at(&self, t: f64) -> f64 {
        interp(&self.t, &self.distance, t)
    }

    /// The time it reached race distance `d` (extrapolated at its last speed beyond its end).
    pub fn time_at(&self, d: f64) -> f64 {
        let n = self.t.len();
        if n == 0 {
            return f64::NAN;
        }
        match self.distance.iter().position(|&x| x >= d) {
            Some(0) => self.t[0],
            Some(k) => {
                let (d0, d1) = (self.distance[k - 1], self.distance[k]);
                let w = if d1 > d0 { (d - d0) / (d1 - d0) } else { 1.0 };
                self.t[k - 1] + w * (self.t[k] - self.t[k - 1])
            }
            None => {
                let v = self.speed[n - 1].max(1.0);
                self.t[n - 1] + (d - self.distance[n - 1]) / v
            }
        }
    }
}

fn interp(x: &[f64], y: &[f64], at: f64) -> f64 {
    match x.iter().position(|&v| v >= at) {
        None => y.last().copied().unwrap_or(f64::NAN),
        Some(0) => y[0],
        Some(k) => {
            let w = (at - x[k - 1]) / (x[k] - x[k - 1]).max(1e-12);
            y[k - 1] + w * (y[k] - y[k - 1])
        }
    }
}

/// A car's trace in an episode (for pictures).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// The car's name.
    pub name: String,
    /// Time [s].
    pub t: Vec<f64>,
    /// Arc length [m].
    pub s: Vec<f64>,
    /// Lateral offset [m].
    pub n: Vec<f64>,
    /// Speed [m/s].
    pub speed: Vec<f64>,
}

/// What one episode measured (the ego's driver's result; `ok = false`: the episode failed and
/// `error` says why, its measures are empty and its score is 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The suite's id.
    pub suite: String,
    /// The situation.
    pub situation: String,
    /// The episode's index in the situation.
    pub index: usize,
    /// Its seed.
    pub seed: u64,
    /// The values its variations drew, by name.
    pub params: BTreeMap<String, serde_json::Value>,
    /// The ego's driver.
    pub driver: String,
    /// Whether it ran to the end (a driver's error, a NaN action, a bad scenario: false).
    pub ok: bool,
    /// What went wrong.
    pub error: Option<String>,
    /// Cars that started ahead of the ego.
    pub cars_ahead: usize,
    /// Of them, those it was ahead of at the end (it did not spin).
    pub cars_passed: usize,
    /// It was ahead of every car that started ahead of it at the end (and some did, and it
    /// did not spin).
    pub pass_completed: bool,
    /// When it got ahead of the last of them for good [s] (none: no completed pass).
    pub time_to_pass_s: Option<f64>,
    /// Smallest centre-to-centre distance to another car [m] (none: alone).
    pub closest_approach_m: Option<f64>,
    /// Collisions it took part in.
    pub contacts: u32,
    /// Whether it spun.
    pub spun: bool,
    /// Time of the spin [s].
    pub spin_time_s: Option<f64>,
    /// Time off the track [s].
    pub off_track_s: f64,
    /// Highest utilisation its chosen plans demanded on the ground truth (0: no planner).
    pub peak_planned_true_utilisation: f64,
    /// Highest delivered tyre utilisation on the ground truth.
    pub peak_true_utilisation: f64,
    /// Time its tyres were beyond the true grip: sliding, or true utilisation > 1 [s].
    pub overuse_s: f64,
    /// Time lost against the solo reference: the episode's time minus the time the solo run
    /// took to cover the same distance [s] (none: it spun, or no reference).
    pub time_lost_s: Option<f64>,
    /// Its race distance over the solo run's in the same time (none: as above).
    pub progress: Option<f64>,
    /// Race distance covered [m].
    pub distance_m: f64,
    /// Simulated time [s] (shorter than the duration when it spun).
    pub sim_time_s: f64,
    /// The episode's score in [0, 100] ([`score_of`]).
    pub score: f64,
    /// Every car's trace (when asked for).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traces: Option<Vec<Trace>>,
}

/// The score of an episode, in [0, 100]: 0 if it failed, spun or touched another car; else
/// 100 × its progress against the solo reference (capped at 1) − [`OVERUSE_PENALTY`] per
/// second of grip overuse − [`OFF_TRACK_PENALTY`] per second off the track, clipped to
/// [0, 100]. Safety first, then progress: a pass that needs more grip than the road has
/// scores less than staying behind.
pub fn score_of(r: &EpisodeResult) -> f64 {
    if !r.ok || r.spun || r.contacts > 0 {
        return 0.0;
    }
    let p = r.progress.unwrap_or(0.0).clamp(0.0, 1.0);
    (100.0 * p - OVERUSE_PENALTY * r.overuse_s - OFF_TRACK_PENALTY * r.off_track_s)
        .clamp(0.0, 100.0)
}

impl EpisodeResult {
    /// The record of an episode that failed with `error`.
    pub fn failed(suite: &str, ep: &Episode, driver: &str, error: String) -> EpisodeResult {
        EpisodeResult {
            suite: suite.to_string(),
            situation: ep.situation.clone(),
            index: ep.index,
            seed: ep.seed,
            params: BTreeMap::new(),
            driver: driver.to_string(),
            ok: false,
            error: Some(error),
            cars_ahead: 0,
            cars_passed: 0,
            pass_completed: false,
            time_to_pass_s: None,
            closest_approach_m: None,
            contacts: 0,
            spun: false,
            spin_time_s: None,
            off_track_s: 0.0,
            peak_planned_true_utilisation: 0.0,
            peak_true_utilisation: 0.0,
            overuse_s: 0.0,
            time_lost_s: None,
            progress: None,
            distance_m: 0.0,
            sim_time_s: 0.0,
            score: 0.0,
            traces: None,
        }
    }
}

/// The ego's pass, approach and overuse over a run.
struct EpisodeObserver {
    ego: usize,
    started_ahead: Vec<bool>,
    ahead_since: Vec<Option<f64>>,
    closest: Option<f64>,
    overuse_s: f64,
}

impl EpisodeObserver {
    fn new(world: &World, ego: usize) -> EpisodeObserver {
        let race = world.race();
        let pe = race.progress(ego);
        let started_ahead: Vec<bool> = (0..world.n_cars())
            .map(|j| j != ego && race.progress(j) > pe)
            .collect();
        EpisodeObserver {
            ego,
            ahead_since: vec![None; started_ahead.len()],
            started_ahead,
            closest: None,
            overuse_s: 0.0,
        }
    }
}

impl<D: Driver> Observer<D> for EpisodeObserver {
    fn on_step(&mut self, step: &StepView<'_, D>) -> Result<Flow> {
        let w = step.world;
        let e = self.ego;
        let track = w.track();
        let pe = w.car(e).pose();
        let xe = track.to_world(pe.s, pe.n);
        let race = w.race();
        for j in 0..w.n_cars() {
            if j == e {
                continue;
            }
            let pj = w.car(j).pose();
            let xj = track.to_world(pj.s, pj.n);
            let d = ((xe[0] - xj[0]).powi(2) + (xe[1] - xj[1]).powi(2) + (xe[2] - xj[2]).powi(2))
                .sqrt();
            self.closest = Some(self.closest.map_or(d, |c| c.min(d)));
            if self.started_ahead[j] {
                let ahead = race.progress(e) > race.progress(j);
                match (ahead, self.ahead_since[j]) {
                    (true, None) => self.ahead_since[j] = Some(w.time()),
                    (false, Some(_)) => self.ahead_since[j] = None,
                    _ => {}
                }
            }
        }
        let sig = w.car(e).signals();
        if sig.sliding || sig.utilisation_true > 1.0 {
            self.overuse_s += w.dt();
        }
        Ok(Flow::Continue)
    }
}

/// An episode's scenario, prepared: what a driver's `setup` is shown, and the run.
pub struct PreparedEpisode {
    /// The episode.
    pub episode: Episode,
    /// Its scenario, prepared (one run, [`EPISODE_RUN`]).
    pub prepared: Prepared,
    /// The values its variations drew.
    pub params: Vec<(String, toml::Value)>,
}

impl Suite {
    /// Prepares episode `ep` for a driver planning on `belief` with planner options `planner`
    /// (see [`Suite::episode_scenario`]): the track loaded (`data:` paths under `paths.data`),
    /// the truth and the beliefs built.
    pub fn prepare_episode(
        &self,
        ep: &Episode,
        data: Option<std::path::PathBuf>,
        driver: Option<&PlannerSpec>,
    ) -> Result<PreparedEpisode> {
        let s = self.situation(&ep.situation)?;
        let belief = match driver {
            Some(p) => p.belief_def(&s.belief)?,
            None => s.belief.clone(),
        };
        let empty = toml::Table::new();
        let planner = driver.map_or(&empty, |p| &p.planner);
        let (sc, params) = self.episode_scenario(ep, &belief, planner)?;
        let paths = Paths {
            base: self.scenario_dir(s),
            data,
        };
        let prepared = Prepared::new(sc, &paths, None).map_err(|e| {
            e.context(format!(
                "suite {} episode {} ({})",
                self.id(),
                ep.id(),
                s.scenario
            ))
        })?;
        Ok(PreparedEpisode {
            episode: ep.clone(),
            prepared,
            params,
        })
    }

    /// The solo reference of episode `ep` (see [`SoloRef`]).
    pub fn solo_reference(
        &self,
        ep: &Episode,
        data: Option<std::path::PathBuf>,
    ) -> Result<SoloRef> {
        let truth = PlannerSpec {
            name: "solo".into(),
            belief: EgoBelief::Truth,
            planner: toml::Table::new(),
        };
        let s = self.situation(&ep.situation)?;
        let (mut sc, _) =
            self.episode_scenario(ep, &BeliefDef::Named("truth".into()), &truth.planner)?;
        let ego = sc
            .ego_def()
            .cloned()
            .ok_or_else(|| Error::invalid("the scenario has no ego"))?;
        sc.cars = vec![ego];
        sc.log_every = 5;
        let paths = Paths {
            base: self.scenario_dir(s),
            data,
        };
        let p = Prepared::new(sc, &paths, None)
            .map_err(|e| e.context(format!("solo reference of {}", ep.id())))?;
        let r = p.run(EPISODE_RUN, &mut |_| {})?;
        let log = &r.cars[0];
        Ok(SoloRef {
            t: log.t.clone(),
            distance: log.distance.clone(),
            speed: log.speed.clone(),
        })
    }
}

impl PreparedEpisode {
    /// Runs the episode with `driver` (none: the built-in planner of the spec it was prepared
    /// for, named `name`) against the solo reference `solo`; `traces`: keep every car's trace.
    /// An error of the run (a driver's, a NaN action) is returned, not recorded: the caller
    /// records it with [`EpisodeResult::failed`].
    pub fn run(
        &self,
        suite: &str,
        name: &str,
        driver: Option<CarDriver>,
        solo: Option<&SoloRef>,
        traces: bool,
    ) -> Result<EpisodeResult> {
        let p = &self.prepared;
        let ego = p.ego();
        let mut drivers = BTreeMap::new();
        if let Some(d) = driver {
            drivers.insert(p.scenario().cars[ego].name.clone(), d);
        }
        // The observer needs the world at the start: it is made on the run's first step.
        let mut obs = LazyEpisode(None, ego);
        let r = {
            let mut list: [&mut dyn Observer<RunDriver>; 1] = [&mut obs];
            p.run_with(EPISODE_RUN, drivers, &mut list, &mut |_| {})?
        };
        let o = obs
            .0
            .ok_or_else(|| Error::invalid("the episode ran no step"))?;
        Ok(self.result(suite, name, &r, &o, solo, traces))
    }

    fn result(
        &self,
        suite: &str,
        name: &str,
        r: &RunResult,
        o: &EpisodeObserver,
        solo: Option<&SoloRef>,
        traces: bool,
    ) -> EpisodeResult {
        let ego = self.prepared.ego();
        let log = &r.cars[ego];
        let distance_m = log.distance.last().copied().unwrap_or(0.0);
        let ahead: Vec<usize> = (0..o.started_ahead.len())
            .filter(|&j| o.started_ahead[j])
            .collect();
        let passed: Vec<usize> = ahead
            .iter()
            .copied()
            .filter(|&j| !r.spun && o.ahead_since[j].is_some())
            .collect();
        let pass_completed = !ahead.is_empty() && passed.len() == ahead.len();
        let time_to_pass_s = pass_completed.then(|| {
            ahead
                .iter()
                .filter_map(|&j| o.ahead_since[j])
                .fold(0.0, f64::max)
        });
        let (time_lost_s, progress) = match solo {
            Some(s) if !r.spun => (
                Some(r.sim_time - s.time_at(distance_m)),
                Some(distance_m / s.distance_at(r.sim_time).max(1e-9)),
            ),
            _ => (None, None),
        };
        let mut out = EpisodeResult {
            suite: suite.to_string(),
            situation: self.episode.situation.clone(),
            index: self.episode.index,
            seed: self.episode.seed,
            params: self
                .params
                .iter()
                .map(|(k, v)| {
                    (
                        k.clone(),
                        serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
                    )
                })
                .collect(),
            driver: name.to_string(),
            ok: true,
            error: None,
            cars_ahead: ahead.len(),
            cars_passed: passed.len(),
            pass_completed,
            time_to_pass_s,
            closest_approach_m: o.closest,
            contacts: r.contacts,
            spun: r.spun,
            spin_time_s: r.spin_time,
            off_track_s: r.off_track_s,
            peak_planned_true_utilisation: r.peak_planned_true_utilisation,
            peak_true_utilisation: r.peak_true_utilisation,
            overuse_s: o.overuse_s,
            time_lost_s,
            progress,
            distance_m,
            sim_time_s: r.sim_time,
            score: 0.0,
            traces: traces.then(|| {
                r.cars
                    .iter()
                    .map(|c| Trace {
                        name: c.name.clone(),
                        t: c.t.clone(),
                        s: c.s.clone(),
                        n: c.n.clone(),
                        speed: c.speed.clone(),
                    })
                    .collect()
            }),
        };
        out.score = score_of(&out);
        out
    }
}

/// An [`EpisodeObserver`] made from the world of the run's first step (the start state is
/// the world before it: the progress order then is what it was set up with).
struct LazyEpisode(Option<EpisodeObserver>, usize);

impl<D: Driver> Observer<D> for LazyEpisode {
    fn on_reset(&mut self, world: &World) -> Result<()> {
        self.0 = Some(EpisodeObserver::new(world, self.1));
        Ok(())
    }

    fn on_step(&mut self, step: &StepView<'_, D>) -> Result<Flow> {
        let o = self
            .0
            .get_or_insert_with(|| EpisodeObserver::new(step.world, self.1));
        o.on_step(step)
    }
}

impl Suite {
    /// Runs episode `ep` with the built-in planner `spec` from start to result, with its solo
    /// reference (computed unless given); any error becomes a failed record.
    pub fn run_planner_episode(
        &self,
        ep: &Episode,
        data: Option<std::path::PathBuf>,
        spec: &PlannerSpec,
        solo: Option<&SoloRef>,
        traces: bool,
    ) -> EpisodeResult {
        let id = self.id();
        let go = || -> Result<EpisodeResult> {
            let own;
            let solo = match solo {
                Some(s) => s,
                None => {
                    own = self.solo_reference(ep, data.clone())?;
                    &own
                }
            };
            let prep = self.prepare_episode(ep, data.clone(), Some(spec))?;
            prep.run(&id, &spec.name, None, Some(solo), traces)
        };
        go().unwrap_or_else(|e| EpisodeResult::failed(&id, ep, &spec.name, e.to_string()))
    }
}
