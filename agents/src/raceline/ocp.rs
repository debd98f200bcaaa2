//! The minimum-lap-time OCP (the reference's offline racing-line OCP), solved in pure Rust by an
//! interior-point method with exact sparse first and second derivatives.
//!
//! * **Solver:** POUNCE (`pounce-rs` 0.14, pinned), an Ipopt-like interior-point method in pure
//!   Rust (measured during development: converges like Ipopt on this problem at 1.1–1.8× its time;
//!   ripopt was 2.4–7× slower). Options: monotone barrier from μ₀ = [`MU_INIT`], `solve_quality_audit = no` (the
//!   audit re-solves lap-time problems whose objective gradient looks small), exact Hessian.
//! * **Grid:** nodes `s_k = k·L/N`, `N = ceil(L/ds)`, closed: interval `N − 1` joins node
//!   `N − 1` to node 0, so the periodicity `X_0 = X_N` holds by construction.
//! * **Variables** per node: `[V, n, χ, a_x, a_y, j_x, j_y]` (the jerks act on the interval
//!   that starts at the node).
//! * **Integration:** trapezoidal collocation (not the reference's single RK4 step):
//!   `X_{k+1} − X_k − Δs/2·(f(X_k, U_k, s_k) + f(X_{k+1}, U_k, s_{k+1})) = 0`, and the cost
//!   `Σ Δs/2·(ℓ_k + ℓ_{k+1})` with `ℓ = 1/ṡ + w_j((j_x/ṡ)² + (j_y/ṡ)²)`; the lap-time part is
//!   exactly the trapezoid `Σ Δs·½(1/ṡ_k + 1/ṡ_{k+1})` the reference lap times are measured with.
//! * **Path constraints** per node (all `≥ 0`, θ = θ(s_k, n_k) from the map's smooth
//!   look-up, limits from [`GgDiff`]):
//!   `θ a_y,max ∓ ã_y`, `1 − (|ã_x|/(θ|a_x,min|))^p − (|ã_y|/(θ a_y,max))^p`,
//!   `θ·a_x,max − ã_x` (θ scales every limit, as in `env-core::gg::utilisation`). The second is the
//!   reference's feasibility test `a_x,avail(|ã_y|) − |ã_x| ≥ 0` rewritten without its clamps
//!   (identical set where `|ã_y| ≤ a_y,max`, except the reference's 1e-3 floor); its two `|·|` are
//!   smoothed as `√(x² + ε²)` with ε = [`ABS_EPS`] (`|x|^p` is not twice differentiable at 0
//!   otherwise); the lateral row is split in two smooth rows. The clamped form stalled the solver
//!   (restoration failure) on a low-θ zone.
//! * **Derivatives:** forward-mode dual numbers (`num-dual`): per interval a 12-variable block
//!   `(X_k, U_k, X_{k+1})`, per node a 5-variable block; assembled into the sparse Jacobian and
//!   the lower triangle of the Lagrangian Hessian with duplicates merged.
//! * **Smoothness:** every function the solver sees is C1 at least: a Newton-type method
//!   cycles on kinks. The g-g-g-v limits are bicubic Hermite patches over the table
//!   ([`GgDiff`], not the reference's bilinear interpolation); θ(s_k, n) at each node is the
//!   cubic Hermite interpolant in n through the map's smooth look-up at the lateral cell
//!   centres; both use shape-preserving slopes (no overshoot of the data).

#![allow(clippy::needless_range_loop)] // index loops over coupled arrays read clearer here

use std::cell::RefCell;
use std::collections::HashMap;
use std::f64::consts::FRAC_PI_2;
use std::rc::Rc;
use std::time::Instant;

use nalgebra::SVector;
use num_dual::{Dual2SVec64, DualNum, DualSVec64, hessian, jacobian};
use pounce_rs::prelude::{
    ApplicationReturnStatus, BoundsInfo, IndexStyle, IpoptApplication, IpoptCq, IpoptData, NlpInfo,
    Solution, SparsityRequest, StartingPoint, TNLP,
};

use super::{Raceline, RacelineOptions, SolveStatus};
use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::gripmap::GripMap;
use griprace_env_core::track::Track;
use griprace_env_core::vehicle::{G, VehicleParams};

/// Smoothing of `|x|` in the a_x,avail row: `|x| ≈ √(x² + ε²)` [m/s²].
pub const ABS_EPS: f64 = 1e-2;

/// Number of variables per node: `[V, n, χ, a_x, a_y, j_x, j_y]`.
const NV: usize = 7;
/// Number of states per node.
const NX: usize = 5;
/// Number of path-constraint rows per node.
const NP: usize = 4;
/// Initial barrier parameter of the monotone (Fiacco–McCormick) barrier strategy. Measured on
/// one core at 2 m (BENCHMARKS.md): against the adaptive strategy 67–93 instead of 71–121
/// iterations on Las Vegas, Yas Marina, Monza, Spielberg and IMS, up to 2× faster, and equal or
/// (by 0.2 %, another local optimum) faster laps; μ₀ = 1e-4 was slower on the road courses, the
/// default 0.1 slower everywhere.
const MU_INIT: f64 = 1e-3;
/// Ipopt's infinity.
const INF: f64 = 2e19;

/// A continuously differentiable evaluation of the margin-scaled diamond limits
/// `[a_x,min, a_x,max, a_y,max, p]` over (V, g̃), generic over the dual number type: bicubic
/// Hermite patches through the table's nodes (equal to the table there) with shape-preserving
/// slopes ([`pchip_slopes`] along V, along g̃, and of the V-slopes along g̃ for the twist),
/// held constant outside the grid.
///
/// The reference interpolates the tables bilinearly (CasADi `linear`), whose gradient jumps at
/// every grid line; a Newton-type solver then cycles wherever the speed sweeps across the V
/// grid (a road course: measured on Yas Marina, no convergence in 3000 iterations against 43
/// with kink-free limits). The spline keeps the table's values at its nodes and differs from
/// the bilinear surface between them by less than the spread of the neighbouring nodes.
#[derive(Debug, Clone)]
pub struct GgDiff {
    v: Vec<f64>,
    g: Vec<f64>,
    /// Per node (iv, ig) and quantity q: `[F, ∂F/∂V, ∂F/∂g̃, ∂²F/∂V∂g̃]`.
    node: Vec<[[f64; 4]; 4]>,
}

