//! Step 3: the lateral candidates. Per longitudinal profile, end offsets evenly across the
//! track band plus the racing line's, end headings and lateral accelerations interpolated
//! between the boundaries' and the line's, and the quintics to them, absolute and (with
//! `relative_generation`) relative to the racing line.

use crate::planner::poly::Quintic;

use super::{Cycle, EgoState, Planner, linspace_into};

/// The end of a longitudinal profile's horizon: the band for the car's centre, the track's
/// edges and Ω_z, and the headings of the right boundary, the racing line and the left
/// boundary there.
#[derive(Debug, Clone, Copy)]
struct ProfileEnd {
    w_right: f64,
    w_left: f64,
    omega_z: f64,
    lo: f64,
    hi: f64,
    chi_rb: f64,
    chi_rl: f64,
    chi_lb: f64,
}

impl Planner {
    /// Step 3: the lateral quintic of every candidate, into `lat_polys` (numbered as in
    /// [`Planner::candidate_cost`]).
    pub(super) fn lateral_profiles(&mut self, ego: &EgoState, cycle: &Cycle) {
        let cfg = &self.cfg;
        let (nt, nl, nlat) = (cfg.num_samples, cfg.v_samples, cfg.n_samples);
        let n_sets = if cfg.relative_generation { 2 } else { 1 };
        let mut n_end = vec_stack::<64>(nlat);
        for i in 0..nl {
            let end = self.profile_end(i, cycle.half_w);
            linspace_into(end.lo, end.hi, nlat - 1, n_end.as_mut_slice());
            n_end.as_mut_slice()[nlat - 1] = self.long[i * nt + nt - 1].n_rl;
            for k in 0..nlat {
                let n_e = n_end.as_slice()[k];
                // The end state is the same for both sets; only the quintic differs.
                let (nd_e, ndd_e) = self.lateral_end(i, &end, n_e);
                for set in 0..n_sets {
                    let c = (set * nl + i) * nlat + k;
                    self.lat_polys[c] = self.lateral_poly(ego, i, n_e, nd_e, ndd_e, set == 1);
                }
            }
        }
    }

    /// The end of profile `i`'s horizon: the band `half_w` inside the track's edges (its middle
    /// where the track is narrower) and the headings there.
    #[inline]
    fn profile_end(&self, i: usize, half_w: f64) -> ProfileEnd {
        let nt = self.cfg.num_samples;
        let last = &self.long[i * nt + nt - 1];
        let tr_e = &self.track.sample(last.s_wrapped);
        let s_e = self.track.wrap_s(last.s);
        let (lo, hi) = (tr_e.w_right + half_w, tr_e.w_left - half_w);
        let (lo, hi) = if lo < hi {
            (lo, hi)
        } else {
            (0.5 * (lo + hi), 0.5 * (lo + hi))
        };
        // Boundary headings relative to the reference line: tan χ_b = w′/(1 − wΩ_z).
        let h = 0.5;
        let (tp, tm) = (self.track.sample(s_e + h), self.track.sample(s_e - h));
        let chi_lb =
            ((tp.w_left - tm.w_left) / (2.0 * h) / (1.0 - tr_e.w_left * tr_e.omega_z)).atan();
        let chi_rb =
            ((tp.w_right - tm.w_right) / (2.0 * h) / (1.0 - tr_e.w_right * tr_e.omega_z)).atan();
        let chi_rl = self.line.at(s_e).chi;
        ProfileEnd {
            w_right: tr_e.w_right,
            w_left: tr_e.w_left,
            omega_z: tr_e.omega_z,
            lo,
            hi,
            chi_rb,
            chi_rl,
            chi_lb,
        }
    }

    /// The lateral rate and acceleration at the end offset `n_e` of profile `i` (end `end`):
    /// its heading and lateral acceleration piecewise-linear in `n_e` between the right
    /// boundary's, the racing line's and the left boundary's.
    #[inline]
    fn lateral_end(&self, i: usize, end: &ProfileEnd, n_e: f64) -> (f64, f64) {
        let nt = self.cfg.num_samples;
        let last = &self.long[i * nt + nt - 1];
        let tr_e = end;
        let chi_e = three_knots(
            n_e,
            [
                (tr_e.w_right, end.chi_rb),
                (last.n_rl, end.chi_rl),
                (tr_e.w_left, end.chi_lb),
            ],
        );
        let nd_e = last.s_dot * chi_e.tan() * (1.0 - tr_e.omega_z * n_e);
        let ndd_e = three_knots(
            n_e,
            [
                (tr_e.w_right, 0.0),
                (last.n_rl, last.n_ddot_rl),
                (tr_e.w_left, 0.0),
            ],
        );
        (nd_e, ndd_e)
    }

    /// The lateral quintic from `ego` to the end state (`n_e`, `nd_e`, `ndd_e`) of profile
    /// `i` ([`Self::lateral_end`]; `relative`: the offset from the racing line).
    #[inline]
    fn lateral_poly(
        &self,
        ego: &EgoState,
        i: usize,
        n_e: f64,
        nd_e: f64,
        ndd_e: f64,
        relative: bool,
    ) -> Quintic {
        let (nt, big_t) = (self.cfg.num_samples, self.cfg.horizon);
        let last = &self.long[i * nt + nt - 1];
        let first = &self.long[i * nt];
        if relative {
            Quintic::from_bc(
                ego.n - first.n_rl,
                ego.n_dot - first.n_dot_rl,
                ego.n_ddot - first.n_ddot_rl,
                n_e - last.n_rl,
                nd_e - last.n_dot_rl,
                ndd_e - last.n_ddot_rl,
                big_t,
            )
        } else {
            Quintic::from_bc(ego.n, ego.n_dot, ego.n_ddot, n_e, nd_e, ndd_e, big_t)
        }
    }
}

/// Piecewise-linear through (x0, y0), (x1, y1), (x2, y2) (x0 < x2; clamped outside).
fn three_knots(x: f64, k: [(f64, f64); 3]) -> f64 {
    let seg = |(xa, ya): (f64, f64), (xb, yb): (f64, f64)| {
        if (xb - xa).abs() < 1e-12 {
            ya
        } else {
            ya + (yb - ya) * ((x - xa) / (xb - xa)).clamp(0.0, 1.0)
        }
    };
    if x <= k[1].0 {
        seg(k[0], k[1])
    } else {
        seg(k[1], k[2])
    }
}

/// A small fixed-capacity stack buffer (no heap allocation per cycle for the end offsets).
struct StackBuf<const N: usize> {
    buf: [f64; N],
    heap: Vec<f64>,
    len: usize,
}

fn vec_stack<const N: usize>(len: usize) -> StackBuf<N> {
    StackBuf {
        buf: [0.0; N],
        heap: if len > N { vec![0.0; len] } else { Vec::new() },
        len,
    }
}

impl<const N: usize> StackBuf<N> {
    fn as_slice(&self) -> &[f64] {
        if self.len > N {
            &self.heap
        } else {
            &self.buf[..self.len]
        }
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        if self.len > N {
            &mut self.heap
        } else {
            &mut self.buf[..self.len]
        }
    }
}
