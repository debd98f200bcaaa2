//! Steps 5–6: the soft feasibility checks, the choice of the plan (the cheapest valid
//! candidate, or the one nearest to the target end state) and its trajectory.

use crate::planner::kinematics::frenet_to_velocity;
use crate::planner::poly::Quintic;
use crate::planner::trajectory::TrajPoint;

use super::{CandStat, GripSource, PlanStats, Planner};

/// The violation measure of check `Q` (0 curvature, 1 track band, 2 friction, 3 collisions).
#[inline(always)]
fn measure<const Q: usize>(c: &CandStat) -> f64 {
    match Q {
        0 => c.kappa,
        1 => c.band,
        2 => c.friction,
        _ => c.collisions as f64,
    }
}

impl Planner {
    /// Step 5: the curvature, track-band, friction and collision checks in turn on the
    /// candidates still valid (into `valid`), each soft: if no candidate passes one, the
    /// least-violating one survives (`last.fallback`). The friction check first completes the
    /// friction measures the fused pass left unfinished. `last.valid`: the counts after each.
    pub(super) fn apply_checks(
        &mut self,
        grip: &GripSource<'_>,
        has_opponents: bool,
        last: &mut PlanStats,
    ) {
        let cfg = &self.cfg;
        let nc = cfg.candidates();
        let early = cfg.friction_filter;
        // (enabled, largest valid measure) of each check.
        let checks = [
            (true, cfg.kappa_max),
            (true, 0.0),
            (cfg.friction_filter, 0.0),
            (cfg.collision_check && has_opponents, 0.0),
        ];
        self.valid[..nc].fill(true);
        let deferred = self.grip_deferred();
        // Valid candidates after the checks so far.
        let mut count = nc;
        for (q, &(on, limit)) in checks.iter().enumerate() {
            if q == 2 && !deferred {
                self.complete_friction(nc, grip, early);
            }
            if on {
                let passed;
                (passed, count) = match q {
                    0 => self.apply_check(nc, measure::<0>, limit),
                    1 => self.apply_check(nc, measure::<1>, limit),
                    2 => self.apply_check(nc, measure::<2>, limit),
                    _ => self.apply_check(nc, measure::<3>, limit),
                };
                last.fallback |= !passed;
            }
            last.valid[q] = count;
        }
    }

    /// One soft check: drops the valid candidates whose `measure` exceeds `limit`; if none is
    /// within it, keeps only the one of the smallest measure (the first of equals) and returns
    /// false. Also returns how many stay valid.
    #[inline(always)]
    fn apply_check(
        &mut self,
        nc: usize,
        measure: impl Fn(&CandStat) -> f64,
        limit: f64,
    ) -> (bool, usize) {
        let mut any = false;
        let mut best = (f64::INFINITY, usize::MAX);
        for c in 0..nc {
            if !self.valid[c] {
                continue;
            }
            let m = measure(&self.stats[c]);
            if m < best.0 || best.1 == usize::MAX {
                best = (m, c);
            }
            any |= m <= limit;
        }
        if any {
            let mut count = 0;
            for (v, st) in self.valid[..nc].iter_mut().zip(&self.stats) {
                // Dropped only where the measure exceeds the limit (a NaN measure stays valid).
                *v &= measure(st).partial_cmp(&limit) != Some(std::cmp::Ordering::Greater);
                count += usize::from(*v);
            }
            (true, count)
        } else {
            for c in 0..nc {
                self.valid[c] = c == best.1;
            }
            (false, usize::from(best.1 != usize::MAX))
        }
    }

    /// Whether the grip cost is left to [`Self::choose_bounded`]: the soft cost without a
    /// friction filter or a target, where only the cheapest candidate's total matters.
    #[inline]
    pub(super) fn grip_deferred(&self) -> bool {
        !self.cfg.friction_filter && self.target.is_none()
    }

    /// Step 6: the plan ([`Self::choose_bounded`] when the grip cost was deferred, else
    /// [`Self::choose_full`]).
    pub(super) fn choose(&mut self, grip: &GripSource<'_>) -> usize {
        if self.grip_deferred() {
            self.choose_bounded(grip)
        } else {
            self.choose_full()
        }
    }

