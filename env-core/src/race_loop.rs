//! The one race loop: a [`World`] stepped with a [`Driver`] per car and a list of
//! [`Observer`]s.
//!
//! Every way of running GripRace runs on it: the Gymnasium env (single agent, PettingZoo,
//! vector), scenario runs, learning sessions and benchmarks. One [`RaceLoop::step`]:
//!
//! 1. every car's driver turns what its car may know — a [`DriverView`]: its own state, its
//!    belief map, the other cars as sensed, the track — into a [`Command`] (in car order);
//! 2. the world advances one step `dt` with these commands ([`World::step`]);
//! 3. every observer sees the step: the world after it, its events and the commands applied,
//!    and may ask the loop to stop ([`Flow::Stop`]).
//!
//! A driver never sees the ground truth (the true GripMap, the true θ and utilisation in its
//! signals) unless the loop is [`privileged`](RaceLoop::privileged). Drivers decide their own
//! re-planning period (a planner replans every 0.1 s and tracks its plan in between; a held
//! action is held). Errors of a driver or an observer stop the step before anything else
//! happens and reach the caller unchanged.
//!
//! ```
//! use std::sync::Arc;
//! use griprace_env_core::gg::av21_tables;
//! use griprace_env_core::gg::{Edge, GgLookup};
//! use griprace_env_core::gripmap::{GripMap, Grid};
//! use griprace_env_core::race_loop::{DriverView, Flow, Held, Observer, RaceLoop, StepView};
//! use griprace_env_core::track::builtin;
//! use griprace_env_core::world::{CarSpec, Command, World, WorldConfig};
//!
//! let track = Arc::new(builtin::get("ring").unwrap());
//! let grid = Grid::for_track(&track, 64, 8, None).unwrap();
//! let truth = Arc::new(GripMap::uniform(grid, 1.0).unwrap());
//! let gg = Arc::new(GgLookup::new(&av21_tables().unwrap(), 0.0, Edge::Clamp).unwrap());
//! let mut world = World::new(track, truth, gg, WorldConfig::default(),
//!                            vec![CarSpec::point_mass()]).unwrap();
//! world.reset(Some(0)).unwrap();
//!
//! /// Counts the steps and stops after 10.
//! struct Count(usize);
//! impl<D> Observer<D> for Count {
//!     fn on_step(&mut self, _: &StepView<'_, D>) -> griprace_env_core::Result<Flow> {
//!         self.0 += 1;
//!         Ok(if self.0 == 10 { Flow::Stop } else { Flow::Continue })
//!     }
//! }
//! let mut drivers = vec![Held(Command::Idle)];
//! let mut count = Count(0);
//! let end = RaceLoop::new().run(&mut world, &mut drivers, &mut [&mut count], 100).unwrap();
//! assert_eq!((end.steps, end.stopped), (10, true));
//! ```

use std::any::Any;

use crate::error::{Error, Result};
use crate::gripmap::GripMap;
use crate::track::Track;
use crate::vehicle::CarSignals;
use crate::world::obs::ObsLayout;
use crate::world::{Car, Command, Event, Pose, World};

/// The vehicle model of a car, as a driver may know it (and as configs name it:
/// `"point_mass"`, `"single_track"`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// The point-mass car (takes [`Command::Accel`]).
    PointMass,
    /// The single-track Pacejka car (takes [`Command::Actuator`]).
    SingleTrack,
}

impl ModelKind {
    /// The model of `car`.
    pub fn of(car: &Car) -> ModelKind {
        match car {
            Car::PointMass(_) => ModelKind::PointMass,
            Car::SingleTrack(_) => ModelKind::SingleTrack,
        }
    }

    /// The default [`CarSpec`](crate::world::CarSpec) of the model.
    pub fn spec(self) -> crate::world::CarSpec {
        match self {
            ModelKind::PointMass => crate::world::CarSpec::point_mass(),
            ModelKind::SingleTrack => crate::world::CarSpec::single_track(),
        }
    }

    /// `"point-mass"` or `"single-track"` (for messages).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::PointMass => "point-mass",
            ModelKind::SingleTrack => "single-track",
        }
    }
}

/// What the driver of car [`car`](DriverView::car) may know of the world: its own state, its
/// belief map, the track, the other cars as sensed (poses and footprints). The ground truth
/// only when the loop is privileged.
#[derive(Clone, Copy)]
pub struct DriverView<'a> {
    world: &'a World,
    car: usize,
    privileged: bool,
}

impl<'a> DriverView<'a> {
    /// The view of car `car` (`privileged`: with the ground truth). Errors: no such car.
    pub fn new(world: &'a World, car: usize, privileged: bool) -> Result<DriverView<'a>> {
        if car >= world.n_cars() {
            return Err(Error::invalid(format!(
                "driver: car {car} does not exist (the world has {} cars)",
                world.n_cars()
            )));
        }
        Ok(DriverView {
            world,
            car,
            privileged,
        })
    }

    /// The car driven.
    pub fn car(&self) -> usize {
        self.car
    }

    /// Whether the view includes the ground truth.
    pub fn privileged(&self) -> bool {
        self.privileged
    }

    /// The track.
    pub fn track(&self) -> &'a Track {
        self.world.track()
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.world.time()
    }

