//! Every option of the environment in one documented, typed [`EnvConfig`] (serde, unknown
//! keys rejected; the enums are tagged by their snake_case names).
//!
//! Its JSON Schema ([`EnvConfig::schema_json`], derived with `schemars` from the serde
//! attributes and the doc comments) is the single source of the Python `TypedDict`s
//! (`griprace._config`) and of the option table in `docs/env.md`: after changing an option,
//! run `cargo run -p griprace-agents --example config_schema -- --write` and
//! `python3 scripts/gen_config_types.py`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gripmap::spec::MapSpec;
use griprace_env_core::lidar::LidarConfig;
use griprace_env_core::race_loop::ModelKind;
use griprace_env_core::world::start::Jitter;

use super::action::ActionMode;
use crate::planner::PlannerConfig;

/// How the cars start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StartKind {
    /// A rolling start at `start_speed`, cars spaced along the track.
    #[default]
    Rolling,
    /// A standing start from a staggered grid.
    Grid,
}

/// Weights of the reward terms (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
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
    /// Divide every float by its documented scale (the track's length and half width, the
    /// look-ahead's reach, the opponent range, or a fixed unit scale) and clip into ±10: the
    /// observation space is then Box(-10, 10) with typical values within ±1 (default false:
    /// the raw units, Box(-1e6, 1e6)).
    pub normalize: bool,
    /// A range sensor (none by default): `beams` distances [m] to the first track edge or car
    /// over a `fov` centred on the heading, up to `range` (f1tenth_gym's scan is 1080 beams
    /// over 270°); appended as `lidar.{k}` (beam 0 the rightmost), scaled by `range`.
    pub lidar: Option<LidarConfig>,
}

impl Default for ObsOptions {
    fn default() -> Self {
        ObsOptions {
            lookahead: 10,
            spacing: 10.0,
            lateral_offsets: vec![-4.0, 0.0, 4.0],
            opponents: 2,
            opponent_range: 100.0,
            normalize: false,
            lidar: None,
        }
    }
}

/// Every option of the environment, the defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// The task whose options these start from (none: the defaults below), e.g.
    /// "GripRace-TimeTrial-Oval-v0"; the other keys override the task's (see docs/tasks.md).
    pub task: Option<String>,
    /// A built-in track name or a track file ("lvms_oval").
    pub track: String,
    /// The ground-truth GripMap (a plateau: θ 1 along the racing line, 0.65 outside).
    pub truth: MapSpec,
    /// Draw a new ground truth at every reset (false): the `random_field` truth's seed is
    /// replaced by one drawn from the reset's seed, so each episode races on another road (and
    /// the same reset seed on the same one). Needs `truth.kind = "random_field"`.
    pub truth_per_episode: bool,
    /// Every car's belief map (none: the cars believe the truth).
    pub belief: Option<MapSpec>,
    /// Every car's belief times this factor (1), in [0.1, 2]: the `belief` map's values, or
    /// the truth's without one (each episode's with `truth_per_episode`). Below 1 a cautious
    /// driver (its planner keeps a margin to the true grip), above 1 an optimistic one.
    pub belief_scale: f64,
    /// Number of cars (3).
    pub n_cars: usize,
    /// Model of the caller's cars: "single_track" (the Pacejka car) or "point_mass".
    pub car_model: ModelKind,
    /// Model of the planner opponents ("point_mass").
    pub opponent_model: ModelKind,
    /// "actuator" (steering, drive/brake; single-track car), "accel" (a_x, a_y; either car:
    /// the single-track car through its steady-state tyre-model inversion) or "target" (end
    /// offset and end speed for the built-in planner and tracker) ("actuator").
    pub action_mode: ActionMode,
    /// World step [s] (0.01).
    pub dt: f64,
    /// Env step [s], a multiple of `dt` (0.05).
    pub control_dt: f64,
    /// Truncate after this simulated time [s] (120).
    pub max_time: f64,
    /// Truncate once the controlled car completed this many laps (2; 0: no limit).
    pub max_laps: u32,
    /// "rolling" or "grid" ("rolling").
    pub start: StartKind,
    /// Speed of a rolling start [m/s] (40).
    pub start_speed: f64,
    /// The controlled car's place in the grid or rolling column (0: the front; `n_cars − 1`:
    /// the back, the other cars ahead of it in their order).
    pub start_slot: usize,
    /// Start perturbation drawn from the reset's seed, half-ranges: along s [m], across [m]
    /// and of the start speed [m/s] (2.5, 0.5, 2): each reset seed starts the cars elsewhere,
    /// and vector sub-environments (seeds `seed + k`) start differently. Zeros: the plain
    /// grid or rolling start.
    pub start_jitter: [f64; 3],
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
            task: None,
            track: "lvms_oval".into(),
            truth: MapSpec::plateau_default(),
            truth_per_episode: false,
            belief: None,
            belief_scale: 1.0,
            n_cars: 3,
            car_model: ModelKind::SingleTrack,
            opponent_model: ModelKind::PointMass,
            action_mode: ActionMode::Actuator,
            dt: 0.01,
            control_dt: 0.05,
            max_time: 120.0,
            max_laps: 2,
            start: StartKind::Rolling,
            start_speed: 40.0,
            start_slot: 0,
            start_jitter: [2.5, 0.5, 2.0],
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