/// Shape-preserving (Fritsch–Carlson, as scipy's PCHIP) slopes at the nodes of `(x, y)`:
/// the Hermite interpolant through them is C1, monotone between monotone data and never
/// overshoots the data (a natural spline rings on the tables' failed fits).
fn pchip_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let del: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    if n == 2 {
        return vec![del[0]; 2];
    }
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        if del[k - 1] * del[k] > 0.0 {
            let (w1, w2) = (2.0 * h[k] + h[k - 1], h[k] + 2.0 * h[k - 1]);
            d[k] = (w1 + w2) / (w1 / del[k - 1] + w2 / del[k]);
        }
    }
    let end = |h0: f64, h1: f64, m0: f64, m1: f64| {
        let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
        if d.signum() != m0.signum() {
            0.0
        } else if m0.signum() != m1.signum() && d.abs() > 3.0 * m0.abs() {
            3.0 * m0
        } else {
            d
        }
    };
    d[0] = end(h[0], h[1], del[0], del[1]);
    d[n - 1] = end(h[n - 2], h[n - 3], del[n - 2], del[n - 3]);
    d
}

/// Cell, (dual) local coordinate in [0, 1] and cell width of `x` on the increasing axis `ax`;
/// clamped (a constant coordinate outside, so a spline over `ax` is constant there).
fn locate<D: DualNum<Primitive = f64> + Copy>(ax: &[f64], x: D) -> (usize, D, f64) {
    let last = ax.len() - 1;
    if last == 0 {
        return (0, D::from(0.0), 1.0);
    }
    let r = x.re();
    if r.is_nan() || r <= ax[0] {
        return (0, D::from(0.0), ax[1] - ax[0]);
    }
    if r >= ax[last] {
        return (last - 1, D::from(1.0), ax[last] - ax[last - 1]);
    }
    let i = (ax.partition_point(|&a| a <= r).saturating_sub(1)).min(last - 1);
    let h = ax[i + 1] - ax[i];
    (i, (x - ax[i]) / h, h)
}

/// The cubic Hermite interpolant over `x` with node values `y` and slopes `d`.
fn spline_eval<D: DualNum<Primitive = f64> + Copy>(x: &[f64], y: &[f64], d: &[f64], at: D) -> D {
    if x.len() == 1 {
        return D::from(y[0]);
    }
    let (i, t, h) = locate(x, at);
    let b = hermite(t);
    b[0] * y[i] + b[1] * (d[i] * h) + b[2] * y[i + 1] + b[3] * (d[i + 1] * h)
}

/// Cubic Hermite basis at `t ∈ [0, 1]`: `[h00, h10, h01, h11]` (h10, h11 per unit step).
fn hermite<D: DualNum<Primitive = f64> + Copy>(t: D) -> [D; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        t3 * 2.0 - t2 * 3.0 + 1.0,
        t3 - t2 * 2.0 + t,
        t2 * 3.0 - t3 * 2.0,
        t3 - t2,
    ]
}

impl GgDiff {
    /// Scales `t` by `1 − margin` (margin in [0, 1)) and builds the spline.
    pub fn new(t: &GgTables, margin: f64) -> Result<GgDiff> {
        if !(margin.is_finite() && (0.0..1.0).contains(&margin)) {
            return Err(Error::invalid(format!(
                "gg margin must lie in [0, 1), got {margin}"
            )));
        }
        let k = 1.0 - margin;
        let (v, g) = (t.v().to_vec(), t.g().to_vec());
        let (nv, ng) = (v.len(), g.len());
        let mut node = vec![[[0.0; 4]; 4]; nv * ng];
        for q in 0..4 {
            let f: Vec<f64> = (0..nv * ng)
                .map(|c| {
                    let l = t.limits_at(c / ng, c % ng);
                    let x = [l.ax_min, l.ax_max, l.ay_max, l.p][q];
                    if q == 3 { x } else { x * k }
                })
                .collect();
            let mut fv = vec![0.0; nv * ng];
            for ig in 0..ng {
                let col: Vec<f64> = (0..nv).map(|iv| f[iv * ng + ig]).collect();
                for (iv, d) in pchip_slopes(&v, &col).into_iter().enumerate() {
                    fv[iv * ng + ig] = d;
                }
            }
            for iv in 0..nv {
                let r = iv * ng..(iv + 1) * ng;
                let fg = pchip_slopes(&g, &f[r.clone()]);
                let fvg = pchip_slopes(&g, &fv[r]);
                for ig in 0..ng {
                    let c = iv * ng + ig;
                    node[c][q] = [f[c], fv[c], fg[ig], fvg[ig]];
                }
            }
        }
        Ok(GgDiff { v, g, node })
    }

    /// `[a_x,min, a_x,max, a_y,max, p]` at (V, g̃).
    pub fn diamond<D: DualNum<Primitive = f64> + Copy>(&self, v: D, g: D) -> [D; 4] {
        let ng = self.g.len();
        let (iv, tv, hv) = locate(&self.v, v);
        let (ig, tg, hg) = locate(&self.g, g);
        let (bv, bg) = (hermite(tv), hermite(tg));
        let (iv1, ig1) = ((iv + 1).min(self.v.len() - 1), (ig + 1).min(ng - 1));
        let corners = [
            (iv * ng + ig, bv[0], bv[1], bg[0], bg[1]),
            (iv * ng + ig1, bv[0], bv[1], bg[2], bg[3]),
            (iv1 * ng + ig, bv[2], bv[3], bg[0], bg[1]),
            (iv1 * ng + ig1, bv[2], bv[3], bg[2], bg[3]),
        ];
        std::array::from_fn(|q| {
            let mut acc = D::from(0.0);
            for &(c, av, dv, ag, dg) in &corners {
                let [f, fv, fg, fvg] = self.node[c][q];
                acc += av * ag * f
                    + dv * ag * (fv * hv)
                    + av * dg * (fg * hg)
                    + dv * dg * (fvg * hv * hg);
            }
            acc
        })
    }
}

