//! The single-track (Pacejka) tracker: steering, throttle and brake for the dynamic car, as
//! [`Command::Actuator`].
//!
//! **Demand.** With the reference point `p` (see [`locate`]), the feed-forward point `p_ff`
//! (the plan `preview` seconds after `p`, for the steering lag) and the errors
//! `e_n = n_p − n`, `e_χ = χ_p − (χ + β)` (velocity heading), `e_V = V_p − V`,
//! `e_s = s_scheduled − s`, the demanded kinematic accelerations are
//!
//! ```text
//! a_y,d = V (χ̇_ff + Ω_z ṡ) + k_n e_n + k_χ V sin e_χ + k_i ∫e_n dt
//! a_x,d = a_x,ff + k_V e_V + k_Vi ∫e_V dt + k_s e_s
//! ```
//!
//! as for the point mass ([`super::point_mass`]): a PID on the lateral offset in terms of the
//! lateral acceleration, whose mapping to steering below makes it a speed-scheduled steering law
//! (`δ_fb ≈ (L/V² + K_us)·Δa_y`).
//!
//! **Steering** (`tyre_feedforward`, the default): the steady-state single-track model is
//! inverted for `(a_x,d, a_y,d)`. The apparent (tyre) accelerations and g̃ on the 3D ribbon
//! ([`apparent_accelerations`]) give, with the car's aerodynamics and quasi-static load
//! transfer (as in the car model, `griprace_env_core::vehicle::single_track`), the four tyre
//! loads; the axle forces follow from the force and yaw-moment balance (`Y_f = m ã_y l_r / L`,
//! `Y_r = m ã_y l_f / L`, the longitudinal force at the driven or braked axles). Each axle's common
//! theoretical slips (σ_x, σ_y) are solved on the car's Pacejka tyres (θ = the car's belief θ under
//! it) by bisection, saturated at the peak, and the kinematics of the axles give
//!
//! ```text
//! r = a_y,d / V,   v_y = l_r r − v_x tan α_r,   β = atan(v_y / v_x),
//! δ = atan((v_y + l_f r) / v_x) + α_f,          tan α = σ_y / (1 − σ_x)
//! ```
//!
//! (two fixed-point passes in β and δ, warm-started from the previous call). Without the tyre
//! model, `δ_ss = atan(L·a_y,d / V²)`. The side-slip builds up slowly at speed (≈ 0.2 s at
//! 80 m/s), so an inner loop on the measured lateral acceleration closes around the inversion,
//!
//! ```text
//! δ = δ_ss(a_x,d, a_y,d) + k_a (∂δ_ss/∂a_y) (a_y,d − a_y),   ∂δ_ss/∂a_y ∈ [0.5, 2.5]·L/V²
//! ```
//!
//! (the sensitivity by a finite difference of the inversion, bounded where the inversion
//! saturates at the grip limit), and the command is clamped to ±δ_max.
//!
//! **Pedals.** The longitudinal force the tyres must deliver, `m_eff ã_x + F_D + F_rr` plus the
//! cornering drag of the front lateral force `F_yf sin δ` (`m_eff` includes the wheels' inertia),
//! is requested as throttle against the drive limit `min(T_d,max, P_max/ω_r)/R_e` or as brake
//! against `F_b,max`, each clamped to `[0, 1]`. The integrators stop while their actuator (for
//! the lateral one also the tyres, per the model) is saturated (anti-windup) and are clamped.
//!
//! [`Command::Actuator`]: griprace_env_core::world::Command::Actuator

use griprace_env_core::gg::apparent_accelerations;
use griprace_env_core::track::Track;
use griprace_env_core::vehicle::params::TireParams;
use griprace_env_core::vehicle::single_track::{SingleTrackCar, SingleTrackConfig};
use griprace_env_core::vehicle::tire::TireState;
use griprace_env_core::vehicle::{CarSignals, VehicleParams};
use griprace_env_core::world::Command;

use super::{Reference, Tracker, TrackingErrors, locate, parallel_ay, wrap_angle};
use crate::planner::Trajectory;

