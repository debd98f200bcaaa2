//! The friction check and the grip cost (Step 5, GripMap extension): the apparent accelerations
//! of a sample against the g-g-g-v limits scaled by θ, the octagon shortcut, the per-candidate
//! re-evaluation the fused pass leaves to the checks, and the exact peak utilisation.

use rayon::prelude::*;

use griprace_env_core::gg::{Limits, apparent_accelerations, utilisation_diamond};
use griprace_env_core::vehicle::G;

use super::fast::{Fast, fast_kinematics, lateral_at};
use super::{CandStat, GripSource, LongPoint, Planner};

impl Planner {
    /// θ at (s, n) from `grip`.
    #[inline]
    fn theta(grip: &GripSource<'_>, s: f64, n: f64) -> f64 {
        match grip {
            GripSource::Uniform(t) => *t,
            GripSource::Map(m) => m.lookup(s, n),
        }
    }

    /// Friction measures and grip costs of the candidates still valid (with `only_missing`:
    /// those the fused pass did not finish), rayon-parallel with `parallel`.
    fn friction_phase(
        &mut self,
        nc: usize,
        grip: &GripSource<'_>,
        early_exit: bool,
        only_missing: bool,
    ) {
        let mut stats = std::mem::take(&mut self.stats);
        {
            let this = &*self;
            let f = |(c, st): (usize, &mut CandStat)| {
                if this.valid[c] && !(only_missing && st.friction_done) {
                    let (fr, jg) = this.evaluate_friction(c, grip, early_exit);
                    st.friction = fr;
                    st.j_grip = jg;
                    st.friction_done = true;
                }
            };
            if self.cfg.parallel {
                stats[..nc].par_iter_mut().enumerate().for_each(f);
            } else {
                stats[..nc].iter_mut().enumerate().for_each(f);
            }
        }
        self.stats = stats;
    }

    /// The friction measures and grip costs of the candidates still valid that the fused pass
    /// left unfinished (they had failed a check the fallback then waived); with `early`, a
    /// candidate that fails the filter stops at its first failing point (its measure is then a
    /// lower bound, made exact here, for all, if every candidate fails).
    pub(super) fn complete_friction(&mut self, nc: usize, grip: &GripSource<'_>, early: bool) {
        self.friction_phase(nc, grip, early, true);
        let any_pass = (0..nc).any(|c| self.valid[c] && self.stats[c].friction <= 0.0);
        if early && !any_pass {
            self.friction_phase(nc, grip, false, false);
        }
    }

    /// θ below which no point of the map goes (the look-up shortcut's bound).
    #[inline]
    pub(super) fn theta_floor(grip: &GripSource<'_>) -> f64 {
        match grip {
            GripSource::Uniform(t) => *t,
            GripSource::Map(g) => g.theta_bounds().0,
        }
    }

    /// Apparent accelerations `(ã_x, ã_y, g̃)` of a point (env-core's `apparent_accelerations`,
    /// with sin/cos of χ from the kinematics and the track's terms precomputed per profile
    /// point; `friction_2d`: `(a_x, a_y, g)`).
    #[inline(always)]
    pub(super) fn apparent(&self, lp: &LongPoint, f: &Fast, n: f64, nd: f64) -> (f64, f64, f64) {
        if self.cfg.friction_2d {
            (f.ax, f.ay, G)
        } else {
            let [g0, g1, g2, g3] = lp.grav;
            (
                f.ax + g0 * f.cc + g1 * f.sc,
                f.ay + g2 * f.sc + g1 * f.cc,
                (2.0 * nd * lp.ox_sd + n * lp.ox_n - f.q * lp.oy_sd2 + g3).max(0.0),
            )
        }
    }

