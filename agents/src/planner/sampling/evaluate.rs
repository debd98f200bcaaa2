//! The fused evaluation of the candidates (Steps 4–5): one pass per longitudinal profile over
//! its candidates, lane-wise, for the curvature, track band, costs, opponent proximity and
//! collisions, and the friction measure and grip cost while a candidate still passes.

use rayon::prelude::*;

use griprace_env_core::gg::Limits;

use super::fast::{Fast, fast_kinematics, lateral_coef, lateral_numerator, speed_terms};
use super::friction::Octagon;
use super::{CandStat, GripSource, LongPoint, Planner, wrap_half};

impl Planner {
    /// Steps 4–5 in one pass per longitudinal profile (its candidates share the profile's
    /// data): kinematics once per point, geometry and costs for every candidate, friction
    /// and the grip cost while the candidate still passes the curvature and band checks; on
    /// rayon's pool with `parallel`. Into `stats`, in the candidates' order.
    pub(super) fn evaluate_candidates(&mut self, grip: &GripSource<'_>) {
        let cfg = &self.cfg;
        let (nl, nlat) = (cfg.v_samples, cfg.n_samples);
        let n_sets = if cfg.relative_generation { 2 } else { 1 };
        let per = n_sets * nlat;
        let (early, parallel) = (cfg.friction_filter, cfg.parallel);
        let deferred = self.grip_deferred();
        let length = self.track.length();
        let mut block = std::mem::take(&mut self.block);
        {
            let this = &*self;
            let profile = |(i, out): (usize, &mut [CandStat])| {
                this.evaluate_profile(i, grip, length, early, !deferred, out);
            };
            if parallel {
                block[..nl * per]
                    .par_chunks_mut(per)
                    .enumerate()
                    .for_each(profile);
            } else {
                block[..nl * per]
                    .chunks_mut(per)
                    .enumerate()
                    .for_each(profile);
            }
        }
        for i in 0..nl {
            for set in 0..n_sets {
                let (from, to) = ((i * n_sets + set) * nlat, (set * nl + i) * nlat);
                self.stats[to..to + nlat].copy_from_slice(&block[from..from + nlat]);
            }
        }
        self.block = block;
    }

    /// Time step after sample `j` (`j + 1 < num_samples`).
    #[inline(always)]
    pub(super) fn dt(&self, j: usize) -> f64 {
        self.times[j + 1] - self.times[j]
    }

