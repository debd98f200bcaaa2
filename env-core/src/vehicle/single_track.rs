//! The dynamic single-track car with Pacejka tyres (Pacejka 2012; the AV21 parameters of the
//! reference; practice of TUM's Open-Car-Dynamics and the CommonRoad models — see ARCHITECTURE.md,
//! References).
//!
//! A 3-DOF planar chassis (v_x, v_y, r) riding on the 3D ribbon in Frenet coordinates
//! (s, n, χ), with front and rear axle wheel speeds (RWD, spool), a first-order steering
//! actuator with rate limit and optional delay, quasi-static longitudinal and lateral load
//! transfer driven by filtered apparent accelerations, aerodynamic drag and downforce at the
//! axles, the gravity components and the apparent normal load of banking, pitch and crests,
//! and the θ-scaled Magic-Formula tyre of [`super::tire`] evaluated with the ground-truth θ at
//! each contact patch. Integration is classic fixed-step RK4 with `substeps` sub-steps per
//! control step; below walking pace the derivatives blend into a kinematic model (in the style
//! of the CommonRoad models) so that standing starts work and a stopped car stays exactly at rest.
//!
//! Loss of control: a SLIDE flag (an axle past its peak slip, or large
//! side-slip) and a latched SPUN flag (side-slip, side-slip divergence, yaw-rate divergence
//! or reversing).

use std::sync::Arc;

use super::CarSignals;
use super::params::{G, VehicleParams};
use super::tire::{TireForces, TireState};
use crate::error::{Error, Result};
use crate::gripmap::GripMap;
use crate::track::Track;

/// Number of past control steps kept for the steering delay.
pub const STEER_HISTORY: usize = 32;

/// Tyre order used by every per-tyre array: front-left, front-right, rear-left, rear-right.
pub const TIRE_NAMES: [&str; 4] = ["fl", "fr", "rl", "rr"];

/// How many RK4 sub-steps a control step takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Substepping {
    /// Always [`SingleTrackConfig::substeps`] sub-steps (the recommended RK4 step: 20 at 10 ms).
    Fixed,
    /// A deterministic, state-dependent count chosen at the start of each control step from a
    /// conservative stability estimate λ of the stiffest mode (the wheel-speed mode):
    /// `n = clamp(ceil(dt·λ / stability_factor), ceil(dt / max_substep), ceil(dt / min_substep))`,
    /// and the finest count below `adaptive_speed` (standing starts, stopping, the kinematic
    /// blend).
    #[default]
    Adaptive,
}

/// Model options, numerical settings and the loss-of-control thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct SingleTrackConfig {
    /// Fixed or adaptive sub-step count (default adaptive).
    pub substepping: Substepping,
    /// RK4 sub-steps per control step in [`Substepping::Fixed`] mode (20 at a 10 ms step =
    /// 0.5 ms, the recommended RK4 step); unused in adaptive mode.
    pub substeps: usize,
    /// Adaptive mode: target |λ·h| of the stiffest mode, well inside RK4's real-axis stability
    /// limit 2.785.
    pub stability_factor: f64,
    /// Adaptive mode: the smallest sub-step [s] (the recommended RK4 step 0.5 ms).
    pub min_substep: f64,
    /// Adaptive mode: the largest sub-step [s] (accuracy of the slow chassis modes).
    pub max_substep: f64,
    /// Adaptive mode: below this speed (or wheel rolling speed) [m/s] the finest sub-step
    /// `min_substep` is used.
    pub adaptive_speed: f64,
    /// `true`: the tyre velocities and yaw moments use the track width (planar double track);
    /// `false`: pure single-track kinematics (left/right tyres share slips, not loads).
    pub track_width_kinematics: bool,
    /// `true`: front and rear wheel-speed states; `false`: quasi-steady longitudinal slip
    /// solved per tyre for the requested force (the quasi-steady fallback).
    pub wheel_speed_dynamics: bool,
    /// Speed governor: throttle scaled by `clamp(v_max − v_x, 0, 1)`.
    pub governor: bool,
    /// Steering command dead time [s] (0 … `STEER_HISTORY` control steps).
    pub steer_delay: f64,
    /// Post-peak floor k_s of the tyre; `None` uses the tyre parameter `slide_floor`.
    pub slide_floor: Option<f64>,
    /// Drive-torque limit at the rear axle [N m]; `None`: only the power limit.
    pub drive_torque_max: Option<f64>,
    /// Low-speed floor of the theoretical-slip denominator v_σ [m/s].
    pub v_sigma: f64,
    /// ω_ε of the power limit P_max / max(ω_r, ω_ε) [rad/s].
    pub omega_eps: f64,
    /// Wheel-speed scale of the brake-torque sign function tanh(ω / ω_b) [rad/s].
    pub brake_omega_scale: f64,
    /// Time constant τ_LT of the filtered apparent accelerations of the load transfer [s].
    pub tau_load_transfer: f64,
    /// Centre speed v_s of the kinematic blend [m/s].
    pub blend_speed: f64,
    /// Width v_b of the kinematic blend [m/s].
    pub blend_width: f64,
    /// Relaxation time of the kinematic part [s].
    pub tau_kinematic: f64,
    /// Include ẇ (surface normal motion off the spine) in g̃.
    pub w_dot: bool,
    /// GripMap channel feeding LMUX; `None`: the channel called `"theta_x"`, else channel 0.
    pub theta_x_channel: Option<usize>,
    /// GripMap channel feeding LMUY; `None`: the channel called `"theta_y"`, else channel 0.
    pub theta_y_channel: Option<usize>,
    /// Debug and benchmark baseline: a constant θ instead of GripMap look-ups.
    pub theta_override: Option<f64>,
    /// Below this speed the spin and slide detectors are idle [m/s].
    pub detect_speed: f64,
    /// SLIDE: side-slip threshold [rad].
    pub slide_beta: f64,
    /// SLIDE: time both tyres of an axle must be past their peak slip [s].
    pub slide_time: f64,
    /// SPIN: side-slip threshold [rad].
    pub spin_beta: f64,
    /// SPIN divergence: side-slip above which β̇ is checked [rad].
    pub diverge_beta: f64,
    /// SPIN divergence: |β̇| threshold with the sign of β [rad/s].
    pub diverge_rate: f64,
    /// SPIN divergence: duration [s].
    pub diverge_time: f64,
    /// SPIN yaw divergence: |r| > factor·|a_y|/V + offset …
    pub yaw_factor: f64,
    /// … + this offset [rad/s] …
    pub yaw_offset: f64,
    /// … for this long [s].
    pub yaw_time: f64,
    /// SPIN when v_x falls below this (reversing) [m/s].
    pub reverse_speed: f64,
}

