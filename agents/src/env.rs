//! The racing environment behind the Python front (`gymnasium.make("GripRace-v0")`, the
//! PettingZoo parallel env and the native vector env): one [`World`], the first
//! `n_controlled` cars driven by the caller's actions, the others by the built-in
//! [`PlannerAgent`]; observations, rewards, terminations and the per-car info.
//!
//! Every option lives in one documented [`EnvConfig`] (serde, unknown keys rejected), the
//! defaults a newcomer's race: the built-in oval, a ground truth with a grippy racing line and a
//! dusty outside, the Pacejka car for the learner, two planner opponents.
//!
//! An env step is `control_dt / dt` world steps with the action held (`actuator`, `accel`) or
//! handed to the car's own planner and tracker (`target`). The reward of controlled car `i`:
//!
//! ```text
//! r = w.progress · Δdistance − w.grip_overuse · Σ max(0, u_true − 1)·dt
//!     − w.off_track · (time off the track) − w.contact · (collisions) − w.spin · (spun this step)
//! ```
//!
//! `terminated` on a spin (`terminate_on_spin`), a collision (`terminate_on_contact`) or leaving
//! the track (`terminate_off_track`); `truncated` once `max_time` or `max_laps` is reached.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::generate::{GenerateOptions, generate, linspace};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::gripmap::{Grid, GripMap, Plateau, RandomField, RefLine, Zone};
use griprace_env_core::track::{Track, builtin, io};
use griprace_env_core::vehicle::{G, VehicleParams};
use griprace_env_core::world::obs::{GROUND_TRUTH_NAMES, ObsConfig, ObsLayout, Spacing};
use griprace_env_core::world::start::StartConfig;
use griprace_env_core::world::{CarSpec, Command, Event, EventKind, World, WorldConfig};

use crate::agent::{AgentConfig, PlannerAgent};
use crate::planner::{PlannerConfig, RacingLine};
use crate::raceline::{RacelineOptions, speed_profile};

/// Bounds of every observation float (values are clipped into them).
pub const OBS_BOUND: f32 = 1.0e6;

/// A GripMap recipe (`kind`: `uniform`, `plateau`, `random_field` or `file`); the keys a kind
/// does not use must be absent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// `uniform`, `plateau`, `random_field` or `file`.
    pub kind: String,
    /// `uniform`: θ everywhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
    /// `plateau`: θ on the racing line (default 1.0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak: Option<f64>,
    /// `plateau`: θ far from it (default 0.65).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor: Option<f64>,
    /// `plateau`: half width of the full-grip band [m] (default 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_width: Option<f64>,
    /// `plateau`: width of the transition to the floor [m] (default 4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub falloff: Option<f64>,
    /// `random_field`: mean θ (default 0.875).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
    /// `random_field`: standard deviation (default 0.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<f64>,
    /// `random_field`: correlation length [m] (default 150).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corr_length: Option<f64>,
    /// `random_field`: seed (default 7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// `random_field`: clip range (default [0.75, 1.0]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clip: Option<(f64, f64)>,
    /// `file`: a GripMap file written by `GripMap.save`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Zones painted over the map (any kind but `file`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zones: Vec<ZoneSpec>,
    /// Cell length along s [m] (default 2).
    #[serde(default = "two")]
    pub cell_s: f64,
    /// Cell width across [m] (default 0.25).
    #[serde(default = "quarter")]
    pub cell_n: f64,
}

fn two() -> f64 {
    2.0
}
fn quarter() -> f64 {
    0.25
}

/// A rectangular zone of constant θ (see `griprace_env_core::gripmap::Zone`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneSpec {
    /// Start along s [m].
    pub s_start: f64,
    /// End along s [m] (smaller than the start: wraps over the seam).
    pub s_end: f64,
    /// Lower lateral bound [m].
    pub n_min: f64,
    /// Upper lateral bound [m].
    pub n_max: f64,
    /// θ inside.
    pub value: f64,
    /// Soft edge [m] (default 0).
    #[serde(default)]
    pub soft: f64,
}