    /// The fused pass over the candidates of longitudinal profile `i` (`out`: theirs, set-major,
    /// then by end offset), [`LANES`] candidates at a time, time step by time step: curvature,
    /// track band, speed and lateral deviation, opponent proximity and collisions at every
    /// point, and the friction measure and grip cost ([`Self::friction_point`]) as long as the
    /// candidate passes the curvature and band checks (and, with `early_exit`, the filter);
    /// without `friction` the geometry and the other costs only.
    ///
    /// The candidates of one profile share its arc length, speed and the track there, so the
    /// per-lane work is a few branch-free lines the compiler vectorises; the friction test
    /// gathers the lanes outside the map-wide L1 shortcut first and looks θ up for those only.
    ///
    /// Compiled for the widest vector unit the CPU has (AVX-512, AVX2, else the baseline); every
    /// path performs the same IEEE operations, so the results are bit-identical.
    fn evaluate_profile(
        &self,
        i: usize,
        grip: &GripSource<'_>,
        length: f64,
        early_exit: bool,
        friction: bool,
        out: &mut [CandStat],
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx2")
            {
                // SAFETY: the CPU supports every feature the function is compiled for.
                return unsafe {
                    self.evaluate_profile_avx512(i, grip, length, early_exit, friction, out)
                };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked above).
                return unsafe {
                    self.evaluate_profile_avx2(i, grip, length, early_exit, friction, out)
                };
            }
        }
        self.evaluate_profile_kernel(i, grip, length, early_exit, friction, out)
    }

    /// [`Self::evaluate_profile`] compiled for AVX-512.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2")]
    fn evaluate_profile_avx512(
        &self,
        i: usize,
        grip: &GripSource<'_>,
        length: f64,
        early_exit: bool,
        friction: bool,
        out: &mut [CandStat],
    ) {
        self.evaluate_profile_kernel(i, grip, length, early_exit, friction, out)
    }

    /// [`Self::evaluate_profile`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn evaluate_profile_avx2(
        &self,
        i: usize,
        grip: &GripSource<'_>,
        length: f64,
        early_exit: bool,
        friction: bool,
        out: &mut [CandStat],
    ) {
        self.evaluate_profile_kernel(i, grip, length, early_exit, friction, out)
    }

    /// The body of [`Self::evaluate_profile`].
    #[inline(always)]
    pub(super) fn evaluate_profile_kernel(
        &self,
        i: usize,
        grip: &GripSource<'_>,
        length: f64,
        early_exit: bool,
        friction: bool,
        out: &mut [CandStat],
    ) {
        let cfg = &self.cfg;
        let (nt, nl, nlat) = (cfg.num_samples, cfg.v_samples, cfg.n_samples);
        let n_opp = self.preds.len() / nt.max(1);
        let reach_s = 0.5 * self.car_length + cfg.collision_margin;
        let reach_n = 0.5 * self.car_width + cfg.collision_margin;
        let theta_lo = Self::theta_floor(grip);
        let long = &self.long[i * nt..(i + 1) * nt];
        let mut lanes = Lanes::default();
        for (chunk, out) in out.chunks_mut(LANES).enumerate() {
            let w = out.len();
            let lanes = &mut lanes;
            for (l, st) in out.iter_mut().enumerate() {
                let m = chunk * LANES + l;
                let (set, k) = (m / nlat, m % nlat);
                let c = self.lat_polys[(set * nl + i) * nlat + k].c;
                for (q, &cq) in c.iter().enumerate() {
                    lanes.c[q][l] = cq;
                }
                lanes.rel[l] = if set == 1 { 1.0 } else { 0.0 };
                (lanes.kappa[l], lanes.band[l], lanes.jv[l], lanes.jn[l]) =
                    (0.0, f64::NEG_INFINITY, 0.0, 0.0);
                *st = CandStat {
                    friction: f64::NEG_INFINITY,
                    ..CandStat::default()
                };
            }
            // The lanes past `w` repeat lane 0 (finite, never read back), so that every
            // step runs on whole vectors without a scalar tail.
            for l in w..LANES {
                for q in 0..6 {
                    lanes.c[q][l] = lanes.c[q][0];
                }
                lanes.rel[l] = lanes.rel[0];
            }
            // Friction per lane: 0 still evaluated, 1 finished (failed the filter), 2 left
            // for later (failed the curvature or band check first, or `friction` is off: the
            // grip cost is left to the bounded choice).
            let mut state = [if friction { 0u8 } else { 2 }; LANES];
            // How many lanes are still evaluated (state 0): none, and the friction part of a
            // step is skipped.
            let mut active = if friction { w } else { 0 };
            // The friction test's lanes outside the shortcut: (lane, ã_x, ã_y, limits), θ.
            let mut need = [(0u8, 0.0f64, 0.0f64, NO_LIMITS); LANES];
            let mut thetas = [0.0f64; LANES];
            let mut octs = [Octagon::default(); LANES];
            for (j, lp) in long.iter().enumerate() {
                let last = j + 1 == nt;
                // Δt = 0 at the last point: its speed and lateral terms add +0.
                let dt = if last { 0.0 } else { self.dt(j) };
                if active > 0 {
                    lanes.step::<true>(lp, self.times[j], cfg.w_v * dt, cfg.w_n * dt);
                } else {
                    lanes.step::<false>(lp, self.times[j], cfg.w_v * dt, cfg.w_n * dt);
                }
                for o in 0..n_opp {
                    let (so, no, hl, hw) = self.preds[o * nt + j];
                    let ds = wrap_half(lp.s_wrapped - so, length);
                    let arg_s = -cfg.k_s * ds * ds;
                    if !last && arg_s > -60.0 {
                        for (st, &n) in out.iter_mut().zip(&lanes.n[..w]) {
                            let dn = n - no;
                            let arg = arg_s - cfg.k_n * dn * dn;
                            if arg > -60.0 {
                                st.j_p += cfg.w_p * arg.exp() * dt;
                            }
                        }
                    }
                    if ds.abs() < hl + reach_s {
                        for (st, &n) in out.iter_mut().zip(&lanes.n[..w]) {
                            st.collisions += u32::from((n - no).abs() < hw + reach_n);
                        }
                    }
                }
                if active == 0 {
                    continue;
                }
                // Friction: the lanes still evaluated, the shortcut first, then the look-ups.
                let mut n_need = 0;
                for l in 0..w {
                    if state[l] != 0 {
                        continue;
                    }
                    if lanes.kappa[l] > cfg.kappa_max || lanes.band[l] > 0.0 {
                        state[l] = 2;
                        active -= 1;
                        continue;
                    }
                    let st = &mut out[l];
                    let (n, nd, f) = (lanes.n[l], lanes.nd[l], lanes.fast(l));
                    let (axt, ayt, g) = self.apparent(lp, &f, n, nd);
                    let base = self.gg.diamond(f.v, g);
                    let oct = Octagon::new(&base, axt, ayt);
                    let inside = oct.inside(theta_lo);
                    need[n_need] = (l as u8, axt, ayt, base);
                    octs[n_need] = oct;
                    n_need += usize::from(!inside);
                    let fr = st.friction.max(-cfg.gg_abs_margin);
                    st.friction = if inside { fr } else { st.friction };
                }
                // The look-ups and the same test at the local θ (branch-free again; a uniform
                // θ is the shortcut's own, so nothing passes there), then the full test for
                // the lanes left.
                let mut n_left = 0;
                match grip {
                    GripSource::Uniform(t) => {
                        thetas[..n_need].fill(*t);
                        n_left = n_need;
                    }
                    GripSource::Map(g) => {
                        let th = g.theta();
                        for k in 0..n_need {
                            let l = usize::from(need[k].0);
                            let theta = th[lp.row + g.column(lanes.n[l])];
                            let inside = octs[k].inside(theta);
                            let st = &mut out[l];
                            let fr = st.friction.max(-cfg.gg_abs_margin);
                            st.friction = if inside { fr } else { st.friction };
                            need[n_left] = need[k];
                            thetas[n_left] = theta;
                            n_left += usize::from(!inside);
                        }
                    }
                }
                for (&(l, axt, ayt, base), &theta) in need[..n_left].iter().zip(&thetas) {
                    let l = usize::from(l);
                    let (e, over) = self.friction_test(&base, axt, ayt, theta);
                    let st = &mut out[l];
                    st.friction = st.friction.max(e);
                    if early_exit && e > 0.0 {
                        st.j_grip = f64::INFINITY;
                        state[l] = 1;
                        active -= 1;
                    } else if !last {
                        st.j_grip += cfg.w_grip * over * dt;
                    }
                }
            }
            for (l, (st, &s)) in out.iter_mut().zip(&state).enumerate() {
                (st.kappa, st.band, st.j_v, st.j_n) =
                    (lanes.kappa[l], lanes.band[l], lanes.jv[l], lanes.jn[l]);
                st.friction_done = s != 2;
                if !st.friction_done {
                    st.friction = f64::INFINITY;
                }
            }
        }
    }
}