impl Default for SingleTrackConfig {
    fn default() -> Self {
        SingleTrackConfig {
            substepping: Substepping::Adaptive,
            substeps: 20,
            stability_factor: 2.0,
            min_substep: 0.5e-3,
            max_substep: 5e-3,
            adaptive_speed: 5.0,
            track_width_kinematics: false,
            wheel_speed_dynamics: true,
            governor: false,
            steer_delay: 0.0,
            slide_floor: None,
            drive_torque_max: Some(4960.0),
            v_sigma: 1.0,
            omega_eps: 1.0,
            brake_omega_scale: 0.5,
            tau_load_transfer: 0.05,
            blend_speed: 2.0,
            blend_width: 0.5,
            tau_kinematic: 0.02,
            w_dot: true,
            theta_x_channel: None,
            theta_y_channel: None,
            theta_override: None,
            detect_speed: 3.0,
            slide_beta: 0.10,
            slide_time: 0.1,
            spin_beta: 0.30,
            diverge_beta: 0.10,
            diverge_rate: 1.0,
            diverge_time: 0.1,
            yaw_factor: 1.5,
            yaw_offset: 0.2,
            yaw_time: 0.2,
            reverse_speed: -1.0,
        }
    }
}

impl SingleTrackConfig {
    /// Checks every value; the message names the field.
    pub fn validate(&self) -> Result<()> {
        if self.substeps == 0 || self.substeps > 10_000 {
            return Err(Error::invalid(format!(
                "single_track.substeps must lie in [1, 10000], got {}",
                self.substeps
            )));
        }
        let pos = [
            ("v_sigma", self.v_sigma),
            ("stability_factor", self.stability_factor),
            ("min_substep", self.min_substep),
            ("max_substep", self.max_substep),
            ("omega_eps", self.omega_eps),
            ("brake_omega_scale", self.brake_omega_scale),
            ("tau_load_transfer", self.tau_load_transfer),
            ("blend_width", self.blend_width),
            ("tau_kinematic", self.tau_kinematic),
            ("spin_beta", self.spin_beta),
            ("diverge_rate", self.diverge_rate),
            ("yaw_factor", self.yaw_factor),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(format!(
                    "single_track.{name} = {v} must be finite and > 0"
                )));
            }
        }
        let nonneg = [
            ("steer_delay", self.steer_delay),
            ("adaptive_speed", self.adaptive_speed),
            ("blend_speed", self.blend_speed),
            ("detect_speed", self.detect_speed),
            ("slide_beta", self.slide_beta),
            ("slide_time", self.slide_time),
            ("diverge_beta", self.diverge_beta),
            ("diverge_time", self.diverge_time),
            ("yaw_offset", self.yaw_offset),
            ("yaw_time", self.yaw_time),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(format!(
                    "single_track.{name} = {v} must be finite and ≥ 0"
                )));
            }
        }
        if self.stability_factor > 2.78 {
            return Err(Error::invalid(format!(
                "single_track.stability_factor = {} must be ≤ 2.78 (RK4 stability limit)",
                self.stability_factor
            )));
        }
        if self.min_substep > self.max_substep {
            return Err(Error::invalid(format!(
                "single_track.min_substep = {} must be ≤ max_substep = {}",
                self.min_substep, self.max_substep
            )));
        }
        if !self.reverse_speed.is_finite() || self.reverse_speed > 0.0 {
            return Err(Error::invalid(format!(
                "single_track.reverse_speed = {} must be finite and ≤ 0",
                self.reverse_speed
            )));
        }
        if let Some(k) = self.slide_floor
            && !(k.is_finite() && (0.0..=1.0).contains(&k))
        {
            return Err(Error::invalid(format!(
                "single_track.slide_floor = {k} must lie in [0, 1]"
            )));
        }
        if let Some(t) = self.drive_torque_max
            && !(t.is_finite() && t > 0.0)
        {
            return Err(Error::invalid(format!(
                "single_track.drive_torque_max = {t} must be finite and > 0"
            )));
        }
        if let Some(t) = self.theta_override
            && !(t.is_finite() && (0.0..=3.0).contains(&t))
        {
            return Err(Error::invalid(format!(
                "single_track.theta_override = {t} must lie in [0, 3]"
            )));
        }
        Ok(())
    }
}

/// The full state of the car, including actuator, filter and detector states (plain data:
/// copy it to snapshot and restore a car).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleTrackState {
    /// Arc length [m], in `[0, length)`.
    pub s: f64,
    /// Lateral offset, positive left [m].
    pub n: f64,
    /// Body heading relative to the track tangent [rad].
    pub chi: f64,
    /// Body longitudinal velocity [m/s].
    pub vx: f64,
    /// Body lateral velocity, positive left [m/s].
    pub vy: f64,
    /// Yaw rate about the road normal [rad/s].
    pub r: f64,
    /// Front axle wheel speed [rad/s] (≥ 0).
    pub omega_f: f64,
    /// Rear axle wheel speed [rad/s] (≥ 0).
    pub omega_r: f64,
    /// Road-wheel steering angle δ [rad].
    pub delta: f64,
    /// Filtered apparent longitudinal acceleration a_x^f (load transfer) [m/s²].
    pub ax_f: f64,
    /// Filtered apparent lateral acceleration a_y^f (load transfer) [m/s²].
    pub ay_f: f64,
    /// Simulated time [s].
    pub t: f64,
    /// Side-slip at the end of the previous step [rad] (for β̇).
    pub beta_prev: f64,
    /// Time an axle has been past its peak slip [s].
    pub slide_timer: f64,
    /// Time the side-slip has been diverging [s].
    pub diverge_timer: f64,
    /// Time the yaw rate has exceeded the path rate [s].
    pub yaw_timer: f64,
    /// The car is sliding.
    pub sliding: bool,
    /// The car has spun (latched).
    pub spun: bool,
    /// Steering commands of the last control steps, newest first (for `steer_delay`).
    pub steer_hist: [f64; STEER_HISTORY],
    /// Durations of those control steps [s].
    pub steer_hist_dt: [f64; STEER_HISTORY],
}