impl MapSpec {
    /// A uniform θ on cells of `cell_s` × `cell_n` m.
    pub fn uniform(theta: f64, cell_s: f64, cell_n: f64) -> MapSpec {
        MapSpec {
            kind: "uniform".into(),
            theta: Some(theta),
            peak: None,
            floor: None,
            half_width: None,
            falloff: None,
            mean: None,
            std: None,
            corr_length: None,
            seed: None,
            clip: None,
            path: None,
            zones: Vec::new(),
            cell_s,
            cell_n,
        }
    }

    /// The default ground truth: grippy along the racing line, dusty outside.
    pub fn plateau_default() -> MapSpec {
        MapSpec {
            kind: "plateau".into(),
            theta: None,
            peak: Some(1.0),
            floor: Some(0.65),
            half_width: Some(3.0),
            falloff: Some(4.0),
            ..MapSpec::uniform(1.0, 2.0, 0.25)
        }
    }

    /// Builds the map on `track` around the racing line `n_ref`; `what` names it in errors.
    pub fn build(&self, track: &Track, n_ref: &RefLine, what: &str) -> Result<GripMap> {
        let used: [(&str, bool); 11] = [
            ("theta", self.theta.is_some()),
            ("peak", self.peak.is_some()),
            ("floor", self.floor.is_some()),
            ("half_width", self.half_width.is_some()),
            ("falloff", self.falloff.is_some()),
            ("mean", self.mean.is_some()),
            ("std", self.std.is_some()),
            ("corr_length", self.corr_length.is_some()),
            ("seed", self.seed.is_some()),
            ("clip", self.clip.is_some()),
            ("path", self.path.is_some()),
        ];
        let allowed: &[&str] = match self.kind.as_str() {
            "uniform" => &["theta"],
            "plateau" => &["peak", "floor", "half_width", "falloff"],
            "random_field" => &["mean", "std", "corr_length", "seed", "clip"],
            "file" => &["path"],
            k => {
                return Err(Error::invalid(format!(
                    "{what}.kind = {k:?}: expected \"uniform\", \"plateau\", \"random_field\" or \"file\""
                )));
            }
        };
        for (key, set) in used {
            if set && !allowed.contains(&key) {
                return Err(Error::invalid(format!(
                    "{what}.{key} is not an option of kind {:?} (its options: {allowed:?})",
                    self.kind
                )));
            }
        }
        for (key, v) in [("cell_s", self.cell_s), ("cell_n", self.cell_n)] {
            if !(v.is_finite() && v > 0.0 && v <= 100.0) {
                return Err(Error::invalid(format!(
                    "{what}.{key} = {v} must lie in (0, 100] m"
                )));
            }
        }
        let s_dim = ((track.length() / self.cell_s).round() as usize).max(1);
        let n_dim = ((track.max_half_width() / self.cell_n).ceil() as usize).max(1);
        let grid = || Grid::for_track(track, s_dim, n_dim, None);
        let map = match self.kind.as_str() {
            "uniform" => GripMap::uniform(grid()?, self.theta.unwrap_or(1.0))?,
            "plateau" => {
                let p = Plateau {
                    peak: self.peak.unwrap_or(1.0),
                    floor: self.floor.unwrap_or(0.65),
                    half_width: self.half_width.unwrap_or(3.0),
                    falloff: self.falloff.unwrap_or(4.0),
                };
                GripMap::plateau(grid()?, n_ref, &p)?
            }
            "random_field" => {
                let (min, max) = self.clip.unwrap_or((0.75, 1.0));
                let p = RandomField {
                    seed: self.seed.unwrap_or(7),
                    corr_length: self.corr_length.unwrap_or(150.0),
                    mean: self.mean.unwrap_or(0.875),
                    std: self.std.unwrap_or(0.1),
                    min,
                    max,
                };
                GripMap::random_field(grid()?, &p)?
            }
            _ => {
                let path = self.path.as_deref().ok_or_else(|| {
                    Error::invalid(format!("{what}.path is required for kind \"file\""))
                })?;
                let m = GripMap::load(Path::new(path))?;
                m.check_track(track)?;
                m
            }
        };
        if self.zones.is_empty() {
            return Ok(map);
        }
        if self.kind == "file" {
            return Err(Error::invalid(format!(
                "{what}.zones cannot be painted over a map file"
            )));
        }
        let zones: Vec<Zone> = self
            .zones
            .iter()
            .map(|z| Zone {
                s_start: z.s_start,
                s_end: z.s_end,
                n_min: z.n_min,
                n_max: z.n_max,
                value: z.value,
                soft: z.soft,
            })
            .collect();
        map.with_zones(&zones)
    }
}

