//! The multi-car race world: one track, one ground-truth GripMap, N cars of either model (each
//! with its own belief map), stepped together at a fixed control step, deterministically for a
//! seed. Contact ([`contact`]), race bookkeeping ([`race`]), starts ([`start`]), observations
//! ([`obs`]), trajectory logs ([`log`]) and batches of worlds ([`batch`]) live in submodules.

pub mod batch;
mod car;
pub mod contact;
pub mod log;
pub mod obs;
pub mod race;
pub mod snapshot;
pub mod start;

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use car::{Car, CarState, Command, Pose};

use crate::error::{Error, Result};
use crate::gg::GgLookup;
use crate::gripmap::GripMap;
use crate::track::Track;
use crate::vehicle::VehicleParams;
use crate::vehicle::point_mass::{PointMassCar, PointMassConfig, PointMassState};
use crate::vehicle::single_track::{SingleTrackCar, SingleTrackConfig, SingleTrackState};

/// Which vehicle model a car uses.
#[allow(clippy::large_enum_variant)] // a handful per world
#[derive(Debug, Clone, PartialEq)]
pub enum CarModel {
    /// The point-mass car with its options.
    PointMass(PointMassConfig),
    /// The dynamic single-track car with its options.
    SingleTrack(SingleTrackConfig),
}

/// One car of a world: model, parameters and belief map.
#[derive(Debug, Clone)]
pub struct CarSpec {
    /// The vehicle model.
    pub model: CarModel,
    /// Vehicle parameters (default: the embedded AV21).
    pub params: Option<Arc<VehicleParams>>,
    /// The car's belief GripMap (default: none, i.e. the car believes the truth).
    pub belief: Option<Arc<GripMap>>,
}

impl CarSpec {
    /// A point-mass car with default options and parameters.
    pub fn point_mass() -> Self {
        CarSpec {
            model: CarModel::PointMass(PointMassConfig::default()),
            params: None,
            belief: None,
        }
    }

    /// A single-track car with default options and parameters.
    pub fn single_track() -> Self {
        CarSpec {
            model: CarModel::SingleTrack(SingleTrackConfig::default()),
            params: None,
            belief: None,
        }
    }
}

/// Options of a world.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    /// Control step [s] (default 0.01).
    pub dt: f64,
    /// Seed of the world's random numbers (sampled starts).
    pub seed: u64,
    /// Car–car contact handling.
    pub contact: contact::ContactConfig,
    /// Race bookkeeping (sectors, lap limit).
    pub race: race::RaceConfig,
    /// How the cars are placed on reset.
    pub start: start::StartConfig,
    /// Seeded perturbation of grid and rolling starts (none by default).
    pub start_jitter: start::Jitter,
    /// The grid or rolling slot of car 0 (0, the front, by default): car `i` takes slot
    /// `(start_slot + i) mod n`, so `n − 1` starts car 0 at the back and the others ahead of it
    /// in their order. Other starts ignore it.
    pub start_slot: usize,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 0.01,
            seed: 0,
            contact: contact::ContactConfig::default(),
            race: race::RaceConfig::default(),
            start: start::StartConfig::default(),
            start_jitter: start::Jitter::default(),
            start_slot: 0,
        }
    }
}

impl WorldConfig {
    /// Checks every option; the message names it and its range.
    pub fn validate(&self) -> Result<()> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 1.0) {
            return Err(Error::invalid(format!(
                "world.dt must lie in (0, 1] s, got {}",
                self.dt
            )));
        }
        self.contact.validate()?;
        self.race.validate()?;
        self.start.validate()?;
        self.start_jitter.validate()?;
        Ok(())
    }
}

/// What happened to a car during a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventKind {
    /// The car started sliding.
    SlideStart,
    /// The car stopped sliding.
    SlideEnd,
    /// The car spun (lost control).
    Spin,
    /// The footprints of this car and `other` overlap.
    Collision {
        /// The other car.
        other: usize,
        /// Closing speed along the contact normal [m/s].
        closing_speed: f64,
    },
    /// The footprint crossed a track edge (`left` or right).
    OffTrack {
        /// True for the left edge.
        left: bool,
    },
    /// The footprint is back between the edges.
    BackOnTrack,
    /// The car completed a lap.
    Lap {
        /// Number of laps completed (1 for the first).
        lap: u32,
        /// Lap time [s], interpolated at the line.
        time: f64,
    },
    /// The car completed a sector.
    Sector {
        /// Sector index (0-based).
        sector: u32,
        /// Sector time [s], interpolated at the sector line.
        time: f64,
    },
    /// The car finished the race (reached the lap limit).
    Finished,
}

