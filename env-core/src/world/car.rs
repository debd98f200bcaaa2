//! One car of the world, of either model, behind one interface.

use crate::error::{Error, Result};
use crate::gripmap::GripMap;
use crate::track::Track;
use crate::vehicle::CarSignals;
use crate::vehicle::point_mass::{PointMassCar, PointMassCommand, PointMassState};
use crate::vehicle::single_track::{SingleTrackCar, SingleTrackCommand, SingleTrackState};

/// A command for one car; each model accepts its own kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Kinematic accelerations along / normal to the velocity [m/s²] (point-mass car).
    Accel {
        /// Along the velocity.
        ax: f64,
        /// Normal to the velocity, positive left.
        ay: f64,
    },
    /// Steering [rad] and pedals in [0, 1] (single-track car).
    Actuator {
        /// Steering command δ_cmd [rad].
        steer: f64,
        /// Throttle in [0, 1].
        throttle: f64,
        /// Brake in [0, 1].
        brake: f64,
    },
    /// No input: zero accelerations / coasting straight ahead.
    Idle,
}

/// Pose and velocity of a car in the road plane, in Frenet terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Arc length [m].
    pub s: f64,
    /// Lateral offset [m].
    pub n: f64,
    /// Body heading relative to the track tangent [rad].
    pub heading: f64,
    /// Velocity along the track tangent [m/s].
    pub v_t: f64,
    /// Velocity along the track normal n̂ (positive left) [m/s].
    pub v_n: f64,
    /// Yaw rate [rad/s].
    pub yaw_rate: f64,
}

/// The full state of a car of either model (plain data, for snapshots).
#[allow(clippy::large_enum_variant)] // plain data copied whole; boxing would allocate per snapshot
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CarState {
    /// Point-mass state.
    PointMass(PointMassState),
    /// Single-track state.
    SingleTrack(SingleTrackState),
}

/// A car of either model.
#[allow(clippy::large_enum_variant)] // cars sit in a Vec and step in place; no box per car
#[derive(Debug, Clone)]
pub enum Car {
    /// The point-mass car.
    PointMass(PointMassCar),
    /// The dynamic single-track car.
    SingleTrack(SingleTrackCar),
}

impl Car {
    /// Advances the car by `dt` with `cmd` under the true map and the car's belief map.
    pub fn step(
        &mut self,
        track: &Track,
        truth: &GripMap,
        belief: Option<&GripMap>,
        cmd: Command,
        dt: f64,
    ) -> Result<()> {
        match (self, cmd) {
            (Car::PointMass(c), Command::Accel { ax, ay }) => {
                c.step(track, truth, belief, PointMassCommand { ax, ay }, dt)
            }
            (Car::PointMass(c), Command::Idle) => c.step(
                track,
                truth,
                belief,
                PointMassCommand { ax: 0.0, ay: 0.0 },
                dt,
            ),
            (
                Car::SingleTrack(c),
                Command::Actuator {
                    steer,
                    throttle,
                    brake,
                },
            ) => c.step(
                track,
                truth,
                belief,
                SingleTrackCommand {
                    steer,
                    throttle,
                    brake,
                },
                dt,
            ),
            (Car::SingleTrack(c), Command::Idle) => c.step(
                track,
                truth,
                belief,
                SingleTrackCommand {
                    steer: 0.0,
                    throttle: 0.0,
                    brake: 0.0,
                },
                dt,
            ),
            (Car::PointMass(_), other) => Err(Error::invalid(format!(
                "the point-mass car takes Accel commands, got {other:?}"
            ))),
            (Car::SingleTrack(_), other) => Err(Error::invalid(format!(
                "the single-track car takes Actuator commands, got {other:?}"
            ))),
        }
    }

    /// The signals after the last step.
    pub fn signals(&self) -> &CarSignals {
        match self {
            Car::PointMass(c) => c.signals(),
            Car::SingleTrack(c) => c.signals(),
        }
    }

    /// The full state (for snapshots).
    pub fn state(&self) -> CarState {
        match self {
            Car::PointMass(c) => CarState::PointMass(*c.state()),
            Car::SingleTrack(c) => CarState::SingleTrack(*c.state()),
        }
    }

    /// Restores a state of the same model.
    pub fn set_state(&mut self, st: CarState) -> Result<()> {
        match (self, st) {
            (Car::PointMass(c), CarState::PointMass(s)) => {
                c.set_state(s);
                Ok(())
            }
            (Car::SingleTrack(c), CarState::SingleTrack(s)) => {
                c.set_state(s);
                Ok(())
            }
            _ => Err(Error::invalid("car state of the other model")),
        }
    }

    /// Pose and velocity in Frenet terms.
    pub fn pose(&self) -> Pose {
        match self {
            Car::PointMass(c) => {
                let s = c.state();
                // β = velocity heading − body heading.
                Pose {
                    s: s.s,
                    n: s.n,
                    heading: s.chi - s.beta,
                    v_t: s.v * s.chi.cos(),
                    v_n: s.v * s.chi.sin(),
                    yaw_rate: c.signals().yaw_rate,
                }
            }
            Car::SingleTrack(c) => {
                let s = c.state();
                let (sc, cc) = s.chi.sin_cos();
                Pose {
                    s: s.s,
                    n: s.n,
                    heading: s.chi,
                    v_t: s.vx * cc - s.vy * sc,
                    v_n: s.vx * sc + s.vy * cc,
                    yaw_rate: s.r,
                }
            }
        }
    }

    /// Moves the car to `(s, n)` and sets its road-plane velocity to `(v_t, v_n)` (collision
    /// response, resets); the heading and the other states are kept.
    pub fn set_motion(&mut self, s: f64, n: f64, v_t: f64, v_n: f64) {
        match self {
            Car::PointMass(c) => {
                let mut st = *c.state();
                let body = st.chi - st.beta;
                st.s = s;
                st.n = n;
                st.v = (v_t * v_t + v_n * v_n).sqrt();
                if st.v > 1e-9 {
                    st.chi = v_n.atan2(v_t);
                    st.beta = st.chi - body;
                }
                c.set_state(st);
            }
            Car::SingleTrack(c) => {
                let mut st = *c.state();
                let (sc, cc) = st.chi.sin_cos();
                st.s = s;
                st.n = n;
                st.vx = v_t * cc + v_n * sc;
                st.vy = -v_t * sc + v_n * cc;
                c.set_state(st);
            }
        }
    }

    /// Footprint length and width [m].
    pub fn footprint(&self) -> (f64, f64) {
        let c = match self {
            Car::PointMass(c) => &c.params().chassis,
            Car::SingleTrack(c) => &c.params().chassis,
        };
        (c.total_length, c.total_width)
    }

    /// Mass [kg].
    pub fn mass(&self) -> f64 {
        match self {
            Car::PointMass(c) => c.params().chassis.m,
            Car::SingleTrack(c) => c.params().chassis.m,
        }
    }

    /// True once the car has spun.
    pub fn spun(&self) -> bool {
        self.signals().spun
    }
}