/// Weights of the reward terms (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// Per metre of progress along the track (default 0.01).
    pub progress: f64,
    /// Per second and unit of true tyre utilisation above 1 (default 1).
    pub grip_overuse: f64,
    /// Per second off the track (default 1).
    pub off_track: f64,
    /// Per collision (default 10).
    pub contact: f64,
    /// Once, on a spin (default 100).
    pub spin: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            progress: 0.01,
            grip_overuse: 1.0,
            off_track: 1.0,
            contact: 10.0,
            spin: 100.0,
        }
    }
}

/// What the observation holds (see `griprace_env_core::world::obs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObsOptions {
    /// Look-ahead points (default 10).
    pub lookahead: usize,
    /// Their spacing [m] (default 10).
    pub spacing: f64,
    /// Lateral offsets of the look-ahead's belief θ [m] (default [-4, 0, 4]).
    pub lateral_offsets: Vec<f64>,
    /// Opponent slots (default 2).
    pub opponents: usize,
    /// Range of the opponent slots [m] (default 100).
    pub opponent_range: f64,
}

impl Default for ObsOptions {
    fn default() -> Self {
        ObsOptions {
            lookahead: 10,
            spacing: 10.0,
            lateral_offsets: vec![-4.0, 0.0, 4.0],
            opponents: 2,
            opponent_range: 100.0,
        }
    }
}

/// Every option of the environment, the defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// A built-in track name or a track file ("lvms_oval").
    pub track: String,
    /// The ground-truth GripMap (a plateau: θ 1 along the racing line, 0.65 outside).
    pub truth: MapSpec,
    /// Every car's belief map (none: the cars believe the truth).
    pub belief: Option<MapSpec>,
    /// Number of cars (3).
    pub n_cars: usize,
    /// Model of the caller's cars: "single_track" (the Pacejka car) or "point_mass".
    pub car_model: String,
    /// Model of the planner opponents ("point_mass").
    pub opponent_model: String,
    /// "actuator" (steering, drive/brake), "accel" (a_x, a_y; point mass) or "target" (end
    /// offset and end speed for the built-in planner and tracker) ("actuator").
    pub action_mode: String,
    /// World step [s] (0.01).
    pub dt: f64,
    /// Env step [s], a multiple of `dt` (0.05).
    pub control_dt: f64,
    /// Truncate after this simulated time [s] (120).
    pub max_time: f64,
    /// Truncate once the controlled car completed this many laps (2; 0: no limit).
    pub max_laps: u32,
    /// "rolling" or "grid" ("rolling").
    pub start: String,
    /// Speed of a rolling start [m/s] (40).
    pub start_speed: f64,
    /// Planning period of the planner agents [s] (0.1).
    pub opponent_period: f64,
    /// Options of the planner agents' sampling planner (the reference's values).
    pub opponent_planner: PlannerConfig,
    /// Reward weights.
    pub reward: RewardWeights,
    /// End the episode on a spin (true).
    pub terminate_on_spin: bool,
    /// End the episode on a collision (false).
    pub terminate_on_contact: bool,
    /// End the episode on leaving the track (false).
    pub terminate_off_track: bool,
    /// Append the true θ and true utilisation to the observation (false).
    pub privileged: bool,
    /// The observation's contents.
    pub obs: ObsOptions,
    /// Scale of the `accel` actions [m/s²] ([15, 15]).
    pub accel_scale: (f64, f64),
    /// End-speed range of the `target` actions [m/s] ([20, 95]).
    pub target_speed: (f64, f64),
    /// A directory of g-g-g-v tables (.npy); none: tables generated for the AV21 (cached).
    pub gg: Option<String>,
    /// Seed of the first reset without a seed (0).
    pub seed: u64,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            track: "lvms_oval".into(),
            truth: MapSpec::plateau_default(),
            belief: None,
            n_cars: 3,
            car_model: "single_track".into(),
            opponent_model: "point_mass".into(),
            action_mode: "actuator".into(),
            dt: 0.01,
            control_dt: 0.05,
            max_time: 120.0,
            max_laps: 2,
            start: "rolling".into(),
            start_speed: 40.0,
            opponent_period: 0.1,
            opponent_planner: PlannerConfig::default(),
            reward: RewardWeights::default(),
            terminate_on_spin: true,
            terminate_on_contact: false,
            terminate_off_track: false,
            privileged: false,
            obs: ObsOptions::default(),
            accel_scale: (15.0, 15.0),
            target_speed: (20.0, 95.0),
            gg: None,
            seed: 0,
        }
    }
}