/// An event with time and place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Simulated time [s].
    pub t: f64,
    /// The car.
    pub car: usize,
    /// Where: arc length [m].
    pub s: f64,
    /// Where: lateral offset [m].
    pub n: f64,
    /// What.
    pub kind: EventKind,
}

/// A car in the world with its belief map and bookkeeping.
#[derive(Debug, Clone)]
pub(crate) struct Slot {
    pub(crate) car: Car,
    pub(crate) belief: Option<Arc<GripMap>>,
    /// Bumped by every [`World::set_belief`]: what a cache built on the belief keys on.
    pub(crate) belief_version: u64,
    /// The car still takes part (not crashed out / finished with `stop_at_finish`).
    pub(crate) active: bool,
    pub(crate) was_sliding: bool,
    pub(crate) was_spun: bool,
}

/// The world.
#[derive(Debug, Clone)]
pub struct World {
    pub(crate) track: Arc<Track>,
    pub(crate) truth: Arc<GripMap>,
    pub(crate) gg: Arc<GgLookup>,
    pub(crate) cfg: WorldConfig,
    pub(crate) specs: Vec<CarSpec>,
    pub(crate) slots: Vec<Slot>,
    pub(crate) time: f64,
    pub(crate) steps: u64,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) events: Vec<Event>,
    pub(crate) race: race::Race,
    pub(crate) contact: contact::ContactState,
    /// Per-step scratch: the car states before the step (rollback) and the poses.
    pub(crate) scratch_states: Vec<CarState>,
    pub(crate) scratch_poses: Vec<Pose>,
}

impl World {
    /// A world on `track` with the ground truth `truth`, the g-g-g-v look-up `gg` (used by the
    /// point-mass cars' limits and by everyone's utilisation) and the cars `cars`, placed by
    /// `cfg.start` (see [`World::reset`]).
    pub fn new(
        track: Arc<Track>,
        truth: Arc<GripMap>,
        gg: Arc<GgLookup>,
        cfg: WorldConfig,
        cars: Vec<CarSpec>,
    ) -> Result<World> {
        cfg.validate()?;
        if cars.is_empty() {
            return Err(Error::invalid("a world needs at least one car"));
        }
        truth.check_track(&track)?;
        truth
            .check_drivable()
            .map_err(|e| e.context("the ground-truth map"))?;
        for (i, c) in cars.iter().enumerate() {
            if let Some(b) = &c.belief {
                b.check_track(&track)
                    .and_then(|_| b.check_drivable())
                    .map_err(|e| e.context(format!("car {i}: belief map")))?;
            }
        }
        let default_params = Arc::new(VehicleParams::av21());
        let mut slots = Vec::with_capacity(cars.len());
        for spec in &cars {
            let params = spec
                .params
                .clone()
                .unwrap_or_else(|| default_params.clone());
            let car = match &spec.model {
                CarModel::PointMass(pc) => Car::PointMass(PointMassCar::new(
                    params,
                    gg.clone(),
                    *pc,
                    PointMassState::new(0.0, 0.0, 0.0, 0.0),
                )?),
                CarModel::SingleTrack(sc) => {
                    let r_e = params.chassis.r_e;
                    Car::SingleTrack(SingleTrackCar::new(
                        params,
                        Some(gg.clone()),
                        sc.clone(),
                        SingleTrackState::rolling(0.0, 0.0, 0.0, r_e),
                    )?)
                }
            };
            slots.push(Slot {
                car,
                belief: spec.belief.clone(),
                belief_version: 0,
                active: true,
                was_sliding: false,
                was_spun: false,
            });
        }
        let n = slots.len();
        let race = race::Race::new(&track, &cfg.race, n)?;
        let mut w = World {
            track,
            truth,
            gg,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            specs: cars,
            slots,
            time: 0.0,
            steps: 0,
            events: Vec::new(),
            race,
            contact: contact::ContactState::new(n),
            scratch_states: Vec::with_capacity(n),
            scratch_poses: Vec::with_capacity(n),
        };
        w.reset(None)?;
        Ok(w)
    }

