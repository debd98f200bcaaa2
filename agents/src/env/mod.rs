//! The racing environment behind the Python front (`gymnasium.make("GripRace-v0")`, the
//! PettingZoo parallel env and the native vector env): one [`World`], the first
//! `n_controlled` cars driven by the caller's actions, the others by the built-in
//! [`PlannerAgent`]; observations, rewards, terminations and the per-car info.
//!
//! Every option lives in one documented [`EnvConfig`] ([`config`]; serde, unknown keys
//! rejected), the
//! defaults a newcomer's race: the built-in oval, a ground truth with a grippy racing line and a
//! dusty outside, the Pacejka car for the learner, two planner opponents.
//!
//! An env step is `control_dt / dt` steps of the race loop
//! ([`griprace_env_core::race_loop`]) with the action held (`actuator`, `accel`) or handed to
//! the car's own planner and tracker (`target`) ([`action`]); the [`reward::Tally`] observer
//! adds up the reward terms ([`reward`]). The reward of controlled car `i`:
//!
//! ```text
//! r = w.progress · Δdistance − w.grip_overuse · Σ max(0, u_true − 1)·dt
//!     − w.off_track · (time off the track) − w.contact · (collisions) − w.spin · (spun this step)
//! ```
//!
//! `terminated` on a spin (`terminate_on_spin`), a collision (`terminate_on_contact`) or leaving
//! the track (`terminate_off_track`); `truncated` once `max_time` or `max_laps` is reached.

use std::path::Path;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::gripmap::{GripMap, RefLine};
use griprace_env_core::lidar::{Lidar, Obstacle};
use griprace_env_core::race_loop::{Driver, DriverView, Held, RaceLoop};
use griprace_env_core::track::Track;
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::world::obs::{GROUND_TRUTH_NAMES, ObsConfig, ObsLayout, Spacing};
use griprace_env_core::world::start::StartConfig;
use griprace_env_core::world::{Command, Event, World, WorldConfig};

use crate::driver::{AgentConfig, PlannerAgent};
use crate::planner::RacingLine;
use crate::raceline::{RacelineOptions, speed_profile};

pub mod action;
mod batch;
pub mod config;
mod external;
pub mod reward;
pub mod tasks;

pub use action::{AccelAid, ActionDecoder, ActionMode, Decoded};
pub use batch::RaceEnvBatch;
pub use config::{EnvConfig, ObsOptions, RewardWeights, StartKind};
pub use external::{ActionFn, DriverInfo, ExternalDriver};
pub use griprace_env_core::gg::av21_tables;
pub use griprace_env_core::gripmap::spec::{MapSpec, ZoneSpec};
pub use griprace_env_core::lidar::LidarConfig;
pub use griprace_env_core::race_loop::ModelKind;
pub use griprace_env_core::track::load_track;
pub use reward::{RewardTerms, StepOutcome};

use reward::Tally;

/// Bounds of every observation float (values are clipped into them).
pub const OBS_BOUND: f32 = 1.0e6;

/// Clips an observation row into [`OBS_BOUND`] (NaN → 0).
pub fn clip_obs(row: &mut [f32]) {
    for x in row.iter_mut() {
        *x = if x.is_nan() {
            0.0
        } else {
            x.clamp(-OBS_BOUND, OBS_BOUND)
        };
    }
}

/// Bound of the normalised observation's floats (`obs.normalize`).
pub const NORM_BOUND: f32 = 10.0;

/// How an observation row is finished after the world wrote it: clipped into ±[`OBS_BOUND`]
/// (raw units), or, with `obs.normalize`, divided by every float's scale
/// ([`ObsLayout::scales`]; the ground-truth block's are 1) and clipped into ±[`NORM_BOUND`].
/// NaN becomes 0 either way.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsFinish {
    scales: Option<Vec<f32>>,
}