    /// One point's friction test under the θ-scaled limits: `(measure, overuse)`, the measure
    /// `−gg_abs_margin` inside the limits, else the largest excess over them plus the margin
    /// (the reference's test; > 0 fails the filter), the overuse `max(0, u − 1)` of the
    /// utilisation `u` (tyre diamond and drive limit, as `utilisation_diamond`). No
    /// trigonometry, and no look-up or power inside the inscribed L1 diamond at the map's
    /// smallest θ.
    #[inline(always)]
    fn friction_point(
        &self,
        lp: &LongPoint,
        f: &Fast,
        n: f64,
        nd: f64,
        grip: &GripSource<'_>,
        theta_lo: f64,
    ) -> (f64, f64) {
        let (axt, ayt, g) = self.apparent(lp, f, n, nd);
        let base = self.gg.diamond(f.v, g);
        if inside_l1(&base, axt, ayt, theta_lo) {
            return (-self.cfg.gg_abs_margin, 0.0);
        }
        let theta = match grip {
            GripSource::Uniform(t) => *t,
            GripSource::Map(g) => g.theta()[lp.row + g.column(n)],
        };
        self.friction_test(&base, axt, ayt, theta)
    }

    /// [`Self::friction_point`] after the shortcut, at the local θ.
    #[inline(always)]
    pub(super) fn friction_test(
        &self,
        base: &Limits,
        axt: f64,
        ayt: f64,
        theta: f64,
    ) -> (f64, f64) {
        let m = self.cfg.gg_abs_margin;
        // The shortcut's test at the local θ.
        if inside_l1(base, axt, ayt, theta) {
            return (-m, 0.0);
        }
        let (x, y) = (axt.abs(), ayt.abs());
        let (a, b, cx) = (
            theta * base.ax_min.abs(),
            theta * base.ay_max,
            theta * base.ax_max,
        );
        let (xp, yp) = ((x / a).powf(base.p), (y / b).powf(base.p));
        let drive = if axt > 0.0 { axt / cx } else { 0.0 };
        if xp + yp <= 1.0 && drive <= 1.0 {
            // u ≤ 1: inside the limits, so inside them plus the margin too.
            return (-m, 0.0);
        }
        // The overuse of the utilisation measure (`utilisation_diamond`): the tyre diamond and
        // the θ-scaled drive limit a_x,max (power at speed), whichever is exceeded more.
        let norm = if xp + yp > 1.0 {
            (xp + yp).powf(1.0 / base.p)
        } else {
            0.0
        };
        let over = norm.max(drive) - 1.0;
        // The reference's test with the absolute margin.
        let ry_p = if y >= b { 1.0 } else { yp };
        let avail = a * (1.0 - ry_p).max(1e-3).powf(1.0 / base.p);
        ((y - b - m).max(x - avail - m).max(axt - cx - m), over)
    }

    /// The friction measure and grip cost of candidate `c` alone (what the fused pass computes,
    /// for the candidates it left unfinished); with `early_exit` it stops at the first failing
    /// point.
    pub(super) fn evaluate_friction(
        &self,
        c: usize,
        grip: &GripSource<'_>,
        early_exit: bool,
    ) -> (f64, f64) {
        let nt = self.cfg.num_samples;
        let (mut friction, mut j_grip) = (f64::NEG_INFINITY, 0.0);
        self.walk_friction(c, grip, nt, |j, e, over| {
            friction = friction.max(e);
            if early_exit && e > 0.0 {
                j_grip = f64::INFINITY;
                return false;
            }
            if j + 1 < nt {
                j_grip += self.cfg.w_grip * over * self.dt(j);
            }
            true
        });
        (friction, j_grip)
    }

    /// Candidate `c`'s grip cost as [`Self::evaluate_friction`] sums it, or +∞ as soon as
    /// `base` plus the partial sum exceeds `best` (`base`: its other costs as
    /// `CandStat::total` adds them; the sum only grows, so it cannot be the cheapest then).
    pub(super) fn grip_cost_bounded(
        &self,
        c: usize,
        grip: &GripSource<'_>,
        base: f64,
        best: f64,
    ) -> f64 {
        let mut j_grip = 0.0;
        // The last point carries no Δt: the grip sum stops before it.
        self.walk_friction(c, grip, self.cfg.num_samples - 1, |j, _, over| {
            j_grip += self.cfg.w_grip * over * self.dt(j);
            if base + j_grip > best {
                j_grip = f64::INFINITY;
                return false;
            }
            true
        });
        j_grip
    }