/// Gains and options of the [`SingleTrackTracker`].
#[derive(Debug, Clone)]
pub struct SingleTrackTrackerConfig {
    /// How the reference point is chosen (default [`Reference::Arc`]).
    pub reference: Reference,
    /// The control step the tracker is called at, for its integrators \[s\] (default 0.01, the
    /// world's default step).
    pub dt: f64,
    /// Look-ahead of the feed-forward point \[s\]; `None` (the default): the car's steering lag
    /// τ_δ plus its steering dead time (0.06 s for the AV21).
    pub preview: Option<f64>,
    /// Lateral-error gain k_n \[1/s²\] (default 9).
    pub k_n: f64,
    /// Heading-error gain k_χ \[1/s\], multiplied by V (default 5).
    pub k_chi: f64,
    /// Integral gain of the lateral error k_i \[1/s³\] (default 1).
    pub k_i: f64,
    /// Clamp of the lateral integral term |k_i ∫e_n| \[m/s²\] (default 3).
    pub i_max: f64,
    /// Gain of the inner lateral-acceleration loop k_a [-]: the steering adds
    /// `k_a (∂δ/∂a_y) (a_y,d − a_y)` with the measured a_y and the steady-state sensitivity
    /// ∂δ/∂a_y of the model, which speeds up the slow side-slip response (default 2.5).
    pub k_ay: f64,
    /// Speed-error gain k_V \[1/s\] (default 1.5).
    pub k_v: f64,
    /// Integral gain of the speed error k_Vi \[1/s²\] (default 0.5).
    pub k_vi: f64,
    /// Clamp of the speed integral term |k_Vi ∫e_V| \[m/s²\] (default 3).
    pub vi_max: f64,
    /// Along-track (schedule) error gain k_s \[1/s²\] (default 0.1; 0 ignores the schedule).
    pub k_s: f64,
    /// Invert the Pacejka single-track model for the steering and the cornering drag (default
    /// true); false: the kinematic `atan(L κ)`.
    pub tyre_feedforward: bool,
    /// Use the car's belief θ under it (`CarSignals::theta_belief`) in the tyre model (default
    /// true); false: θ = 1.
    pub use_belief_theta: bool,
    /// Speed floor of the control laws \[m/s\] (default 5).
    pub v_min: f64,
}

impl Default for SingleTrackTrackerConfig {
    fn default() -> Self {
        SingleTrackTrackerConfig {
            reference: Reference::Arc,
            dt: 0.01,
            preview: None,
            k_n: 9.0,
            k_chi: 5.0,
            k_i: 1.0,
            i_max: 3.0,
            k_ay: 2.5,
            k_v: 1.5,
            k_vi: 0.5,
            vi_max: 3.0,
            k_s: 0.1,
            tyre_feedforward: true,
            use_belief_theta: true,
            v_min: 5.0,
        }
    }
}

/// The steady-state solution behind the last command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedforward {
    /// Demanded kinematic acceleration along the velocity a_x,d \[m/s²\].
    pub ax: f64,
    /// Demanded kinematic acceleration normal to the velocity a_y,d \[m/s²\].
    pub ay: f64,
    /// Steady-state steering angle of the model for (a_x,d, a_y,d) \[rad\].
    pub delta_ss: f64,
    /// Steering command before the clamp: `delta_ss` plus the inner lateral-acceleration
    /// loop \[rad\].
    pub delta: f64,
    /// Body side-slip β \[rad\].
    pub beta: f64,
    /// Front slip angle α_f \[rad\].
    pub alpha_f: f64,
    /// Rear slip angle α_r \[rad\].
    pub alpha_r: f64,
    /// Longitudinal force requested from the pedals (> 0 drive, < 0 brake) \[N\].
    pub force: f64,
    /// The demand exceeds the model's peak tyre forces at an axle (the slips were saturated
    /// at the peak).
    pub saturated: bool,
}