    /// Places the cars again by the start configuration (sampled starts and the start jitter
    /// draw from the world's generator, reseeded when `seed` is given) and clears time, events
    /// and race bookkeeping.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<()> {
        if let Some(s) = seed {
            self.cfg.seed = s;
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let mut placements = start::place(
            &self.track,
            &self.cfg.start,
            self.slots.len(),
            &mut self.rng,
        )?;
        if matches!(
            self.cfg.start,
            start::StartConfig::Grid { .. } | start::StartConfig::Rolling { .. }
        ) {
            self.cfg
                .start_jitter
                .apply(&self.track, &mut placements, &mut self.rng);
            let n = placements.len();
            if n > 0 {
                placements.rotate_left(self.cfg.start_slot % n);
            }
        }
        for (slot, p) in self.slots.iter_mut().zip(&placements) {
            start::apply(&mut slot.car, p, &self.track);
            // The signals must describe the placed car before the first step.
            if let Car::SingleTrack(c) = &mut slot.car {
                c.refresh(&self.track, &self.truth, slot.belief.as_deref())?;
            }
            slot.active = true;
            slot.was_sliding = false;
            slot.was_spun = false;
        }
        self.time = 0.0;
        self.steps = 0;
        self.events.clear();
        self.race = race::Race::new(&self.track, &self.cfg.race, self.slots.len())?;
        self.contact = contact::ContactState::new(self.slots.len());
        for (i, slot) in self.slots.iter().enumerate() {
            self.race.start(i, &slot.car.pose());
        }
        Ok(())
    }