/// How the caller's actions are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// `[steer, drive/brake]` in [-1, 1]: steering `a0·δ_max`, throttle `max(a1, 0)`, brake
    /// `max(−a1, 0)` (single-track car).
    Actuator,
    /// `[a_x, a_y]` in [-1, 1] times `accel_scale` (point-mass car).
    Accel,
    /// `[end offset, end speed]` in [-1, 1]: the offset spans the track (−1 right edge, +1 left
    /// edge at the car), the speed `target_speed`; the car's own planner picks the valid
    /// candidate nearest to it and its tracker drives it.
    Target,
}

fn check_range(name: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(Error::invalid(format!(
            "{name} = {v} must lie in [{lo}, {hi}]"
        )));
    }
    Ok(())
}

impl EnvConfig {
    /// Checks the options that need no track; the message names the key and its range.
    pub fn validate(&self) -> Result<ActionMode> {
        if !(1..=64).contains(&self.n_cars) {
            return Err(Error::invalid(format!(
                "n_cars = {} must lie in [1, 64]",
                self.n_cars
            )));
        }
        for (k, m) in [
            ("car_model", &self.car_model),
            ("opponent_model", &self.opponent_model),
        ] {
            if m != "single_track" && m != "point_mass" {
                return Err(Error::invalid(format!(
                    "{k} = {m:?}: expected \"single_track\" or \"point_mass\""
                )));
            }
        }
        let mode = match self.action_mode.as_str() {
            "actuator" => ActionMode::Actuator,
            "accel" => ActionMode::Accel,
            "target" => ActionMode::Target,
            m => {
                return Err(Error::invalid(format!(
                    "action_mode = {m:?}: expected \"actuator\", \"accel\" or \"target\""
                )));
            }
        };
        match (mode, self.car_model.as_str()) {
            (ActionMode::Actuator, "point_mass") => {
                return Err(Error::invalid(
                    "action_mode \"actuator\" needs car_model \"single_track\" (use \"accel\" or \"target\" for the point mass)",
                ));
            }
            (ActionMode::Accel, "single_track") => {
                return Err(Error::invalid(
                    "action_mode \"accel\" needs car_model \"point_mass\" (use \"actuator\" or \"target\" for the single-track car)",
                ));
            }
            _ => {}
        }
        check_range("dt", self.dt, 1e-4, 0.1)?;
        check_range("control_dt", self.control_dt, self.dt, 1.0)?;
        let k = self.control_dt / self.dt;
        if (k - k.round()).abs() > 1e-6 {
            return Err(Error::invalid(format!(
                "control_dt = {} must be a multiple of dt = {}",
                self.control_dt, self.dt
            )));
        }
        check_range("max_time", self.max_time, self.control_dt, 1e6)?;
        if self.max_laps > 10_000 {
            return Err(Error::invalid(format!(
                "max_laps = {} must be at most 10000",
                self.max_laps
            )));
        }
        if self.start != "rolling" && self.start != "grid" {
            return Err(Error::invalid(format!(
                "start = {:?}: expected \"rolling\" or \"grid\"",
                self.start
            )));
        }
        check_range("start_speed", self.start_speed, 0.0, 120.0)?;
        check_range("opponent_period", self.opponent_period, self.dt, 10.0)?;
        self.opponent_planner.validate()?;
        let w = &self.reward;
        for (k, v) in [
            ("reward.progress", w.progress),
            ("reward.grip_overuse", w.grip_overuse),
            ("reward.off_track", w.off_track),
            ("reward.contact", w.contact),
            ("reward.spin", w.spin),
        ] {
            check_range(k, v, -1e9, 1e9)?;
        }
        check_range("accel_scale[0]", self.accel_scale.0, 0.0, 100.0)?;
        check_range("accel_scale[1]", self.accel_scale.1, 0.0, 100.0)?;
        check_range("target_speed[0]", self.target_speed.0, 0.0, 150.0)?;
        check_range(
            "target_speed[1]",
            self.target_speed.1,
            self.target_speed.0,
            150.0,
        )?;
        check_range("obs.spacing", self.obs.spacing, 1e-3, 1e4)?;
        Ok(mode)
    }
}

