//! The built-in driver: the reference's replanning loop (with real tracking instead of the
//! reference's perfect tracking) as a [`Driver`] for any car: every planning period the
//! [`Planner`] replans from the car's measured state, with the other active cars predicted over
//! the horizon and θ from the car's belief GripMap; between replans a tracking controller (the
//! [`PointMassTracker`] or the [`SingleTrackTracker`], by the car's model) follows the current
//! plan.
//!
//! * The ego state: the car's signals `(s, n, V, χ_v)` through
//!   [`EgoState::from_velocity_frame`], with the velocity heading `χ_v = χ + β` for the
//!   single-track car (its `chi` is the body heading) and `χ_v = χ` for the point mass; the
//!   accelerations `(a_x, a_y)` are the previous plan's at the car's arc length or the
//!   measured ones ([`EgoAccel`]).
//! * The opponents: every other *active* car within `sensor_range` along the track (seam-aware),
//!   with its own footprint, predicted at constant speed along s (`ṡ = v_t / (1 − nΩ_z)` from
//!   its pose, constant n; the reference's `constant` mode) or along the racing line's time law
//!   at its current offset from the line ([`PredictionMode`]).
//! * θ: the car's belief map when the world has one for it ([`World::belief`]), else a
//!   uniform θ = 1 (the reference planner).
//! * Timing: a plan is made on the first call, after a world reset (time going back) and at the
//!   first call at least one planning period (within half a control step) after the last plan;
//!   the tracker gets `t_in_plan` = world time since the plan was made.
//!
//! An [`act`](PlannerAgent::act) call allocates nothing beyond what the planner does (the
//! opponent list is a reused buffer; the plan lives in the planner). The agent sees the world
//! through its [`DriverView`]: its own state, its belief, the other cars' poses; never the
//! ground truth.

use crate::planner::sampling::wrap_half;
use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::GgLookup;
use griprace_env_core::race_loop::{Driver, DriverView, ModelKind};
use griprace_env_core::vehicle::CarSignals;
use griprace_env_core::world::{Car, Command, World};

use crate::control::{
    PointMassTracker, PointMassTrackerConfig, Reference, SingleTrackTracker,
    SingleTrackTrackerConfig, Tracker, TrackingErrors, locate,
};
use crate::planner::{
    EgoState, GripSource, Opponent, PlanStats, Planner, PlannerConfig, Prediction, RacingLine,
    Trajectory,
};

/// How a [`PlannerAgent`] predicts the other cars over the planning horizon.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum PredictionMode {
    /// `s_o(t) = s_o + ṡ_o t` with the opponent's current ṡ, `n_o(t) = n_o` (the reference's
    /// `constant` mode; the default).
    #[default]
    ConstantSpeed,
    /// Along the racing line's time law at the opponent's current offset from the line
    /// ([`Prediction::Raceline`]).
    Raceline {
        /// Scale of the line's progress; `None`: the opponent's ṡ over the line's ṡ at its
        /// position (clamped to [0, 3]).
        speed_scale: Option<f64>,
    },
}

/// Where the accelerations of the ego state at the start of a planning cycle come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EgoAccel {
    /// The previous plan's `(a_x, a_y)` at the car's arc length (the default; the measured ones
    /// on the first cycle). The car's actuator lags (steering, brakes, load transfer) then do
    /// not feed back into the plan: a car that starts braking a few metres early because the
    /// tracker previews the plan would otherwise start the next plan with an extra
    /// deceleration on top of the racing line's and find every candidate over the limits.
    #[default]
    Plan,
    /// The car's measured `(a_x, a_y)` (its signals).
    Measured,
}

/// Options of a [`PlannerAgent`] (plain data; [`AgentConfig::validate`] checks them).
#[derive(Debug, Clone)]
pub struct AgentConfig {
    /// Planning period \[s\] (default 0.1, the reference's `assumed_calc_time`); in (0, 10] and
    /// at least the world's control step.
    pub period: f64,
    /// How the other cars are predicted (default [`PredictionMode::ConstantSpeed`]).
    pub prediction: PredictionMode,
    /// Where the ego state's accelerations come from (default [`EgoAccel::Plan`]; position,
    /// speed and heading are always the car's).
    pub ego_accel: EgoAccel,
    /// Cars farther than this along the track (either direction, seam-aware) are ignored \[m\]
    /// (default 200, the reference's sensor range; `f64::INFINITY`: all cars).
    pub sensor_range: f64,
    /// Gains of the tracker of a point-mass car.
    pub point_mass_tracker: PointMassTrackerConfig,
    /// Gains of the tracker of a single-track car; its `dt` is replaced by the world's control
    /// step.
    pub single_track_tracker: SingleTrackTrackerConfig,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            period: 0.1,
            prediction: PredictionMode::ConstantSpeed,
            ego_accel: EgoAccel::Plan,
            sensor_range: 200.0,
            point_mass_tracker: PointMassTrackerConfig::default(),
            single_track_tracker: SingleTrackTrackerConfig::default(),
        }
    }
}