/// Track data of one node.
#[derive(Debug, Clone, Copy)]
struct NodeTrack {
    s: f64,
    mu: f64,
    phi: f64,
    omega_x: f64,
    omega_y: f64,
    omega_z: f64,
    domega_x: f64,
    domega_z: f64,
    n_lo: f64,
    n_hi: f64,
}

/// ṡ = V cos χ/(1 − nΩ_z).
fn sdot<D: DualNum<Primitive = f64> + Copy>(x: &[D], nt: &NodeTrack) -> D {
    x[0] * x[2].cos() / (-(x[1] * nt.omega_z) + 1.0)
}

/// Apparent accelerations (ã_x, ã_y, g̃) on the ribbon (Lovato & Massaro 2022; the correct s̈
/// denominator, where the reference has `(1 + nΩ_z)²`).
fn apparent<D: DualNum<Primitive = f64> + Copy>(x: &[D], nt: &NodeTrack) -> [D; 3] {
    let (v, n, chi, ax, ay) = (x[0], x[1], x[2], x[3], x[4]);
    let (sm, cm) = nt.mu.sin_cos();
    let (sp, cp) = nt.phi.sin_cos();
    let (sc, cc) = (chi.sin(), chi.cos());
    let k = -(n * nt.omega_z) + 1.0;
    let sd = v * cc / k;
    let nd = v * sc;
    let v_chid = ay - v * sd * nt.omega_z;
    let sdd =
        ((ax * cc - sc * v_chid) * k + v * cc * (nd * nt.omega_z + n * sd * nt.domega_z)) / (k * k);
    let w_dot = nd * sd * nt.omega_x + n * sd * sd * nt.domega_x + n * sdd * nt.omega_x;
    let v_omega = v * sd * (sc * (-nt.omega_x) + cc * nt.omega_y);
    let g_raw = w_dot - v_omega + G * cm * cp;
    let g = if g_raw.re() > 0.0 {
        g_raw
    } else {
        D::from(0.0)
    };
    [
        ax + cc * (-G * sm) + sc * (G * cm * sp),
        ay + sc * (G * sm) + cc * (G * cm * sp),
        g,
    ]
}

/// `√(x² + ε²)`.
fn sabs<D: DualNum<Primitive = f64> + Copy>(x: D) -> D {
    (x * x + ABS_EPS * ABS_EPS).sqrt()
}

/// θ(s_k, ·) at one node as a function of n: the shape-preserving cubic Hermite interpolant
/// through the map's smooth look-up at the lateral cell centres.
#[derive(Debug, Clone, Copy)]
struct ThetaRow<'a> {
    n: &'a [f64],
    y: &'a [f64],
    d: &'a [f64],
}

/// The four path rows (all ≥ 0) at node `nt` with θ from `th`.
fn path_rows<D: DualNum<Primitive = f64> + Copy>(
    x: &[D],
    nt: &NodeTrack,
    gg: &GgDiff,
    th: Option<ThetaRow<'_>>,
) -> [D; NP] {
    let theta = match th {
        Some(r) => spline_eval(r.n, r.y, r.d, x[1]),
        None => D::from(1.0),
    };
    let [axt, ayt, gt] = apparent(x, nt);
    let [ax_min, ax_max, ay_max, p] = gg.diamond(x[0], gt);
    let aymax = ay_max * theta;
    let amin = ax_min.abs() * theta;
    // (|ã_x|/|a_x,min|)^p + (|ã_y|/a_y,max)^p ≤ 1: the a_x,avail row without its clamps (the
    // same set wherever |ã_y| ≤ a_y,max, which the first two rows enforce; the reference's
    // 1e-3 floor is dropped), smooth and without flat regions for the solver.
    let ry = sabs(ayt) / aymax;
    let rx = sabs(axt) / amin;
    let row3 = -(rx.ln() * p).exp() - (ry.ln() * p).exp() + 1.0;
    [aymax - ayt, aymax + ayt, row3, ax_max * theta - axt]
}

/// Spatial dynamics and running cost at one end of an interval: (dX/ds, ℓ).
fn dyn_cost<D: DualNum<Primitive = f64> + Copy>(
    x: &[D],
    u: &[D],
    nt: &NodeTrack,
    wj: f64,
) -> ([D; NX], D) {
    let sd = sdot(x, nt);
    let isd = sd.recip();
    let f = [
        x[3] * isd,
        x[0] * x[2].sin() * isd,
        x[4] * isd / x[0] - nt.omega_z,
        u[0] * isd,
        u[1] * isd,
    ];
    let (jx, jy) = (u[0] * isd, u[1] * isd);
    (f, isd + (jx * jx + jy * jy) * wj)
}

/// Continuity residuals and cost of one interval, `z = (X_k, U_k, X_{k+1})`.
fn interval<D: DualNum<Primitive = f64> + Copy>(
    z: &[D],
    a: &NodeTrack,
    b: &NodeTrack,
    ds: f64,
    wj: f64,
) -> ([D; NX], D) {
    let (x0, u, x1) = (&z[0..NX], &z[NX..NV], &z[NV..NV + NX]);
    let (f0, l0) = dyn_cost(x0, u, a, wj);
    let (f1, l1) = dyn_cost(x1, u, b, wj);
    let h = 0.5 * ds;
    let r = std::array::from_fn(|i| x1[i] - x0[i] - (f0[i] + f1[i]) * h);
    (r, (l0 + l1) * h)
}

/// The NLP (owned data: the solver wants a `'static` problem).
struct Ocp {
    nn: usize,
    ds: f64,
    wj: f64,
    nodes: Vec<NodeTrack>,
    gg: GgDiff,
    /// Lateral cell centres of the map (empty without a map).
    theta_n: Vec<f64>,
    /// Per node: θ at the lateral cell centres and the spline's slopes there.
    theta_rows: Vec<(Vec<f64>, Vec<f64>)>,
    v_max: f64,
    x0: Vec<f64>,
    /// Hessian positions of each interval block's lower-triangle pairs.
    h_int: Vec<Vec<usize>>,
    /// Hessian positions of each node block's lower-triangle pairs.
    h_node: Vec<Vec<usize>>,
    h_irow: Vec<i32>,
    h_jcol: Vec<i32>,
    result: Option<(Vec<f64>, f64)>,
}