impl SingleTrackState {
    /// A car at `(s, n)` aligned with the track, rolling straight at `v` m/s (wheels rolling
    /// without slip, steering centred, filters at rest).
    pub fn rolling(s: f64, n: f64, v: f64, r_e: f64) -> Self {
        SingleTrackState {
            s,
            n,
            chi: 0.0,
            vx: v,
            vy: 0.0,
            r: 0.0,
            omega_f: v.max(0.0) / r_e,
            omega_r: v.max(0.0) / r_e,
            delta: 0.0,
            ax_f: 0.0,
            ay_f: 0.0,
            t: 0.0,
            beta_prev: 0.0,
            slide_timer: 0.0,
            diverge_timer: 0.0,
            yaw_timer: 0.0,
            sliding: false,
            spun: false,
            steer_hist: [0.0; STEER_HISTORY],
            steer_hist_dt: [0.0; STEER_HISTORY],
        }
    }

    fn check(&self) -> Result<()> {
        let v = [
            ("s", self.s),
            ("n", self.n),
            ("chi", self.chi),
            ("vx", self.vx),
            ("vy", self.vy),
            ("r", self.r),
            ("omega_f", self.omega_f),
            ("omega_r", self.omega_r),
            ("delta", self.delta),
            ("ax_f", self.ax_f),
            ("ay_f", self.ay_f),
            ("t", self.t),
            ("beta_prev", self.beta_prev),
        ];
        for (name, x) in v {
            if !x.is_finite() {
                return Err(Error::invalid(format!(
                    "single_track state.{name} = {x} is not finite"
                )));
            }
        }
        if self.omega_f < 0.0 || self.omega_r < 0.0 {
            return Err(Error::invalid(format!(
                "single_track state: wheel speeds must be ≥ 0, got omega_f = {}, omega_r = {}",
                self.omega_f, self.omega_r
            )));
        }
        Ok(())
    }

    fn to_x(self) -> X {
        [
            self.s,
            self.n,
            self.chi,
            self.vx,
            self.vy,
            self.r,
            self.omega_f,
            self.omega_r,
            self.delta,
            self.ax_f,
            self.ay_f,
        ]
    }

    fn set_x(&mut self, x: &X) {
        self.s = x[S];
        self.n = x[N];
        self.chi = x[CHI];
        self.vx = x[VX];
        self.vy = x[VY];
        self.r = x[R];
        self.omega_f = x[WF];
        self.omega_r = x[WR];
        self.delta = x[DEL];
        self.ax_f = x[AXF];
        self.ay_f = x[AYF];
    }
}

/// Driver inputs, held over one control step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SingleTrackCommand {
    /// Steering command δ_cmd [rad], clamped to ±δ_max.
    pub steer: f64,
    /// Throttle in `[0, 1]` (clamped).
    pub throttle: f64,
    /// Brake in `[0, 1]` (clamped).
    pub brake: f64,
}

impl SingleTrackCommand {
    /// Steering plus one signed pedal value in `[-1, 1]`: ≥ 0 throttle, < 0 brake.
    pub fn signed(steer: f64, drive: f64) -> Self {
        // NaN propagates into both pedals (and is then rejected by `step`).
        let (throttle, brake) = if drive >= 0.0 {
            (drive, 0.0)
        } else if drive < 0.0 {
            (0.0, -drive)
        } else {
            (drive, drive)
        };
        SingleTrackCommand {
            steer,
            throttle,
            brake,
        }
    }

    fn check(&self) -> Result<()> {
        for (name, v) in [
            ("steer", self.steer),
            ("throttle", self.throttle),
            ("brake", self.brake),
        ] {
            if !v.is_finite() {
                return Err(Error::invalid(format!(
                    "single_track command.{name} = {v} is not finite"
                )));
            }
        }
        Ok(())
    }
}

/// Per-tyre diagnostics of the last evaluation (order [`TIRE_NAMES`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TireDiagnostics {
    /// Normal loads N_i [N] (before the tyre's clamp to `[0, n_max]`).
    pub load: [f64; 4],
    /// Wheel-frame forces [N].
    pub force: [TireForces; 4],
    /// Theoretical longitudinal slip σ_x.
    pub sigma_x: [f64; 4],
    /// Theoretical lateral slip σ_y.
    pub sigma_y: [f64; 4],
    /// True θ feeding LMUX at the contact patch.
    pub theta_x: [f64; 4],
    /// True θ feeding LMUY at the contact patch.
    pub theta_y: [f64; 4],
    /// Contact-patch arc length s_i [m] (not wrapped).
    pub s: [f64; 4],
    /// Contact-patch lateral offset n_i [m].
    pub n: [f64; 4],
    /// Friction-ellipse utilisation (true θ).
    pub force_utilisation: [f64; 4],
    /// Slip utilisation σ/σ*(ψ): above 1 past the peak.
    pub slip_utilisation: [f64; 4],
}

// ---------------------------------------------------------------------------------------------
// Internals

const NX: usize = 11;
type X = [f64; NX];
const S: usize = 0;
const N: usize = 1;
const CHI: usize = 2;
const VX: usize = 3;
const VY: usize = 4;
const R: usize = 5;
const WF: usize = 6;
const WR: usize = 7;
const DEL: usize = 8;
const AXF: usize = 9;
const AYF: usize = 10;

/// Chassis constants flattened for the hot path.
#[derive(Debug, Clone, Copy)]
struct K {
    m: f64,
    h: f64,
    a: f64,
    b: f64,
    l: f64,
    tw: f64,
    eps: f64,
    q_drag: f64,
    q_lf: f64,
    q_lr: f64,
    p_max: f64,
    iz: f64,
    re: f64,
    iw_axle: f64,
    tau_d: f64,
    drate: f64,
    dmax: f64,
    fb_max: f64,
    crr: f64,
    kbf: f64,
    vmax: f64,
    td_max: f64,
    floor: f64,
    /// Normalised peak arguments B·σ* of the pure-slip curves (independent of load and θ).
    u_star_x: f64,
    u_star_y: f64,
    /// Contact-patch positions.
    xi: [f64; 4],
    yi: [f64; 4],
}

/// Inputs of one derivative evaluation.
#[derive(Debug, Clone, Copy)]
struct In {
    delta_cmd: f64,
    throttle: f64,
    brake: f64,
    /// θ_x, θ_y per contact patch, sampled once per sub-step (the map is piecewise constant).
    theta: [[f64; 2]; 4],
}

/// Quantities of one derivative evaluation besides the derivative.
#[derive(Debug, Clone, Copy, Default)]
struct Out {
    tires: TireDiagnostics,
    states: [Option<TireState>; 4],
    /// Wheel-frame contact-patch velocities (u_i, w_i) [m/s].
    u: [f64; 4],
    w: [f64; 4],
    /// Weight of the dynamic model in the low-speed blend (CommonRoad style).
    blend: f64,
    /// Body-frame apparent accelerations (blended) [m/s²].
    ax_t: f64,
    ay_t: f64,
    g_t: f64,
    gx: f64,
    gy: f64,
}