impl AgentConfig {
    /// Checks the options that do not depend on the world; the message names the field and its
    /// range.
    pub fn validate(&self) -> Result<()> {
        if !(self.period.is_finite() && self.period > 0.0 && self.period <= 10.0) {
            return Err(Error::invalid(format!(
                "agent.period = {} must lie in (0, 10] s",
                self.period
            )));
        }
        if self.sensor_range.is_nan() || self.sensor_range <= 0.0 {
            return Err(Error::invalid(format!(
                "agent.sensor_range = {} must be > 0 m (or infinite)",
                self.sensor_range
            )));
        }
        if let PredictionMode::Raceline {
            speed_scale: Some(k),
        } = self.prediction
            && !(k.is_finite() && (0.0..=3.0).contains(&k))
        {
            return Err(Error::invalid(format!(
                "agent.prediction.speed_scale = {k} must lie in [0, 3]"
            )));
        }
        Ok(())
    }

    /// [`AgentConfig::validate`] plus the checks against a world with control step `dt`
    /// (the planning period must be at least one step).
    pub fn validate_for(&self, dt: f64) -> Result<()> {
        self.validate()?;
        if self.period < dt * (1.0 - 1e-9) {
            return Err(Error::invalid(format!(
                "agent.period = {} s must be at least the world's control step dt = {dt} s",
                self.period
            )));
        }
        Ok(())
    }
}

/// The tracker matching the car's model.
#[derive(Debug, Clone)]
enum AgentTracker {
    PointMass(PointMassTracker),
    SingleTrack(Box<SingleTrackTracker>),
}

impl AgentTracker {
    fn as_tracker(&mut self) -> &mut dyn Tracker {
        match self {
            AgentTracker::PointMass(t) => t,
            AgentTracker::SingleTrack(t) => t.as_mut(),
        }
    }

    fn errors(&self) -> &TrackingErrors {
        match self {
            AgentTracker::PointMass(t) => t.errors(),
            AgentTracker::SingleTrack(t) => t.errors(),
        }
    }

    fn model_name(&self) -> &'static str {
        match self {
            AgentTracker::PointMass(_) => "point-mass",
            AgentTracker::SingleTrack(_) => "single-track",
        }
    }
}

/// The signals of car `car`. Before the world's first step the car has not driven yet: its
/// signals are those of an earlier state after `World::car_mut` placements, and after a reset
/// they carry the accelerations of the idle command (coasting against drag). The first plan
/// should start from the placed motion held steady, so then the kinematic signals are taken
/// from the car's pose and the accelerations are those of that motion parallel to the track
/// (`a_x = 0`, `a_y = V Ω_z ṡ`). Measured on ex2: starting from the coasting deceleration
/// delays the Pacejka car's pass from 7.78 s to 8.62 s.
fn signals(view: &DriverView<'_>) -> CarSignals {
    let mut sig = view.signals();
    if view.steps() == 0 {
        let p = view.pose(view.car());
        let v = p.v_t.hypot(p.v_n);
        let chi_v = if v > 1e-9 {
            p.v_n.atan2(p.v_t)
        } else {
            p.heading
        };
        let tr = view.track().sample(p.s);
        let s_dot = p.v_t / (1.0 - p.n * tr.omega_z).max(0.05);
        sig.s = p.s;
        sig.n = p.n;
        sig.speed = v;
        sig.beta = chi_v - p.heading;
        sig.chi = match view.model(view.car()) {
            ModelKind::PointMass => chi_v,
            ModelKind::SingleTrack => p.heading,
        };
        sig.ax = 0.0;
        sig.ay = v * tr.omega_z * s_dot;
        sig.yaw_rate = p.yaw_rate;
    }
    sig
}

