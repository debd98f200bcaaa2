//! The planner's closed-form profiles and its Frenet → velocity-frame kinematics
//! (the reference's sampling planner, Ögretmen et al. 2024): boundary conditions, derivatives
//! against finite differences, and the kinematics against a Cartesian ground truth on a circle and
//! a clothoid.

use std::f64::consts::PI;

use griprace_agents::planner::kinematics::{VelFrame, frenet_to_velocity};
use griprace_agents::planner::poly::{Quartic, Quintic};
use proptest::prelude::*;

/// Boundary conditions must hold to this, relative to the magnitudes involved.
const BC_TOL: f64 = 1e-9;
/// Kinematics must match the Cartesian ground truth to this, relative to the magnitudes.
const KIN_TOL: f64 = 1e-5;

/// Panics unless `|got − want| ≤ tol · max(1, scale)`.
#[track_caller]
fn assert_close(what: &str, got: f64, want: f64, scale: f64, tol: f64) {
    let bound = tol * scale.max(1.0);
    assert!(
        (got - want).abs() <= bound,
        "{what}: got {got:e}, want {want:e} (error {:e} > {bound:e})",
        (got - want).abs()
    );
}

/// Fourth-order central differences at `t`: `(f'(t), f''(t))`.
fn central_diff(f: impl Fn(f64) -> f64, t: f64, h: f64) -> (f64, f64) {
    let (m2, m1, z, p1, p2) = (f(t - 2.0 * h), f(t - h), f(t), f(t + h), f(t + 2.0 * h));
    let d1 = (m2 - 8.0 * m1 + 8.0 * p1 - p2) / (12.0 * h);
    let d2 = (-m2 + 16.0 * m1 - 30.0 * z + 16.0 * p1 - p2) / (12.0 * h * h);
    (d1, d2)
}

// ---------------------------------------------------------------------------------------------
// Polynomials
// ---------------------------------------------------------------------------------------------

/// The quartic from these BCs meets them at `t = 0` and `t = T`.
fn check_quartic_bc(x0: f64, v0: f64, a0: f64, v_end: f64, a_end: f64, t_end: f64) {
    let q = Quartic::from_bc(x0, v0, a0, v_end, a_end, t_end);
    let [x, v, a, _] = q.eval(0.0);
    assert_eq!((x, v, a), (x0, v0, a0), "quartic start state");
    let [_, v, a, _] = q.eval(t_end);
    let scale = v0.abs() + a0.abs() * t_end + v_end.abs() + a_end.abs() * t_end;
    assert_close("quartic v(T)", v, v_end, scale, BC_TOL);
    assert_close("quartic a(T)", a, a_end, scale / t_end, BC_TOL);
}

/// The quintic from these BCs meets them at `t = 0` and `t = T`.
fn check_quintic_bc(x0: f64, v0: f64, a0: f64, x_end: f64, v_end: f64, a_end: f64, t_end: f64) {
    let q = Quintic::from_bc(x0, v0, a0, x_end, v_end, a_end, t_end);
    let [x, v, a, _] = q.eval(0.0);
    assert_eq!((x, v, a), (x0, v0, a0), "quintic start state");
    let [x, v, a, _] = q.eval(t_end);
    let t = t_end;
    let scale =
        x0.abs() + x_end.abs() + (v0.abs() + v_end.abs()) * t + (a0.abs() + a_end.abs()) * t * t;
    assert_close("quintic x(T)", x, x_end, scale, BC_TOL);
    assert_close("quintic v(T)", v, v_end, scale / t, BC_TOL);
    assert_close("quintic a(T)", a, a_end, scale / (t * t), BC_TOL);
}

