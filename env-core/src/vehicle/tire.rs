//! The Pacejka Magic-Formula tyre (MF 5.2, Pacejka 2012; see ARCHITECTURE.md, References):
//! load-dependent coefficients, combined slip by normalised theoretical slip (option A,
//! consistent with the TUM g-g-g-v tables), grip scaling of the peak friction by the local GripMap
//! θ (LMUX/LMUY), an optional post-peak sliding floor, peak slips and utilisation.
//!
//! Sign convention: a positive slip angle gives a positive (leftward) lateral force and a
//! positive longitudinal slip (driving) a positive longitudinal force; `|p_ky1|` is used.

use super::params::TireParams;

/// Loads at or below this are a lifted wheel: no force [N].
pub const LIFTED_LOAD_N: f64 = 1.0;

/// The Magic-Formula coefficients of one tyre at one load and grip (one axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// Slip stiffness K [N per unit slip].
    pub k: f64,
    /// Stiffness factor B = K / (C·μ·F_z).
    pub b: f64,
    /// Shape factor C.
    pub c: f64,
    /// Peak friction μ (the normalised D, θ included).
    pub mu: f64,
    /// Curvature factor E.
    pub e: f64,
}

impl Axis {
    /// `B·x − E·(B·x − atan(B·x))`, the argument inside `C·atan(·)`.
    #[inline]
    fn inner(&self, x: f64) -> f64 {
        let bx = self.b * x;
        bx - self.e * (bx - bx.atan())
    }

    /// Normalised force `sin(C·atan(inner(x)))` for x ≥ 0, floored past the peak at `floor`.
    ///
    /// Hot path: for C = 2 it uses the exact identity sin(2·atan y) = 2y / (1 + y²) and the
    /// peak test `y > tan(π/4) = 1`; otherwise the library `atan`/`sin` with the peak test
    /// `C·atan(y) > π/2` (equivalent to `y > tan(π / 2C)` without a `tan`).
    #[inline]
    pub fn shape(&self, x: f64, floor: f64) -> f64 {
        let inner = self.inner(x);
        let (v, past_peak) = if self.c == 2.0 {
            (sin_2atan(inner), inner > 1.0)
        } else {
            let phase = self.c * inner.atan();
            (
                phase.sin(),
                self.c > 1.0 && phase > std::f64::consts::FRAC_PI_2,
            )
        };
        if floor > 0.0 && past_peak {
            v.max(floor)
        } else {
            v
        }
    }