/// A placeholder diamond (never evaluated).
const NO_LIMITS: Limits = Limits {
    ax_min: -1.0,
    ax_max: 1.0,
    ay_max: 1.0,
    p: 1.0,
};

/// Candidates evaluated together by [`Planner::evaluate_profile`].
const LANES: usize = 32;

/// One chunk of candidates of a profile, lane by lane (structure of arrays, so that the
/// compiler vectorises [`Lanes::step`]): lateral coefficients, set (1: raceline-relative), the
/// running curvature, band and cost sums, and the current point's (n, ṅ) and kinematics.
struct Lanes {
    c: [[f64; LANES]; 6],
    rel: [f64; LANES],
    kappa: [f64; LANES],
    band: [f64; LANES],
    jv: [f64; LANES],
    jn: [f64; LANES],
    n: [f64; LANES],
    nd: [f64; LANES],
    q: [f64; LANES],
    v2: [f64; LANES],
    v: [f64; LANES],
    cc: [f64; LANES],
    sc: [f64; LANES],
    ax: [f64; LANES],
    ay: [f64; LANES],
}

impl Default for Lanes {
    fn default() -> Self {
        let z = [0.0; LANES];
        Lanes {
            c: [z; 6],
            rel: z,
            kappa: z,
            band: z,
            jv: z,
            jn: z,
            n: z,
            nd: z,
            q: z,
            v2: z,
            v: z,
            cc: z,
            sc: z,
            ax: z,
            ay: z,
        }
    }
}