/// The g-g-g-v tables generated once per process for the embedded AV21 (a 9 × 8 × 72 grid,
/// ≈ 0.8 s on two cores).
pub fn av21_tables() -> Result<Arc<GgTables>> {
    static TABLES: OnceLock<std::result::Result<Arc<GgTables>, String>> = OnceLock::new();
    TABLES
        .get_or_init(|| {
            let opts = GenerateOptions {
                v: linspace(10.0, 90.0, 9),
                g: linspace(0.5 * G, 3.5 * G, 8),
                n_alpha: 72,
                ..GenerateOptions::default()
            };
            generate(&VehicleParams::av21(), &opts)
                .and_then(|t| t.to_tables())
                .map(Arc::new)
                .map_err(|e| e.to_string())
        })
        .clone()
        .map_err(Error::invalid)
}

/// The track of `name`: a built-in name, else a file.
pub fn load_track(name: &str) -> Result<Track> {
    if builtin::names().contains(&name) {
        return builtin::get(name);
    }
    let p = Path::new(name);
    if !p.exists() {
        return Err(Error::NotFound {
            path: format!(
                "{name} (no such track file, and not a built-in track: {:?})",
                builtin::names()
            ),
        });
    }
    io::load(p, None)
}

/// What a reset or step reports for one controlled car.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepOutcome {
    /// The reward of the step.
    pub reward: f64,
    /// The episode ended for this car (spin, contact or off track, as configured).
    pub terminated: bool,
    /// The episode was cut (time or laps).
    pub truncated: bool,
}

/// The reward's parts of the last step (already weighted and signed).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RewardTerms {
    /// `w.progress · Δdistance`.
    pub progress: f64,
    /// `−w.grip_overuse · Σ max(0, u_true − 1)·dt`.
    pub grip_overuse: f64,
    /// `−w.off_track · time off the track`.
    pub off_track: f64,
    /// `−w.contact · collisions`.
    pub contact: f64,
    /// `−w.spin` on a spin.
    pub spin: f64,
}

