//! The candidates' lateral samples and velocity-frame kinematics without trigonometry, the
//! arithmetic of the fused evaluation and of the friction re-evaluation.

use crate::planner::poly::Quintic;

use super::LongPoint;

/// [`lateral_at`] from raw quintic coefficients, `rel` 1 (raceline-relative) or 0.
#[inline(always)]
pub(super) fn lateral_coef(lp: &LongPoint, c: &[f64; 6], t: f64, rel: f64) -> (f64, f64, f64) {
    let [n, nd, ndd, _] = Quintic { c: *c }.eval(t);
    (
        n + rel * lp.n_rl,
        nd + rel * lp.n_dot_rl,
        ndd + rel * lp.n_ddot_rl,
    )
}

/// Lateral sample at `t` of a candidate with profile point `lp`, lateral `poly`, `relative`
/// to the racing line or not: (n, ṅ, n̈).
#[inline(always)]
pub(super) fn lateral_at(
    lp: &LongPoint,
    poly: &Quintic,
    t: f64,
    relative: bool,
) -> (f64, f64, f64) {
    lateral_coef(lp, &poly.c, t, if relative { 1.0 } else { 0.0 })
}

/// Velocity-frame kinematics without trigonometry: V², V, cos χ, sin χ, a_x, a_y
/// (Step 4 of the reference's sampling planner, see ARCHITECTURE.md, References; equal to
/// [`frenet_to_velocity`](crate::planner::kinematics::frenet_to_velocity)).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Fast {
    pub(super) q: f64,
    pub(super) v2: f64,
    pub(super) v: f64,
    pub(super) cc: f64,
    pub(super) sc: f64,
    pub(super) ax: f64,
    pub(super) ay: f64,
}

#[inline(always)]
pub(super) fn fast_kinematics(
    sd: f64,
    sdd: f64,
    n: f64,
    nd: f64,
    ndd: f64,
    oz: f64,
    doz: f64,
) -> Fast {
    let (q, qsd, v2, v) = speed_terms(sd, n, nd, oz);
    let iv = 1.0 / v;
    let w = doz * sd * n + oz * nd;
    let ax = (sd * sdd * q * q - sd * sd * q * w + nd * ndd) * iv;
    let ay = lateral_numerator(sd, sdd, nd, ndd, oz, q, w) * iv;
    Fast {
        q,
        v2,
        v,
        cc: qsd * iv,
        sc: nd * iv,
        ax,
        ay,
    }
}

/// `q = 1 − nΩ_z`, `q ṡ`, V² (at least 1e-18) and V of [`fast_kinematics`].
#[inline(always)]
pub(super) fn speed_terms(sd: f64, n: f64, nd: f64, oz: f64) -> (f64, f64, f64, f64) {
    let q = 1.0 - n * oz;
    let qsd = q * sd;
    let v2 = (qsd * qsd + nd * nd).max(1e-18);
    (q, qsd, v2, v2.sqrt())
}

/// `a_y · V` of [`fast_kinematics`] (`w = Ω′_z ṡ n + Ω_z ṅ`): a_y is this times `1 / V`.
#[inline(always)]
pub(super) fn lateral_numerator(
    sd: f64,
    sdd: f64,
    nd: f64,
    ndd: f64,
    oz: f64,
    q: f64,
    w: f64,
) -> f64 {
    sd * nd * (w + oz * nd) - sdd * nd * q + sd * sd * sd * oz * q * q + sd * ndd * q
}