    /// Steps every active car by one control step with `commands` (one per car), then resolves
    /// contact, leaving the track and the race bookkeeping. On an error (wrong number of
    /// commands, a NaN command) nothing changes.
    pub fn step(&mut self, commands: &[Command]) -> Result<()> {
        if commands.len() != self.slots.len() {
            return Err(Error::invalid(format!(
                "world.step expects {} commands (one per car), got {}",
                self.slots.len(),
                commands.len()
            )));
        }
        for (i, c) in commands.iter().enumerate() {
            check_command(i, c)?;
        }
        // Reused buffers: no allocation per step.
        let mut before = std::mem::take(&mut self.scratch_states);
        let mut poses = std::mem::take(&mut self.scratch_poses);
        before.clear();
        poses.clear();
        before.extend(self.slots.iter().map(|s| s.car.state()));
        poses.extend(self.slots.iter().map(|s| s.car.pose()));
        let dt = self.cfg.dt;
        for (i, (slot, cmd)) in self.slots.iter_mut().zip(commands).enumerate() {
            if !slot.active {
                continue;
            }
            if let Err(e) =
                slot.car
                    .step(&self.track, &self.truth, slot.belief.as_deref(), *cmd, dt)
            {
                // Roll back the cars already stepped: a failed step changes nothing.
                for (s, st) in self.slots.iter_mut().zip(&before) {
                    s.car.set_state(*st).expect("same model");
                }
                self.scratch_states = before;
                self.scratch_poses = poses;
                return Err(e.context(format!("car {i}")));
            }
        }
        self.events.clear();
        let t_new = self.time + dt;
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let sig = *slot.car.signals();
            let ev = |kind| Event {
                t: t_new,
                car: i,
                s: sig.s,
                n: sig.n,
                kind,
            };
            if sig.sliding && !slot.was_sliding {
                self.events.push(ev(EventKind::SlideStart));
            }
            if !sig.sliding && slot.was_sliding {
                self.events.push(ev(EventKind::SlideEnd));
            }
            if sig.spun && !slot.was_spun {
                self.events.push(ev(EventKind::Spin));
            }
            slot.was_sliding = sig.sliding;
            slot.was_spun = sig.spun;
        }
        contact::resolve(self, t_new);
        for (i, slot) in self.slots.iter().enumerate() {
            let new_pose = slot.car.pose();
            self.race
                .update(i, &poses[i], &new_pose, self.time, t_new, &mut self.events);
        }
        self.time = t_new;
        self.steps += 1;
        self.scratch_states = before;
        self.scratch_poses = poses;
        Ok(())
    }

    /// Number of cars.
    pub fn n_cars(&self) -> usize {
        self.slots.len()
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Control steps taken since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The control step [s].
    pub fn dt(&self) -> f64 {
        self.cfg.dt
    }

    /// The options.
    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }

    /// The track.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// The ground-truth GripMap.
    pub fn truth(&self) -> &GripMap {
        &self.truth
    }

    /// Replaces the ground-truth map (a new road for the next episode, say), checked as the
    /// constructor checks it; the cars' signals are refreshed at once, and every car that
    /// believes the truth gets a new [`belief_version`](Self::belief_version) (what its planner
    /// derived from the old truth is stale). Errors (nothing changes): a map for a track of
    /// another length, a map with θ below [`THETA_DRIVE_MIN`](crate::gripmap::THETA_DRIVE_MIN).
    pub fn set_truth(&mut self, truth: Arc<GripMap>) -> Result<()> {
        truth
            .check_track(&self.track)
            .and_then(|_| truth.check_drivable())
            .map_err(|e| e.context("the ground-truth map"))?;
        self.truth = truth;
        for slot in &mut self.slots {
            if slot.belief.is_none() {
                slot.belief_version += 1;
            }
            if let Car::SingleTrack(c) = &mut slot.car {
                c.refresh(&self.track, &self.truth, slot.belief.as_deref())?;
            }
        }
        Ok(())
    }

    /// The g-g-g-v look-up.
    pub fn gg(&self) -> &GgLookup {
        &self.gg
    }

    /// Car `i`.
    pub fn car(&self, i: usize) -> &Car {
        &self.slots[i].car
    }

    /// The specification car `i` was built from.
    pub fn spec(&self, i: usize) -> &CarSpec {
        &self.specs[i]
    }

    /// The belief map of car `i` (`None`: it believes the truth).
    pub fn belief(&self, i: usize) -> Option<&GripMap> {
        self.slots[i].belief.as_deref()
    }

    /// The version of car `i`'s belief map: 0 at construction, bumped by every
    /// [`set_belief`](Self::set_belief). Anything derived from the belief (a racing line's speed
    /// profile, a planner's cache) is current while the version it was built at is.
    pub fn belief_version(&self, i: usize) -> u64 {
        self.slots[i].belief_version
    }

    /// Replaces car `i`'s belief map while the world runs (an online grip estimate); the next
    /// step and every planner reading [`belief`](Self::belief) see the new map. `None`: the car
    /// believes the truth. Returns the new [`belief_version`](Self::belief_version). Errors
    /// (nothing changes): no car `i`, a map for a track of another length, a map with θ below
    /// [`THETA_DRIVE_MIN`](crate::gripmap::THETA_DRIVE_MIN).
    pub fn set_belief(&mut self, i: usize, belief: Option<Arc<GripMap>>) -> Result<u64> {
        if i >= self.slots.len() {
            return Err(Error::invalid(format!(
                "set_belief: car {i} does not exist (the world has {} cars)",
                self.slots.len()
            )));
        }
        if let Some(b) = &belief {
            b.check_track(&self.track)
                .and_then(|_| b.check_drivable())
                .map_err(|e| e.context(format!("car {i}: belief map")))?;
        }
        let slot = &mut self.slots[i];
        slot.belief = belief;
        slot.belief_version += 1;
        if let Car::SingleTrack(c) = &mut slot.car {
            // The signals (θ and utilisation under the belief) describe the new map at once.
            c.refresh(&self.track, &self.truth, slot.belief.as_deref())?;
        }
        Ok(slot.belief_version)
    }

    /// Whether car `i` still takes part.
    pub fn active(&self, i: usize) -> bool {
        self.slots[i].active
    }

    /// The events of the last step.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Race bookkeeping (laps, lap and sector times, positions, gaps).
    pub fn race(&self) -> &race::Race {
        &self.race
    }
}

fn check_command(i: usize, c: &Command) -> Result<()> {
    let vals: &[f64] = match c {
        Command::Accel { ax, ay } => &[*ax, *ay],
        Command::Actuator {
            steer,
            throttle,
            brake,
        } => &[*steer, *throttle, *brake],
        Command::Idle => &[],
    };
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "car {i}: command {c:?} is not finite"
        )));
    }
    Ok(())
}
