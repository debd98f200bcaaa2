//! Vehicle models on the 3D ribbon: parameters ([`params`]), the Pacejka tyre ([`tire`]), the
//! point-mass car ([`point_mass`]) and the dynamic single-track car ([`single_track`]). Both cars
//! step in Frenet coordinates under the ground-truth GripMap and report the same
//! [`CarSignals`].

pub mod params;
pub mod point_mass;
pub mod single_track;
pub mod tire;

pub use params::{G, VehicleParams};

/// What every car reports after each step (the same fields for both models).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CarSignals {
    /// Arc length along the reference line [m], in `[0, length)`.
    pub s: f64,
    /// Lateral offset, positive left [m].
    pub n: f64,
    /// Heading relative to the track tangent [rad]: of the velocity (point mass) or of the body
    /// (single track; the velocity heading is `chi + beta`).
    pub chi: f64,
    /// Speed in the road plane [m/s].
    pub speed: f64,
    /// Realised kinematic acceleration along the velocity [m/s²].
    pub ax: f64,
    /// Realised kinematic acceleration normal to the velocity, positive left [m/s²].
    pub ay: f64,
    /// Apparent (tyre) acceleration along the velocity, ã_x [m/s²].
    pub ax_tilde: f64,
    /// Apparent (tyre) acceleration normal to the velocity, ã_y [m/s²].
    pub ay_tilde: f64,
    /// Apparent normal acceleration g̃ [m/s²].
    pub g_tilde: f64,
    /// Body side-slip angle β [rad] (velocity heading minus body heading).
    pub beta: f64,
    /// Yaw rate about the road normal [rad/s].
    pub yaw_rate: f64,
    /// Ground-truth θ under the car (mean over the contact points).
    pub theta_true: f64,
    /// θ under the car in the car's belief map (equal to `theta_true` without a belief map).
    pub theta_belief: f64,
    /// Tyre utilisation against the true θ-scaled g-g-g-v limits (1.0 on the limit).
    pub utilisation_true: f64,
    /// The utilisation the car's belief map predicts for the same accelerations.
    pub utilisation_belief: f64,
    /// The car is sliding (past the grip limit).
    pub sliding: bool,
    /// The car has spun (lost control); terminal for most uses.
    pub spun: bool,
}