/// The environment: a world, its planner agents and the caller's cars.
#[derive(Debug, Clone)]
pub struct RaceEnv {
    cfg: EnvConfig,
    mode: ActionMode,
    world: World,
    layout: ObsLayout,
    names: Vec<String>,
    n_controlled: usize,
    substeps: usize,
    /// One agent per car: the opponents' always, the caller's cars' in `target` mode.
    agents: Vec<Option<PlannerAgent>>,
    delta_max: f64,
    first_reset: bool,
    done: Vec<bool>,
    last_distance: Vec<f64>,
    terms: Vec<RewardTerms>,
    events: Vec<Event>,
    commands: Vec<Command>,
    held: Vec<Command>,
    tally: Vec<Tally>,
}

/// What one env step accumulates for a controlled car over its world steps.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    overuse: f64,
    off: f64,
    contacts: u32,
    spun: bool,
}

impl RaceEnv {
    /// The environment of `cfg` with the first `n_controlled` cars (1..=n_cars) driven by the
    /// caller. Errors name the bad option.
    pub fn new(cfg: EnvConfig, n_controlled: usize) -> Result<RaceEnv> {
        let mode = cfg.validate()?;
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
            Some(b) => Some(Arc::new(b.build(&track, &n_ref, "belief")?)),
            None => None,
        };
        let start = match cfg.start.as_str() {
            "grid" => StartConfig::grid(),
            _ => match StartConfig::rolling() {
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
            ..WorldConfig::default()
        };
        let spec = |model: &str| {
            let mut s = if model == "point_mass" {
                CarSpec::point_mass()
            } else {
                CarSpec::single_track()
            };
            s.belief = belief.clone();
            s
        };
        let cars: Vec<CarSpec> = (0..cfg.n_cars)
            .map(|i| {
                spec(if i < n_controlled {
                    &cfg.car_model
                } else {
                    &cfg.opponent_model
                })
            })
            .collect();
        let world = World::new(track.clone(), truth, Arc::new(gg.clone()), wcfg, cars)?;
        let obs_cfg = ObsConfig {
            lookahead: cfg.obs.lookahead,
            spacing: Spacing::Distance(cfg.obs.spacing),
            lateral_offsets: cfg.obs.lateral_offsets.clone(),
            opponents: cfg.obs.opponents,
            opponent_range: cfg.obs.opponent_range,
        };
        let layout = ObsLayout::new(obs_cfg)?;
        let mut names = layout.names();
        if cfg.privileged {
            names.extend(GROUND_TRUTH_NAMES.iter().map(|n| format!("truth.{n}")));
        }
        let acfg = AgentConfig {
            period: cfg.opponent_period,
            ..AgentConfig::default()
        };
        let rl = RacingLine::new(&track, &line)?;
        let mut agents = Vec::with_capacity(cfg.n_cars);
        for i in 0..cfg.n_cars {
            let needs = i >= n_controlled || mode == ActionMode::Target;
            agents.push(if needs {
                Some(PlannerAgent::new(
                    &world,
                    i,
                    rl.clone(),
                    gg.clone(),
                    cfg.opponent_planner.clone(),
                    acfg.clone(),
                )?)
            } else {
                None
            });
        }
        let substeps = (cfg.control_dt / cfg.dt).round() as usize;
        let n = cfg.n_cars;
        Ok(RaceEnv {
            mode,
            world,
            layout,
            names,
            n_controlled,
            substeps,
            agents,
            delta_max: params.chassis.delta_max,
            first_reset: true,
            done: vec![true; n_controlled],
            last_distance: vec![0.0; n],
            terms: vec![RewardTerms::default(); n_controlled],
            events: Vec::new(),
            commands: vec![Command::Idle; n],
            held: vec![Command::Idle; n_controlled],
            tally: Vec::with_capacity(n_controlled),
            cfg,
        })
    }