/// Chassis constants of the car.
#[derive(Debug, Clone, Copy)]
struct Consts {
    m: f64,
    m_eff: f64,
    a: f64,
    b: f64,
    l: f64,
    h: f64,
    tw: f64,
    eps: f64,
    q_drag: f64,
    q_lf: f64,
    q_lr: f64,
    p_max: f64,
    re: f64,
    td_max: f64,
    omega_eps: f64,
    fb_max: f64,
    kbf: f64,
    dmax: f64,
    crr: f64,
    floor: f64,
    /// Normalised peak arguments B·σ* of the pure-slip curves (load- and θ-independent).
    u_star_x: f64,
    u_star_y: f64,
}

/// The single-track tracker (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct SingleTrackTracker {
    cfg: SingleTrackTrackerConfig,
    /// The car's steering lag plus dead time \[s\] (the default preview).
    steer_lag: f64,
    k: Consts,
    tire: TireParams,
    int_n: f64,
    int_v: f64,
    ff: Feedforward,
    errors: TrackingErrors,
}

impl SingleTrackTracker {
    /// A tracker for a car with `params` and model options `car` (drive-torque limit, slide
    /// floor, ω_ε), with the gains `cfg`.
    pub fn new(
        params: &VehicleParams,
        car: &SingleTrackConfig,
        cfg: SingleTrackTrackerConfig,
    ) -> Self {
        let c = &params.chassis;
        let t = &params.tire;
        let q = 0.5 * c.rho_air;
        let ref_state = t.state(t.n0, 1.0, 1.0);
        let u_star = |p: f64, b: f64| if p.is_finite() { p * b } else { f64::INFINITY };
        let k = Consts {
            m: c.m,
            m_eff: c.m + 4.0 * c.i_w / (c.r_e * c.r_e),
            a: c.a,
            b: c.b,
            l: c.a + c.b,
            h: c.h,
            tw: c.track_width,
            eps: c.epsilon,
            q_drag: q * c.c_d_a,
            q_lf: q * c.c_lf_a,
            q_lr: q * c.c_lr_a,
            p_max: c.p_max,
            re: c.r_e,
            td_max: car.drive_torque_max.unwrap_or(f64::INFINITY),
            omega_eps: car.omega_eps,
            fb_max: c.f_b_max,
            kbf: c.gamma / (1.0 + c.gamma),
            dmax: c.delta_max,
            crr: c.c_rr,
            floor: car.slide_floor.unwrap_or(t.slide_floor),
            u_star_x: u_star(ref_state.x.peak_slip(), ref_state.x.b),
            u_star_y: u_star(ref_state.y.peak_slip(), ref_state.y.b),
        };
        SingleTrackTracker {
            cfg,
            steer_lag: c.tau_delta + car.steer_delay,
            k,
            tire: t.clone(),
            int_n: 0.0,
            int_v: 0.0,
            ff: Feedforward::default(),
            errors: TrackingErrors::default(),
        }
    }

    /// A tracker for `car` (its parameters and options) with the gains `cfg`.
    pub fn for_car(car: &SingleTrackCar, cfg: SingleTrackTrackerConfig) -> Self {
        Self::new(car.params(), car.config(), cfg)
    }

    /// The gains and options.
    pub fn config(&self) -> &SingleTrackTrackerConfig {
        &self.cfg
    }

    /// The errors of the last command.
    pub fn errors(&self) -> &TrackingErrors {
        &self.errors
    }

    /// The steady-state solution behind the last command.
    pub fn feedforward(&self) -> &Feedforward {
        &self.ff
    }

    /// Tyre coefficients at load `fz` and grip `theta`.
    fn tyre(&self, fz: f64, theta: f64) -> TireState {
        let mut ts = self.tire.state(fz, theta, theta);
        ts.floor = self.k.floor;
        ts
    }

