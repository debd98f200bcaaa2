//! Versioned tasks: named presets of [`EnvConfig`] made to be learned by a standard algorithm
//! out of the box (`gymnasium.make("GripRace-TimeTrial-Oval-v0")`), documented in
//! `docs/tasks.md`.
//!
//! A task is a partial config: the options it sets. A config with `task = "<id>"` starts from
//! the task's options and the caller's other keys override them ([`resolve`]): the plain option
//! dicts (`obs`, `reward`, `opponent_planner`) key by key, everything else, a map spec
//! included, whole. A task's options never change under its id: a change gets a new version
//! (`…-v1`, which may [`extend`](Task::extends) the old one and set only what changes) and a
//! line in the task's version history.
//!
//! What the tasks share, and why:
//!
//! - **`action_mode = "accel"`** with the single-track Pacejka car: the policy asks for
//!   accelerations along and across its velocity; the car's [`AccelAid`](super::AccelAid) turns
//!   them into steering and pedals under a full-grip assumption. A steering action scaled by
//!   δ_max (0.43 rad) asks for many times the tyres' grip at racing speed, so that a random
//!   policy spins within a second; an acceleration action has the same meaning at every speed,
//!   and asking for more than the true grip still makes the car slide and spin.
//! - **The normalised observation** (`obs.normalize`): every float in ±10 and near ±1.
//! - **A fixed time, no lap limit**: the return is the distance driven in `max_time` (0.01 per
//!   metre), so it grows with the speed; with a lap limit, two slow laps earn what two fast ones
//!   do.
//! - **A spin costs 10** (the progress of 1 km) and ends the episode; the progress reward is
//!   0.01 per metre as in `GripRace-v0`. With `GripRace-v0`'s 100 per spin, standing still is
//!   what a standard algorithm learns first.
//! - **Leaving the track ends the episode** (track limits): with `GripRace-v0`'s run-off
//!   areas and 1 per second off the track, a car rolling on the infield for a minute costs more
//!   than a spin, and a learner prefers to spin.

use serde_json::{Map, Value};

use griprace_env_core::error::{Error, Result};

/// One task: its id, what it is, and its options as JSON.
#[derive(Debug, Clone, Copy)]
pub struct Task {
    /// The Gymnasium id (`GripRace-…-vN`) and the value of the `task` option.
    pub id: &'static str,
    /// One line: what the task asks.
    pub summary: &'static str,
    /// The task whose options this one starts from (a new version that changes a few), if any.
    pub extends: Option<&'static str>,
    /// The options the task sets (over those of `extends`), as a JSON object.
    pub options: &'static str,
}

/// The options every task sets, before its own.
const COMMON: &str = r#"{
    "car_model": "single_track",
    "action_mode": "accel",
    "accel_scale": [12.0, 25.0],
    "obs": {"normalize": true},
    "reward": {"progress": 0.01, "grip_overuse": 1.0, "off_track": 1.0, "contact": 10.0, "spin": 10.0},
    "terminate_on_spin": true,
    "terminate_off_track": true
}"#;

