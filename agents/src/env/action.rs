//! The env's action space: two floats in [-1, 1] per car, read in one of three
//! [`ActionMode`]s, validated and turned into a world [`Command`] (or a planner target) by an
//! [`ActionDecoder`]; an [`AccelAid`] drives a single-track car from `accel` actions.

use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::race_loop::DriverView;
use griprace_env_core::track::Track;
use griprace_env_core::world::{Car, Command};

use crate::control::Tracker;
use crate::control::single_track::{SingleTrackTracker, SingleTrackTrackerConfig};

/// How the caller's actions are read.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// `[steer, drive/brake]` in [-1, 1]: steering `a0·δ_max`, throttle `max(a1, 0)`, brake
    /// `max(−a1, 0)` (single-track car).
    #[default]
    Actuator,
    /// `[a_x, a_y]` in [-1, 1] times `accel_scale`: the kinematic accelerations along and
    /// normal to the velocity. The point-mass car takes them as they are; the single-track car
    /// gets them through an [`AccelAid`] (steering and pedals from the inverted tyre model,
    /// every world step), so a demand beyond the true grip still makes it slide or spin.
    Accel,
    /// `[end offset, end speed]` in [-1, 1]: the offset spans the track (−1 right edge, +1 left
    /// edge at the car), the speed `target_speed`; the car's own planner picks the valid
    /// candidate nearest to it (its grip cost added) and its tracker drives it.
    Target,
}

/// What a decoded action asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decoded {
    /// A command to hold over the env step.
    Command(Command),
    /// A target `(n, v)` for the car's own planner (`target` mode): end offset [m] and end
    /// speed [m/s].
    Target(f64, f64),
}

/// Turns actions into commands: the mode and its scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionDecoder {
    /// The mode.
    pub mode: ActionMode,
    /// The steering limit δ_max of an `actuator` car [rad].
    pub delta_max: f64,
    /// Scale of the `accel` actions [m/s²].
    pub accel_scale: (f64, f64),
    /// End-speed range of the `target` actions [m/s].
    pub target_speed: (f64, f64),
}

impl ActionDecoder {
    /// Checks that every value of `actions` is finite and in [-1, 1]; `row` names the first
    /// index in errors (`action[row][k]`).
    pub fn check(actions: &[f64], row: usize) -> Result<()> {
        for (k, a) in actions.iter().enumerate() {
            if !(a.is_finite() && (-1.0..=1.0).contains(a)) {
                return Err(Error::invalid(format!(
                    "action[{}][{}] = {a} must be finite and in [-1, 1]",
                    row + k / 2,
                    k % 2
                )));
            }
        }
        Ok(())
    }

    /// The meaning of the (checked) action `[a0, a1]` of a car at arc length `s` on `track`.
    pub fn decode(&self, a0: f64, a1: f64, track: &Track, s: f64) -> Decoded {
        match self.mode {
            ActionMode::Actuator => Decoded::Command(Command::Actuator {
                steer: a0 * self.delta_max,
                throttle: a1.max(0.0),
                brake: (-a1).max(0.0),
            }),
            ActionMode::Accel => Decoded::Command(Command::Accel {
                ax: a0 * self.accel_scale.0,
                ay: a1 * self.accel_scale.1,
            }),
            ActionMode::Target => {
                let tr = track.sample(s);
                let n = 0.5 * (tr.w_left + tr.w_right) + 0.5 * a0 * (tr.w_left - tr.w_right);
                let (lo, hi) = self.target_speed;
                Decoded::Target(n, lo + 0.5 * (a1 + 1.0) * (hi - lo))
            }
        }
    }
}

/// The low-level controller of a single-track car in `accel` mode: every world step, the
/// demanded kinematic accelerations `(a_x, a_y)` of the held [`Command::Accel`] become steering
/// and pedals ([`SingleTrackTracker::accel_actuators`]), the way a driver's hands and feet turn
/// an intended acceleration into inputs: the kinematic steering `δ = atan(L a_y / V²)` plus the
/// inner loop on the measured lateral acceleration (which makes up for the tyres' slip), the
/// pedals from the longitudinal force balance (inertia, drag, rolling resistance) against the
/// drive and brake limits. It knows nothing of the grip: what the car may ask of the road is
/// the policy's decision, not the aid's. (The tracker's Pacejka inversion, tried first, made an
/// env step an order of magnitude slower; the kinematic one is a few operations.)
#[derive(Debug, Clone)]
pub struct AccelAid {
    tracker: SingleTrackTracker,
}

impl AccelAid {
    /// The aid for `car` stepped every `dt` seconds; `None` for a point-mass car (it takes
    /// accelerations as they are).
    pub fn for_car(car: &Car, dt: f64) -> Option<AccelAid> {
        match car {
            Car::PointMass(_) => None,
            Car::SingleTrack(st) => {
                let cfg = SingleTrackTrackerConfig {
                    dt,
                    use_belief_theta: false,
                    tyre_feedforward: false,
                    ..SingleTrackTrackerConfig::default()
                };
                Some(AccelAid {
                    tracker: SingleTrackTracker::for_car(st, cfg),
                })
            }
        }
    }

    /// The command that realises `cmd` for the viewed car: a [`Command::Accel`] becomes a
    /// [`Command::Actuator`]; any other command passes unchanged.
    pub fn command(&mut self, view: &DriverView<'_>, cmd: Command) -> Command {
        match cmd {
            Command::Accel { ax, ay } => {
                let sig = view.signals();
                let (steer, throttle, brake) =
                    self.tracker.accel_actuators(view.track(), &sig, ax, ay);
                Command::Actuator {
                    steer,
                    throttle,
                    brake,
                }
            }
            other => other,
        }
    }

    /// Clears the controller's state (its warm start).
    pub fn reset(&mut self) {
        self.tracker.reset();
    }
}