/// Where the committed schema lives, relative to the workspace root.
pub const SCHEMA_PATH: &str = "docs/schema/env-config.schema.json";

impl EnvConfig {
    /// The JSON Schema (draft 2020-12) of the config as pretty-printed JSON with a trailing
    /// newline: the text of [`SCHEMA_PATH`] (keys sorted; `default` holds each option's default,
    /// `description` its doc comment).
    pub fn schema_json() -> String {
        let schema = schemars::schema_for!(EnvConfig);
        let mut text =
            serde_json::to_string_pretty(&schema).expect("a JSON Schema always serialises");
        text.push('\n');
        text
    }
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
    /// The world's start perturbation ([`EnvConfig::start_jitter`]).
    pub fn jitter(&self) -> Jitter {
        let [s, n, speed] = self.start_jitter;
        Jitter { s, n, speed }
    }

    /// Checks the options that need no track; the message names the key and its range.
    pub fn validate(&self) -> Result<()> {
        self.check().map_err(Error::into_config)
    }

    fn check(&self) -> Result<()> {
        if !(1..=64).contains(&self.n_cars) {
            return Err(Error::invalid(format!(
                "n_cars = {} must lie in [1, 64]",
                self.n_cars
            )));
        }
        if self.action_mode == ActionMode::Actuator && self.car_model == ModelKind::PointMass {
            return Err(Error::invalid(
                "action_mode \"actuator\" needs car_model \"single_track\" (use \"accel\" or \"target\" for the point mass)",
            ));
        }
        if self.truth_per_episode && self.truth.with_seed(0).is_none() {
            return Err(Error::invalid(
                "truth_per_episode needs truth.kind = \"random_field\" (the only kind with a seed)",
            ));
        }
        check_range("belief_scale", self.belief_scale, 0.1, 2.0)?;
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
        check_range("start_speed", self.start_speed, 0.0, 120.0)?;
        if self.start_slot >= self.n_cars {
            return Err(Error::invalid(format!(
                "start_slot = {} must lie in [0, n_cars - 1 = {}]",
                self.start_slot,
                self.n_cars - 1
            )));
        }
        self.jitter().validate()?;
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
        if let Some(l) = &self.obs.lidar {
            l.validate()
                .map_err(|e| Error::invalid(format!("obs.{e}")))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed schema is what the types give (regenerate: see the module docs).
    #[test]
    fn committed_schema_is_current() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(SCHEMA_PATH);
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == EnvConfig::schema_json(),
            "{SCHEMA_PATH} is stale: run `cargo run -p griprace-agents --example config_schema \
             -- --write`, then `python3 scripts/gen_config_types.py`"
        );
    }

    /// The schema's defaults, read back by serde, are the config's defaults.
    #[test]
    fn schema_defaults_are_the_defaults() {
        let schema: serde_json::Value = serde_json::from_str(&EnvConfig::schema_json()).unwrap();
        let defaults: serde_json::Map<String, serde_json::Value> = schema["properties"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(key, p)| (key.clone(), p["default"].clone()))
            .collect();
        let cfg: EnvConfig = serde_json::from_value(serde_json::Value::Object(defaults)).unwrap();
        assert_eq!(cfg, EnvConfig::default());
    }

    /// Deriving the schema leaves serde's messages as they were: they name the expected keys
    /// and values.
    #[test]
    fn serde_messages_name_the_expected_values() {
        let err = |json: &str| {
            serde_json::from_str::<EnvConfig>(json)
                .unwrap_err()
                .to_string()
        };
        let e = err(r#"{"n_car": 2}"#);
        assert!(
            e.contains("unknown field `n_car`") && e.contains("`n_cars`"),
            "{e}"
        );
        let e = err(r#"{"start": "flying"}"#);
        assert!(
            e.contains("unknown variant `flying`") && e.contains("`grid`"),
            "{e}"
        );
        let e = err(r#"{"truth": {"kind": "flat"}}"#);
        assert!(
            e.contains("unknown variant `flat`") && e.contains("`random_field`"),
            "{e}"
        );
        let e = err(r#"{"truth": {"kind": "uniform", "peak": 1.0}}"#);
        assert!(
            e.contains("unknown field `peak`") && e.contains("`theta`"),
            "{e}"
        );
    }
}