/// Every task, by id.
pub const TASKS: &[Task] = &[
    Task {
        id: "GripRace-TimeTrial-Oval-v0",
        summary: "Alone on the Las Vegas oval for 80 s: as far as the grippy racing line (θ 1, \
                  dusty 0.65 outside) allows, without spinning or leaving the track.",
        extends: None,
        options: r#"{
            "track": "lvms_oval",
            "n_cars": 1,
            "obs": {"opponents": 0},
            "start": "rolling",
            "start_speed": 40.0,
            "max_laps": 0,
            "max_time": 80.0
        }"#,
    },
    Task {
        id: "GripRace-TimeTrial-Road-v0",
        summary: "Alone on the 4.2 km road course with elevation (hairpin, crest, dip) for 120 s: \
                  as far as possible without spinning or leaving the track.",
        extends: None,
        options: r#"{
            "track": "road_course",
            "n_cars": 1,
            "obs": {"opponents": 0, "lookahead": 12, "spacing": 10.0},
            "start": "rolling",
            "start_speed": 25.0,
            "max_laps": 0,
            "max_time": 120.0
        }"#,
    },
    Task {
        id: "GripRace-Overtake-v0",
        summary: "Start last of three on the oval behind two cars of the GripMap-informed \
                  planner held to 60 m/s: pass them (the outside is dusty, θ 0.65) and go as far \
                  as possible in 60 s without contact or spin.",
        extends: None,
        options: r#"{
            "track": "lvms_oval",
            "n_cars": 3,
            "start": "rolling",
            "start_speed": 45.0,
            "start_slot": 2,
            "opponent_model": "point_mass",
            "opponent_planner": {"v_max": 60.0},
            "obs": {"opponents": 2, "opponent_range": 100.0},
            "max_laps": 0,
            "max_time": 60.0
        }"#,
    },
    Task {
        id: "GripRace-GripAware-v0",
        summary: "Alone on the oval on a ground truth drawn anew each episode (a random field, \
                  θ 0.6–1); the belief θ in the observation is the true map: reading it \
                  separates a fast lap from a spin.",
        extends: None,
        options: r#"{
            "track": "lvms_oval",
            "n_cars": 1,
            "truth": {"kind": "random_field", "mean": 0.8, "std": 0.15, "clip": [0.6, 1.0],
                      "corr_length": 80.0, "cell_s": 4.0, "cell_n": 1.0},
            "truth_per_episode": true,
            "obs": {"opponents": 0, "lookahead": 12, "spacing": 12.5},
            "start": "rolling",
            "start_speed": 40.0,
            "max_laps": 0,
            "max_time": 80.0
        }"#,
    },
    Task {
        id: "GripRace-GripAware-v1",
        summary: "Alone on the oval on a ground truth drawn anew each episode: a coarse random \
                  field (θ 0.5–1, patches a corner long); the belief θ in the observation is \
                  the true map: reading it separates a fast lap from a spin.",
        extends: Some("GripRace-GripAware-v0"),
        options: r#"{
            "truth": {"kind": "random_field", "mean": 0.75, "std": 0.2, "clip": [0.5, 1.0],
                      "corr_length": 300.0, "cell_s": 4.0, "cell_n": 1.0}
        }"#,
    },
];

/// The task `id`. Errors: an unknown id (the message lists the known ones).
pub fn task(id: &str) -> Result<&'static Task> {
    TASKS.iter().find(|t| t.id == id).ok_or_else(|| {
        let ids: Vec<&str> = TASKS.iter().map(|t| t.id).collect();
        Error::config(
            "task",
            format!("task = {id:?} is not a task; the tasks: {}", ids.join(", ")),
        )
    })
}

/// The option dicts merged key by key under a task; any other value is replaced whole.
const MERGED: [&str; 3] = ["obs", "reward", "opponent_planner"];

fn object(text: &str) -> Map<String, Value> {
    match serde_json::from_str(text) {
        Ok(Value::Object(m)) => m,
        _ => unreachable!("a task's options are a JSON object (checked by the tests)"),
    }
}