impl ObsFinish {
    /// The finish of `layout` (plus the ground-truth block when `privileged`, then the lidar
    /// of `obs`) on `track`, normalised when `obs.normalize`.
    pub fn new(layout: &ObsLayout, obs: &ObsOptions, privileged: bool, track: &Track) -> ObsFinish {
        let scales = obs.normalize.then(|| {
            let mut v = layout.scales(track.length(), track.max_half_width().max(1e-3));
            if privileged {
                v.extend(GROUND_TRUTH_NAMES.iter().map(|_| 1.0));
            }
            if let Some(l) = &obs.lidar {
                v.extend(std::iter::repeat_n(l.range, l.beams));
            }
            v.into_iter().map(|x| x as f32).collect()
        });
        ObsFinish { scales }
    }

    /// Finishes one row (its length that of the layout's names).
    pub fn apply(&self, row: &mut [f32]) {
        match &self.scales {
            None => clip_obs(row),
            Some(sc) => {
                for (x, &k) in row.iter_mut().zip(sc) {
                    *x = if x.is_nan() {
                        0.0
                    } else {
                        (*x / k).clamp(-NORM_BOUND, NORM_BOUND)
                    };
                }
            }
        }
    }

    /// The bound of every float: [`NORM_BOUND`] when normalised, else [`OBS_BOUND`].
    pub fn bound(&self) -> f32 {
        if self.scales.is_some() {
            NORM_BOUND
        } else {
            OBS_BOUND
        }
    }

    /// The scale of every float (all 1 in raw units).
    pub fn scales(&self, len: usize) -> Vec<f64> {
        match &self.scales {
            Some(sc) => sc.iter().map(|&x| f64::from(x)).collect(),
            None => vec![1.0; len],
        }
    }
}

/// The observation layout of `cfg` and the names of its floats (with the ground-truth block
/// when `privileged`).
pub fn obs_layout(cfg: &ObsOptions, privileged: bool) -> Result<(ObsLayout, Vec<String>)> {
    let obs_cfg = ObsConfig {
        lookahead: cfg.lookahead,
        spacing: Spacing::Distance(cfg.spacing),
        lateral_offsets: cfg.lateral_offsets.clone(),
        opponents: cfg.opponents,
        opponent_range: cfg.opponent_range,
    };
    let layout = ObsLayout::new(obs_cfg)?;
    let mut names = layout.names();
    if privileged {
        names.extend(GROUND_TRUTH_NAMES.iter().map(|n| format!("truth.{n}")));
    }
    if let Some(l) = &cfg.lidar {
        names.extend((0..l.beams).map(|k| format!("lidar.{k}")));
    }
    Ok((layout, names))
}

/// The observation's range sensor (`obs.lidar`): one [`Lidar`] on the track, shared by every
/// car (it is immutable while it scans), and its scan of a car's surroundings.
#[derive(Debug, Clone)]
pub struct LidarObs {
    lidar: Arc<Lidar>,
}

impl LidarObs {
    /// The sensor of `cfg` on `track` (`None` without one). Errors: a bad config.
    pub fn new(track: &Track, cfg: Option<&LidarConfig>) -> Result<Option<LidarObs>> {
        cfg.map(|c| {
            Ok(LidarObs {
                lidar: Arc::new(Lidar::new(track, *c)?),
            })
        })
        .transpose()
    }

    /// Floats of a scan.
    pub fn beams(&self) -> usize {
        self.lidar.beams()
    }

    /// Scans from the viewed car (at its pose: the track's heading plus the car's heading to
    /// it) against the track edges and the other active cars' footprints into `out`
    /// (`beams()` floats, metres).
    pub fn scan(&self, view: &DriverView<'_>, out: &mut [f32]) -> Result<()> {
        let track = view.track();
        let at = |j: usize| {
            let p = view.pose(j);
            let w = track.to_world(p.s, p.n);
            (w[0], w[1], track.sample(p.s).theta + p.heading)
        };
        let own = view.car();
        let cars: Vec<Obstacle> = (0..view.n_cars())
            .filter(|&j| j != own && view.active(j))
            .map(|j| {
                let (x, y, yaw) = at(j);
                let (length, width) = view.footprint(j);
                Obstacle {
                    x,
                    y,
                    yaw,
                    length,
                    width,
                }
            })
            .collect();
        let (x, y, yaw) = at(own);
        self.lidar.scan(x, y, yaw, &cars, out)
    }
}