#[inline]
fn axpy(x: &X, h: f64, k: &X) -> X {
    let mut o = *x;
    for i in 0..NX {
        o[i] += h * k[i];
    }
    o
}

/// The dynamic single-track car (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct SingleTrackCar {
    params: Arc<VehicleParams>,
    gg: Option<Arc<crate::gg::GgLookup>>,
    cfg: SingleTrackConfig,
    k: K,
    state: SingleTrackState,
    signals: CarSignals,
    tires: TireDiagnostics,
    last_cmd: SingleTrackCommand,
    last_substeps: usize,
}

impl SingleTrackCar {
    /// A car with `params`, optional g-g-g-v limits for the utilisation signal, options `cfg`
    /// and initial state `start` (validated: finite, wheel speeds ≥ 0). The steering history
    /// of `start` is overwritten with its δ. Signals are zero until the first
    /// [`SingleTrackCar::step`] or [`SingleTrackCar::refresh`].
    pub fn new(
        params: Arc<VehicleParams>,
        gg: Option<Arc<crate::gg::GgLookup>>,
        cfg: SingleTrackConfig,
        start: SingleTrackState,
    ) -> Result<Self> {
        cfg.validate()?;
        params.validate().map_err(Error::invalid)?;
        start.check()?;
        let c = &params.chassis;
        let t = &params.tire;
        let q = 0.5 * c.rho_air;
        let ref_state = t.state(t.n0, 1.0, 1.0);
        let u_star = |ax: &super::tire::Axis| {
            let p = ax.peak_slip();
            if p.is_finite() {
                p * ax.b
            } else {
                f64::INFINITY
            }
        };
        let l = c.a + c.b;
        let k = K {
            m: c.m,
            h: c.h,
            a: c.a,
            b: c.b,
            l,
            tw: c.track_width,
            eps: c.epsilon,
            q_drag: q * c.c_d_a,
            q_lf: q * c.c_lf_a,
            q_lr: q * c.c_lr_a,
            p_max: c.p_max,
            iz: c.i_z,
            re: c.r_e,
            iw_axle: 2.0 * c.i_w,
            tau_d: c.tau_delta,
            drate: c.delta_rate_max,
            dmax: c.delta_max,
            fb_max: c.f_b_max,
            crr: c.c_rr,
            kbf: c.gamma / (1.0 + c.gamma),
            vmax: c.v_max,
            td_max: cfg.drive_torque_max.unwrap_or(f64::INFINITY),
            floor: cfg.slide_floor.unwrap_or(t.slide_floor),
            u_star_x: u_star(&ref_state.x),
            u_star_y: u_star(&ref_state.y),
            xi: [c.a, c.a, -c.b, -c.b],
            yi: [
                0.5 * c.track_width,
                -0.5 * c.track_width,
                0.5 * c.track_width,
                -0.5 * c.track_width,
            ],
        };
        let mut state = start;
        state.steer_hist = [start.delta; STEER_HISTORY];
        state.steer_hist_dt = [f64::INFINITY; STEER_HISTORY];
        state.steer_hist_dt[1..].fill(0.0);
        Ok(SingleTrackCar {
            params,
            gg,
            cfg,
            k,
            state,
            signals: CarSignals::default(),
            tires: TireDiagnostics::default(),
            last_cmd: SingleTrackCommand {
                steer: start.delta,
                ..Default::default()
            },
            last_substeps: 0,
        })
    }

    /// The current state.
    pub fn state(&self) -> &SingleTrackState {
        &self.state
    }

    /// Replaces the state (signals keep their old values until the next step or refresh).
    pub fn set_state(&mut self, s: SingleTrackState) {
        self.state = s;
    }

    /// Signals of the last step (or refresh).
    pub fn signals(&self) -> &CarSignals {
        &self.signals
    }

    /// Per-tyre diagnostics of the last step (or refresh).
    pub fn tires(&self) -> &TireDiagnostics {
        &self.tires
    }

    /// The vehicle parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The options.
    pub fn config(&self) -> &SingleTrackConfig {
        &self.cfg
    }

    /// RK4 sub-steps taken by the last successful [`SingleTrackCar::step`] (0 before the
    /// first step).
    pub fn last_substeps(&self) -> usize {
        self.last_substeps
    }

    fn channels(&self, truth: &GripMap) -> Result<(usize, usize)> {
        let pick = |c: Option<usize>, name: &str| -> Result<usize> {
            match c {
                Some(c) if c < truth.n_channels() => Ok(c),
                Some(c) => Err(Error::invalid(format!(
                    "single_track: theta channel {c} out of range (the GripMap has {} channels)",
                    truth.n_channels()
                ))),
                None => Ok(truth.channel_index(name).unwrap_or(0)),
            }
        };
        Ok((
            pick(self.cfg.theta_x_channel, "theta_x")?,
            pick(self.cfg.theta_y_channel, "theta_y")?,
        ))
    }