impl Ocp {
    fn n_var(&self) -> usize {
        NV * self.nn
    }
    fn n_con(&self) -> usize {
        (NX + NP) * self.nn
    }
    /// Global variable indices of interval k's 12-variable block.
    fn cols_int(&self, k: usize) -> [usize; NV + NX] {
        let k1 = (k + 1) % self.nn;
        std::array::from_fn(|i| if i < NV { NV * k + i } else { NV * k1 + i - NV })
    }
    fn cols_node(&self, k: usize) -> [usize; NX] {
        std::array::from_fn(|i| NV * k + i)
    }
    fn theta(&self, k: usize) -> Option<ThetaRow<'_>> {
        (!self.theta_n.is_empty()).then(|| ThetaRow {
            n: &self.theta_n,
            y: &self.theta_rows[k].0,
            d: &self.theta_rows[k].1,
        })
    }

    fn build_hessian_structure(&mut self) {
        let mut map: HashMap<(usize, usize), usize> = HashMap::new();
        let (mut irow, mut jcol) = (Vec::new(), Vec::new());
        let mut add = |r: usize, c: usize| -> usize {
            let key = (r.max(c), r.min(c));
            *map.entry(key).or_insert_with(|| {
                irow.push(key.0 as i32);
                jcol.push(key.1 as i32);
                irow.len() - 1
            })
        };
        let mut h_int = Vec::with_capacity(self.nn);
        let mut h_node = Vec::with_capacity(self.nn);
        for k in 0..self.nn {
            let c = self.cols_int(k);
            let mut v = Vec::with_capacity(78);
            for i in 0..c.len() {
                for j in 0..=i {
                    v.push(add(c[i], c[j]));
                }
            }
            h_int.push(v);
            let c = self.cols_node(k);
            let mut v = Vec::with_capacity(15);
            for i in 0..c.len() {
                for j in 0..=i {
                    v.push(add(c[i], c[j]));
                }
            }
            h_node.push(v);
        }
        self.h_int = h_int;
        self.h_node = h_node;
        self.h_irow = irow;
        self.h_jcol = jcol;
    }

    fn z_int(&self, x: &[f64], k: usize) -> SVector<f64, 12> {
        let c = self.cols_int(k);
        SVector::from_fn(|i, _| x[c[i]])
    }
    fn z_node(&self, x: &[f64], k: usize) -> SVector<f64, 5> {
        SVector::from_fn(|i, _| x[NV * k + i])
    }

    fn objective(&self, x: &[f64]) -> f64 {
        (0..self.nn)
            .map(|k| {
                let z = self.z_int(x, k);
                let (a, b) = (&self.nodes[k], &self.nodes[(k + 1) % self.nn]);
                interval(z.as_slice(), a, b, self.ds, self.wj).1
            })
            .sum()
    }

    fn constraints(&self, x: &[f64], g: &mut [f64]) {
        for k in 0..self.nn {
            let z = self.z_int(x, k);
            let (a, b) = (&self.nodes[k], &self.nodes[(k + 1) % self.nn]);
            let (r, _) = interval(z.as_slice(), a, b, self.ds, self.wj);
            g[NX * k..NX * (k + 1)].copy_from_slice(&r);
            let xn = self.z_node(x, k);
            let th = self.theta(k);
            let p = path_rows(xn.as_slice(), a, &self.gg, th);
            let o = NX * self.nn + NP * k;
            g[o..o + NP].copy_from_slice(&p);
        }
    }

    fn gradient(&self, x: &[f64], gr: &mut [f64]) {
        gr.fill(0.0);
        for k in 0..self.nn {
            let z = self.z_int(x, k);
            let (a, b) = (&self.nodes[k], &self.nodes[(k + 1) % self.nn]);
            let (ds, wj) = (self.ds, self.wj);
            let (_, jac) = jacobian(
                |z: SVector<DualSVec64<12>, 12>| {
                    SVector::<DualSVec64<12>, 1>::from([interval(z.as_slice(), a, b, ds, wj).1])
                },
                &z,
            );
            for (i, &c) in self.cols_int(k).iter().enumerate() {
                gr[c] += jac[(0, i)];
            }
        }
    }

    /// Jacobian values in the order of [`Ocp::jac_structure`].
    fn jac_values(&self, x: &[f64], vals: &mut [f64]) {
        let mut p = 0;
        for k in 0..self.nn {
            let z = self.z_int(x, k);
            let (a, b) = (&self.nodes[k], &self.nodes[(k + 1) % self.nn]);
            let (ds, wj) = (self.ds, self.wj);
            let (_, jac) = jacobian(
                |z: SVector<DualSVec64<12>, 12>| {
                    SVector::<DualSVec64<12>, 5>::from(interval(z.as_slice(), a, b, ds, wj).0)
                },
                &z,
            );
            for r in 0..NX {
                for c in 0..NV + NX {
                    vals[p] = jac[(r, c)];
                    p += 1;
                }
            }
        }
        for k in 0..self.nn {
            let xn = self.z_node(x, k);
            let th = self.theta(k);
            let nt = &self.nodes[k];
            let gg = &self.gg;
            let (_, jac) = jacobian(
                |z: SVector<DualSVec64<5>, 5>| {
                    SVector::<DualSVec64<5>, 4>::from(path_rows(z.as_slice(), nt, gg, th))
                },
                &xn,
            );
            for r in 0..NP {
                for c in 0..NX {
                    vals[p] = jac[(r, c)];
                    p += 1;
                }
            }
        }
    }

    fn jac_structure(&self) -> (Vec<i32>, Vec<i32>) {
        let (mut ir, mut jc) = (Vec::new(), Vec::new());
        for k in 0..self.nn {
            let cols = self.cols_int(k);
            for r in 0..NX {
                for &c in &cols {
                    ir.push((NX * k + r) as i32);
                    jc.push(c as i32);
                }
            }
        }
        for k in 0..self.nn {
            let cols = self.cols_node(k);
            for r in 0..NP {
                for &c in &cols {
                    ir.push((NX * self.nn + NP * k + r) as i32);
                    jc.push(c as i32);
                }
            }
        }
        (ir, jc)
    }

    fn hess_values(&self, x: &[f64], sigma: f64, lam: &[f64], vals: &mut [f64]) {
        vals.fill(0.0);
        for k in 0..self.nn {
            let z = self.z_int(x, k);
            let (a, b) = (&self.nodes[k], &self.nodes[(k + 1) % self.nn]);
            let (ds, wj) = (self.ds, self.wj);
            let l: [f64; NX] = std::array::from_fn(|i| lam[NX * k + i]);
            let (_, _, h) = hessian(
                |z: SVector<Dual2SVec64<12>, 12>| {
                    let (r, c) = interval(z.as_slice(), a, b, ds, wj);
                    let mut s = c * sigma;
                    for i in 0..NX {
                        s += r[i] * l[i];
                    }
                    s
                },
                &z,
            );
            let pos = &self.h_int[k];
            let mut q = 0;
            for i in 0..NV + NX {
                for j in 0..=i {
                    vals[pos[q]] += h[(i, j)];
                    q += 1;
                }
            }
        }
        for k in 0..self.nn {
            let xn = self.z_node(x, k);
            let th = self.theta(k);
            let nt = &self.nodes[k];
            let gg = &self.gg;
            let o = NX * self.nn + NP * k;
            let l: [f64; NP] = std::array::from_fn(|i| lam[o + i]);
            let (_, _, h) = hessian(
                |z: SVector<Dual2SVec64<5>, 5>| {
                    let r = path_rows(z.as_slice(), nt, gg, th);
                    let mut s = r[0] * l[0];
                    for i in 1..NP {
                        s += r[i] * l[i];
                    }
                    s
                },
                &xn,
            );
            let pos = &self.h_node[k];
            let mut q = 0;
            for i in 0..NX {
                for j in 0..=i {
                    vals[pos[q]] += h[(i, j)];
                    q += 1;
                }
            }
        }
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut lo, mut hi) = (vec![-INF; self.n_var()], vec![INF; self.n_var()]);
        for (k, nt) in self.nodes.iter().enumerate() {
            let o = NV * k;
            lo[o] = 0.0;
            hi[o] = self.v_max;
            lo[o + 1] = nt.n_lo;
            hi[o + 1] = nt.n_hi;
            lo[o + 2] = -FRAC_PI_2;
            hi[o + 2] = FRAC_PI_2;
        }
        (lo, hi)
    }

    /// Largest violation of bounds, dynamics and path rows at `x`.
    fn max_violation(&self, x: &[f64]) -> f64 {
        let (lo, hi) = self.bounds();
        let mut v: f64 = 0.0;
        for i in 0..x.len() {
            v = v.max(lo[i] - x[i]).max(x[i] - hi[i]);
        }
        let mut g = vec![0.0; self.n_con()];
        self.constraints(x, &mut g);
        for (i, &gi) in g.iter().enumerate() {
            v = v.max(if i < NX * self.nn { gi.abs() } else { -gi });
        }
        v
    }
}