/// The driver of one car of the env: the caller's held command, or a planner agent (the
/// opponents', and the caller's cars' in `target` mode).
#[derive(Debug, Clone)]
enum EnvDriver {
    Held(Held),
    /// A single-track car in `accel` mode: the held demand and its aid.
    Aided(Held, Box<AccelAid>),
    Planner(Box<PlannerAgent>),
}

impl Driver for EnvDriver {
    fn act(&mut self, view: &DriverView<'_>) -> Result<Command> {
        match self {
            EnvDriver::Held(h) => h.act(view),
            EnvDriver::Aided(h, aid) => Ok(aid.command(view, h.0)),
            EnvDriver::Planner(p) => p.drive(view),
        }
    }

    fn reset(&mut self) {
        match self {
            EnvDriver::Planner(p) => p.reset(),
            EnvDriver::Aided(h, aid) => {
                h.0 = Command::Idle;
                aid.reset();
            }
            EnvDriver::Held(_) => {}
        }
    }
}

/// The environment: a world, its planner agents and the caller's cars.
#[derive(Debug, Clone)]
pub struct RaceEnv {
    cfg: EnvConfig,
    world: World,
    layout: ObsLayout,
    finish: ObsFinish,
    lidar: Option<LidarObs>,
    names: Vec<String>,
    n_controlled: usize,
    substeps: usize,
    /// One driver per car: the caller's cars' held commands (their planners in `target`
    /// mode), the opponents' planner agents.
    drivers: Vec<EnvDriver>,
    decoder: ActionDecoder,
    race: RaceLoop,
    first_reset: bool,
    /// Draws the seeds of the per-episode truths (`truth_per_episode`), reseeded by seeded
    /// resets.
    truth_rng: ChaCha8Rng,
    /// The seed of the current episode's truth (`truth_per_episode`).
    truth_seed: Option<u64>,
    done: Vec<bool>,
    last_distance: Vec<f64>,
    terms: Vec<RewardTerms>,
    tally: Tally,
}