/// `eval`'s derivatives equal finite differences of the lower ones at a few times in `[0, T]`.
fn check_eval_derivatives(eval: impl Fn(f64) -> [f64; 4], t_end: f64) {
    let h = 1e-3 * t_end;
    for k in 0..=8 {
        let t = t_end * f64::from(k) / 8.0;
        let [_, v, a, j] = eval(t);
        let (dx, ddx) = central_diff(|t| eval(t)[0], t, h);
        let (dv, _) = central_diff(|t| eval(t)[1], t, h);
        let (da, _) = central_diff(|t| eval(t)[2], t, h);
        let scale = eval(t)
            .iter()
            .chain(&eval(0.0))
            .fold(0.0, |m: f64, x| m.max(x.abs()));
        assert_close("v = dx/dt", v, dx, scale, 1e-7);
        assert_close("a = d²x/dt²", a, ddx, scale, 1e-6);
        assert_close("a = dv/dt", a, dv, scale, 1e-7);
        assert_close("j = da/dt", j, da, scale, 1e-7);
    }
}

#[test]
fn quartic_meets_bc_fixed() {
    // Planner-like cases (the reference planner's T = 3 s horizon), a short and a long horizon,
    // and zeros.
    check_quartic_bc(1234.5, 50.0, 2.0, 60.0, 0.0, 3.0);
    check_quartic_bc(0.0, 1.0, -15.0, 90.0, 5.0, 3.0);
    check_quartic_bc(-3.0, 80.0, 0.0, 1.0, -10.0, 0.5);
    check_quartic_bc(4000.0, 30.0, 8.0, 30.0, 8.0, 5.0);
    check_quartic_bc(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
}

#[test]
fn quintic_meets_bc_fixed() {
    check_quintic_bc(0.5, 1.2, -3.0, -4.0, 0.3, 0.0, 3.0);
    check_quintic_bc(-6.0, 0.0, 0.0, 6.0, 0.0, 0.0, 3.0);
    check_quintic_bc(2.0, -5.0, 10.0, 2.0, 5.0, -10.0, 0.5);
    check_quintic_bc(1000.0, 40.0, 3.0, 1130.0, 45.0, 0.0, 5.0);
    check_quintic_bc(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
}

#[test]
fn constant_jerk_and_snap_cases() {
    // Constant acceleration: the quartic is the parabola itself.
    let q = Quartic::from_bc(10.0, 20.0, 4.0, 32.0, 4.0, 3.0);
    assert_close("c3", q.c[3], 0.0, 1.0, 1e-14);
    assert_close("c4", q.c[4], 0.0, 1.0, 1e-14);
    // A cubic's BCs give the cubic back (c4 = c5 = 0).
    let cubic = |t: f64| {
        [
            1.0 + 2.0 * t - t * t + 0.5 * t.powi(3),
            2.0 - 2.0 * t + 1.5 * t * t,
            -2.0 + 3.0 * t,
        ]
    };
    let t_end = 2.0;
    let [x1, v1, a1] = cubic(t_end);
    let q = Quintic::from_bc(1.0, 2.0, -2.0, x1, v1, a1, t_end);
    for (k, want) in [1.0, 2.0, -1.0, 0.5, 0.0, 0.0].into_iter().enumerate() {
        assert_close(&format!("c{k}"), q.c[k], want, 1.0, 1e-13);
    }
}

#[test]
fn eval_matches_finite_differences_fixed() {
    let q4 = Quartic::from_bc(1234.5, 50.0, 2.0, 60.0, -3.0, 3.0);
    check_eval_derivatives(|t| q4.eval(t), 3.0);
    let q5 = Quintic::from_bc(0.5, 1.2, -3.0, -4.0, 0.3, 1.0, 3.0);
    check_eval_derivatives(|t| q5.eval(t), 3.0);
}

#[test]
fn eval_into_matches_eval() {
    let t: Vec<f64> = (0..30).map(|j| 3.0 * f64::from(j) / 29.0).collect();
    let (mut x, mut v, mut a) = (vec![0.0; 30], vec![0.0; 30], vec![0.0; 30]);
    let q4 = Quartic::from_bc(100.0, 40.0, -2.0, 55.0, 1.0, 3.0);
    q4.eval_into(&t, &mut x, &mut v, &mut a);
    for j in 0..30 {
        let [xe, ve, ae, _] = q4.eval(t[j]);
        assert_eq!((x[j], v[j], a[j]), (xe, ve, ae), "quartic sample {j}");
    }
    let q5 = Quintic::from_bc(1.0, -0.5, 0.2, -3.0, 0.0, 0.0, 3.0);
    q5.eval_into(&t, &mut x, &mut v, &mut a);
    for j in 0..30 {
        let [xe, ve, ae, _] = q5.eval(t[j]);
        assert_eq!((x[j], v[j], a[j]), (xe, ve, ae), "quintic sample {j}");
    }
}

proptest! {
    #[test]
    fn quartic_meets_bc_random(
        x0 in -5000.0..5000.0f64,
        v0 in -10.0..90.0f64,
        a0 in -30.0..30.0f64,
        v_end in -10.0..90.0f64,
        a_end in -30.0..30.0f64,
        t_end in 0.5..5.0f64,
    ) {
        check_quartic_bc(x0, v0, a0, v_end, a_end, t_end);
        let q = Quartic::from_bc(x0, v0, a0, v_end, a_end, t_end);
        check_eval_derivatives(|t| q.eval(t), t_end);
    }

    #[test]
    fn quintic_meets_bc_random(
        x0 in -15.0..15.0f64,
        v0 in -10.0..10.0f64,
        a0 in -20.0..20.0f64,
        x_end in -15.0..15.0f64,
        v_end in -10.0..10.0f64,
        a_end in -20.0..20.0f64,
        t_end in 0.5..5.0f64,
    ) {
        check_quintic_bc(x0, v0, a0, x_end, v_end, a_end, t_end);
        let q = Quintic::from_bc(x0, v0, a0, x_end, v_end, a_end, t_end);
        check_eval_derivatives(|t| q.eval(t), t_end);
    }

    /// BCs taken from a random quintic give that quintic back.
    #[test]
    fn quintic_recovers_its_polynomial(
        c in prop::array::uniform6(-10.0..10.0f64),
        t_end in 0.5..5.0f64,
    ) {
        let truth = Quintic { c };
        let [x1, v1, a1, _] = truth.eval(t_end);
        let q = Quintic::from_bc(c[0], c[1], 2.0 * c[2], x1, v1, a1, t_end);
        for k in 0..6 {
            // Coefficient k is weighted by T^k in x(T): compare at that scale.
            let w = t_end.powi(k as i32);
            let scale = c.iter().fold(0.0, |m: f64, x| m.max(x.abs())) * t_end.powi(5) / w;
            assert_close(&format!("c{k}"), q.c[k], c[k], scale, 1e-9);
        }
    }

    /// BCs taken from a random quartic give that quartic back.
    #[test]
    fn quartic_recovers_its_polynomial(
        c in prop::array::uniform5(-10.0..10.0f64),
        t_end in 0.5..5.0f64,
    ) {
        let truth = Quartic { c };
        let [_, v1, a1, _] = truth.eval(t_end);
        let q = Quartic::from_bc(c[0], c[1], 2.0 * c[2], v1, a1, t_end);
        for k in 0..5 {
            let w = t_end.powi(k as i32);
            let scale = c.iter().fold(0.0, |m: f64, x| m.max(x.abs())) * t_end.powi(4) / w;
            assert_close(&format!("c{k}"), q.c[k], c[k], scale, 1e-9);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Kinematics against a Cartesian ground truth
// ---------------------------------------------------------------------------------------------

/// A planar reference line parameterised by arc length.
trait RefLine {
    /// Position `r(s)` and tangent heading `ψ(s)`.
    fn pose(&self, s: f64) -> ([f64; 2], f64);
    /// `Ω_z(s) = dψ/ds` and `dΩ_z/ds`.
    fn curvature(&self, s: f64) -> (f64, f64);
}

/// A circle of signed curvature `k` (radius `1/|k|`, left turn for `k > 0`) through the origin,
/// heading along +x at `s = 0`; closed form.
struct Circle {
    k: f64,
}

impl RefLine for Circle {
    fn pose(&self, s: f64) -> ([f64; 2], f64) {
        let psi = self.k * s;
        ([psi.sin() / self.k, (1.0 - psi.cos()) / self.k], psi)
    }
    fn curvature(&self, _s: f64) -> (f64, f64) {
        (self.k, 0.0)
    }
}

/// A clothoid `Ω_z(s) = k0 + k1 s` from the origin, heading along +x at `s = 0`. The heading is
/// exact (`ψ = k0 s + k1 s²/2`); the position `∫₀ˢ (cos ψ, sin ψ) ds` is integrated numerically
/// by composite 3-point Gauss–Legendre on `PANELS` panels spanning `[0, s]`, so the result (and
/// its tiny quadrature error) is a smooth function of `s` and can be finite-differenced.
struct Clothoid {
    k0: f64,
    k1: f64,
}

impl Clothoid {
    const PANELS: usize = 400;

    fn heading(&self, s: f64) -> f64 {
        s * (self.k0 + 0.5 * self.k1 * s)
    }
}

impl RefLine for Clothoid {
    fn pose(&self, s: f64) -> ([f64; 2], f64) {
        let node = (0.6f64).sqrt();
        let rule = [(-node, 5.0 / 9.0), (0.0, 8.0 / 9.0), (node, 5.0 / 9.0)];
        let h = s / Self::PANELS as f64;
        let (mut x, mut y) = (0.0, 0.0);
        for i in 0..Self::PANELS {
            let mid = (i as f64 + 0.5) * h;
            for (xi, w) in rule {
                let psi = self.heading(mid + 0.5 * h * xi);
                x += w * psi.cos();
                y += w * psi.sin();
            }
        }
        ([0.5 * h * x, 0.5 * h * y], self.heading(s))
    }
    fn curvature(&self, s: f64) -> (f64, f64) {
        (self.k0 + self.k1 * s, self.k1)
    }
}

/// A Frenet state at `t = 0` with cubic motions `s(t)`, `n(t)` (the jerks only make the
/// ground-truth motion non-trivial; they do not enter the kinematics at `t = 0`).
#[derive(Debug, Clone, Copy)]
struct Motion {
    s: [f64; 4],
    n: [f64; 4],
}

impl Motion {
    /// `x(t)` for Taylor coefficients `[x, ẋ, ẍ, x⃛]` at `t = 0`.
    fn taylor(c: &[f64; 4], t: f64) -> f64 {
        c[0] + t * (c[1] + t * (c[2] / 2.0 + t * c[3] / 6.0))
    }

    /// Cartesian position `p(t) = r(s(t)) + n(t) · normal(s(t))`.
    fn position(&self, line: &impl RefLine, t: f64) -> [f64; 2] {
        let (s, n) = (Self::taylor(&self.s, t), Self::taylor(&self.n, t));
        let ([x, y], psi) = line.pose(s);
        [x - n * psi.sin(), y + n * psi.cos()]
    }
}

/// The velocity-frame kinematics of `m` at `t = 0` from finite differences of its Cartesian
/// motion, plus the magnitude of `p̈` (for error scales).
fn ground_truth(line: &impl RefLine, m: &Motion) -> (VelFrame, f64) {
    let h = 2e-3;
    let (vx, axx) = central_diff(|t| m.position(line, t)[0], 0.0, h);
    let (vy, ayy) = central_diff(|t| m.position(line, t)[1], 0.0, h);
    let v = vx.hypot(vy);
    let (_, psi) = line.pose(m.s[0]);
    let chi = (vy.atan2(vx) - psi + PI).rem_euclid(2.0 * PI) - PI;
    let ax = (vx * axx + vy * ayy) / v;
    let ay = (vx * ayy - vy * axx) / v;
    let frame = VelFrame {
        v,
        chi,
        ax,
        ay,
        kappa: ay / (v * v),
    };
    (frame, axx.hypot(ayy))
}

/// `frenet_to_velocity` at `m`'s state equals the Cartesian ground truth.
fn check_kinematics(line: &impl RefLine, m: &Motion) {
    let (omega, domega) = line.curvature(m.s[0]);
    let got = frenet_to_velocity(m.s[1], m.s[2], m.n[0], m.n[1], m.n[2], omega, domega);
    let (want, acc) = ground_truth(line, m);
    let ctx = format!("{m:?} Ω_z = {omega}, Ω_z' = {domega}");
    assert_close(&format!("V at {ctx}"), got.v, want.v, want.v, KIN_TOL);
    assert_close(&format!("χ at {ctx}"), got.chi, want.chi, 1.0, KIN_TOL);
    assert_close(&format!("a_x at {ctx}"), got.ax, want.ax, acc, KIN_TOL);
    assert_close(&format!("a_y at {ctx}"), got.ay, want.ay, acc, KIN_TOL);
    // κ = a_y / V²: its error is a_y's scaled by 1/V².
    let kappa_scale = acc / (want.v * want.v);
    let kappa_err = (got.kappa - want.kappa).abs();
    assert!(
        kappa_err <= KIN_TOL * kappa_scale.max(want.kappa.abs()),
        "κ at {ctx}: got {:e}, want {:e}",
        got.kappa,
        want.kappa
    );
}

/// The expanded Frenet → velocity-frame formulas of the reference planner, written out literally.
fn spec_formulas(
    s_dot: f64,
    s_ddot: f64,
    n: f64,
    n_dot: f64,
    n_ddot: f64,
    om: f64,
    dom: f64,
) -> VelFrame {
    let q = 1.0 - n * om;
    let v = (q * q * s_dot * s_dot + n_dot * n_dot).sqrt();
    let chi = (n_dot / (q * s_dot)).atan();
    let ax = (s_dot * s_ddot * q * q - s_dot * s_dot * q * (dom * s_dot * n + om * n_dot)
        + n_dot * n_ddot)
        / v;
    let ay = (s_dot * n_dot * (dom * s_dot * n + 2.0 * om * n_dot) - s_ddot * n_dot * q
        + s_dot.powi(3) * om * q * q
        + s_dot * n_ddot * q)
        / v;
    let kappa = (s_dot / v)
        * ((s_dot * q * n_ddot - n_dot * (s_ddot * q - s_dot * (dom * s_dot * n + om * n_dot)))
            / (s_dot * v * v)
            + om);
    VelFrame {
        v,
        chi,
        ax,
        ay,
        kappa,
    }
}

fn motion(s: [f64; 4], n: [f64; 4]) -> Motion {
    Motion { s, n }
}

#[test]
fn kinematics_circle_fixed() {
    for k in [1.0 / 50.0, -1.0 / 50.0, 1.0 / 400.0] {
        let line = Circle { k };
        check_kinematics(&line, &motion([0.0, 50.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]));
        check_kinematics(
            &line,
            &motion([120.0, 60.0, -8.0, 2.0], [3.0, -2.0, 4.0, -1.0]),
        );
        check_kinematics(
            &line,
            &motion([700.0, 1.0, 5.0, 0.0], [-8.0, 6.0, -10.0, 3.0]),
        );
        check_kinematics(
            &line,
            &motion([33.0, 85.0, 3.0, -4.0], [10.0, 0.5, 0.0, 0.0]),
        );
    }
}

#[test]
fn kinematics_straight_line_closed_form() {
    // Ω_z = 0: the Frenet frame is Cartesian, V = |(ṡ, ṅ)|, χ = atan(ṅ/ṡ).
    let f = frenet_to_velocity(30.0, 2.0, 1.5, 40.0, -3.0, 0.0, 0.0);
    assert_close("V", f.v, 50.0, 50.0, 1e-15);
    assert_close("χ", f.chi, (40.0f64 / 30.0).atan(), 1.0, 1e-15);
    assert_close("a_x", f.ax, (30.0 * 2.0 + 40.0 * -3.0) / 50.0, 1.0, 1e-14);
    assert_close("a_y", f.ay, (30.0 * -3.0 - 40.0 * 2.0) / 50.0, 1.0, 1e-14);
    assert_close("κ", f.kappa, f.ay / 2500.0, 1.0, 1e-16);
}

#[test]
fn kinematics_clothoid_fixed() {
    let lines = [
        Clothoid { k0: 0.0, k1: 1e-4 },
        Clothoid {
            k0: 0.02,
            k1: -2e-4,
        }, // curvature changes sign at s = 100 m
        Clothoid {
            k0: -0.01,
            k1: -5e-5,
        },
    ];
    let motions = [
        motion([10.0, 50.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]),
        motion([80.0, 60.0, -8.0, 2.0], [3.0, -2.0, 4.0, -1.0]),
        motion([100.0, 1.0, 5.0, 0.0], [-8.0, 6.0, -10.0, 3.0]),
        motion([150.0, 85.0, 3.0, -4.0], [10.0, 0.5, 0.0, 0.0]),
    ];
    for line in &lines {
        for m in &motions {
            check_kinematics(line, m);
        }
    }
}

#[test]
fn kinematics_standstill_is_finite() {
    let f = frenet_to_velocity(0.0, 3.0, 2.0, 0.0, 1.0, 0.05, 1e-3);
    assert_eq!(f.v, 0.0);
    assert_eq!((f.chi, f.ay, f.kappa), (0.0, 0.0, 0.0));
    assert_close("a_x = q s̈", f.ax, (1.0 - 2.0 * 0.05) * 3.0, 1.0, 1e-15);
    let f = frenet_to_velocity(1e-12, -1.0, 0.0, -1e-12, 0.0, 0.0, 0.0);
    assert!(f.v < 1e-9 && f.chi == 0.0 && f.ax == -1.0 && f.ay == 0.0 && f.kappa == 0.0);
    let f = frenet_to_velocity(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert_eq!(f, VelFrame::default());
}

#[test]
fn kinematics_reversing_heading() {
    // Backwards along the reference (q ṡ < 0): χ is the true velocity direction, near ±π.
    let f = frenet_to_velocity(-10.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    assert_close("χ", f.chi, PI - 0.1f64.atan(), 1.0, 1e-15);
    let f = frenet_to_velocity(-10.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0);
    assert_close("χ", f.chi, -PI + 0.1f64.atan(), 1.0, 1e-15);
}

proptest! {
    #[test]
    fn kinematics_circle_random(
        radius in 30.0..1000.0f64,
        left in any::<bool>(),
        s in [0.0..2000.0f64, 1.0..90.0f64, -20.0..15.0f64, -10.0..10.0f64],
        n in [-12.0..12.0f64, -8.0..8.0f64, -15.0..15.0f64, -10.0..10.0f64],
    ) {
        let k = if left { 1.0 / radius } else { -1.0 / radius };
        check_kinematics(&Circle { k }, &motion(s, n));
    }

    #[test]
    fn kinematics_clothoid_random(
        k0 in -0.02..0.02f64,
        k1 in -1e-4..1e-4f64,
        s in [0.0..200.0f64, 1.0..90.0f64, -20.0..15.0f64, -10.0..10.0f64],
        n in [-12.0..12.0f64, -8.0..8.0f64, -15.0..15.0f64, -10.0..10.0f64],
    ) {
        check_kinematics(&Clothoid { k0, k1 }, &motion(s, n));
    }

    /// The vector form used by `frenet_to_velocity` equals the spec's expanded formulas.
    #[test]
    fn kinematics_equal_spec_formulas(
        s_dot in 0.5..90.0f64,
        s_ddot in -20.0..15.0f64,
        n in -12.0..12.0f64,
        n_dot in -8.0..8.0f64,
        n_ddot in -15.0..15.0f64,
        om in -0.03..0.03f64,
        dom in -1e-3..1e-3f64,
    ) {
        let got = frenet_to_velocity(s_dot, s_ddot, n, n_dot, n_ddot, om, dom);
        let want = spec_formulas(s_dot, s_ddot, n, n_dot, n_ddot, om, dom);
        let acc = want.ax.hypot(want.ay);
        assert_close("V", got.v, want.v, want.v, 1e-13);
        assert_close("χ", got.chi, want.chi, 1.0, 1e-13);
        assert_close("a_x", got.ax, want.ax, acc, 1e-12);
        assert_close("a_y", got.ay, want.ay, acc, 1e-12);
        assert_close("κ", got.kappa, want.kappa, acc / (want.v * want.v), 1e-12);
    }
}