    /// The world's step [s].
    pub fn dt(&self) -> f64 {
        self.world.dt()
    }

    /// World steps since the last reset.
    pub fn steps(&self) -> u64 {
        self.world.steps()
    }

    /// Number of cars.
    pub fn n_cars(&self) -> usize {
        self.world.n_cars()
    }

    /// The model of car `j` (any car: what a driver sees of the others too).
    pub fn model(&self, j: usize) -> ModelKind {
        ModelKind::of(self.world.car(j))
    }

    /// The car's own signals; the ground-truth fields (`theta_true`, `utilisation_true`) are
    /// NaN unless the view is privileged.
    pub fn signals(&self) -> CarSignals {
        let mut s = *self.world.car(self.car).signals();
        if !self.privileged {
            s.theta_true = f64::NAN;
            s.utilisation_true = f64::NAN;
        }
        s
    }

    /// The own car: its model, parameters and state (for a driver's own low-level controller,
    /// e.g. a tracker built for the car's parameters).
    pub fn vehicle(&self) -> &'a Car {
        self.world.car(self.car)
    }

    /// The pose of car `j` (the own car's or another's as sensed).
    pub fn pose(&self, j: usize) -> Pose {
        self.world.car(j).pose()
    }

    /// `(length, width)` of car `j` [m].
    pub fn footprint(&self, j: usize) -> (f64, f64) {
        self.world.car(j).footprint()
    }

    /// Whether car `j` still takes part.
    pub fn active(&self, j: usize) -> bool {
        self.world.active(j)
    }

    /// Whether the own car has spun.
    pub fn spun(&self) -> bool {
        self.world.car(self.car).spun()
    }

    /// The car's belief map (none: the car believes the truth, which the world then uses for
    /// its belief signals; a driver without a belief plans on its own assumption).
    pub fn belief(&self) -> Option<&'a GripMap> {
        self.world.belief(self.car)
    }

    /// Version of the car's belief (bumped by every [`World::set_belief`]).
    pub fn belief_version(&self) -> u64 {
        self.world.belief_version(self.car)
    }

    /// The ground-truth map: only for a privileged view.
    pub fn truth(&self) -> Option<&'a GripMap> {
        self.privileged.then(|| self.world.truth())
    }

    /// Laps the car has completed.
    pub fn laps(&self) -> u32 {
        self.world.race().laps(self.car)
    }

    /// Race distance of the car [m].
    pub fn distance(&self) -> f64 {
        self.world.race().distance(self.car)
    }

    /// Writes the car's observation of `layout` into `out` ([`World::observe`]: belief θ, no
    /// truth), followed by the ground-truth block when the view is privileged and `out` has
    /// room for it (`layout.len() + GROUND_TRUTH_NAMES.len()` floats).
    pub fn observe(&self, layout: &ObsLayout, out: &mut [f32]) -> Result<()> {
        let base = layout.len();
        if out.len() < base {
            return Err(Error::invalid(format!(
                "driver observation buffer holds {} floats, expected at least {base}",
                out.len()
            )));
        }
        self.world.observe(self.car, layout, &mut out[..base])?;
        if self.privileged && out.len() > base {
            self.world.ground_truth(self.car, &mut out[base..])?;
        }
        Ok(())
    }
}

/// What drives one car: turns its [`DriverView`] into a command every world step.
pub trait Driver {
    /// The command for the next world step.
    fn act(&mut self, view: &DriverView<'_>) -> Result<Command>;

    /// Called after the world was reset (forget plans, held commands…).
    fn reset(&mut self) {}

    /// A short name for reports and errors.
    fn name(&self) -> &str {
        "driver"
    }

    /// The driver as [`Any`], for observers that read a concrete driver's state (e.g. a
    /// planner's last plan); none by default.
    fn as_any(&self) -> Option<&dyn Any> {
        None
    }
}

impl<T: Driver + ?Sized> Driver for Box<T> {
    fn act(&mut self, view: &DriverView<'_>) -> Result<Command> {
        (**self).act(view)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn name(&self) -> &str {
        (**self).name()
    }
    fn as_any(&self) -> Option<&dyn Any> {
        (**self).as_any()
    }
}

/// A driver that holds one command until it is replaced (the env's learner: its action is
/// held over the env step; [`Command::Idle`] for a car nobody drives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held(pub Command);

impl Driver for Held {
    fn act(&mut self, _: &DriverView<'_>) -> Result<Command> {
        Ok(self.0)
    }
    fn name(&self) -> &str {
        "held"
    }
    fn as_any(&self) -> Option<&dyn Any> {
        Some(self)
    }
}

/// Whether the loop goes on after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Stop after this step (any observer may ask).
    Stop,
}

/// What an observer sees of one step.
pub struct StepView<'a, D> {
    /// The world after the step.
    pub world: &'a World,
    /// The commands applied, one per car.
    pub commands: &'a [Command],
    /// The drivers, one per car.
    pub drivers: &'a [D],
    /// Steps of this loop since its last [`RaceLoop::reset`] or construction, this one
    /// included.
    pub step: u64,
}