/// The sampling planner and a tracking controller as one agent for one car of a [`World`]
/// (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct PlannerAgent {
    cfg: AgentConfig,
    planner: Planner,
    tracker: AgentTracker,
    /// Opponent predictions of the current cycle (reused buffer).
    opponents: Vec<Opponent>,
    /// World time at which the current plan was made; `None`: no plan yet.
    plan_time: Option<f64>,
    /// `t_in_plan` of the last command \[s\].
    last_age: f64,
    /// Planning cycles run.
    cycles: u64,
    /// Wall-clock time of the last planning cycle \[s\] (what a closed-loop timing reads;
    /// never part of a result).
    last_cycle_s: Option<f64>,
}

impl PlannerAgent {
    /// An agent for car `car` of `world`: a [`Planner`] on the world's track following `line`
    /// under the g-g-g-v limits `gg` with the options `planner` (the car's footprint from the
    /// world), and the tracker of the car's model with the gains in `cfg`. Errors: a car index
    /// out of range, an invalid `cfg` (also a period shorter than the world's step) or planner
    /// options, a racing line of another length than the track.
    pub fn new(
        world: &World,
        car: usize,
        line: RacingLine,
        gg: GgLookup,
        planner: PlannerConfig,
        cfg: AgentConfig,
    ) -> Result<PlannerAgent> {
        if car >= world.n_cars() {
            return Err(Error::invalid(format!(
                "agent: car {car} does not exist (the world has {} cars)",
                world.n_cars()
            )));
        }
        cfg.validate_for(world.dt())?;
        let c = world.car(car);
        let (length, width) = c.footprint();
        let planner = Planner::new(world.track(), line, gg, width, length, planner)?;
        let tracker = match c {
            Car::PointMass(_) => {
                AgentTracker::PointMass(PointMassTracker::new(cfg.point_mass_tracker.clone()))
            }
            Car::SingleTrack(st) => {
                let tc = SingleTrackTrackerConfig {
                    dt: world.dt(),
                    ..cfg.single_track_tracker.clone()
                };
                AgentTracker::SingleTrack(Box::new(SingleTrackTracker::for_car(st, tc)))
            }
        };
        Ok(PlannerAgent {
            opponents: Vec::with_capacity(world.n_cars()),
            cfg,
            planner,
            tracker,
            plan_time: None,
            last_age: 0.0,
            cycles: 0,
            last_cycle_s: None,
        })
    }

    /// The options.
    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    /// The planner.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// The planner, mutable (e.g. for [`Planner::set_target`]).
    pub fn planner_mut(&mut self) -> &mut Planner {
        &mut self.planner
    }

    /// The current plan (empty before the first [`act`](Self::act)).
    pub fn plan(&self) -> &Trajectory {
        self.planner.trajectory()
    }

    /// Statistics of the last planning cycle.
    pub fn stats(&self) -> &PlanStats {
        self.planner.stats()
    }

    /// World time at which the current plan was made (`None` before the first plan).
    pub fn plan_time(&self) -> Option<f64> {
        self.plan_time
    }

    /// `t_in_plan` of the last command: time since the plan was made \[s\].
    pub fn plan_age(&self) -> f64 {
        self.last_age
    }