    /// Advances the car by `dt` seconds with `cmd` held (RK4 with a fixed or adaptive number of
    /// sub-steps, see [`Substepping`]) on `track` under the ground-truth `truth` map; `belief`
    /// (if any) only feeds the belief signals. θ is sampled at the contact patches at the start
    /// of every sub-step. A non-finite command or `dt ≤ 0` (or non-finite) is rejected and
    /// leaves the state unchanged. Allocation-free and deterministic (the sub-step count
    /// depends only on the state, the command and `dt`).
    pub fn step(
        &mut self,
        track: &Track,
        truth: &GripMap,
        belief: Option<&GripMap>,
        cmd: SingleTrackCommand,
        dt: f64,
    ) -> Result<()> {
        cmd.check()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::invalid(format!(
                "single_track step: dt = {dt} must be finite and > 0"
            )));
        }
        let (chx, chy) = self.channels(truth)?;
        let k = self.k;
        let steer = cmd.steer.clamp(-k.dmax, k.dmax);
        let mut inp = In {
            delta_cmd: steer,
            throttle: cmd.throttle.clamp(0.0, 1.0),
            brake: cmd.brake.clamp(0.0, 1.0),
            theta: [[1.0; 2]; 4],
        };
        let mut st = self.state;
        // Steering history: the current command becomes the newest entry.
        st.steer_hist.copy_within(0..STEER_HISTORY - 1, 1);
        st.steer_hist_dt.copy_within(0..STEER_HISTORY - 1, 1);
        st.steer_hist[0] = steer;
        st.steer_hist_dt[0] = dt;
        let mut x = st.to_x();
        let mut out = Out::default();
        // The first sub-step's θ, delayed command and k1 do not depend on the step size: they
        // also feed the stability estimate of the adaptive mode.
        if self.cfg.steer_delay > 0.0 {
            inp.delta_cmd = delayed(&st, 0.0, self.cfg.steer_delay);
        }
        inp.theta = self.contact_theta(track, truth, &x, chx, chy);
        let mut k1 = self.deriv(track, &x, &inp, &mut out);
        let n_sub = match self.cfg.substepping {
            Substepping::Fixed => self.cfg.substeps,
            Substepping::Adaptive => self.adaptive_substeps(&x, &out, dt),
        };
        let h = dt / n_sub as f64;
        for i in 0..n_sub {
            if i > 0 {
                if self.cfg.steer_delay > 0.0 {
                    inp.delta_cmd = delayed(&st, i as f64 * h, self.cfg.steer_delay);
                }
                inp.theta = self.contact_theta(track, truth, &x, chx, chy);
                k1 = self.deriv(track, &x, &inp, &mut out);
            }
            let k2 = self.deriv(track, &axpy(&x, 0.5 * h, &k1), &inp, &mut out);
            let k3 = self.deriv(track, &axpy(&x, 0.5 * h, &k2), &inp, &mut out);
            let k4 = self.deriv(track, &axpy(&x, h, &k3), &inp, &mut out);
            for j in 0..NX {
                x[j] += h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
            }
            x[S] = track.wrap_s(x[S]);
            x[WF] = x[WF].max(0.0);
            x[WR] = x[WR].max(0.0);
            x[DEL] = x[DEL].clamp(-k.dmax, k.dmax);
            if !self.cfg.wheel_speed_dynamics {
                x[WF] = x[VX].max(0.0) / k.re;
                x[WR] = x[WF];
            }
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "single_track step: the state became non-finite; state left unchanged",
            ));
        }
        st.set_x(&x);
        st.t += dt;
        self.last_substeps = n_sub;
        self.last_cmd = SingleTrackCommand {
            steer,
            throttle: inp.throttle,
            brake: inp.brake,
        };
        let dx = self.deriv(track, &x, &inp, &mut out);
        self.finish(&mut st, &dx, &out, belief, chx, chy, Some(dt));
        self.state = st;
        Ok(())
    }

    /// The adaptive sub-step count for a control step of `dt` from state `x`, whose
    /// derivative evaluation filled `out` (loads, tyre coefficients, slip velocities, blend).
    ///
    /// Stability estimate of the RK4 step, deliberately conservative: per axle the wheel-speed mode
    /// λ_w = R_e² Σ_i K_x,i |∂σ_i/∂V_r| / I_w,axle with the initial slip stiffness K_x (an upper
    /// bound of ∂F_x/∂σ_x for option A with E_x ≤ 1) and |∂σ/∂V_r| ≤ max(|u| + |w|, V_ref) /
    /// V_ref², V_ref = max(min(V_r, |u|), v_σ), plus the coupled v_x rate ΣK_x/(m V_ref); the
    /// lateral/yaw rate ΣK_y/(m V) + (l_f² K_y,f + l_r² K_y,r)/(I_z V); both weighted by the
    /// dynamic share of the low-speed blend; the kinematic, load-transfer and steering
    /// relaxation rates. λ is the largest of these (separate modes), evaluated at the start of
    /// the control step; `stability_factor` ≤ 2 leaves a margin for its change within the step
    /// and for complex eigenvalues (RK4 is stable for |z| ≤ 2 everywhere in the left half-plane).
    fn adaptive_substeps(&self, x: &X, out: &Out, dt: f64) -> usize {
        let cfg = &self.cfg;
        let k = &self.k;
        let n_max = (dt / cfg.min_substep).ceil().clamp(1.0, 100_000.0) as usize;
        let n_min = ((dt / cfg.max_substep).ceil().max(1.0) as usize).min(n_max);
        let v = x[VX].hypot(x[VY]);
        let vr = [k.re * x[WF].max(0.0), k.re * x[WR].max(0.0)];
        // Low speed (and, with wheel states, a locked or slow wheel): the finest step.
        let slow_wheel = cfg.wheel_speed_dynamics && vr[0].min(vr[1]) < cfg.adaptive_speed;
        if v < cfg.adaptive_speed || slow_wheel {
            return n_max;
        }
        let v_sig = cfg.v_sigma;
        let mut lam_w: f64 = 0.0;
        let (mut kx_sum, mut ky_f, mut ky_r) = (0.0, 0.0, 0.0);
        for (axle, &vr_axle) in vr.iter().enumerate() {
            let mut lam = 0.0;
            for i in 2 * axle..2 * axle + 2 {
                let Some(ts) = &out.states[i] else { continue };
                if ts.fz <= super::tire::LIFTED_LOAD_N {
                    continue;
                }
                let (u, w) = (out.u[i].abs(), out.w[i].abs());
                let v_ref = vr_axle.min(u).max(v_sig);
                lam += ts.x.k * (u + w).max(v_ref) / (v_ref * v_ref);
                kx_sum += ts.x.k / v_ref;
                if axle == 0 {
                    ky_f += ts.y.k;
                } else {
                    ky_r += ts.y.k;
                }
            }
            if cfg.wheel_speed_dynamics {
                lam_w = lam_w.max(k.re * k.re * lam / k.iw_axle);
            }
        }
        let v_c = v.max(v_sig);
        // The wheel mode couples with v_x (fast eigenvalue ≈ λ_w + ΣK_x/(m V_ref)); lateral,
        // yaw and the relaxation states are separate modes: the largest of them counts.
        let lam_long = lam_w + kx_sum / k.m;
        let lam_lat =
            (ky_f + ky_r) / (k.m * v_c) + (k.a * k.a * ky_f + k.b * k.b * ky_r) / (k.iz * v_c);
        let wgt = out.blend;
        let lam = (wgt * lam_long.max(lam_lat))
            .max((1.0 - wgt) / cfg.tau_kinematic)
            .max(1.0 / cfg.tau_load_transfer)
            .max(1.0 / k.tau_d);
        let n = (dt * lam / cfg.stability_factor).ceil();
        if n.is_finite() {
            (n.max(1.0) as usize).clamp(n_min, n_max)
        } else {
            n_max
        }
    }

    /// Recomputes signals and tyre diagnostics at the current state (e.g. after
    /// [`SingleTrackCar::set_state`]) with the last command, without advancing time or the
    /// detectors.
    pub fn refresh(
        &mut self,
        track: &Track,
        truth: &GripMap,
        belief: Option<&GripMap>,
    ) -> Result<()> {
        let (chx, chy) = self.channels(truth)?;
        let mut st = self.state;
        let x = st.to_x();
        let inp = In {
            delta_cmd: self.last_cmd.steer,
            throttle: self.last_cmd.throttle,
            brake: self.last_cmd.brake,
            theta: self.contact_theta(track, truth, &x, chx, chy),
        };
        let mut out = Out::default();
        let dx = self.deriv(track, &x, &inp, &mut out);
        self.finish(&mut st, &dx, &out, belief, chx, chy, None);
        self.state = st;
        Ok(())
    }

    /// Signals, per-tyre utilisation and the loss-of-control detector at the end of a step.
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &mut self,
        st: &mut SingleTrackState,
        dx: &X,
        out: &Out,
        belief: Option<&GripMap>,
        chx: usize,
        chy: usize,
        dt: Option<f64>,
    ) {
        let k = self.k;
        let mut tires = out.tires;
        let mut util_true: f64 = 0.0;
        let mut util_belief: f64 = 0.0;
        let mut th_b = 0.0;
        for i in 0..4 {
            let (sx, sy) = (tires.sigma_x[i], tires.sigma_y[i]);
            if let Some(ts) = out.states[i] {
                tires.force_utilisation[i] = ts.force_utilisation(tires.force[i]);
                let ex = sx * ts.x.b / k.u_star_x;
                let ey = sy * ts.y.b / k.u_star_y;
                tires.slip_utilisation[i] = (ex * ex + ey * ey).sqrt();
            }
            util_true = util_true.max(tires.force_utilisation[i]);
            let (bx, by) = match belief {
                Some(b) => {
                    let bx = b.lookup_channel(chx.min(b.n_channels() - 1), tires.s[i], tires.n[i]);
                    let by = if chy == chx {
                        bx
                    } else {
                        b.lookup_channel(chy.min(b.n_channels() - 1), tires.s[i], tires.n[i])
                    };
                    (bx, by)
                }
                None => (tires.theta_x[i], tires.theta_y[i]),
            };
            th_b += 0.5 * (bx + by);
            if belief.is_some() {
                let ts = self.params.tire.state(tires.load[i], bx, by);
                util_belief = util_belief.max(ts.force_utilisation(tires.force[i]));
            }
        }
        if belief.is_none() {
            util_belief = util_true;
        }
        let th_t = 0.25
            * (0..4)
                .map(|i| 0.5 * (tires.theta_x[i] + tires.theta_y[i]))
                .sum::<f64>();
        let th_b = 0.25 * th_b;

        let (vx, vy, r) = (st.vx, st.vy, st.r);
        let v = vx.hypot(vy);
        let beta = if v > 0.5 { vy.atan2(vx) } else { 0.0 };
        let (sb, cb) = beta.sin_cos();
        // Kinematic (body) acceleration of the CoG in the road plane.
        let abx = dx[VX] - r * vy;
        let aby = dx[VY] + r * vx;
        let (atx, aty) = (out.ax_t, out.ay_t);
        let ax_v = abx * cb + aby * sb;
        let ay_v = -abx * sb + aby * cb;
        let axt_v = atx * cb + aty * sb;
        let ayt_v = -atx * sb + aty * cb;
        if let Some(lk) = &self.gg {
            util_true = crate::gg::utilisation_polar(lk, v, out.g_t, th_t, axt_v, ayt_v);
            util_belief = crate::gg::utilisation_polar(lk, v, out.g_t, th_b, axt_v, ayt_v);
        }

        // Loss-of-control detector (side slip, its divergence, yaw-rate divergence), once per
        // control step.
        if let Some(dt) = dt {
            let c = &self.cfg;
            let beta_dot = (beta - st.beta_prev) / dt;
            let active = v > c.detect_speed;
            let su = &tires.slip_utilisation;
            let axle = (su[0] > 1.0 && su[1] > 1.0) || (su[2] > 1.0 && su[3] > 1.0);
            st.slide_timer = if active && axle {
                st.slide_timer + dt
            } else {
                0.0
            };
            let diverging = active
                && beta.abs() > c.diverge_beta
                && beta * beta_dot > 0.0
                && beta_dot.abs() > c.diverge_rate;
            st.diverge_timer = if diverging {
                st.diverge_timer + dt
            } else {
                0.0
            };
            let yaw_bad = active && r.abs() > c.yaw_factor * ay_v.abs() / v + c.yaw_offset;
            st.yaw_timer = if yaw_bad { st.yaw_timer + dt } else { 0.0 };
            st.sliding = (st.slide_timer > c.slide_time) || (active && beta.abs() > c.slide_beta);
            let spin = (active && beta.abs() > c.spin_beta)
                || st.diverge_timer >= c.diverge_time - 1e-12
                || st.yaw_timer >= c.yaw_time - 1e-12
                || vx < c.reverse_speed;
            st.spun |= spin;
            if st.spun {
                st.sliding = true;
            }
            st.beta_prev = beta;
        }

        self.tires = tires;
        self.signals = CarSignals {
            s: st.s,
            n: st.n,
            chi: st.chi,
            speed: v,
            ax: ax_v,
            ay: ay_v,
            ax_tilde: axt_v,
            ay_tilde: ayt_v,
            g_tilde: out.g_t,
            beta,
            yaw_rate: r,
            theta_true: th_t,
            theta_belief: th_b,
            utilisation_true: util_true,
            utilisation_belief: util_belief,
            sliding: st.sliding,
            spun: st.spun,
        };
    }

    /// True θ_x, θ_y at the four contact patches (the GripMap θ scales LMUX / LMUY) of state `x`.
    #[inline]
    fn contact_theta(
        &self,
        track: &Track,
        truth: &GripMap,
        x: &X,
        chx: usize,
        chy: usize,
    ) -> [[f64; 2]; 4] {
        if let Some(t) = self.cfg.theta_override {
            return [[t; 2]; 4];
        }
        let k = &self.k;
        let (s, n) = (x[S], x[N]);
        let (sc, cc) = x[CHI].sin_cos();
        let denom = (1.0 - n * track.curvature(s)).max(0.05);
        let mut th = [[0.0; 2]; 4];
        for (i, t) in th.iter_mut().enumerate() {
            let (xi, yi) = (k.xi[i], k.yi[i]);
            let si = s + (xi * cc - yi * sc) / denom;
            let ni = n + xi * sc + yi * cc;
            let thx = if chx == 0 {
                truth.lookup(si, ni)
            } else {
                truth.lookup_channel(chx, si, ni)
            };
            let thy = if chy == chx {
                thx
            } else {
                truth.lookup_channel(chy, si, ni)
            };
            *t = [thx, thy];
        }
        th
    }

    /// The state derivative (3D-road kinematics and gravity, loads, tyres, equations of motion,
    /// wheel speeds, low-speed blend) and the evaluation's diagnostics.
    #[inline]
    fn deriv(&self, track: &Track, x: &X, inp: &In, out: &mut Out) -> X {
        let k = &self.k;
        let cfg = &self.cfg;
        let (s, n, chi, vx, vy, r) = (x[S], x[N], x[CHI], x[VX], x[VY], x[R]);
        let (wf, wr, del, axf, ayf) = (x[WF].max(0.0), x[WR].max(0.0), x[DEL], x[AXF], x[AYF]);
        let ts = track.sample(s);
        let (sc, cc) = chi.sin_cos();
        let (smu, cmu) = ts.mu.sin_cos();
        let (sphi, cphi) = ts.phi.sin_cos();
        let denom = (1.0 - n * ts.omega_z).max(0.05);
        let sdot = (vx * cc - vy * sc) / denom;
        let ndot = vx * sc + vy * cc;
        let chidot = r - ts.omega_z * sdot;
        let om_x = sdot * (ts.omega_x * cc + ts.omega_y * sc);
        let om_y = sdot * (-ts.omega_x * sc + ts.omega_y * cc);
        let gx = G * (smu * cc - cmu * sphi * sc);
        let gy = G * (-smu * sc - cmu * sphi * cc);
        let wdot = if cfg.w_dot {
            let sdd = ((axf + gx) * cc - (ayf + gy) * sc) / denom;
            ndot * ts.omega_x * sdot + n * ts.domega_x * sdot * sdot + n * ts.omega_x * sdd
        } else {
            0.0
        };
        let g_t = (G * cmu * cphi + wdot + om_x * vy - om_y * vx).max(0.0);

        // Aerodynamics.
        let vx2 = vx * vx;
        let f_d = k.q_drag * vx * vx.abs();
        let (f_lf, f_lr) = (k.q_lf * vx2, k.q_lr * vx2);

        // Loads (quasi-static pitch and roll transfer).
        let mg = k.m * g_t;
        let lon = k.m * axf * k.h / k.l;
        let nf = mg * k.b / k.l - lon + f_lf;
        let nr = mg * k.a / k.l + lon + f_lr;
        let dlf = k.eps * k.m * ayf * k.h / k.tw;
        let dlr = (1.0 - k.eps) * k.m * ayf * k.h / k.tw;
        let loads = [
            0.5 * nf - dlf,
            0.5 * nf + dlf,
            0.5 * nr - dlr,
            0.5 * nr + dlr,
        ];

        // Drive and brakes.
        let gov = if cfg.governor {
            (k.vmax - vx).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let ut = inp.throttle * gov;
        let fb = inp.brake * k.fb_max;

        let (sd, cd) = del.sin_cos();
        let tire = &self.params.tire;
        let mut fxv = [0.0; 4];
        let mut fyv = [0.0; 4];
        let mut fxw = [0.0; 4];
        let mut frr = [0.0; 4];
        let mut mu_x_n = [0.0; 4];
        let tdg = &mut out.tires;
        for i in 0..4 {
            let (xi, yi) = (k.xi[i], k.yi[i]);
            // Contact patch (its θ was sampled at the sub-step start).
            let si = s + (xi * cc - yi * sc) / denom;
            let ni = n + xi * sc + yi * cc;
            let [thx, thy] = inp.theta[i];
            let yk = if cfg.track_width_kinematics { yi } else { 0.0 };
            let vix = vx - r * yk;
            let viy = vy + r * xi;
            let front = i < 2;
            let (u, w) = if front {
                (vix * cd + viy * sd, -vix * sd + viy * cd)
            } else {
                (vix, viy)
            };
            let mut ts_i = tire.state(loads[i], thx, thy);
            ts_i.floor = k.floor;
            let (sx, sy) = if cfg.wheel_speed_dynamics {
                let vr = k.re * if front { wf } else { wr };
                let den = vr.max(cfg.v_sigma);
                ((vr - u) / den, -w / den)
            } else {
                let sy = -w / u.abs().max(cfg.v_sigma);
                let sgn = (u / cfg.brake_omega_scale).tanh();
                let req = if front {
                    -0.5 * k.kbf * fb * sgn
                } else {
                    let fd = ut * (k.td_max / k.re).min(k.p_max / vx.max(1.0));
                    0.5 * (fd - (1.0 - k.kbf) * fb * sgn)
                };
                (quasi_steady_sx(&ts_i, req, sy, u, cfg.v_sigma), sy)
            };
            let f = ts_i.forces(sx, sy);
            fxw[i] = f.fx;
            if front {
                fxv[i] = f.fx * cd - f.fy * sd;
                fyv[i] = f.fx * sd + f.fy * cd;
            } else {
                fxv[i] = f.fx;
                fyv[i] = f.fy;
            }
            if k.crr > 0.0 {
                frr[i] = k.crr * ts_i.fz * (u / cfg.brake_omega_scale).tanh();
            }
            mu_x_n[i] = ts_i.x.mu * ts_i.fz;
            tdg.load[i] = loads[i];
            tdg.force[i] = f;
            tdg.sigma_x[i] = sx;
            tdg.sigma_y[i] = sy;
            tdg.theta_x[i] = thx;
            tdg.theta_y[i] = thy;
            tdg.s[i] = si;
            tdg.n[i] = ni;
            out.states[i] = Some(ts_i);
            out.u[i] = u;
            out.w[i] = w;
        }
        // Axle sums first (exact left/right mirror symmetry).
        let xf = fxv[0] + fxv[1];
        let xr = fxv[2] + fxv[3];
        let yf = fyv[0] + fyv[1];
        let yr = fyv[2] + fyv[3];
        let rrf = frr[0] + frr[1];
        let rrr = frr[2] + frr[3];
        let big_x = xf + xr - (rrf + rrr);
        let big_y = yf + yr;
        let mut mz = k.a * yf - k.b * yr;
        if cfg.track_width_kinematics {
            let ht = 0.5 * k.tw;
            mz += ht * (fxv[1] - fxv[0]) + ht * (fxv[3] - fxv[2]);
        }

        // Dynamic derivatives (equations of motion, wheel speeds).
        let ax_dyn = (big_x - f_d) / k.m;
        let ay_dyn = big_y / k.m;
        let dvx_d = r * vy + ax_dyn + gx;
        let dvy_d = -r * vx + ay_dyn + gy;
        let dr_d = mz / k.iz;
        let td = ut * (k.p_max / wr.max(cfg.omega_eps)).min(k.td_max);
        let (mut dwf_d, mut dwr_d) = if cfg.wheel_speed_dynamics {
            let tbf = k.kbf * fb * k.re;
            let tbr = (1.0 - k.kbf) * fb * k.re;
            let bs = cfg.brake_omega_scale;
            (
                (-tbf * (wf / bs).tanh() - k.re * (fxw[0] + fxw[1] + rrf)) / k.iw_axle,
                (td - tbr * (wr / bs).tanh() - k.re * (fxw[2] + fxw[3] + rrr)) / k.iw_axle,
            )
        } else {
            (0.0, 0.0)
        };

        // Low-speed blend with the kinematic model.
        let v = vx.hypot(vy);
        let wgt = 0.5 * (1.0 + ((v - cfg.blend_speed) / cfg.blend_width).tanh());
        let (dvx, dvy, dr, ax_t, ay_t);
        if wgt < 1.0 {
            let tk = cfg.tau_kinematic;
            let tand = del.tan();
            let r_t = vx * tand / k.l;
            let vy_t = vx * k.b * tand / k.l;
            let f_drive = (td / k.re).min(mu_x_n[2] + mu_x_n[3]);
            let f_brake = (fb * (vx / cfg.brake_omega_scale).tanh())
                .clamp(-mu_x_n.iter().sum::<f64>(), mu_x_n.iter().sum::<f64>());
            let ax_k = (f_drive - f_brake - f_d) / k.m;
            let dvx_k = ax_k + gx;
            let dvy_k = (vy_t - vy) / tk;
            let dr_k = (r_t - r) / tk;
            let wk = vx.max(0.0) / k.re;
            let dwf_k = (wk - wf) / tk;
            let dwr_k = (wk - wr) / tk;
            let wm = 1.0 - wgt;
            dvx = wgt * dvx_d + wm * dvx_k;
            dvy = wgt * dvy_d + wm * dvy_k;
            dr = wgt * dr_d + wm * dr_k;
            if cfg.wheel_speed_dynamics {
                dwf_d = wgt * dwf_d + wm * dwf_k;
                dwr_d = wgt * dwr_d + wm * dwr_k;
            }
            ax_t = wgt * ax_dyn + wm * ax_k;
            ay_t = wgt * ay_dyn + wm * (vx * r_t);
        } else {
            dvx = dvx_d;
            dvy = dvy_d;
            dr = dr_d;
            ax_t = ax_dyn;
            ay_t = ay_dyn;
        }
        if wf <= 0.0 && dwf_d < 0.0 {
            dwf_d = 0.0;
        }
        if wr <= 0.0 && dwr_d < 0.0 {
            dwr_d = 0.0;
        }

        // Steering actuator.
        let mut ddel = ((inp.delta_cmd - del) / k.tau_d).clamp(-k.drate, k.drate);
        if (del >= k.dmax && ddel > 0.0) || (del <= -k.dmax && ddel < 0.0) {
            ddel = 0.0;
        }
        let tlt = cfg.tau_load_transfer;
        out.blend = wgt;
        out.ax_t = ax_t;
        out.ay_t = ay_t;
        out.g_t = g_t;
        out.gx = gx;
        out.gy = gy;
        [
            sdot,
            ndot,
            chidot,
            dvx,
            dvy,
            dr,
            dwf_d,
            dwr_d,
            ddel,
            (ax_t - axf) / tlt,
            (ay_t - ayf) / tlt,
        ]
    }
}