impl Lanes {
    /// All lanes at the profile point `lp` (time `t`): lateral state, kinematics, curvature
    /// and band maxima, speed and lateral costs (weights `wv_dt`, `wn_dt` include Δt). The
    /// same arithmetic as [`lateral_at`](super::fast::lateral_at) and [`fast_kinematics`].
    /// Whole vectors: the lanes past a chunk's candidates hold copies (see the kernel).
    /// Without `FRICTION` (no lane left for the friction test) only n is kept of the point's
    /// state, and the curvature's two divisions run only when some lane's |κ| may exceed its
    /// maximum so far ([`may_raise`]; the same maxima, bit for bit).
    #[inline(always)]
    fn step<const FRICTION: bool>(&mut self, lp: &LongPoint, t: f64, wv_dt: f64, wn_dt: f64) {
        if FRICTION {
            for l in 0..LANES {
                let (n, nd, ndd) = lateral_coef(lp, &self.coef(l), t, self.rel[l]);
                let f = fast_kinematics(lp.s_dot, lp.s_ddot, n, nd, ndd, lp.omega_z, lp.domega_z);
                self.kappa[l] = self.kappa[l].max((f.ay / f.v2).abs());
                self.costs(l, lp, n, f.v, wv_dt, wn_dt);
                (self.nd[l], self.q[l], self.v2[l], self.v[l]) = (nd, f.q, f.v2, f.v);
                (self.cc[l], self.sc[l], self.ax[l], self.ay[l]) = (f.cc, f.sc, f.ax, f.ay);
            }
            return;
        }
        let mut raise = false;
        for l in 0..LANES {
            let (n, nd, ndd) = lateral_coef(lp, &self.coef(l), t, self.rel[l]);
            let (sd, oz) = (lp.s_dot, lp.omega_z);
            let (q, _, v2, v) = speed_terms(sd, n, nd, oz);
            let w = lp.domega_z * sd * n + oz * nd;
            let y = lateral_numerator(sd, lp.s_ddot, nd, ndd, oz, q, w);
            raise |= may_raise(self.kappa[l], y, v2, v);
            self.costs(l, lp, n, v, wv_dt, wn_dt);
            (self.ay[l], self.v2[l], self.v[l]) = (y, v2, v);
        }
        if raise {
            for l in 0..LANES {
                // a_y = y · (1 / V), as in `fast_kinematics`.
                let ay = self.ay[l] * (1.0 / self.v[l]);
                self.kappa[l] = self.kappa[l].max((ay / self.v2[l]).abs());
            }
        }
    }

