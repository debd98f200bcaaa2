//! Steps 0–2: the time grid, the racing-line window s_rl(t) and the longitudinal profiles (one
//! per end speed), each sampled at the planner's times with the track and the racing line there.

use griprace_env_core::track::TrackSample;
use griprace_env_core::vehicle::G;

use crate::planner::poly::Quartic;

use super::{Cycle, EgoState, GripSource, LongPoint, Planner, linspace_into};

impl Planner {
    /// Steps 0–1: the time grid and the racing-line window s_rl(t) from `ego` (into `times` and
    /// `rl_t`), and what the later steps share.
    pub(super) fn horizon(&mut self, ego: &EgoState) -> Cycle {
        let cfg = &self.cfg;
        let nt = cfg.num_samples;
        let s0 = self.track.wrap_s(ego.s);
        let sd0 = ego.s_dot.max(cfg.s_dot_min);
        linspace_into(0.0, cfg.horizon, nt, &mut self.times);
        let t0 = self.line.time_at(s0);
        for j in 0..nt {
            let s_rl = if j == 0 {
                s0
            } else {
                self.line.s_at_time(t0 + self.times[j]).max(s0)
            };
            let p = self.line.at(s_rl);
            self.rl_t[j] = (s_rl, p.s_dot, p.s_ddot);
        }
        let (_, sd_rl0, sdd_rl0) = self.rl_t[0];
        let (_, sd_rl_t, sdd_rl_t) = self.rl_t[nt - 1];
        let relative_long =
            cfg.relative_generation && ((sd_rl0 - sd0) / sd_rl0).abs() < cfg.relative_threshold;
        Cycle {
            s0,
            sd0,
            t0,
            sd_rl0,
            sdd_rl0,
            sd_rl_t,
            sdd_rl_t,
            relative_long,
            half_w: 0.5 * self.car_width + cfg.safety_distance,
        }
    }

    /// Step 2: the longitudinal profiles (into `long_polys` and `long`), their end
    /// speeds evenly from `s_dot_min` to `v_end_factor · max(ṡ_0, ṡ_rl(T))` (capped by `v_max`),
    /// the last one the racing line's.
    pub(super) fn longitudinal_profiles(
        &mut self,
        ego: &EgoState,
        cycle: &Cycle,
        grip: &GripSource<'_>,
    ) {
        let cfg = &self.cfg;
        let nl = cfg.v_samples;
        let sd_max = (cfg.v_end_factor * cycle.sd0.max(cycle.sd_rl_t)).min(cfg.v_max);
        let sd_min = cfg.s_dot_min.min(sd_max);
        // The fused pass tests friction on every profile (and needs gravity's terms and the
        // map rows there); with the grip cost deferred only the few candidates the bounded
        // choice reaches do.
        let eager = !self.grip_deferred();
        self.friction_ready[..nl].fill(false);
        for i in 0..nl {
            let sd_e = if i + 1 == nl {
                cycle.sd_rl_t
            } else {
                sd_min + (sd_max - sd_min) * i as f64 / (nl - 2).max(1) as f64
            };
            let poly = self.longitudinal_poly(ego, cycle, sd_e);
            self.long_polys[i] = (poly, cycle.relative_long);
            self.sample_profile(i, &poly, cycle, eager.then_some(grip));
        }
    }

    /// What only the friction test reads at profile `i`'s points, once per cycle: gravity's
    /// terms (`LongPoint::grav`, not with `friction_2d`) and the belief map's row offset
    /// (`LongPoint::row`, with a map).
    pub(super) fn ensure_friction_terms(&mut self, i: usize, grip: &GripSource<'_>) {
        if self.friction_ready[i] {
            return;
        }
        let nt = self.cfg.num_samples;
        let gravity = !self.cfg.friction_2d;
        for j in i * nt..(i + 1) * nt {
            // The track where the profile point was sampled (the same sample: `s_wrapped` is
            // already wrapped).
            let tr = self.track.sample(self.long[j].s_wrapped);
            let lp = &mut self.long[j];
            (lp.grav, lp.row) = friction_terms(&tr, grip, gravity, lp.grav);
        }
        self.friction_ready[i] = true;
    }