impl<D> StepView<'_, D> {
    /// The events of the step.
    pub fn events(&self) -> &[Event] {
        self.world.events()
    }
}

/// Sees every step (and reset) of a race loop: metrics, logs, learners, progress, rendering.
pub trait Observer<D> {
    /// After the world was reset through [`RaceLoop::reset`], or when [`RaceLoop::begin`]
    /// shows the start state ([`RaceLoop::run`] does not call it).
    fn on_reset(&mut self, _world: &World) -> Result<()> {
        Ok(())
    }

    /// After each step.
    fn on_step(&mut self, step: &StepView<'_, D>) -> Result<Flow>;
}

/// How a [`RaceLoop::run`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunEnd {
    /// Steps taken.
    pub steps: u64,
    /// An observer stopped the run (else the step limit was reached).
    pub stopped: bool,
}

/// The race loop (see the [module docs](self)); holds the reused command buffer.
#[derive(Debug, Clone, Default)]
pub struct RaceLoop {
    commands: Vec<Command>,
    privileged: bool,
    step: u64,
}

impl RaceLoop {
    /// A loop whose drivers see no ground truth.
    pub fn new() -> RaceLoop {
        RaceLoop::default()
    }

    /// A loop whose drivers see the ground truth (`true`) or not.
    pub fn privileged(mut self, privileged: bool) -> RaceLoop {
        self.privileged = privileged;
        self
    }

    /// Whether the drivers see the ground truth.
    pub fn is_privileged(&self) -> bool {
        self.privileged
    }

    /// The commands of the last step, one per car.
    pub fn commands(&self) -> &[Command] {
        &self.commands
    }

    /// Steps since the last reset.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Resets the world (`seed`: see [`World::reset`]) and every driver, then tells the
    /// observers.
    pub fn reset<D: Driver>(
        &mut self,
        world: &mut World,
        seed: Option<u64>,
        drivers: &mut [D],
        observers: &mut [&mut dyn Observer<D>],
    ) -> Result<()> {
        world.reset(seed)?;
        for d in drivers.iter_mut() {
            d.reset();
        }
        self.step = 0;
        self.begin(world, observers)
    }

    /// Shows the observers the world's current state as a start (their `on_reset`).
    pub fn begin<D>(
        &mut self,
        world: &World,
        observers: &mut [&mut dyn Observer<D>],
    ) -> Result<()> {
        for o in observers.iter_mut() {
            o.on_reset(world)?;
        }
        Ok(())
    }

    /// One step (see the [module docs](self)). Errors: not one driver per car; a driver's
    /// error (the world has not moved); a world failure; an observer's error (the world has
    /// moved, the later observers have not seen the step).
    pub fn step<D: Driver>(
        &mut self,
        world: &mut World,
        drivers: &mut [D],
        observers: &mut [&mut dyn Observer<D>],
    ) -> Result<Flow> {
        if drivers.len() != world.n_cars() {
            return Err(Error::invalid(format!(
                "race loop: {} drivers for {} cars (one per car)",
                drivers.len(),
                world.n_cars()
            )));
        }
        self.commands.clear();
        for (i, d) in drivers.iter_mut().enumerate() {
            let view = DriverView {
                world,
                car: i,
                privileged: self.privileged,
            };
            self.commands.push(d.act(&view)?);
        }
        world.step(&self.commands)?;
        self.step += 1;
        let view = StepView {
            world,
            commands: &self.commands,
            drivers,
            step: self.step,
        };
        let mut flow = Flow::Continue;
        for o in observers.iter_mut() {
            if o.on_step(&view)? == Flow::Stop {
                flow = Flow::Stop;
            }
        }
        Ok(flow)
    }

    /// Steps until an observer stops the loop or `max_steps` steps were taken; an interrupt
    /// ([`crate::cancel::check`], before each step) ends it with [`crate::Error::Interrupted`].
    pub fn run<D: Driver>(
        &mut self,
        world: &mut World,
        drivers: &mut [D],
        observers: &mut [&mut dyn Observer<D>],
        max_steps: u64,
    ) -> Result<RunEnd> {
        let mut steps = 0;
        while steps < max_steps {
            steps += 1;
            // Between steps: a pending interrupt stops the run ([`crate::cancel`]).
            crate::cancel::check("the race loop")?;
            if self.step(world, drivers, observers)? == Flow::Stop {
                return Ok(RunEnd {
                    steps,
                    stopped: true,
                });
            }
        }
        Ok(RunEnd {
            steps,
            stopped: false,
        })
    }
}