    /// The cheapest valid candidate by branch and bound, the same choice as
    /// [`Self::choose_full`] on fully evaluated costs: the valid candidates in the order of
    /// their cost without the grip term (then index), each one's grip cost summed only while
    /// the total stays within the best total so far (a candidate beyond it cannot win: its
    /// `j_grip` is then +∞), and none after the first whose cost without the grip term
    /// already exceeds the best (the grip term is ≥ 0). Most candidates never reach the
    /// friction test.
    fn choose_bounded(&mut self, grip: &GripSource<'_>) -> usize {
        let nc = self.cfg.candidates();
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        for c in 0..nc {
            if self.valid[c] {
                let st = &self.stats[c];
                order.push((st.j_v + st.j_n + st.j_p, c));
            }
        }
        let by = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let mut best = (f64::INFINITY, usize::MAX);
        // The first in that order is evaluated on its own; only those not beyond its total
        // can come next (the same candidates in the same order as sorting all: usually a
        // handful, so the sort is short).
        if let Some(&(base, c)) = order.iter().min_by(|a, b| by(a, b)) {
            best = (self.bounded_total(c, grip, base, best.0), c);
            let bound = best.0;
            order.retain(|&(b, k)| k != c && b.total_cmp(&bound).is_le());
        }
        order.sort_unstable_by(by);
        for &(base, c) in &order {
            if base > best.0 {
                break;
            }
            let total = self.bounded_total(c, grip, base, best.0);
            if total < best.0 || (total == best.0 && c < best.1) {
                best = (total, c);
            }
        }
        self.order = order;
        if best.1 == usize::MAX { 0 } else { best.1 }
    }

    /// Candidate `c`'s total with its grip cost summed against the bound `best`
    /// ([`Self::grip_cost_bounded`]; +∞ beyond it), the grip cost kept in its stats.
    fn bounded_total(&mut self, c: usize, grip: &GripSource<'_>, base: f64, best: f64) -> f64 {
        self.ensure_friction_terms(self.candidate(c).0, grip);
        let j_grip = self.grip_cost_bounded(c, grip, base, best);
        let st = &mut self.stats[c];
        st.j_grip = j_grip;
        st.friction_done = j_grip.is_finite();
        st.total()
    }

    /// The valid candidate nearest to the target (see [`Planner::set_target`]; without one,
    /// all are equally near) with its grip cost added to the distance, ties to the lower
    /// cost, then to the lower index. The grip cost keeps the target from overruling the
    /// grip: without a friction filter every candidate is valid, and a target beyond the
    /// belief's grip (top speed into a low-grip corner) would otherwise be driven into a spin.
    fn choose_full(&self) -> usize {
        let nc = self.cfg.candidates();
        let mut chosen = (f64::INFINITY, 0usize);
        let mut nearest = f64::INFINITY;
        for c in 0..nc {
            if self.valid[c] {
                let st = &self.stats[c];
                let j = st.total();
                let d = match self.target {
                    Some(_) => self.target_distance(c) + st.j_grip,
                    None => 0.0,
                };
                if d < nearest || (d == nearest && (j < chosen.0 || chosen.0.is_infinite())) {
                    chosen = (j, c);
                    nearest = d;
                }
            }
        }
        chosen.1
    }

    /// `Δn² + (ΔV / 5 m/s)²` from candidate `c`'s end point to the target (0 without one).
    #[inline]
    fn target_distance(&self, c: usize) -> f64 {
        match self.target {
            Some((n_t, v_t)) => {
                let (i, relative) = self.candidate(c);
                let nt = self.cfg.num_samples;
                let e = self.point(i, nt - 1, &self.lat_polys[c], relative);
                (e.n - n_t).powi(2) + ((e.v - v_t) / 5.0).powi(2)
            }
            None => 0.0,
        }
    }

    /// The cycle's statistics (`last`: the checks') with candidate `c` chosen.
    pub(super) fn record(&mut self, c: usize, grip: &GripSource<'_>, mut last: PlanStats) {
        last.chosen = c;
        last.cost = self.stats[c].parts();
        last.peak_utilisation = self.peak_utilisation(c, grip);
        self.last = last;
    }

    /// The output trajectory: candidate `c`'s samples.
    pub(super) fn emit(&mut self, c: usize) {
        let nt = self.cfg.num_samples;
        let (i, relative) = self.candidate(c);
        let poly = self.lat_polys[c];
        self.out.points.clear();
        for j in 0..nt {
            let p = self.point(i, j, &poly, relative);
            self.out.points.push(p);
        }
    }

    /// Sample `j` of candidate (longitudinal profile `i`, lateral `poly`).
    #[inline]
    pub(super) fn point(&self, i: usize, j: usize, poly: &Quintic, relative: bool) -> TrajPoint {
        let nt = self.cfg.num_samples;
        let lp = &self.long[i * nt + j];
        let [mut n, mut nd, mut ndd, _] = poly.eval(self.times[j]);
        if relative {
            n += lp.n_rl;
            nd += lp.n_dot_rl;
            ndd += lp.n_ddot_rl;
        }
        let k = frenet_to_velocity(lp.s_dot, lp.s_ddot, n, nd, ndd, lp.omega_z, lp.domega_z);
        TrajPoint {
            t: self.times[j],
            s: lp.s,
            s_dot: lp.s_dot,
            s_ddot: lp.s_ddot,
            n,
            n_dot: nd,
            n_ddot: ndd,
            v: k.v,
            chi: k.chi,
            ax: k.ax,
            ay: k.ay,
            kappa: k.kappa,
        }
    }
}