    /// Planning cycles run since construction or [`reset`](Self::reset).
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Wall-clock time of the last planning cycle (opponent predictions and the planner's
    /// cycle) \[s\]; `None` before the first. For closed-loop timing (the planner bench);
    /// nothing simulated depends on it.
    pub fn last_cycle_seconds(&self) -> Option<f64> {
        self.last_cycle_s
    }

    /// The opponent predictions of the last planning cycle.
    pub fn opponents(&self) -> &[Opponent] {
        &self.opponents
    }

    /// Tracking errors of the last command (plan minus car; the lateral one at the car's arc
    /// length with the default [`Reference::Arc`]).
    pub fn tracking_errors(&self) -> &TrackingErrors {
        self.tracker.errors()
    }

    /// Forgets the plan and clears the tracker (the next [`act`](Self::act) replans).
    pub fn reset(&mut self) {
        self.plan_time = None;
        self.last_age = 0.0;
        self.cycles = 0;
        self.last_cycle_s = None;
        self.opponents.clear();
        self.tracker.as_tracker().reset();
    }

    /// The command for car `car` of `world` for the next step (a non-privileged
    /// [`DriverView`] of it; see [`PlannerAgent::drive`]).
    pub fn act(&mut self, world: &World, car: usize) -> Result<Command> {
        self.drive(&DriverView::new(world, car, false)?)
    }

    /// The command for the car of `view` for the next step: replans when due (see the
    /// [module docs](self)), then tracks the current plan. An inactive car gets
    /// [`Command::Idle`]. Errors: a car of the other model than the agent was built for, a
    /// planner failure (a non-finite car state).
    pub fn drive(&mut self, view: &DriverView<'_>) -> Result<Command> {
        let car = view.car();
        let model = view.model(car);
        let same = matches!(
            (model, &self.tracker),
            (ModelKind::PointMass, AgentTracker::PointMass(_))
                | (ModelKind::SingleTrack, AgentTracker::SingleTrack(_))
        );
        if !same {
            return Err(Error::invalid(format!(
                "agent: built for a {} car, but car {car} is a {} car",
                self.tracker.model_name(),
                model.name()
            )));
        }
        if !view.active(car) {
            return Ok(Command::Idle);
        }
        let t = view.time();
        let due = match self.plan_time {
            None => true,
            Some(t0) if t < t0 - 1e-9 => {
                // The world was reset: start over.
                self.tracker.as_tracker().reset();
                self.plan_time = None;
                true
            }
            Some(t0) => t - t0 + 0.5 * view.dt() >= self.cfg.period,
        };
        let sig = signals(view);
        if due {
            self.replan(view, &sig)?;
            self.plan_time = Some(t);
        }
        let age = t - self.plan_time.unwrap_or(t);
        self.last_age = age;
        let cmd =
            self.tracker
                .as_tracker()
                .command(view.track(), &sig, self.planner.trajectory(), age);
        Ok(cmd)
    }

    /// One planning cycle from the car's current state (`sig`).
    fn replan(&mut self, view: &DriverView<'_>, sig: &CarSignals) -> Result<()> {
        let start = std::time::Instant::now();
        let car = view.car();
        let track = view.track();
        let length = track.length();
        let chi_v = match view.model(car) {
            ModelKind::SingleTrack => sig.chi + sig.beta,
            ModelKind::PointMass => sig.chi,
        };
        let (ax, ay) = match (self.cfg.ego_accel, self.plan_time) {
            (EgoAccel::Plan, Some(t0)) => {
                let age = view.time() - t0;
                match locate(track, self.planner.trajectory(), sig.s, age, Reference::Arc) {
                    Some(loc) => (loc.point.ax, loc.point.ay),
                    None => (sig.ax, sig.ay),
                }
            }
            _ => (sig.ax, sig.ay),
        };
        let ego = EgoState::from_velocity_frame(track, sig.s, sig.n, sig.speed, chi_v, ax, ay);
        self.opponents.clear();
        for j in 0..view.n_cars() {
            if j == car || !view.active(j) {
                continue;
            }
            let pose = view.pose(j);
            if wrap_half(pose.s - sig.s, length).abs() > self.cfg.sensor_range {
                continue;
            }
            let tr = track.sample(pose.s);
            let s_dot = pose.v_t / (1.0 - pose.n * tr.omega_z).max(0.05);
            let prediction = match self.cfg.prediction {
                PredictionMode::ConstantSpeed => Prediction::ConstantSpeed {
                    s: pose.s,
                    n: pose.n,
                    v: s_dot,
                },
                PredictionMode::Raceline { speed_scale } => {
                    let rl = self.planner.racing_line().at(pose.s);
                    let scale =
                        speed_scale.unwrap_or_else(|| (s_dot / rl.s_dot.max(1.0)).clamp(0.0, 3.0));
                    Prediction::Raceline {
                        s: pose.s,
                        n_offset: pose.n - rl.n,
                        speed_scale: scale,
                    }
                }
            };
            let (length, width) = view.footprint(j);
            self.opponents.push(Opponent {
                prediction,
                length,
                width,
            });
        }
        let grip = match view.belief() {
            Some(b) => GripSource::Map(b),
            None => GripSource::Uniform(1.0),
        };
        self.planner
            .plan(&ego, &self.opponents, grip)
            .map_err(|e| e.context(format!("agent (car {car})")))?;
        self.cycles += 1;
        self.last_cycle_s = Some(start.elapsed().as_secs_f64());
        Ok(())
    }
}

impl Driver for PlannerAgent {
    fn act(&mut self, view: &DriverView<'_>) -> Result<Command> {
        self.drive(view)
    }

    fn reset(&mut self) {
        PlannerAgent::reset(self)
    }

    fn name(&self) -> &str {
        "planner"
    }

    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}