impl TNLP for Ocp {
    fn get_nlp_info(&mut self) -> Option<NlpInfo> {
        Some(NlpInfo {
            n: self.n_var() as i32,
            m: self.n_con() as i32,
            nnz_jac_g: ((NX * (NV + NX) + NP * NX) * self.nn) as i32,
            nnz_h_lag: self.h_irow.len() as i32,
            index_style: IndexStyle::C,
        })
    }

    fn get_bounds_info(&mut self, b: BoundsInfo<'_>) -> bool {
        let (lo, hi) = self.bounds();
        b.x_l.copy_from_slice(&lo);
        b.x_u.copy_from_slice(&hi);
        let nd = NX * self.nn;
        b.g_l[..nd].fill(0.0);
        b.g_u[..nd].fill(0.0);
        b.g_l[nd..].fill(0.0);
        b.g_u[nd..].fill(INF);
        true
    }

    fn get_starting_point(&mut self, sp: StartingPoint<'_>) -> bool {
        sp.x.copy_from_slice(&self.x0);
        true
    }

    fn eval_f(&mut self, x: &[f64], _new_x: bool) -> Option<f64> {
        let f = self.objective(x);
        f.is_finite().then_some(f)
    }

    fn eval_grad_f(&mut self, x: &[f64], _new_x: bool, grad_f: &mut [f64]) -> bool {
        self.gradient(x, grad_f);
        grad_f.iter().all(|v| v.is_finite())
    }