impl RaceEnv {
    /// The environment of `cfg` with the first `n_controlled` cars (1..=n_cars) driven by the
    /// caller. Errors name the bad option.
    pub fn new(cfg: EnvConfig, n_controlled: usize) -> Result<RaceEnv> {
        cfg.validate()?;
        let mode = cfg.action_mode;
        if !(1..=cfg.n_cars).contains(&n_controlled) {
            return Err(Error::invalid(format!(
                "n_controlled = {n_controlled} must lie in [1, n_cars = {}]",
                cfg.n_cars
            )));
        }
        let track = Arc::new(load_track(&cfg.track)?);
        let tables = match &cfg.gg {
            None => av21_tables()?,
            Some(dir) => Arc::new(GgTables::load_dir(Path::new(dir))?),
        };
        let gg = GgLookup::new(&tables, 0.0, Edge::Clamp)?;
        // The racing line: the exact speed profile along the centre line (margin 0.1).
        let params = VehicleParams::av21();
        let opts = RacelineOptions {
            ds: 2.0,
            ..RacelineOptions::default()
        };
        let gg_line = GgLookup::new(&tables, 0.1, Edge::Clamp)?;
        let n0 = vec![0.0; crate::raceline::profile::grid(&track, opts.ds).len()];
        let line = speed_profile(&track, &gg_line, None, &params, &n0, &opts)?;
        let n_ref = RefLine::constant(0.0);
        let truth = Arc::new(cfg.truth.build(&track, &n_ref, "truth")?);
        let belief = match &cfg.belief {
            Some(b) => Some(b.build(&track, &n_ref, "belief")?),
            None => None,
        };
        let belief = if cfg.belief_scale == 1.0 {
            belief
        } else {
            let k = cfg.belief_scale;
            Some(
                belief
                    .as_ref()
                    .unwrap_or(truth.as_ref())
                    .scaled(k)
                    .map_err(|e| {
                        e.context("belief_scale (the believed θ must stay in the valid range)")
                    })?,
            )
        }
        .map(Arc::new);
        let start = match cfg.start {
            StartKind::Grid => StartConfig::grid(),
            StartKind::Rolling => match StartConfig::rolling() {
                StartConfig::Rolling {
                    first_s,
                    spacing,
                    stagger,
                    ..
                } => StartConfig::Rolling {
                    first_s,
                    spacing,
                    stagger,
                    speed: cfg.start_speed,
                },
                other => other,
            },
        };
        let wcfg = WorldConfig {
            dt: cfg.dt,
            seed: cfg.seed,
            start,
            start_jitter: cfg.jitter(),
            start_slot: cfg.start_slot,
            ..WorldConfig::default()
        };
        let cars = (0..cfg.n_cars)
            .map(|i| {
                let model = if i < n_controlled {
                    cfg.car_model
                } else {
                    cfg.opponent_model
                };
                let mut s = model.spec();
                s.belief = belief.clone();
                s
            })
            .collect();
        let world = World::new(track.clone(), truth, Arc::new(gg.clone()), wcfg, cars)?;
        let (layout, names) = obs_layout(&cfg.obs, cfg.privileged)?;
        let finish = ObsFinish::new(&layout, &cfg.obs, cfg.privileged, &track);
        let lidar = LidarObs::new(&track, cfg.obs.lidar.as_ref())?;
        let acfg = AgentConfig {
            period: cfg.opponent_period,
            ..AgentConfig::default()
        };
        let rl = RacingLine::new(&track, &line)?;
        let mut drivers = Vec::with_capacity(cfg.n_cars);
        for i in 0..cfg.n_cars {
            let needs = i >= n_controlled || mode == ActionMode::Target;
            drivers.push(if needs {
                EnvDriver::Planner(Box::new(PlannerAgent::new(
                    &world,
                    i,
                    rl.clone(),
                    gg.clone(),
                    cfg.opponent_planner.clone(),
                    acfg.clone(),
                )?))
            } else {
                match AccelAid::for_car(world.car(i), cfg.dt) {
                    Some(aid) if mode == ActionMode::Accel => {
                        EnvDriver::Aided(Held(Command::Idle), Box::new(aid))
                    }
                    _ => EnvDriver::Held(Held(Command::Idle)),
                }
            });
        }
        let substeps = (cfg.control_dt / cfg.dt).round() as usize;
        let n = cfg.n_cars;
        Ok(RaceEnv {
            world,
            layout,
            finish,
            lidar,
            names,
            n_controlled,
            substeps,
            drivers,
            decoder: ActionDecoder {
                mode,
                delta_max: params.chassis.delta_max,
                accel_scale: cfg.accel_scale,
                target_speed: cfg.target_speed,
            },
            race: RaceLoop::new(),
            first_reset: true,
            truth_rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            truth_seed: None,
            done: vec![true; n_controlled],
            last_distance: vec![0.0; n],
            terms: vec![RewardTerms::default(); n_controlled],
            tally: Tally::default(),
            cfg,
        })
    }

    /// The options (every default filled in).
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// The action mode.
    pub fn action_mode(&self) -> ActionMode {
        self.cfg.action_mode
    }