    /// Common slips (σ_x, σ_y) of an axle's two tyres delivering the forces (`fx`, `fy`)
    /// (wheel frame), saturated at the pure-slip peaks, and whether the lateral slip
    /// saturated.
    fn solve_axle(&self, ts: &[TireState; 2], fx: f64, fy: f64) -> (f64, f64, bool) {
        let peak = |u_star: f64, b0: f64, b1: f64| {
            let b = 0.5 * (b0 + b1);
            if b > 0.0 { u_star / b } else { 0.0 }
        };
        let sx_max = peak(self.k.u_star_x, ts[0].x.b, ts[1].x.b).min(0.5);
        let sy_max = peak(self.k.u_star_y, ts[0].y.b, ts[1].y.b).min(0.5);
        // Each search needs one component of the axle force: computed alone (bit for bit the
        // component of `forces`), half the tyre's transcendental calls.
        let (mut sx, mut sy) = (0.0, 0.0);
        for _ in 0..3 {
            sy = bisect(|y| ts[0].force_y(sx, y) + ts[1].force_y(sx, y), fy, sy_max);
            sx = bisect(|x| ts[0].force_x(x, sy) + ts[1].force_x(x, sy), fx, sx_max);
        }
        (sx, sy, sy.abs() >= sy_max)
    }

    /// Steering and pedal force for the demanded kinematic accelerations `(ax, ay)` of a car
    /// at `(s, n)` with velocity heading `chi_v` and speed `v` on grip `theta` (module docs).
    #[allow(clippy::too_many_arguments)]
    fn steady_state(
        &self,
        track: &Track,
        s: f64,
        n: f64,
        chi_v: f64,
        v: f64,
        ax: f64,
        ay: f64,
        theta: f64,
    ) -> Feedforward {
        let k = self.k;
        let r = ay / v;
        let tr = track.sample(s);
        let app = apparent_accelerations(&tr, n, chi_v, v, ax, ay, false);
        let g_t = if app.g.is_finite() { app.g } else { 0.0 };
        let mut ff = Feedforward {
            ax,
            ay,
            delta_ss: self.ff.delta_ss,
            beta: self.ff.beta,
            ..Feedforward::default()
        };
        if !self.cfg.tyre_feedforward {
            let (sb, cb) = ff.beta.sin_cos();
            let atx = app.ax * cb - app.ay * sb;
            ff.delta_ss = (k.l * ay / (v * v)).atan();
            ff.delta = ff.delta_ss;
            ff.beta = 0.0;
            ff.force = k.m_eff * atx + k.q_drag * v * v + k.crr * (k.m * g_t);
            return ff;
        }
        for _ in 0..2 {
            let (sb, cb) = ff.beta.sin_cos();
            // Apparent accelerations in the body frame.
            let atx = app.ax * cb - app.ay * sb;
            let aty = app.ax * sb + app.ay * cb;
            let vx = v * cb;
            let vx2 = vx * vx;
            let mg = k.m * g_t;
            let lon = k.m * atx * k.h / k.l;
            let nf = mg * k.b / k.l - lon + k.q_lf * vx2;
            let nr = mg * k.a / k.l + lon + k.q_lr * vx2;
            let dlf = k.eps * k.m * aty * k.h / k.tw;
            let dlr = (1.0 - k.eps) * k.m * aty * k.h / k.tw;
            let front = [
                self.tyre(0.5 * nf - dlf, theta),
                self.tyre(0.5 * nf + dlf, theta),
            ];
            let rear = [
                self.tyre(0.5 * nr - dlr, theta),
                self.tyre(0.5 * nr + dlr, theta),
            ];
            // Body-frame force balance: lateral split by the yaw moment, longitudinal total.
            let y_req = k.m * aty;
            let x_req = k.m_eff * atx + k.q_drag * vx2 + k.crr * (nf + nr);
            let (sd, cd) = ff.delta_ss.sin_cos();
            let fyf = y_req * k.b / k.l / cd.max(0.5);
            let yr = y_req * k.a / k.l;
            // Pedal force: rear drive, or brakes split k_bf front / rest rear.
            let drag_f = fyf * sd;
            let force = if x_req + drag_f >= 0.0 {
                x_req + drag_f
            } else {
                (x_req + drag_f) / (k.kbf * cd + 1.0 - k.kbf)
            };
            let (fxf, fxr) = if force >= 0.0 {
                (0.0, force)
            } else {
                (k.kbf * force, (1.0 - k.kbf) * force)
            };
            let (sxr, syr, sat_r) = self.solve_axle(&rear, fxr, yr);
            let (sxf, syf, sat_f) = self.solve_axle(&front, fxf, fyf);
            ff.saturated = sat_r || sat_f;
            let tan_ar = syr / (1.0 - sxr);
            let tan_af = syf / (1.0 - sxf);
            let vy = k.b * r - vx * tan_ar;
            ff.beta = vy.atan2(vx);
            ff.alpha_r = tan_ar.atan();
            ff.alpha_f = tan_af.atan();
            ff.delta_ss = ((vy + k.a * r) / vx).atan() + ff.alpha_f;
            ff.force = force;
        }
        ff.delta = ff.delta_ss;
        ff
    }

