//! Snapshot and restore of the whole dynamic world state (scenario resets, replays, search).
//!
//! A [`Snapshot`] holds what a step changes: every car (state, signals and internal histories,
//! sharing parameters and look-ups by `Arc`), the activity and edge-detection flags, time, step
//! count, the random generator, the race and contact bookkeeping and the last step's events.
//! Track, maps and options are not copied: a snapshot restores into the world it came from or
//! into any world with the same track, car models and parameters.

use rand_chacha::ChaCha8Rng;

use super::{Car, CarModel, Event, World, contact, race};
use crate::error::{Error, Result};

/// The dynamic state of a car slot.
#[derive(Debug, Clone)]
struct SlotSnap {
    car: Car,
    active: bool,
    was_sliding: bool,
    was_spun: bool,
}

/// The dynamic state of a [`World`] (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct Snapshot {
    slots: Vec<SlotSnap>,
    models: Vec<CarModel>,
    track_name: String,
    track_length: f64,
    seed: u64,
    time: f64,
    steps: u64,
    rng: ChaCha8Rng,
    race: race::Race,
    contact: contact::ContactState,
    events: Vec<Event>,
}

impl Snapshot {
    /// Number of cars of the world it was taken from.
    pub fn n_cars(&self) -> usize {
        self.slots.len()
    }

    /// Simulated time at the snapshot [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Step count at the snapshot.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

impl World {
    /// The current dynamic state (see [`Snapshot`]).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            slots: self
                .slots
                .iter()
                .map(|s| SlotSnap {
                    car: s.car.clone(),
                    active: s.active,
                    was_sliding: s.was_sliding,
                    was_spun: s.was_spun,
                })
                .collect(),
            models: self.specs.iter().map(|s| s.model.clone()).collect(),
            track_name: self.track.name().to_string(),
            track_length: self.track.length(),
            seed: self.cfg.seed,
            time: self.time,
            steps: self.steps,
            rng: self.rng.clone(),
            race: self.race.clone(),
            contact: self.contact.clone(),
            events: self.events.clone(),
        }
    }

    /// Overwrites `snap` with the current dynamic state, reusing its buffers where possible.
    pub fn snapshot_into(&self, snap: &mut Snapshot) {
        if snap.slots.len() != self.slots.len() {
            *snap = self.snapshot();
            return;
        }
        for (d, s) in snap.slots.iter_mut().zip(&self.slots) {
            d.car.clone_from(&s.car);
            d.active = s.active;
            d.was_sliding = s.was_sliding;
            d.was_spun = s.was_spun;
        }
        if snap.models.len() != self.specs.len() {
            snap.models = self.specs.iter().map(|s| s.model.clone()).collect();
        }
        for (d, s) in snap.models.iter_mut().zip(&self.specs) {
            if *d != s.model {
                d.clone_from(&s.model);
            }
        }
        if snap.track_name != self.track.name() {
            snap.track_name = self.track.name().to_string();
        }
        snap.track_length = self.track.length();
        snap.seed = self.cfg.seed;
        snap.time = self.time;
        snap.steps = self.steps;
        snap.rng.clone_from(&self.rng);
        snap.race.clone_from(&self.race);
        snap.contact.clone_from(&self.contact);
        snap.events.clone_from(&self.events);
    }

    /// Restores `snap`. Fails, changing nothing, when it comes from a world with another track
    /// (name or length), another number of cars or other car models / options. The belief maps
    /// stay those of this world.
    pub fn restore(&mut self, snap: &Snapshot) -> Result<()> {
        if snap.slots.len() != self.slots.len() {
            return Err(Error::invalid(format!(
                "restore: the snapshot has {} cars, the world {}",
                snap.slots.len(),
                self.slots.len()
            )));
        }
        if snap.track_name != self.track.name() || snap.track_length != self.track.length() {
            return Err(Error::invalid(format!(
                "restore: the snapshot is of track {:?} ({} m), the world runs on {:?} ({} m)",
                snap.track_name,
                snap.track_length,
                self.track.name(),
                self.track.length()
            )));
        }
        for (i, (m, spec)) in snap.models.iter().zip(&self.specs).enumerate() {
            if *m != spec.model {
                return Err(Error::invalid(format!(
                    "restore: car {i} of the snapshot has another model or model options"
                )));
            }
        }
        for (i, (d, s)) in self.slots.iter().zip(&snap.slots).enumerate() {
            let (a, b) = (params_of(&d.car), params_of(&s.car));
            if !std::ptr::eq(a, b) && a != b {
                return Err(Error::invalid(format!(
                    "restore: car {i} of the snapshot has other vehicle parameters"
                )));
            }
        }
        for (d, s) in self.slots.iter_mut().zip(&snap.slots) {
            d.car.clone_from(&s.car);
            d.active = s.active;
            d.was_sliding = s.was_sliding;
            d.was_spun = s.was_spun;
        }
        self.cfg.seed = snap.seed;
        self.time = snap.time;
        self.steps = snap.steps;
        self.rng.clone_from(&snap.rng);
        self.race.clone_from(&snap.race);
        self.contact.clone_from(&snap.contact);
        self.events.clone_from(&snap.events);
        Ok(())
    }
}

fn params_of(c: &Car) -> &crate::vehicle::VehicleParams {
    match c {
        Car::PointMass(c) => c.params(),
        Car::SingleTrack(c) => c.params(),
    }
}