/// The steering command active `delay` seconds before time `tau` of the current step.
fn delayed(st: &SingleTrackState, tau: f64, delay: f64) -> f64 {
    if tau >= delay {
        return st.steer_hist[0];
    }
    let mut back = delay - tau;
    for j in 1..STEER_HISTORY {
        back -= st.steer_hist_dt[j];
        if back <= 0.0 {
            return st.steer_hist[j];
        }
    }
    st.steer_hist[STEER_HISTORY - 1]
}

/// Quasi-steady longitudinal slip (no wheel-speed states): σ_x with F_x(σ_x, σ_y) = `req` by
/// bisection between the peaks; a saturated request locks (braking) or spins (driving) the
/// wheel.
fn quasi_steady_sx(ts: &TireState, req: f64, sy: f64, u: f64, v_sigma: f64) -> f64 {
    if req == 0.0 || ts.x.b <= 0.0 {
        return 0.0;
    }
    let peak = ts.x.peak_slip().min(1.0);
    let lim = if req > 0.0 { peak } else { -peak };
    let f_lim = ts.force_x(lim, sy);
    if req.abs() >= f_lim.abs() {
        return if req > 0.0 {
            3.0 * peak
        } else {
            -(u.abs() / v_sigma).max(peak)
        };
    }
    let (mut lo, mut hi) = if req > 0.0 { (0.0, lim) } else { (lim, 0.0) };
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if ts.force_x(mid, sy) < req {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_command_and_delay_history() {
        let c = SingleTrackCommand::signed(0.1, -0.4);
        assert_eq!((c.throttle, c.brake), (0.0, 0.4));
        assert!(SingleTrackCommand::signed(0.0, f64::NAN).check().is_err());
        let mut st = SingleTrackState::rolling(0.0, 0.0, 10.0, 0.3);
        st.steer_hist[..3].copy_from_slice(&[3.0, 2.0, 1.0]);
        st.steer_hist_dt[..3].copy_from_slice(&[0.01, 0.01, 0.01]);
        assert_eq!(delayed(&st, 0.005, 0.0), 3.0);
        assert_eq!(delayed(&st, 0.0, 0.005), 2.0);
        assert_eq!(delayed(&st, 0.0, 0.015), 1.0);
        assert!(SingleTrackConfig::default().validate().is_ok());
        let bad = SingleTrackConfig {
            slide_floor: Some(2.0),
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("slide_floor")
        );
    }

    #[test]
    fn normalised_peak_matches_the_tyre() {
        let p = Arc::new(VehicleParams::av21());
        let car = SingleTrackCar::new(
            p.clone(),
            None,
            SingleTrackConfig::default(),
            SingleTrackState::rolling(0.0, 0.0, 0.0, 0.3),
        )
        .unwrap();
        // B·σ* is load- and θ-independent: σ* = u*/B at any load and θ.
        let t = p.tire.state(2000.0, 0.7, 0.7);
        assert!((car.k.u_star_x / t.x.b - t.x.peak_slip()).abs() < 1e-9);
        assert!((car.k.u_star_y / t.y.b - t.y.peak_slip()).abs() < 1e-9);
    }
}