fn overlay(base: &mut Map<String, Value>, top: &Map<String, Value>) {
    for (k, v) in top {
        match (base.get_mut(k), v) {
            (Some(Value::Object(b)), Value::Object(t)) if MERGED.contains(&k.as_str()) => {
                for (kk, vv) in t {
                    b.insert(kk.clone(), vv.clone());
                }
            }
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The options of task `id`: the shared ones overlaid with the task's own.
pub fn task_options(id: &str) -> Result<Map<String, Value>> {
    let t = task(id)?;
    let mut base = match t.extends {
        Some(parent) => task_options(parent)?,
        None => object(COMMON),
    };
    overlay(&mut base, &object(t.options));
    base.insert("task".into(), Value::String(t.id.into()));
    Ok(base)
}

/// The config JSON `value` with its `task` resolved: a config object with a string `task`
/// becomes the task's options overlaid with the config's other keys (see the [module
/// docs](self)); any other value is returned as it is. Errors: an unknown task, a `task` that is
/// not a string.
pub fn resolve(value: Value) -> Result<Value> {
    let Value::Object(cfg) = value else {
        return Ok(value);
    };
    match cfg.get("task") {
        None | Some(Value::Null) => Ok(Value::Object(cfg)),
        Some(Value::String(id)) => {
            let mut base = task_options(id)?;
            overlay(&mut base, &cfg);
            Ok(Value::Object(base))
        }
        Some(other) => Err(Error::config(
            "task",
            format!("task must be a task id (a string), got {other}"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvConfig;

    /// Every task's options are a valid config, and each id is a versioned Gymnasium id.
    #[test]
    fn every_task_is_a_valid_config() {
        for t in TASKS {
            let v = resolve(serde_json::json!({ "task": t.id })).unwrap();
            let cfg: EnvConfig =
                serde_json::from_value(v).unwrap_or_else(|e| panic!("{}: {e}", t.id));
            cfg.validate().unwrap_or_else(|e| panic!("{}: {e}", t.id));
            assert_eq!(cfg.task.as_deref(), Some(t.id));
            assert!(t.id.starts_with("GripRace-") && t.id.rsplit_once("-v").is_some());
            assert!(cfg.obs.normalize && cfg.action_mode == crate::env::ActionMode::Accel);
        }
    }

    /// A task that extends another has the other's options with its own over them: v1 of the
    /// grip-aware task differs from v0 in its truth only.
    #[test]
    fn a_new_version_extends_the_old() {
        let (mut v0, mut v1) = (
            task_options("GripRace-GripAware-v0").unwrap(),
            task_options("GripRace-GripAware-v1").unwrap(),
        );
        assert_eq!(v1["truth"]["corr_length"], 300.0);
        assert_eq!(v1["task"], "GripRace-GripAware-v1");
        for m in [&mut v0, &mut v1] {
            m.remove("truth");
            m.remove("task");
        }
        assert_eq!(v0, v1);
    }

    /// The caller's keys override the task's: option dicts key by key, map specs whole.
    #[test]
    fn caller_keys_override_the_task() {
        let v = resolve(serde_json::json!({
            "task": "GripRace-GripAware-v0",
            "reward": {"spin": 50.0},
            "obs": {"lookahead": 3},
            "max_time": 10.0,
        }))
        .unwrap();
        let cfg: EnvConfig = serde_json::from_value(v).unwrap();
        assert_eq!(cfg.reward.spin, 50.0);
        assert_eq!(cfg.reward.progress, 0.01);
        assert_eq!(cfg.obs.lookahead, 3);
        assert!(cfg.obs.normalize && cfg.obs.opponents == 0);
        assert_eq!(cfg.max_time, 10.0);
        assert!(cfg.truth_per_episode);
        // A map spec of another kind replaces the task's whole (no stray random-field keys);
        // with it, the per-episode truth is an error naming the option.
        let v = resolve(serde_json::json!({
            "task": "GripRace-GripAware-v0",
            "truth": {"kind": "uniform", "theta": 0.9},
        }))
        .unwrap();
        let cfg: EnvConfig = serde_json::from_value(v).unwrap();
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("truth_per_episode"), "{e}");
    }

    /// Unknown tasks are config errors listing the tasks; no task leaves the config as it is.
    #[test]
    fn unknown_task_names_the_tasks() {
        let e = resolve(serde_json::json!({"task": "GripRace-Nope-v0"}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("GripRace-Nope-v0") && e.contains("GripRace-TimeTrial-Oval-v0"));
        assert!(resolve(serde_json::json!({"task": 3})).is_err());
        let plain = serde_json::json!({"n_cars": 2});
        assert_eq!(resolve(plain.clone()).unwrap(), plain);
    }
}