    /// Throttle and brake in `[0, 1]` for the pedal force `force` at speed `v`.
    fn pedals(&self, force: f64, v: f64) -> (f64, f64) {
        let k = self.k;
        if force >= 0.0 {
            let omega_r = (v / k.re).max(k.omega_eps);
            let f_max = (k.p_max / omega_r).min(k.td_max) / k.re;
            ((force / f_max).clamp(0.0, 1.0), 0.0)
        } else {
            (0.0, (-force / k.fb_max).clamp(0.0, 1.0))
        }
    }

    /// The steady-state solution for the demanded `(ax, ay)` of a car with signals `sig`,
    /// velocity heading `chi_v` and (floored) speed `v`, the inner lateral-acceleration loop
    /// added, and the clamped command `(steer, throttle, brake)` it gives (module docs).
    fn demand(
        &self,
        track: &Track,
        sig: &CarSignals,
        chi_v: f64,
        v: f64,
        ax: f64,
        ay: f64,
    ) -> (Feedforward, f64, f64, f64) {
        let c = &self.cfg;
        let theta = if c.use_belief_theta && sig.theta_belief > 0.0 {
            sig.theta_belief
        } else {
            1.0
        };
        let mut ff = self.steady_state(track, sig.s, sig.n, chi_v, v, ax, ay, theta);
        if c.k_ay > 0.0 {
            // Inner loop on the measured lateral acceleration, scaled by the model's ∂δ/∂a_y.
            const DA: f64 = 0.5;
            let up = self.steady_state(track, sig.s, sig.n, chi_v, v, ax, ay + DA, theta);
            // Bounded near the grip limit, where the inversion saturates.
            let kin = self.k.l / (v * v);
            let sens = ((up.delta_ss - ff.delta_ss) / DA).clamp(0.5 * kin, 2.5 * kin);
            ff.delta += c.k_ay * sens * (ay - sig.ay);
        }
        let dmax = self.k.dmax;
        let steer = ff.delta.clamp(-dmax, dmax);
        let (throttle, brake) = self.pedals(ff.force, v);
        (ff, steer, throttle, brake)
    }

    /// The actuator command `(steer, throttle, brake)` that asks the car for the kinematic
    /// accelerations `ax` along and `ay` normal to its velocity [m/s²], with no plan to track:
    /// the steady-state inversion and the inner lateral-acceleration loop of
    /// [`Self::actuators`] alone (the env's `accel` action mode for the single-track car). A
    /// demand beyond the true grip is passed on: the tyres saturate and the car slides.
    pub fn accel_actuators(
        &mut self,
        track: &Track,
        sig: &CarSignals,
        ax: f64,
        ay: f64,
    ) -> (f64, f64, f64) {
        let chi_v = sig.chi + sig.beta;
        let v = sig.speed.max(self.cfg.v_min);
        let (ff, steer, throttle, brake) = self.demand(track, sig, chi_v, v, ax, ay);
        self.ff = ff;
        (steer, throttle, brake)
    }