    /// The quartic of the profile that ends at speed `sd_e`: s(t) itself, or, for relative
    /// profiles, the time warp τ(t) of the racing line.
    fn longitudinal_poly(&self, ego: &EgoState, cycle: &Cycle, sd_e: f64) -> Quartic {
        let big_t = self.cfg.horizon;
        let &Cycle {
            s0,
            sd0,
            sd_rl0,
            sdd_rl0,
            sd_rl_t,
            sdd_rl_t,
            ..
        } = cycle;
        let sdd_e = sdd_rl_t * (sd_e / sd_rl_t).clamp(0.0, 1.0) * (sd0 / sd_rl0).clamp(0.0, 1.0);
        // Relative mode: a time warp of the racing line, s(t) = s_rl(τ(t)) with the quartic
        // τ(t) from τ(0) = 0, τ̇(0) = ṡ_0/ṡ_rl(s_0), τ̈(0) from s̈_0, τ̇(T) = ṡ_e/ṡ_rl(T),
        // τ̈(T) = 0; then ṡ = ṡ_rl(s) τ̇ and s̈ = s̈_rl(s) τ̇² + ṡ_rl(s) τ̈ at the profile's
        // own s. The reference's offset Δs(t) added to s_rl(t) instead evaluates ṡ_rl, s̈_rl
        // at s_rl(t) but the geometry at s_rl(t) + Δs: where ṡ_rl changes quickly along s (the
        // line far inside a tight bend of the reference line, ṡ tripling within 5 m) every
        // candidate but one exactly on the line's schedule then has wrong accelerations.
        if cycle.relative_long {
            let r0 = sd0 / sd_rl0;
            Quartic::from_bc(
                0.0,
                r0,
                (ego.s_ddot - sdd_rl0 * r0 * r0) / sd_rl0,
                sd_e / sd_rl_t,
                0.0,
                big_t,
            )
        } else {
            Quartic::from_bc(s0, sd0, ego.s_ddot, sd_e, sdd_e, big_t)
        }
    }

    /// Profile `i` (quartic `poly`) at the planner's times, into its slots of `long`.
    /// With `friction` (the eager friction test) its terms are filled at once, from the same
    /// track samples.
    fn sample_profile(
        &mut self,
        i: usize,
        poly: &Quartic,
        cycle: &Cycle,
        friction: Option<&GripSource<'_>>,
    ) {
        let nt = self.cfg.num_samples;
        for j in 0..nt {
            let [x, v, a, _] = poly.eval(self.times[j]);
            let s = if !cycle.relative_long {
                x
            } else if j == 0 {
                cycle.s0
            } else {
                self.line.s_at_time(cycle.t0 + x).max(cycle.s0)
            };
            self.long[i * nt + j] = self.profile_point(s, v, a, cycle, friction);
        }
        self.friction_ready[i] = friction.is_some();
    }

    /// The profile point at arc length `s` where the quartic's rate is `v` and its derivative
    /// `a` (ṡ and s̈, or, for relative profiles, τ̇ and τ̈), with the track there.
    #[inline]
    fn profile_point(
        &self,
        s: f64,
        v: f64,
        a: f64,
        cycle: &Cycle,
        friction: Option<&GripSource<'_>>,
    ) -> LongPoint {
        let half_w = cycle.half_w;
        let sw = self.track.wrap_s(s);
        let tr = self.track.sample(sw);
        let rl = self.line.at_sample(sw, &tr);
        let (sd, sdd) = if cycle.relative_long {
            (rl.s_dot * v, rl.s_ddot * v * v + rl.s_dot * a)
        } else {
            (v, a)
        };
        let mut lp = LongPoint {
            s,
            s_dot: sd,
            s_ddot: sdd,
            n_rl: rl.n,
            n_dot_rl: rl.dn * sd,
            n_ddot_rl: rl.ddn * sd * sd + rl.dn * sdd,
            v_rl: rl.v,
            inv_v_rl: 1.0 / rl.v.max(1.0),
            s_wrapped: tr.s,
            omega_z: tr.omega_z,
            domega_z: tr.domega_z,
            ox_sd: tr.omega_x * sd,
            ox_n: tr.domega_x * sd * sd + tr.omega_x * sdd,
            oy_sd2: tr.omega_y * sd * sd,
            band_lo: tr.w_right + half_w,
            band_hi: tr.w_left - half_w,
            grav: [0.0; 4],
            row: 0,
        };
        if let Some(grip) = friction {
            (lp.grav, lp.row) = friction_terms(&tr, grip, !self.cfg.friction_2d, lp.grav);
        }
        lp
    }
}

/// Gravity's terms at `tr` (`LongPoint::grav`; `grav` kept without `gravity`, i.e. with
/// `friction_2d`) and the belief map's row offset there (0 for a uniform θ).
#[inline]
fn friction_terms(
    tr: &TrackSample,
    grip: &GripSource<'_>,
    gravity: bool,
    grav: [f64; 4],
) -> ([f64; 4], usize) {
    let grav = if gravity {
        let ((sm, cm), (sp, cp)) = (tr.mu.sin_cos(), tr.phi.sin_cos());
        [-G * sm, G * cm * sp, G * sm, G * cm * cp]
    } else {
        grav
    };
    let row = match grip {
        GripSource::Map(g) => g.row_offset(tr.s),
        GripSource::Uniform(_) => 0,
    };
    (grav, row)
}
