//! A driver outside the crate — a Python object, a trained policy, any closure — that acts in
//! the env's action space: every `period` it gets the car's env observation and a
//! [`DriverInfo`], returns `[a0, a1]` in [-1, 1], and the action is decoded in the car's
//! [`ActionMode`] (held over the period, or a target for the car's own planner).

use griprace_env_core::error::{Error, Result};
use griprace_env_core::race_loop::{Driver, DriverView, ModelKind};
use griprace_env_core::track::Track;
use griprace_env_core::world::Command;

use super::action::{AccelAid, ActionDecoder, ActionMode, Decoded};
use super::config::ObsOptions;
use super::{LidarObs, ObsFinish, obs_layout};
use crate::driver::PlannerAgent;
use griprace_env_core::world::obs::ObsLayout;

/// What an external driver is told with each observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverInfo {
    /// The car's index in the world.
    pub car: usize,
    /// Simulated time [s].
    pub t: f64,
    /// Arc length [m].
    pub s: f64,
    /// Lateral offset [m].
    pub n: f64,
    /// Speed [m/s].
    pub speed: f64,
    /// Laps completed.
    pub laps: u32,
    /// Race distance [m].
    pub distance: f64,
    /// Version of the car's belief map.
    pub belief_version: u64,
    /// The car has spun.
    pub spun: bool,
}

/// The policy of an [`ExternalDriver`]: observation and info in, `[a0, a1]` out. An error
/// stops the run and reaches its caller unchanged.
pub type ActionFn = Box<dyn FnMut(&[f32], &DriverInfo) -> Result<[f64; 2]> + Send>;

/// A driver acting in the env's action space (see the [module docs](self)).
pub struct ExternalDriver {
    name: String,
    policy: ActionFn,
    layout: ObsLayout,
    finish: ObsFinish,
    lidar: Option<LidarObs>,
    names: Vec<String>,
    obs: Vec<f32>,
    decoder: ActionDecoder,
    period: f64,
    planner: Option<Box<PlannerAgent>>,
    /// The `accel` mode's controller of a single-track car (built at the first step).
    aid: Option<Box<AccelAid>>,
    held: Command,
    last: Option<f64>,
    calls: u64,
}

impl std::fmt::Debug for ExternalDriver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExternalDriver")
            .field("name", &self.name)
            .field("mode", &self.decoder.mode)
            .field("period", &self.period)
            .field("calls", &self.calls)
            .finish()
    }
}

impl ExternalDriver {
    /// A driver `name` calling `policy` every `period` seconds (at least one world step: it is
    /// called at the first step at least `period` after the last call) with the observation of
    /// `obs` (and the ground-truth block when `privileged`: the loop must be privileged too) on
    /// `track` (the normalised observation's scales).
    /// `target` mode needs the car's own `planner`. Errors: a period outside (0, 10] s, an
    /// action mode that does not fit `model`, `target` without a planner.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: &str,
        policy: ActionFn,
        obs: &ObsOptions,
        privileged: bool,
        track: &Track,
        decoder: ActionDecoder,
        model: ModelKind,
        period: f64,
        planner: Option<PlannerAgent>,
    ) -> Result<ExternalDriver> {
        if !(period.is_finite() && period > 0.0 && period <= 10.0) {
            return Err(Error::invalid(format!(
                "driver {name:?}: period = {period} must lie in (0, 10] s"
            )));
        }
        match (decoder.mode, model, planner.is_some()) {
            (ActionMode::Actuator, ModelKind::PointMass, _) => {
                return Err(Error::invalid(format!(
                    "driver {name:?}: action mode {:?} does not fit a {} car (actuator: single_track, accel and target: both)",
                    decoder.mode,
                    model.name()
                )));
            }
            (ActionMode::Target, _, false) => {
                return Err(Error::invalid(format!(
                    "driver {name:?}: target actions need the car's own planner"
                )));
            }
            _ => {}
        }
        let (layout, names) = obs_layout(obs, privileged)?;
        let finish = ObsFinish::new(&layout, obs, privileged, track);
        let lidar = LidarObs::new(track, obs.lidar.as_ref())?;
        Ok(ExternalDriver {
            finish,
            lidar,
            name: name.to_string(),
            policy,
            obs: vec![0.0; names.len()],
            layout,
            names,
            decoder,
            period,
            planner: planner.map(Box::new),
            aid: None,
            held: Command::Idle,
            last: None,
            calls: 0,
        })
    }

    /// The names of the observation's floats.
    pub fn obs_names(&self) -> &[String] {
        &self.names
    }

    /// The action mode.
    pub fn action_mode(&self) -> ActionMode {
        self.decoder.mode
    }

    /// Calls of the policy since construction or the last reset.
    pub fn calls(&self) -> u64 {
        self.calls
    }

    /// The car's own planner (`target` mode).
    pub fn planner(&self) -> Option<&PlannerAgent> {
        self.planner.as_deref()
    }
}

impl Driver for ExternalDriver {
    fn act(&mut self, view: &DriverView<'_>) -> Result<Command> {
        let t = view.time();
        let due = match self.last {
            None => true,
            Some(t0) if t < t0 - 1e-9 => true,
            Some(t0) => t - t0 + 0.5 * view.dt() >= self.period,
        };
        if due {
            let beams = self.lidar.as_ref().map_or(0, LidarObs::beams);
            let end = self.obs.len() - beams;
            view.observe(&self.layout, &mut self.obs[..end])?;
            if let Some(l) = &self.lidar {
                l.scan(view, &mut self.obs[end..])?;
            }
            self.finish.apply(&mut self.obs);
            let sig = view.signals();
            let info = DriverInfo {
                car: view.car(),
                t,
                s: sig.s,
                n: sig.n,
                speed: sig.speed,
                laps: view.laps(),
                distance: view.distance(),
                belief_version: view.belief_version(),
                spun: view.spun(),
            };
            let a = (self.policy)(&self.obs, &info)
                .map_err(|e| e.context(format!("driver {:?}", self.name)))?;
            ActionDecoder::check(&a, 0)
                .map_err(|e| e.context(format!("driver {:?}", self.name)))?;
            match self.decoder.decode(a[0], a[1], view.track(), sig.s) {
                Decoded::Command(c) => self.held = c,
                Decoded::Target(n, v) => {
                    if let Some(p) = self.planner.as_mut() {
                        p.planner_mut().set_target(Some((n, v)))?;
                    }
                }
            }
            self.last = Some(t);
            self.calls += 1;
        }
        if let Some(p) = self.planner.as_mut() {
            return p.drive(view);
        }
        if self.aid.is_none() && self.decoder.mode == ActionMode::Accel {
            self.aid = AccelAid::for_car(view.vehicle(), view.dt()).map(Box::new);
        }
        Ok(match self.aid.as_mut() {
            Some(aid) => aid.command(view, self.held),
            None => self.held,
        })
    }

    fn reset(&mut self) {
        self.last = None;
        self.held = Command::Idle;
        self.calls = 0;
        if let Some(aid) = self.aid.as_mut() {
            aid.reset();
        }
        if let Some(p) = self.planner.as_mut() {
            p.reset();
        }
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}