    fn eval_g(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> bool {
        self.constraints(x, g);
        g.iter().all(|v| v.is_finite())
    }

    fn eval_jac_g(&mut self, x: Option<&[f64]>, _new_x: bool, mode: SparsityRequest<'_>) -> bool {
        match mode {
            SparsityRequest::Structure { irow, jcol } => {
                let (ir, jc) = self.jac_structure();
                irow.copy_from_slice(&ir);
                jcol.copy_from_slice(&jc);
                true
            }
            SparsityRequest::Values { values } => match x {
                Some(x) => {
                    self.jac_values(x, values);
                    values.iter().all(|v| v.is_finite())
                }
                None => false,
            },
        }
    }

    fn eval_h(
        &mut self,
        x: Option<&[f64]>,
        _new_x: bool,
        obj_factor: f64,
        lambda: Option<&[f64]>,
        _new_lambda: bool,
        mode: SparsityRequest<'_>,
    ) -> bool {
        match mode {
            SparsityRequest::Structure { irow, jcol } => {
                irow.copy_from_slice(&self.h_irow);
                jcol.copy_from_slice(&self.h_jcol);
                true
            }
            SparsityRequest::Values { values } => match (x, lambda) {
                (Some(x), Some(l)) => {
                    self.hess_values(x, obj_factor, l, values);
                    values.iter().all(|v| v.is_finite())
                }
                _ => false,
            },
        }
    }

    /// After each iteration: a pending interrupt ([`griprace_env_core::cancel`]) stops the
    /// solve (status `UserRequestedStop`, reported as [`Error::Interrupted`]).
    fn intermediate_callback(
        &mut self,
        _stats: pounce_rs::IterStats,
        _d: &IpoptData,
        _q: &IpoptCq,
    ) -> bool {
        griprace_env_core::cancel::check("the raceline solve").is_ok()
    }

    fn finalize_solution(&mut self, sol: Solution<'_>, _d: &IpoptData, _q: &IpoptCq) {
        self.result = Some((sol.x.to_vec(), sol.obj_value));
    }
}

/// Solver diagnostics of one [`optimize_with_report`] call.
#[derive(Debug, Clone, PartialEq)]
pub struct OcpReport {
    /// The solver's return status (Debug form).
    pub status: String,
    /// Number of nodes N.
    pub nodes: usize,
    /// Number of NLP variables.
    pub n_var: usize,
    /// Number of NLP constraints.
    pub n_con: usize,
    /// Final objective (lap time + jerk regularisation) [s].
    pub objective: f64,
    /// Final dual infeasibility reported by the solver (scaled).
    pub dual_inf: f64,
    /// Final constraint violation reported by the solver.
    pub constr_viol: f64,
    /// Final complementarity reported by the solver.
    pub compl: f64,
    /// Whether the warm start came from the fixed-path speed profile (else a constant speed).
    pub profile_start: bool,
    /// Largest constraint violation of the starting point.
    pub start_violation: f64,
}

/// Builds the NLP for `track` with its starting point: the lateral path `start = (s, n)`
/// (interpolated, clamped into the band) if given, else the band centre, with the fixed-path
/// speed profile along it.
fn build(
    track: &Track,
    tables: &GgTables,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    opts: &RacelineOptions,
    start: Option<(&[f64], &[f64])>,
) -> Result<(Ocp, bool)> {
    opts.validate()?;
    if let Some(m) = gripmap {
        m.check_track(track)?;
    }
    let l = track.length();
    let nn = (l / opts.ds).ceil().max(3.0) as usize;
    let ds = l / nn as f64;
    let half = 0.5 * params.chassis.total_width + opts.safety_margin;
    let mut nodes = Vec::with_capacity(nn);
    for k in 0..nn {
        let s = k as f64 * ds;
        let t = track.sample(s);
        let (n_lo, n_hi) = (t.w_right + half, t.w_left - half);
        if n_lo >= n_hi {
            return Err(Error::invalid(format!(
                "raceline OCP: the track band is empty at s = {s:.1} m (w_r = {}, w_l = {}, half car + safety = {half})",
                t.w_right, t.w_left
            )));
        }
        nodes.push(NodeTrack {
            s,
            mu: t.mu,
            phi: t.phi,
            omega_x: t.omega_x,
            omega_y: t.omega_y,
            omega_z: t.omega_z,
            domega_x: t.domega_x,
            domega_z: t.domega_z,
            n_lo,
            n_hi,
        });
    }
    let v_max = opts.v_max.unwrap_or(params.chassis.v_max);
    let gg = GgDiff::new(tables, opts.gg_margin)?;
    let n_mid: Vec<f64> = match start {
        Some((ss, sn)) => {
            let path = start_path(ss, sn, l)?;
            nodes
                .iter()
                .map(|t| path(t.s).clamp(t.n_lo, t.n_hi))
                .collect()
        }
        None => nodes.iter().map(|t| 0.5 * (t.n_lo + t.n_hi)).collect(),
    };
    // Warm start: the fixed-path speed profile on that path, else a constant speed.
    let lookup = GgLookup::new(tables, opts.gg_margin, Edge::Clamp)?;
    let prof = super::speed_profile(track, &lookup, gripmap, params, &n_mid, opts)
        .ok()
        .filter(|r| r.v.len() == nn && r.v.iter().all(|v| v.is_finite() && *v > 0.5));
    let profile_start = prof.is_some();
    let mut x0 = vec![0.0; NV * nn];
    for (k, nt) in nodes.iter().enumerate() {
        let o = NV * k;
        let n = n_mid[k];
        let (v, chi, ax, ay) = match &prof {
            Some(r) => (r.v[k].min(v_max * 0.999), r.chi[k], r.ax[k], r.ay[k]),
            None => {
                let v = 20.0f64.min(0.5 * v_max);
                (v, 0.0, 0.0, v * v * nt.omega_z / (1.0 - n * nt.omega_z))
            }
        };
        x0[o..o + NX].copy_from_slice(&[v, n, chi, ax, ay]);
    }
    for k in 0..nn {
        let k1 = (k + 1) % nn;
        let (o, o1) = (NV * k, NV * k1);
        let sd = x0[o] * x0[o + 2].cos() / (1.0 - x0[o + 1] * nodes[k].omega_z);
        x0[o + 5] = sd * (x0[o1 + 3] - x0[o + 3]) / ds;
        x0[o + 6] = sd * (x0[o1 + 4] - x0[o + 4]) / ds;
    }
    let (theta_n, theta_rows) = match gripmap {
        Some(m) => {
            let g = m.grid();
            let cn: Vec<f64> = (0..g.n_lat()).map(|j| g.cell_center(0, j).1).collect();
            let rows = nodes
                .iter()
                .map(|nt| {
                    let y: Vec<f64> = cn.iter().map(|&n| m.lookup_smooth(nt.s, n)).collect();
                    let d = pchip_slopes(&cn, &y);
                    (y, d)
                })
                .collect();
            (cn, rows)
        }
        None => (Vec::new(), Vec::new()),
    };
    let mut ocp = Ocp {
        nn,
        ds,
        wj: opts.w_jerk,
        nodes,
        gg,
        theta_n,
        theta_rows,
        v_max,
        x0,
        h_int: Vec::new(),
        h_node: Vec::new(),
        h_irow: Vec::new(),
        h_jcol: Vec::new(),
        result: None,
    };
    ocp.build_hessian_structure();
    Ok((ocp, profile_start))
}

/// The lateral path n(s) through the nodes `(s, n)` of a closed lap of length `len`, linear
/// between them.
fn start_path<'a>(s: &'a [f64], n: &'a [f64], len: f64) -> Result<impl Fn(f64) -> f64 + 'a> {
    let m = s.len();
    let ok = m >= 2
        && n.len() == m
        && n.iter().all(|v| v.is_finite())
        && s.windows(2).all(|w| w[1] > w[0])
        && s[0] >= 0.0
        && s[m - 1] < len;
    if !ok {
        return Err(Error::invalid(format!(
            "raceline OCP: the start path must have as many s as n values (>= 2, {} and {} given), finite, s increasing in [0, {len:.1}) m",
            m,
            n.len()
        )));
    }
    Ok(move |x: f64| {
        let k = s.partition_point(|&v| v <= x);
        let (i0, s0) = if k == 0 {
            (m - 1, s[m - 1] - len)
        } else {
            (k - 1, s[k - 1])
        };
        let (i1, s1) = if k == m { (0, s[0] + len) } else { (k, s[k]) };
        n[i0] + (x - s0) / (s1 - s0) * (n[i1] - n[i0])
    })
}

/// The minimum-lap-time raceline (the reference's offline OCP) under the θ-scaled g-g-g-v limits
/// (θ ≡ 1 without a map); see the module docs for the formulation. Errors: invalid options,
/// an empty track band, or a solver failure (status and iteration count in the message).
pub fn optimize(
    track: &Track,
    tables: &GgTables,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    opts: &RacelineOptions,
) -> Result<Raceline> {
    optimize_with_report(track, tables, gripmap, params, opts).map(|(r, _)| r)
}

/// [`optimize_with_report`] started from the lateral path through the nodes
/// `(start_s, start_n)` (e.g. the raceline under another map of the same track, any node
/// spacing) instead of the band centre: the same NLP, a starting point nearer its solution. On
/// a patchy map the solver converges many times faster from a line near the optimum, and may
/// end in another local optimum than from the centre.
pub fn optimize_from(
    track: &Track,
    tables: &GgTables,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    opts: &RacelineOptions,
    start_s: &[f64],
    start_n: &[f64],
) -> Result<(Raceline, OcpReport)> {
    solve(
        track,
        tables,
        gripmap,
        params,
        opts,
        Some((start_s, start_n)),
    )
}

/// [`optimize`] plus the solver's diagnostics.
pub fn optimize_with_report(
    track: &Track,
    tables: &GgTables,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    opts: &RacelineOptions,
) -> Result<(Raceline, OcpReport)> {
    solve(track, tables, gripmap, params, opts, None)
}

/// Builds the NLP (from `start`'s path, else the band centre) and solves it.
fn solve(
    track: &Track,
    tables: &GgTables,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    opts: &RacelineOptions,
    start: Option<(&[f64], &[f64])>,
) -> Result<(Raceline, OcpReport)> {
    let t0 = Instant::now();
    super::profile::check_grid(track, opts.ds)?;
    let (ocp, profile_start) = build(track, tables, gripmap, params, opts, start)?;
    let (nn, ds) = (ocp.nn, ocp.ds);
    let start_violation = ocp.max_violation(&ocp.x0);
    let (n_var, n_con) = (ocp.n_var(), ocp.n_con());
    let mut app = IpoptApplication::new();
    let opt_err =
        |e: &dyn std::fmt::Debug| Error::invalid(format!("raceline OCP: solver option: {e:?}"));
    {
        let o = app.options_mut();
        o.set_numeric_value("tol", opts.tol, true, false)
            .map_err(|e| opt_err(&e))?;
        o.set_numeric_value("acceptable_tol", opts.tol.max(1e-4), true, false)
            .map_err(|e| opt_err(&e))?;
        o.set_integer_value(
            "max_iter",
            opts.max_iter.min(i32::MAX as usize) as i32,
            true,
            false,
        )
        .map_err(|e| opt_err(&e))?;
        o.set_string_value("mu_strategy", "monotone", true, false)
            .map_err(|e| opt_err(&e))?;
        o.set_numeric_value("mu_init", MU_INIT, true, false)
            .map_err(|e| opt_err(&e))?;
        o.set_string_value("solve_quality_audit", "no", true, false)
            .map_err(|e| opt_err(&e))?;
        o.set_integer_value("print_level", opts.print_level.clamp(0, 12), true, false)
            .map_err(|e| opt_err(&e))?;
        for (name, value) in &opts.solver_options {
            // Ipopt's option kinds are fixed per name: try integer, then number, then string.
            let mut r = Err(None);
            if let Ok(i) = value.parse::<i32>() {
                r = o.set_integer_value(name, i, true, false).map_err(Some);
            }
            if r.is_err()
                && let Ok(x) = value.parse::<f64>()
            {
                r = o.set_numeric_value(name, x, true, false).map_err(Some);
            }
            if r.is_err() {
                r = o.set_string_value(name, value, true, false).map_err(Some);
            }
            r.map_err(|e| {
                Error::invalid(format!(
                    "raceline OCP: solver option {name} = {value:?} rejected: {e:?}"
                ))
            })?;
        }
    }
    app.initialize().map_err(|e| {
        Error::solver(
            format!("{e:?}"),
            0,
            "raceline OCP: solver initialisation failed",
        )
    })?;
    let prob = Rc::new(RefCell::new(ocp));
    let status = app.optimize_tnlp(Rc::clone(&prob) as Rc<RefCell<dyn TNLP>>);
    let stats = app.statistics();
    let iterations = stats.iteration_count.max(0) as usize;
    // A stop asked for while the solver was in a phase that does not report it as such (e.g.
    // its feasibility restoration) is still an interruption, not a solver failure.
    if matches!(status, ApplicationReturnStatus::UserRequestedStop)
        || griprace_env_core::cancel::requested()
    {
        return Err(Error::Interrupted(format!(
            "the raceline solve, after {iterations} iterations"
        )));
    }
    let sstatus = match status {
        ApplicationReturnStatus::SolveSucceeded => SolveStatus::Optimal,
        ApplicationReturnStatus::SolvedToAcceptableLevel => SolveStatus::Acceptable,
        other => {
            return Err(Error::solver(
                format!("{other:?}"),
                iterations,
                format!(
                    "raceline OCP: solver failed (start violation {start_violation:.3e}, profile start {profile_start})"
                ),
            ));
        }
    };
    let ocp = prob.borrow();
    let Some((x, obj)) = ocp.result.clone() else {
        return Err(Error::solver(
            format!("{status:?}"),
            iterations,
            "raceline OCP: the solver returned no solution",
        ));
    };
    let max_violation = ocp.max_violation(&x);
    let col = |i: usize| -> Vec<f64> { (0..nn).map(|k| x[NV * k + i]).collect() };
    let (v, n, chi, ax, ay, jx, jy) = (col(0), col(1), col(2), col(3), col(4), col(5), col(6));
    let inv_sd: Vec<f64> = (0..nn)
        .map(|k| (1.0 - n[k] * ocp.nodes[k].omega_z) / (v[k] * chi[k].cos()))
        .collect();
    let mut t = vec![0.0; nn];
    for k in 1..nn {
        t[k] = t[k - 1] + 0.5 * ds * (inv_sd[k - 1] + inv_sd[k]);
    }
    let lap_time = t[nn - 1] + 0.5 * ds * (inv_sd[nn - 1] + inv_sd[0]);
    let s = ocp.nodes.iter().map(|nt| nt.s).collect();
    let line = Raceline {
        s,
        v,
        n,
        chi,
        ax,
        ay,
        jx,
        jy,
        t,
        lap_time,
        status: sstatus,
        iterations,
        solve_time_s: t0.elapsed().as_secs_f64(),
        max_violation,
    };
    let report = OcpReport {
        status: format!("{status:?}"),
        nodes: nn,
        n_var,
        n_con,
        objective: obj,
        dual_inf: stats.final_dual_inf,
        constr_viol: stats.final_constr_viol,
        compl: stats.final_compl,
        profile_start,
        start_violation,
    };
    Ok((line, report))
}

/// Checks the exact derivatives of the NLP against central finite differences at the starting
/// point perturbed by a deterministic pseudo-random offset of relative size `perturb`; returns
/// the largest relative error `|exact − fd| / (1 + |exact|)` over the objective gradient, the
/// constraint Jacobian and the Lagrangian Hessian (multipliers pseudo-random in [−1, 1]).
pub fn derivative_check(
    track: &Track,
    tables: &GgTables,
    gripmap: Option<&GripMap>,
    params: &VehicleParams,
    opts: &RacelineOptions,
    perturb: f64,
) -> Result<f64> {
    let (ocp, _) = build(track, tables, gripmap, params, opts, None)?;
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut x = ocp.x0.clone();
    for (i, xi) in x.iter_mut().enumerate() {
        let scale = if i % NV == 0 { 0.1 } else { 1.0 };
        *xi += perturb * scale * rnd() * (1.0 + xi.abs());
    }
    let (nv, nc) = (ocp.n_var(), ocp.n_con());
    let lam: Vec<f64> = (0..nc).map(|_| rnd()).collect();
    let sigma = 0.7;
    let h = 1e-6;
    let mut err: f64 = 0.0;
    let rel = |a: f64, b: f64| (a - b).abs() / (1.0 + a.abs());
    // Gradient.
    let mut gr = vec![0.0; nv];
    ocp.gradient(&x, &mut gr);
    // Jacobian, dense by columns from the sparse values.
    let (ir, jc) = ocp.jac_structure();
    let mut jv = vec![0.0; ir.len()];
    ocp.jac_values(&x, &mut jv);
    let mut jd: HashMap<(usize, usize), f64> = HashMap::new();
    for p in 0..ir.len() {
        *jd.entry((ir[p] as usize, jc[p] as usize)).or_insert(0.0) += jv[p];
    }
    let mut hv = vec![0.0; ocp.h_irow.len()];
    ocp.hess_values(&x, sigma, &lam, &mut hv);
    let mut hd: HashMap<(usize, usize), f64> = HashMap::new();
    for p in 0..hv.len() {
        hd.insert((ocp.h_irow[p] as usize, ocp.h_jcol[p] as usize), hv[p]);
    }
    // Lagrangian gradient for the Hessian check.
    let lag_grad = |x: &[f64]| -> Vec<f64> {
        let mut g = vec![0.0; nv];
        ocp.gradient(x, &mut g);
        let mut jv = vec![0.0; ir.len()];
        ocp.jac_values(x, &mut jv);
        let mut out: Vec<f64> = g.iter().map(|v| v * sigma).collect();
        for p in 0..ir.len() {
            out[jc[p] as usize] += lam[ir[p] as usize] * jv[p];
        }
        out
    };
    let mut gp = vec![0.0; nc];
    let mut gm = vec![0.0; nc];
    // Check the columns of a window of nodes (the first 3 and the last 2: the seam).
    let nodes: Vec<usize> = vec![0, 1, 2, ocp.nn - 2, ocp.nn - 1];
    for &k in &nodes {
        for i in 0..NV {
            let c = NV * k + i;
            let hc = h * (1.0 + x[c].abs());
            let mut xp = x.clone();
            xp[c] += hc;
            let mut xm = x.clone();
            xm[c] -= hc;
            let fd = (ocp.objective(&xp) - ocp.objective(&xm)) / (2.0 * hc);
            err = err.max(rel(gr[c], fd));
            ocp.constraints(&xp, &mut gp);
            ocp.constraints(&xm, &mut gm);
            for r in 0..nc {
                let fd = (gp[r] - gm[r]) / (2.0 * hc);
                let ex = jd.get(&(r, c)).copied().unwrap_or(0.0);
                if fd.abs() > 1e-12 || ex != 0.0 {
                    err = err.max(rel(ex, fd));
                }
            }
            let (lp, lm) = (lag_grad(&xp), lag_grad(&xm));
            for r in 0..nv {
                let fd = (lp[r] - lm[r]) / (2.0 * hc);
                let ex = hd.get(&(r.max(c), r.min(c))).copied().unwrap_or(0.0);
                if fd.abs() > 1e-12 || ex != 0.0 {
                    err = err.max(rel(ex, fd));
                }
            }
        }
    }
    Ok(err)
}
