//! A scenario run on the race loop: the cars' drivers (the built-in planner agents, or the
//! caller's [`CarDriver`]s), the [`MetricsObserver`], the [`LogObserver`], progress and any
//! observers of the caller.

use std::collections::BTreeMap;

use griprace_env_core::error::{Error, Result};
use griprace_env_core::race_loop::{Driver, Observer, RaceLoop};
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::world::World;

use super::metrics::{
    LogObserver, MetricsObserver, PlanWatch, ProgressObserver, RunResult, planner_of,
};
use super::prepare::{Prepared, Setup};
use super::spec::PlannerBenchDef;
use crate::driver::PlannerAgent;
use crate::env::{ActionDecoder, ActionFn, ActionMode, ExternalDriver, ObsOptions};
use crate::planner::bench::{PlannerBench, time_cycles};
use crate::planner::{EgoState, Opponent, Prediction};

/// A scenario car's driver in a run.
pub type RunDriver = Box<dyn Driver + Send>;

/// How a policy in the env's action space drives a scenario car ([`CarDriver::Policy`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyOptions {
    /// The action mode (none: `actuator` for the single-track car, `accel` for the point mass;
    /// `target` hands the action to the car's own planner as its target).
    pub action_mode: Option<ActionMode>,
    /// Seconds between two calls of the policy (none: the car's planning period).
    pub period: Option<f64>,
    /// The observation (the env's default).
    pub obs: ObsOptions,
    /// The policy sees the ground truth (the observation's truth block; the whole run is then
    /// privileged).
    pub privileged: bool,
    /// Scale of the `accel` actions [m/s²] ([15, 15]).
    pub accel_scale: (f64, f64),
    /// End-speed range of the `target` actions [m/s] ([20, 95]).
    pub target_speed: (f64, f64),
}

impl Default for PolicyOptions {
    fn default() -> Self {
        PolicyOptions {
            action_mode: None,
            period: None,
            obs: ObsOptions::default(),
            privileged: false,
            accel_scale: (15.0, 15.0),
            target_speed: (20.0, 95.0),
        }
    }
}

/// What the caller brings to drive one car of a run (by car name, [`Prepared::run_with`]).
pub enum CarDriver {
    /// A policy in the env's action space (an [`ExternalDriver`]): observation and info in,
    /// two floats in [-1, 1] out.
    Policy(ActionFn, PolicyOptions),
    /// Any driver (it sees what a non-privileged [`DriverView`](griprace_env_core::race_loop::DriverView) shows, unless a
    /// policy of the run is privileged).
    Custom(RunDriver),
}

impl Prepared {
    /// Times the ego's planner from the world's current state (see [`PlannerBenchDef`]).
    pub(crate) fn bench_planner(
        &self,
        world: &World,
        agents: &mut [PlannerAgent],
        ego: usize,
        b: &PlannerBenchDef,
    ) -> Result<PlannerBench> {
        let sig = *world.car(ego).signals();
        let state = EgoState::from_velocity_frame(
            &self.track,
            sig.s,
            sig.n,
            sig.speed,
            sig.chi,
            sig.ax,
            sig.ay,
        );
        let opps: Vec<Opponent> = (0..world.n_cars())
            .filter(|&j| j != ego)
            .map(|j| {
                let p = world.car(j).pose();
                let (length, width) = world.car(j).footprint();
                Opponent {
                    prediction: Prediction::ConstantSpeed {
                        s: p.s,
                        n: p.n,
                        v: p.v_t,
                    },
                    length,
                    width,
                }
            })
            .collect();
        let map = world.belief(ego).unwrap_or(world.truth());
        let agent = &mut agents[ego];
        let cfg = agent.planner().config().clone();
        let (cands, points) = (cfg.candidates(), cfg.num_samples);
        time_cycles(
            agent.planner_mut(),
            map,
            &state,
            &opps,
            b.rounds,
            b.per_round,
            cands,
            points,
        )
    }

    /// Runs `run` (a run name of the scenario) with the built-in drivers; `progress(t)` is
    /// called about every simulated second.
    pub fn run(&self, run: &str, progress: &mut dyn FnMut(f64)) -> Result<RunResult> {
        self.run_with(run, BTreeMap::new(), &mut [], progress)
    }