    /// The seed of the current episode's ground truth (`truth_per_episode`; `None` otherwise
    /// and before the first reset): `truth` with this seed rebuilds the map the cars race on.
    pub fn truth_seed(&self) -> Option<u64> {
        self.truth_seed
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Replaces car `car`'s belief map while the env runs (e.g. an online grip estimate): its
    /// planner (and the observations' belief θ) use it from the next step on; it stays across
    /// resets. `None`: the car believes the truth. Returns the belief's new version
    /// ([`World::belief_version`]). Errors (nothing changes): no such car, a map for a track of
    /// another length.
    pub fn set_belief(&mut self, car: usize, belief: Option<Arc<GripMap>>) -> Result<u64> {
        self.world.set_belief(car, belief)
    }

    /// The planner agent of car `i`, if it has one.
    pub fn agent(&self, i: usize) -> Option<&PlannerAgent> {
        match self.drivers.get(i) {
            Some(EnvDriver::Planner(p)) => Some(p),
            _ => None,
        }
    }

    /// Cars driven by the caller.
    pub fn n_controlled(&self) -> usize {
        self.n_controlled
    }

    /// Floats per observation.
    pub fn obs_dim(&self) -> usize {
        self.names.len()
    }

    /// Floats per action (2).
    pub fn action_dim(&self) -> usize {
        2
    }

    /// The bound of every observation float (the space is Box(−bound, bound)): 10 with
    /// `obs.normalize`, else 1e6.
    pub fn obs_bound(&self) -> f32 {
        self.finish.bound()
    }

    /// The scale every observation float is divided by (all 1 without `obs.normalize`).
    pub fn obs_scales(&self) -> Vec<f64> {
        self.finish.scales(self.names.len())
    }

    /// The observation's names, in order.
    pub fn obs_names(&self) -> &[String] {
        &self.names
    }

    /// The events of the last step (every car).
    pub fn events(&self) -> &[Event] {
        self.tally.events()
    }

    /// The reward parts of controlled car `i` in the last step.
    pub fn reward_terms(&self, i: usize) -> RewardTerms {
        self.terms.get(i).copied().unwrap_or_default()
    }

    /// Whether controlled car `i`'s episode has ended (terminated or truncated).
    pub fn done(&self, i: usize) -> bool {
        self.done.get(i).copied().unwrap_or(true)
    }

    /// Resets the world (`seed`: none on the first reset → the config's seed; none later →
    /// the world's generator continues) and writes the observations of the controlled cars
    /// into `obs` (`n_controlled × obs_dim`).
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()> {
        self.check_obs(obs)?;
        let seed = match (seed, self.first_reset) {
            (Some(s), _) => Some(s),
            (None, true) => Some(self.cfg.seed),
            (None, false) => None,
        };
        if self.cfg.truth_per_episode {
            if let Some(s) = seed {
                self.truth_rng = ChaCha8Rng::seed_from_u64(s);
            }
            let k = self.truth_rng.next_u64();
            let spec = self.cfg.truth.with_seed(k).ok_or_else(|| {
                Error::invalid("truth_per_episode needs truth.kind = \"random_field\"")
            })?;
            let map = spec.build(self.world.track(), &RefLine::constant(0.0), "truth")?;
            let scale = self.cfg.belief_scale;
            let belief = match &self.cfg.belief {
                None if scale != 1.0 => Some(Arc::new(map.scaled(scale)?)),
                _ => None,
            };
            self.world.set_truth(Arc::new(map))?;
            if let Some(b) = belief {
                for i in 0..self.world.n_cars() {
                    self.world.set_belief(i, Some(b.clone()))?;
                }
            }
            self.truth_seed = Some(k);
        }
        self.race
            .reset(&mut self.world, seed, &mut self.drivers, &mut [])?;
        self.first_reset = false;
        for i in 0..self.world.n_cars() {
            self.last_distance[i] = self.world.race().distance(i);
        }
        self.done.fill(false);
        self.terms.fill(RewardTerms::default());
        self.tally.clear_events();
        self.write_obs(obs)
    }

    fn check_obs(&self, obs: &[f32]) -> Result<()> {
        let want = self.n_controlled * self.obs_dim();
        if obs.len() != want {
            return Err(Error::invalid(format!(
                "observation buffer holds {} floats, expected n_controlled × obs_dim = {want}",
                obs.len()
            )));
        }
        Ok(())
    }

    fn write_obs(&self, obs: &mut [f32]) -> Result<()> {
        let (d, base) = (self.obs_dim(), self.layout.len());
        let truth_end = if self.cfg.privileged {
            base + GROUND_TRUTH_NAMES.len()
        } else {
            base
        };
        for (i, row) in obs.chunks_mut(d).enumerate() {
            self.world.observe(i, &self.layout, &mut row[..base])?;
            if self.cfg.privileged {
                self.world.ground_truth(i, &mut row[base..truth_end])?;
            }
            if let Some(l) = &self.lidar {
                l.scan(
                    &DriverView::new(&self.world, i, false)?,
                    &mut row[truth_end..],
                )?;
            }
            self.finish.apply(row);
        }
        Ok(())
    }

    /// Validates the actions (`n_controlled × 2`, finite, in [-1, 1]) and turns them into the
    /// held commands / planner targets. Nothing changes on an error.
    fn read_actions(&mut self, actions: &[f64]) -> Result<()> {
        if actions.len() != self.n_controlled * 2 {
            return Err(Error::invalid(format!(
                "actions hold {} values, expected n_controlled × 2 = {}",
                actions.len(),
                self.n_controlled * 2
            )));
        }
        ActionDecoder::check(actions, 0)?;
        for i in 0..self.n_controlled {
            let s = self.world.car(i).signals().s;
            let d = self
                .decoder
                .decode(actions[2 * i], actions[2 * i + 1], self.world.track(), s);
            match (d, &mut self.drivers[i]) {
                (Decoded::Command(c), EnvDriver::Held(h) | EnvDriver::Aided(h, _)) => h.0 = c,
                (Decoded::Target(n, v), EnvDriver::Planner(p)) => {
                    p.planner_mut().set_target(Some((n, v)))?
                }
                _ => {
                    return Err(Error::invalid(format!(
                        "env: car {i}'s driver does not take {:?} actions",
                        self.decoder.mode
                    )));
                }
            }
        }
        Ok(())
    }

    /// One env step with `actions` (`n_controlled × 2`, row-major): `control_dt / dt` world
    /// steps; writes the observations into `obs` and the outcome of each controlled car into
    /// `out`. Errors (nothing changes): wrong sizes, NaN or out-of-range actions, stepping after
    /// every controlled car's episode ended.
    #[allow(clippy::needless_range_loop)] // `i` indexes five per-car buffers and the world
    pub fn step(
        &mut self,
        actions: &[f64],
        obs: &mut [f32],
        out: &mut [StepOutcome],
    ) -> Result<()> {
        self.check_obs(obs)?;
        if out.len() != self.n_controlled {
            return Err(Error::invalid(format!(
                "outcome buffer holds {} entries, expected n_controlled = {}",
                out.len(),
                self.n_controlled
            )));
        }
        if self.done.iter().all(|d| *d) {
            return Err(Error::invalid(
                "every controlled car's episode has ended: call reset before step",
            ));
        }
        self.read_actions(actions)?;
        let nc = self.n_controlled;
        self.tally
            .begin(nc, self.cfg.dt, self.cfg.terminate_on_spin);
        self.race.run(
            &mut self.world,
            &mut self.drivers,
            &mut [&mut self.tally],
            self.substeps as u64,
        )?;
        let time_up = self.world.time() >= self.cfg.max_time - 1e-9;
        for i in 0..nc {
            let d = self.world.race().distance(i);
            let (w, a) = (&self.cfg.reward, self.tally.cars()[i]);
            let terms = RewardTerms {
                progress: w.progress * (d - self.last_distance[i]),
                grip_overuse: -w.grip_overuse * a.overuse,
                off_track: -w.off_track * a.off,
                contact: -w.contact * a.contacts as f64,
                spin: if a.spun { -w.spin } else { 0.0 },
            };
            self.last_distance[i] = d;
            let reward = if self.done[i] {
                0.0
            } else {
                terms.progress + terms.grip_overuse + terms.off_track + terms.contact + terms.spin
            };
            let car_spun = self.world.car(i).spun();
            let terminated = (self.cfg.terminate_on_spin && car_spun)
                || (self.cfg.terminate_on_contact && a.contacts > 0)
                || (self.cfg.terminate_off_track && a.off > 0.0);
            let laps_done = self.cfg.max_laps > 0 && self.world.race().laps(i) >= self.cfg.max_laps;
            let truncated = !terminated && (time_up || laps_done);
            out[i] = StepOutcome {
                reward,
                terminated: terminated && !self.done[i],
                truncated: truncated && !self.done[i],
            };
            self.terms[i] = terms;
            self.done[i] |= terminated || truncated;
        }
        self.write_obs(obs)
    }
}