    /// Lane `l`'s lateral coefficients.
    #[inline(always)]
    fn coef(&self, l: usize) -> [f64; 6] {
        [
            self.c[0][l],
            self.c[1][l],
            self.c[2][l],
            self.c[3][l],
            self.c[4][l],
            self.c[5][l],
        ]
    }

    /// Lane `l`'s band maximum, speed and lateral costs at `lp` (its n and V there), and n.
    #[inline(always)]
    fn costs(&mut self, l: usize, lp: &LongPoint, n: f64, v: f64, wv_dt: f64, wn_dt: f64) {
        self.band[l] = self.band[l].max((lp.band_lo - n).max(n - lp.band_hi));
        let dv = (v - lp.v_rl) * lp.inv_v_rl;
        self.jv[l] += wv_dt * dv * dv;
        let dn = lp.n_rl - n;
        self.jn[l] += wn_dt * dn * dn;
        self.n[l] = n;
    }

    /// Lane `l`'s kinematics.
    #[inline(always)]
    fn fast(&self, l: usize) -> Fast {
        Fast {
            q: self.q[l],
            v2: self.v2[l],
            v: self.v[l],
            cc: self.cc[l],
            sc: self.sc[l],
            ax: self.ax[l],
            ay: self.ay[l],
        }
    }
}

/// Whether |κ| = |(y · (1 / V)) / V²| (a_y's numerator `y`) may exceed `kappa`, the lane's
/// maximum so far. False only where |y| ≤ b = κ V² V (1 − 1e-12) (three roundings), with b in
/// [1e-200, 1e200] and V² ≤ 1e40: then the exact quotient is at most κ (1 − 1e-12)(1 + 2⁻⁵³)³,
/// the three roundings of |κ| (no overflow, and an underflow's absolute error far below
/// κ · 1e-12 in that range) cannot lift it above κ, a representable number, and the maximum
/// stays κ bit for bit. NaN compares false, so such a lane is computed.
#[inline(always)]
fn may_raise(kappa: f64, y: f64, v2: f64, v: f64) -> bool {
    let bound = kappa * v2 * v * (1.0 - 1e-12);
    !((1e-200..=1e200).contains(&bound) && v2 <= 1e40 && y.abs() <= bound)
}

#[cfg(test)]
mod tests {
    use super::may_raise;
    use proptest::prelude::*;

    proptest! {
        /// Where `may_raise` says no, the curvature update keeps the maximum bit for bit: κ at
        /// and around the lane's own |κ| (within ±1e-11, where the margin decides), over the
        /// whole range of speeds and numerators (subnormal ones included).
        #[test]
        fn a_skipped_curvature_update_changes_nothing(
            lv2 in -18.0f64..41.0,
            ly in -320.0f64..300.0,
            sign in prop::bool::ANY,
            rel in -1e-11f64..1e-11,
            far in prop::bool::ANY,
            scale in 0.0f64..4.0,
        ) {
            let v2 = 10f64.powf(lv2).max(1e-18);
            let v = v2.sqrt();
            let y = if sign { -1.0 } else { 1.0 } * 10f64.powf(ly);
            let exact = ((y * (1.0 / v)) / v2).abs();
            let kappa = if far { exact * scale } else { exact * (1.0 + rel) };
            prop_assume!(kappa.is_finite());
            if !may_raise(kappa, y, v2, v) {
                prop_assert_eq!(kappa.max(exact).to_bits(), kappa.to_bits());
            }
        }
    }

    #[test]
    fn typical_lanes_skip_below_their_maximum_and_not_above() {
        // V = 80 m/s, |κ| = 0.005 1/m: y = κ V³.
        let (v, k) = (80.0f64, 0.005);
        let y = k * v * v * v;
        assert!(!may_raise(0.01, y, v * v, v));
        assert!(may_raise(0.004, y, v * v, v));
        assert!(may_raise(0.0, y, v * v, v));
        assert!(may_raise(0.01, f64::NAN, v * v, v));
    }
}