    /// The options (every default filled in).
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// The action mode.
    pub fn action_mode(&self) -> ActionMode {
        self.mode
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
        self.agents.get(i).and_then(|a| a.as_ref())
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

    /// The observation's names, in order.
    pub fn obs_names(&self) -> &[String] {
        &self.names
    }

    /// The events of the last step (every car).
    pub fn events(&self) -> &[Event] {
        &self.events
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
        self.world.reset(seed)?;
        self.first_reset = false;
        for a in self.agents.iter_mut().flatten() {
            a.reset();
        }
        for i in 0..self.world.n_cars() {
            self.last_distance[i] = self.world.race().distance(i);
        }
        self.done.fill(false);
        self.terms.fill(RewardTerms::default());
        self.events.clear();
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
        for (i, row) in obs.chunks_mut(d).enumerate() {
            self.world.observe(i, &self.layout, &mut row[..base])?;
            if self.cfg.privileged {
                self.world.ground_truth(i, &mut row[base..])?;
            }
            for x in row.iter_mut() {
                *x = if x.is_nan() {
                    0.0
                } else {
                    x.clamp(-OBS_BOUND, OBS_BOUND)
                };
            }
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
        for (k, a) in actions.iter().enumerate() {
            if !(a.is_finite() && (-1.0..=1.0).contains(a)) {
                return Err(Error::invalid(format!(
                    "action[{}][{}] = {a} must be finite and in [-1, 1]",
                    k / 2,
                    k % 2
                )));
            }
        }
        for i in 0..self.n_controlled {
            let (a0, a1) = (actions[2 * i], actions[2 * i + 1]);
            match self.mode {
                ActionMode::Actuator => {
                    self.held[i] = Command::Actuator {
                        steer: a0 * self.delta_max,
                        throttle: a1.max(0.0),
                        brake: (-a1).max(0.0),
                    };
                }
                ActionMode::Accel => {
                    self.held[i] = Command::Accel {
                        ax: a0 * self.cfg.accel_scale.0,
                        ay: a1 * self.cfg.accel_scale.1,
                    };
                }
                ActionMode::Target => {
                    let sig = self.world.car(i).signals();
                    let tr = self.world.track().sample(sig.s);
                    let n = 0.5 * (tr.w_left + tr.w_right) + 0.5 * a0 * (tr.w_left - tr.w_right);
                    let (lo, hi) = self.cfg.target_speed;
                    let v = lo + 0.5 * (a1 + 1.0) * (hi - lo);
                    if let Some(agent) = self.agents[i].as_mut() {
                        agent.planner_mut().set_target(Some((n, v)))?;
                    }
                }
            }
        }
        Ok(())
    }

    /// One env step with `actions` (`n_controlled × 2`, row-major): `control_dt / dt` world
    /// steps; writes the observations into `obs` and the outcome of each controlled car into
    /// `out`. Errors (nothing changes): wrong sizes, NaN or out-of-range actions, stepping after
    /// every controlled car's episode ended.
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
        let dt = self.cfg.dt;
        // Per-step tallies of the controlled cars, in buffers kept across steps.
        let mut acc = std::mem::take(&mut self.tally);
        acc.clear();
        acc.resize(nc, Tally::default());
        self.events.clear();
        for _ in 0..self.substeps {
            let held = &self.held;
            let mode = self.mode;
            crate::agent::step_agents(
                &mut self.world,
                &mut self.agents,
                &mut |_, i| match mode {
                    ActionMode::Target => Command::Idle,
                    _ => held.get(i).copied().unwrap_or(Command::Idle),
                },
                &mut self.commands,
            )?;
            for (i, a) in acc.iter_mut().enumerate() {
                let sig = self.world.car(i).signals();
                a.overuse += (sig.utilisation_true - 1.0).max(0.0) * dt;
                if self.world.off_track(i) {
                    a.off += dt;
                }
            }
            for e in self.world.events() {
                if e.car < nc {
                    match e.kind {
                        EventKind::Collision { .. } => acc[e.car].contacts += 1,
                        EventKind::Spin => acc[e.car].spun = true,
                        _ => {}
                    }
                }
            }
            self.events.extend_from_slice(self.world.events());
            if (0..nc).all(|i| self.world.car(i).spun() && self.cfg.terminate_on_spin) {
                break;
            }
        }
        let time_up = self.world.time() >= self.cfg.max_time - 1e-9;
        for i in 0..nc {
            let d = self.world.race().distance(i);
            let (w, a) = (&self.cfg.reward, acc[i]);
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
        self.tally = acc;
        self.write_obs(obs)
    }
}

/// Many independent copies of one single-agent env stepped together (rayon), with the
/// Gymnasium `NEXT_STEP` autoreset: an env whose episode ended on the previous step is reset
/// instead of stepped, its action ignored, reward 0, neither terminated nor truncated.
#[derive(Debug, Clone)]
pub struct RaceEnvBatch {
    envs: Vec<RaceEnv>,
    pending_reset: Vec<bool>,
    next_seed: Vec<Option<u64>>,
}

impl RaceEnvBatch {
    /// `num_envs` (1..=65536) copies of the env of `cfg` with one controlled car each.
    pub fn new(cfg: EnvConfig, num_envs: usize) -> Result<RaceEnvBatch> {
        if !(1..=65_536).contains(&num_envs) {
            return Err(Error::invalid(format!(
                "num_envs = {num_envs} must lie in [1, 65536]"
            )));
        }
        let first = RaceEnv::new(cfg, 1)?;
        let envs = vec![first; num_envs];
        Ok(RaceEnvBatch {
            pending_reset: vec![false; num_envs],
            next_seed: vec![None; num_envs],
            envs,
        })
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the batch is empty (never: at least one env).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Env `k`.
    pub fn env(&self, k: usize) -> &RaceEnv {
        &self.envs[k]
    }

    /// Resets every env (env `k` with `seed + k`; none: each env's own next seed) and writes
    /// the observations (`num_envs × obs_dim`).
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()> {
        let d = self.envs[0].obs_dim();
        if obs.len() != d * self.envs.len() {
            return Err(Error::invalid(format!(
                "observation buffer holds {} floats, expected num_envs × obs_dim = {}",
                obs.len(),
                d * self.envs.len()
            )));
        }
        self.envs
            .par_iter_mut()
            .zip(obs.par_chunks_mut(d))
            .enumerate()
            .try_for_each(|(k, (e, o))| e.reset(seed.map(|s| s.wrapping_add(k as u64)), o))?;
        self.pending_reset.fill(false);
        self.next_seed.fill(None);
        Ok(())
    }

    /// One step of every env (`actions`: `num_envs × 2`) with the autoreset described above;
    /// writes observations, rewards, terminations and truncations.
    pub fn step(
        &mut self,
        actions: &[f64],
        obs: &mut [f32],
        out: &mut [StepOutcome],
    ) -> Result<()> {
        let (n, d) = (self.envs.len(), self.envs[0].obs_dim());
        if actions.len() != 2 * n || obs.len() != d * n || out.len() != n {
            return Err(Error::invalid(format!(
                "batch step: actions hold {} values (expected num_envs × 2 = {}), observations {} floats (expected {}), outcomes {} (expected {n})",
                actions.len(),
                2 * n,
                obs.len(),
                d * n,
                out.len()
            )));
        }
        for (k, a) in actions.iter().enumerate() {
            if !(a.is_finite() && (-1.0..=1.0).contains(a)) {
                return Err(Error::invalid(format!(
                    "action[{}][{}] = {a} must be finite and in [-1, 1]",
                    k / 2,
                    k % 2
                )));
            }
        }
        self.envs
            .par_iter_mut()
            .zip(self.pending_reset.par_iter_mut())
            .zip(obs.par_chunks_mut(d))
            .zip(out.par_iter_mut().zip(actions.par_chunks(2)))
            .try_for_each(|(((e, pending), o), (r, a))| {
                if *pending {
                    e.reset(None, o)?;
                    *r = StepOutcome::default();
                    *pending = false;
                } else {
                    let mut one = [StepOutcome::default()];
                    e.step(a, o, &mut one)?;
                    *r = one[0];
                    *pending = r.terminated || r.truncated;
                }
                Ok::<(), Error>(())
            })
    }
}