    /// The slip at which the pure-slip force peaks (`inner = tan(π / 2C)`); infinite for C ≤ 1.
    pub fn peak_slip(&self) -> f64 {
        if self.c <= 1.0 || self.b <= 0.0 {
            return f64::INFINITY;
        }
        let target = (std::f64::consts::FRAC_PI_2 / self.c).tan();
        // inner(x) is increasing for E ≤ 1: bracket and bisect.
        let (mut lo, mut hi) = (0.0, 1.0 / self.b);
        while self.inner(hi) < target {
            hi *= 2.0;
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if self.inner(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// `sin(2·atan(y))` by the exact identity `2y / (1 + y²)` (no transcendental calls).
#[inline]
fn sin_2atan(y: f64) -> f64 {
    if y.is_infinite() {
        // sin(±π) → 0 (2y / (1 + y²) would be ∞/∞).
        return 0.0;
    }
    2.0 * y / (1.0 + y * y)
}

/// Both axes of one tyre at one load and grip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TireState {
    /// Normal load F_z [N] (clamped to `[0, n_max]`).
    pub fz: f64,
    /// Longitudinal axis.
    pub x: Axis,
    /// Lateral axis.
    pub y: Axis,
    /// Post-peak floor k_s (0 = off).
    pub floor: f64,
}

/// Forces of one tyre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TireForces {
    /// Longitudinal force [N].
    pub fx: f64,
    /// Lateral force [N].
    pub fy: f64,
}

impl TireParams {
    /// The coefficients at load `fz` with grip factors `theta_x`, `theta_y` (LMUX, LMUY ∝ θ).
    pub fn state(&self, fz: f64, theta_x: f64, theta_y: f64) -> TireState {
        let fz = fz.clamp(0.0, self.n_max);
        let dfz = (fz - self.n0) / self.n0;
        let kx = fz * self.p_kx1 * (self.p_kx3 * dfz).exp();
        let mux = (self.p_dx1 + self.p_dx2 * dfz) * self.lambda_mu_x * theta_x;
        // K_y = |p_Ky1| F_z0 sin(2 atan(F_z / (p_Ky2 F_z0))), by the exact rational identity.
        let ky = self.p_ky1.abs() * self.n0 * sin_2atan(fz / (self.p_ky2 * self.n0));
        let muy = (self.p_dy1 + self.p_dy2 * dfz) * self.lambda_mu_y * theta_y;
        let b = |k: f64, c: f64, mu: f64| {
            let d = c * mu * fz;
            if d > 0.0 { k / d } else { 0.0 }
        };
        TireState {
            fz,
            x: Axis {
                k: kx,
                b: b(kx, self.p_cx1, mux),
                c: self.p_cx1,
                mu: mux,
                e: self.p_ex1,
            },
            y: Axis {
                k: ky,
                b: b(ky, self.p_cy1, muy),
                c: self.p_cy1,
                mu: muy,
                e: self.p_ey1,
            },
            floor: self.slide_floor,
        }
    }
}

impl TireState {
    /// Pure longitudinal force at theoretical slip `sx`.
    pub fn fx_pure(&self, sx: f64) -> f64 {
        if self.fz <= LIFTED_LOAD_N {
            return 0.0;
        }
        sx.signum() * self.fz * self.x.mu * self.x.shape(sx.abs(), self.floor)
    }

    /// Pure lateral force at theoretical slip `sy`.
    pub fn fy_pure(&self, sy: f64) -> f64 {
        if self.fz <= LIFTED_LOAD_N {
            return 0.0;
        }
        sy.signum() * self.fz * self.y.mu * self.y.shape(sy.abs(), self.floor)
    }

    /// Combined-slip forces (option A) at theoretical slips `σ_x = κ/(1+κ)` and
    /// `σ_y = tan α/(1+κ)`.
    #[inline]
    pub fn forces(&self, sx: f64, sy: f64) -> TireForces {
        TireForces {
            fx: self.force_x(sx, sy),
            fy: self.force_y(sx, sy),
        }
    }

    /// The longitudinal force of [`forces`](Self::forces) alone, bit for bit the same: half the
    /// transcendental calls, for the slip searches that need one component.
    #[inline]
    pub fn force_x(&self, sx: f64, sy: f64) -> f64 {
        self.component(sx, sy, sx, &self.x)
    }

    /// The lateral force of [`forces`](Self::forces) alone, bit for bit the same.
    #[inline]
    pub fn force_y(&self, sx: f64, sy: f64) -> f64 {
        self.component(sx, sy, sy, &self.y)
    }

    /// `σ_axis / σ · F_z · μ · shape(σ)` with σ = |(σ_x, σ_y)| (linear below σ = 1e-12).
    #[inline]
    fn component(&self, sx: f64, sy: f64, s_axis: f64, axis: &Axis) -> f64 {
        if self.fz <= LIFTED_LOAD_N {
            return 0.0;
        }
        let s = (sx * sx + sy * sy).sqrt();
        if s < 1e-12 {
            return axis.k * s_axis;
        }
        s_axis / s * self.fz * axis.mu * axis.shape(s, self.floor)
    }

    /// Forces at practical slips κ and α (tan-α slip): `σ_x = κ/(1+κ)`, `σ_y = tan α/(1+κ)`.
    pub fn forces_kappa_alpha(&self, kappa: f64, alpha: f64) -> TireForces {
        let d = 1.0 + kappa;
        self.forces(kappa / d, alpha.tan() / d)
    }

    /// Friction-ellipse utilisation `√((F_x/μ_x F_z)² + (F_y/μ_y F_z)²)`.
    pub fn force_utilisation(&self, f: TireForces) -> f64 {
        if self.fz <= LIFTED_LOAD_N {
            return 0.0;
        }
        let ux = f.fx / (self.x.mu * self.fz);
        let uy = f.fy / (self.y.mu * self.fz);
        (ux * ux + uy * uy).sqrt()
    }

    /// Slip-based utilisation `σ / σ*(ψ)`: above 1 the tyre is past its peak (sliding).
    pub fn slip_utilisation(&self, sx: f64, sy: f64) -> f64 {
        let s = (sx * sx + sy * sy).sqrt();
        if s == 0.0 {
            return 0.0;
        }
        let (px, py) = (self.x.peak_slip(), self.y.peak_slip());
        let (c, sn) = (sx / s, sy / s);
        let star = 1.0 / ((c / px).powi(2) + (sn / py).powi(2)).sqrt();
        s / star
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::params::VehicleParams;

    fn at(theta: f64) -> TireState {
        VehicleParams::av21().tire.state(3114.0, theta, theta)
    }

    /// Worked examples of the AV21 tyre at F_z = 3114 N, computed independently (tolerance 0.1 N).
    #[test]
    fn worked_examples() {
        let t = at(1.0);
        assert!((t.y.k - 75_625.5).abs() < 0.1, "{}", t.y.k);
        assert!((t.y.mu - 1.38936).abs() < 1e-5);
        assert!((t.y.b - 10.90439).abs() < 1e-4);
        assert!((t.x.k - 198_517.5).abs() < 0.1, "{}", t.x.k);
        assert!((t.x.mu - 1.596624).abs() < 1e-6);
        assert!((t.x.b - 19.96400).abs() < 1e-4);
        let fy = |a: f64| t.forces_kappa_alpha(0.0, a).fy;
        assert!((fy(0.05) - 3331.43).abs() < 0.1, "{}", fy(0.05));
        assert!((fy(0.01) - 753.58).abs() < 0.1);
        assert!((fy(0.02) - 1489.61).abs() < 0.1);
        assert!((fy(0.10) - 4326.13).abs() < 0.1);
        assert_eq!(fy(-0.05), -fy(0.05));
        // Peak D_y·F_z = 4326.5 N at σ*_y = 0.1016.
        assert!((t.y.peak_slip() - 0.1016).abs() < 1e-4);
        assert!((t.fy_pure(t.y.peak_slip()) - 4326.5).abs() < 0.1);
        let fx = t.forces_kappa_alpha(0.05, 0.0).fx;
        assert!((fx - 4872.93).abs() < 0.1, "{fx}");
        assert!((t.x.peak_slip() - 0.0623).abs() < 1e-4);
        assert!((t.fx_pure(t.x.peak_slip()) - 4971.9).abs() < 0.1);
        let c = t.forces_kappa_alpha(0.05, 0.05);
        assert!(
            (c.fx - 3508.88).abs() < 0.1 && (c.fy - 2798.68).abs() < 0.1,
            "{c:?}"
        );
        assert!((t.force_utilisation(c) - 0.957).abs() < 1e-3);
        let c = t.forces_kappa_alpha(-0.05, 0.05);
        assert!(
            (c.fx + 3487.24).abs() < 0.1 && (c.fy - 2909.27).abs() < 0.1,
            "{c:?}"
        );
        // Grip scaling enters the peak only.
        let t8 = at(0.8);
        assert!((t8.forces_kappa_alpha(0.0, 0.05).fy - 3054.79).abs() < 0.1);
        assert!((t8.fy_pure(t8.y.peak_slip()) - 3461.2).abs() < 0.1);
        assert_eq!(t8.y.k, t.y.k);
        assert!((at(0.5).forces_kappa_alpha(0.0, 0.05).fy - 2162.99).abs() < 0.1);
    }

    /// Each component alone is the component of the pair, bit for bit, at slips of both signs,
    /// near zero, past the peak with the floor on, and on a lifted wheel.
    #[test]
    fn single_components_are_the_pairs_bit_for_bit() {
        let p = VehicleParams::av21().tire;
        let mut floored = p.state(3114.0, 0.9, 0.8);
        floored.floor = 0.6;
        let states = [at(1.0), at(0.7), floored, p.state(0.5, 1.0, 1.0)];
        let slips = [
            0.0, 1e-13, -3e-13, 0.004, -0.02, 0.0623, 0.1016, -0.3, 0.5, 2.0,
        ];
        for ts in &states {
            for &sx in &slips {
                for &sy in &slips {
                    let f = ts.forces(sx, sy);
                    assert_eq!(ts.force_x(sx, sy).to_bits(), f.fx.to_bits(), "{sx} {sy}");
                    assert_eq!(ts.force_y(sx, sy).to_bits(), f.fy.to_bits(), "{sx} {sy}");
                }
            }
        }
    }

    #[test]
    fn rational_fast_paths_match_the_library() {
        let mut y: f64 = 1e-9;
        while y < 1e9 {
            let lib = (2.0 * y.atan()).sin();
            // Relative 1e-13, plus the library's own absolute error of sin near π at large y.
            assert!(
                (sin_2atan(y) - lib).abs() <= 1e-13 * lib.abs() + 1e-15,
                "{y}"
            );
            y *= 1.37;
        }
        assert_eq!(sin_2atan(0.0), 0.0);
        assert_eq!(sin_2atan(f64::INFINITY), 0.0);
        // C = 2 shape (rational) against the generic formula, with and without the floor.
        let t = at(0.9);
        let mut generic = t.x;
        generic.c = 2.0 + 1e-15;
        for k in 0..400 {
            let x = 1e-4 * 1.03f64.powi(k);
            for floor in [0.0, 0.8] {
                let (a, b) = (t.x.shape(x, floor), generic.shape(x, floor));
                assert!((a - b).abs() < 1e-12, "{x} {floor}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn load_sensitivity() {
        let p = VehicleParams::av21().tire;
        // μ_y = (p_Dy1 + p_Dy2·dfz)·λ_μy (MF 5.2 load dependence).
        let mu = |fz: f64| p.state(fz, 1.0, 1.0).y.mu;
        assert!((mu(1544.0) - 1.4649).abs() < 1e-4, "{}", mu(1544.0));
        assert!((mu(2135.0) - 1.4365).abs() < 1e-4, "{}", mu(2135.0));
        assert!((mu(5000.0) - 1.2987).abs() < 1e-4, "{}", mu(5000.0));
        // K_y(F_z); the spec quotes 39 142 and 53 418 N/rad (rounded loads): within 0.03 %.
        assert!((p.state(1544.0, 1.0, 1.0).y.k - 39_142.0).abs() < 10.0);
        assert!((p.state(2135.0, 1.0, 1.0).y.k - 53_418.0).abs() < 10.0);
        assert_eq!(
            p.state(0.5, 1.0, 1.0).forces(0.1, 0.1),
            TireForces::default()
        );
    }

    #[test]
    fn slide_floor_keeps_locked_wheel_braking() {
        let t = at(1.0);
        // Locked wheel at 40 m/s: σ_x ≈ −u / v_σ = −40.
        let f = t.fx_pure(-40.0) / (t.fz * t.x.mu);
        assert!((f + 0.8).abs() < 1e-12, "{f}");
        let mut nofloor = t;
        nofloor.floor = 0.0;
        assert!(nofloor.fx_pure(-0.9 / 1.9 * 2.0).abs() / (t.fz * t.x.mu) < 0.5);
        // The floor leaves the peak untouched.
        assert_eq!(
            t.fx_pure(t.x.peak_slip()),
            nofloor.fx_pure(nofloor.x.peak_slip())
        );
        assert!(t.slip_utilisation(2.0 * t.x.peak_slip(), 0.0) > 1.99);
    }
}