    /// The actuator command `(steer, throttle, brake)` of the next step; `None` for an empty
    /// plan.
    pub fn actuators(
        &mut self,
        track: &Track,
        sig: &CarSignals,
        plan: &Trajectory,
        t_in_plan: f64,
    ) -> Option<(f64, f64, f64)> {
        let c = &self.cfg;
        let loc = locate(track, plan, sig.s, t_in_plan, c.reference)?;
        let p = loc.point;
        let preview = c.preview.unwrap_or(self.steer_lag);
        let ffp = if preview > 0.0 {
            plan.sample(loc.t + preview)?
        } else {
            p
        };
        let chi_v = sig.chi + sig.beta;
        let e = TrackingErrors {
            t_ref: loc.t,
            n: p.n - sig.n,
            chi: wrap_angle(p.chi - chi_v),
            v: p.v - sig.speed,
            s: loc.scheduled.s - loc.s_car,
        };
        let v = sig.speed.max(c.v_min);
        let ay_i = if c.k_i > 0.0 {
            (c.k_i * self.int_n).clamp(-c.i_max, c.i_max)
        } else {
            0.0
        };
        let ay = parallel_ay(track, &ffp, sig.n, chi_v, v)
            + c.k_n * e.n
            + c.k_chi * v * e.chi.sin()
            + ay_i;
        let ax_i = if c.k_vi > 0.0 {
            (c.k_vi * self.int_v).clamp(-c.vi_max, c.vi_max)
        } else {
            0.0
        };
        let ax = ffp.ax + c.k_v * e.v + ax_i + c.k_s * e.s;
        let (ff, steer, throttle, brake) = self.demand(track, sig, chi_v, v, ax, ay);
        let dmax = self.k.dmax;
        // Integrators with anti-windup: hold while the actuator (or the tyres) are saturated in
        // the direction the error pushes.
        let steer_sat = (ff.delta.abs() >= dmax || ff.saturated) && e.n * ff.delta > 0.0;
        let int_n = if c.k_i > 0.0 && !steer_sat {
            let lim = c.i_max / c.k_i;
            (self.int_n + e.n * c.dt).clamp(-lim, lim)
        } else {
            self.int_n
        };
        let pedal_sat = (throttle >= 1.0 && e.v > 0.0) || (brake >= 1.0 && e.v < 0.0);
        let int_v = if c.k_vi > 0.0 && !pedal_sat {
            let lim = c.vi_max / c.k_vi;
            (self.int_v + e.v * c.dt).clamp(-lim, lim)
        } else {
            self.int_v
        };
        self.int_n = int_n;
        self.int_v = int_v;
        self.errors = e;
        self.ff = ff;
        Some((steer, throttle, brake))
    }
}

/// The x in `[−max, max]` with `f(x) = target` for an increasing, odd-like `f` with `f(0) = 0`;
/// `±max` when the target lies beyond `f(±max)`.
fn bisect(f: impl Fn(f64) -> f64, target: f64, max: f64) -> f64 {
    if target == 0.0 || max <= 0.0 {
        return 0.0;
    }
    let sg = target.signum();
    let goal = target.abs();
    if sg * f(sg * max) <= goal {
        return sg * max;
    }
    let (mut lo, mut hi) = (0.0, max);
    for _ in 0..48 {
        let mid = 0.5 * (lo + hi);
        if sg * f(sg * mid) < goal {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    sg * 0.5 * (lo + hi)
}

impl Tracker for SingleTrackTracker {
    fn command(
        &mut self,
        track: &Track,
        signals: &CarSignals,
        plan: &Trajectory,
        t_in_plan: f64,
    ) -> Command {
        match self.actuators(track, signals, plan, t_in_plan) {
            Some((steer, throttle, brake)) => Command::Actuator {
                steer,
                throttle,
                brake,
            },
            None => Command::Idle,
        }
    }

    fn reset(&mut self) {
        self.int_n = 0.0;
        self.int_v = 0.0;
        self.ff = Feedforward::default();
        self.errors = TrackingErrors::default();
    }
}