    /// Runs `run` with the cars named in `drivers` driven by the caller's drivers (the others
    /// by their planner agents) and `observers` seeing every step after the run's own
    /// (metrics, logs, progress). The result has the same metrics whoever drives (a car
    /// without a planner reports 0 plan cycles and planned utilisation). Errors: an unknown
    /// car name, a driver that does not fit its car, any driver's or observer's error (the run
    /// stops there; nothing is returned).
    pub fn run_with(
        &self,
        run: &str,
        drivers: BTreeMap<String, CarDriver>,
        observers: &mut [&mut dyn Observer<RunDriver>],
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunResult> {
        let sc = &self.scenario;
        let rd = sc.run_def(run)?;
        for name in drivers.keys() {
            if !sc.cars.iter().any(|c| &c.name == name) {
                return Err(Error::invalid(format!(
                    "drivers.{name}: scenario {:?} has no car {name:?} (cars: {:?})",
                    sc.name,
                    sc.car_names()
                )));
            }
        }
        let Setup {
            mut world,
            mut agents,
            ego,
            offline,
            ..
        } = self.setup(rd, None)?;
        let bench = match &sc.planner_bench {
            Some(b) => {
                if drivers.contains_key(&sc.cars[ego].name) {
                    return Err(Error::invalid(
                        "a planner benchmark times the built-in planner: the ego cannot take another driver",
                    ));
                }
                Some(self.bench_planner(&world, &mut agents, ego, b)?)
            }
            None => None,
        };
        let mut privileged = false;
        let mut drivers = drivers;
        let mut cars: Vec<RunDriver> = Vec::with_capacity(agents.len());
        for (i, agent) in agents.into_iter().enumerate() {
            let c = &sc.cars[i];
            cars.push(match drivers.remove(&c.name) {
                None => Box::new(agent),
                Some(CarDriver::Custom(d)) => d,
                Some(CarDriver::Policy(policy, o)) => {
                    privileged |= o.privileged;
                    Box::new(self.policy_driver(&world, i, agent, policy, o)?)
                }
            });
        }
        let steps = match (&sc.raceline, bench.is_some()) {
            (_, true) => 0,
            (Some(r), _) if !r.flying_lap => 0,
            _ => (sc.duration / sc.dt).round() as u64,
        };
        let margins: Vec<f64> = sc.cars.iter().map(|c| c.gg_margin).collect();
        let watch = PlanWatch::new(self.truth.clone(), margins, &cars);
        let names: Vec<String> = sc.cars.iter().map(|c| c.name.clone()).collect();
        let mut logs = LogObserver::new(&world, &names, sc.log_every, watch.clone());
        let mut metrics =
            MetricsObserver::new(&world, ego, sc.metrics.turn, sc.raceline.is_some(), watch);
        let mut prog = ProgressObserver::new(progress);
        let mut race = RaceLoop::new().privileged(privileged);
        {
            let mut all: Vec<&mut dyn Observer<RunDriver>> =
                Vec::with_capacity(3 + observers.len());
            all.push(&mut metrics);
            all.push(&mut logs);
            all.push(&mut prog);
            for o in observers.iter_mut() {
                all.push(&mut **o);
            }
            race.begin(&world, &mut all)?;
            race.run(&mut world, &mut cars, &mut all, steps)?;
        }
        let plan_cycles = planner_of(&cars[ego]).map_or(0, |a| a.cycles());
        let logs = logs.finish(&world);
        Ok(metrics.result(
            &world,
            &rd.name,
            &sc.cars[ego].name,
            plan_cycles,
            offline,
            bench.as_ref(),
            logs,
        ))
    }

    /// The [`ExternalDriver`] of car `i` for `policy` (its planner agent `agent` for `target`).
    fn policy_driver(
        &self,
        world: &World,
        i: usize,
        agent: PlannerAgent,
        policy: ActionFn,
        o: PolicyOptions,
    ) -> Result<ExternalDriver> {
        let c = &self.scenario.cars[i];
        let mode = o.action_mode.unwrap_or(match c.model {
            crate::env::ModelKind::SingleTrack => ActionMode::Actuator,
            crate::env::ModelKind::PointMass => ActionMode::Accel,
        });
        let decoder = ActionDecoder {
            mode,
            delta_max: VehicleParams::av21().chassis.delta_max,
            accel_scale: o.accel_scale,
            target_speed: o.target_speed,
        };
        let period = o.period.unwrap_or(c.period).max(world.dt());
        let planner = (mode == ActionMode::Target).then_some(agent);
        ExternalDriver::new(
            &c.name,
            policy,
            &o.obs,
            o.privileged,
            world.track(),
            decoder,
            c.model,
            period,
            planner,
        )
        .map_err(|e| e.context(format!("drivers.{}", c.name)))
    }
}