    /// The friction test of candidate `c`'s first `points` samples in turn, each one's index,
    /// measure and overuse ([`Self::friction_point`]) to `visit`, until it returns false.
    fn walk_friction(
        &self,
        c: usize,
        grip: &GripSource<'_>,
        points: usize,
        mut visit: impl FnMut(usize, f64, f64) -> bool,
    ) {
        let nt = self.cfg.num_samples;
        let (i, relative) = self.candidate(c);
        let poly = self.lat_polys[c];
        let theta_lo = Self::theta_floor(grip);
        for (j, lp) in self.long[i * nt..i * nt + points].iter().enumerate() {
            let (n, nd, ndd) = lateral_at(lp, &poly, self.times[j], relative);
            let f = fast_kinematics(lp.s_dot, lp.s_ddot, n, nd, ndd, lp.omega_z, lp.domega_z);
            let (e, over) = self.friction_point(lp, &f, n, nd, grip, theta_lo);
            if !visit(j, e, over) {
                return;
            }
        }
    }

    /// Exact peak θ-scaled utilisation (`utilisation_diamond`) of candidate `c` of the last
    /// cycle under `grip`.
    pub(super) fn peak_utilisation(&self, c: usize, grip: &GripSource<'_>) -> f64 {
        let cfg = &self.cfg;
        let nt = cfg.num_samples;
        let (i, relative) = self.candidate(c);
        let poly = self.lat_polys[c];
        let mut u_peak: f64 = 0.0;
        for j in 0..nt {
            let p = self.point(i, j, &poly, relative);
            let tr = &self.track.sample(self.long[i * nt + j].s_wrapped);
            let (axt, ayt, g) = if cfg.friction_2d {
                (p.ax, p.ay, G)
            } else {
                let a = apparent_accelerations(tr, p.n, p.chi, p.v, p.ax, p.ay, false);
                (a.ax, a.ay, a.g)
            };
            let base = self.gg.diamond(p.v, g);
            let theta = Self::theta(grip, tr.s, p.n);
            u_peak = u_peak.max(utilisation_diamond(&base, theta, axt, ayt));
        }
        u_peak
    }
}

/// Whether `(ã_x, ã_y)` lies inside an octagon inscribed in the diamond of the limits scaled
/// by `theta`, and under its `a_x,max` (so u ≤ 1 there). In the normalised quadrant
/// `X = |ã_x|/θ|a_x,min|`, `Y = |ã_y|/θ a_y,max` the diamond `X^p + Y^p ≤ 1` is convex
/// (p ≥ 1) and holds (1, 0), (0, 1) and (c, c) with `c = 2^(−1/p)`, so it holds their hull;
/// `c_lb`, the chord of the concave `2^(−1/p)` over p ∈ [1, 2], is below c. The hull contains
/// the inscribed L1 diamond (c ≥ ½). Written without divisions (both limits > 0).
#[inline(always)]
fn inside_l1(base: &Limits, axt: f64, ayt: f64, theta: f64) -> bool {
    Octagon::new(base, axt, ayt).inside(theta)
}

/// [`inside_l1`]'s θ-free part for one point: `inside(θ)` is three products and comparisons.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Octagon {
    s1: f64,
    s2: f64,
    lim: f64,
    axt: f64,
    ax_max: f64,
}

impl Octagon {
    #[inline(always)]
    pub(super) fn new(base: &Limits, axt: f64, ayt: f64) -> Octagon {
        const CHORD: f64 = std::f64::consts::FRAC_1_SQRT_2 - 0.5;
        let c = 0.5 - 1e-9 + CHORD * (base.p.clamp(1.0, 2.0) - 1.0);
        let (a1, b1) = (base.ax_min.abs(), base.ay_max);
        let (xb, ya) = (axt.abs() * b1, ayt.abs() * a1);
        Octagon {
            s1: c * xb + (1.0 - c) * ya,
            s2: (1.0 - c) * xb + c * ya,
            lim: c * (a1 * b1),
            axt,
            ax_max: base.ax_max,
        }
    }

    #[inline(always)]
    pub(super) fn inside(&self, theta: f64) -> bool {
        let lim = theta * self.lim;
        self.s1 <= lim && self.s2 <= lim && self.axt <= theta * self.ax_max
    }
}
