//! Property tests of the ribbon geometry on the built-in tracks (no external data needed).

use griprace_env_core::track::{Track, builtin};
use proptest::prelude::*;

fn check_round_trip(t: &Track, u: f64, v: f64, h: f64) -> Result<(), TestCaseError> {
    let s = u * t.length();
    let (wl, wr) = (t.w_left(s), t.w_right(s));
    let n = wr + v * (wl - wr);
    let p = t.to_world_h(s, n, h);
    let f = t.to_frenet(p);
    let mut ds = (f.s - t.wrap_s(s)).abs();
    ds = ds.min(t.length() - ds);
    prop_assert!(ds < 1e-3, "{}: s {} → {}", t.name(), s, f.s);
    prop_assert!((f.n - n).abs() < 1e-3, "{}: n {} → {}", t.name(), n, f.n);
    prop_assert!((f.h - h).abs() < 1e-3, "{}: h {} → {}", t.name(), h, f.h);
    let q = t.to_world_h(f.s, f.n, f.h);
    let err = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
    prop_assert!(err < 1e-3);
    let g = t.to_frenet_near(p, s - 25.0);
    prop_assert!((g.n - f.n).abs() < 1e-6);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    /// Frenet → world → Frenet below 1 mm anywhere inside every built-in track (and 0.5 m above it).
    #[test]
    fn round_trip_inside_builtin_tracks(k in 0usize..16, u in 0.0f64..1.0, v in 0.0f64..=1.0, h in 0.0f64..0.5) {
        let names = builtin::names();
        let t = builtin::get(names[k % names.len()]).unwrap();
        check_round_trip(&t, u, v, h)?;
    }

    /// Interpolation is periodic: any s and s + k·L give the same sample.
    #[test]
    fn sampling_is_periodic(u in -3.0f64..3.0, k in -3i32..3) {
        let t = builtin::get("road_course").unwrap();
        let s = u * t.length();
        let a = t.sample(s);
        let b = t.sample(s + k as f64 * t.length());
        prop_assert!((a.x - b.x).abs() < 1e-6 && (a.y - b.y).abs() < 1e-6 && (a.z - b.z).abs() < 1e-6);
        prop_assert!((a.phi - b.phi).abs() < 1e-9 && (a.omega_z - b.omega_z).abs() < 1e-9);
        prop_assert!((0.0..t.length()).contains(&a.s));
    }

    /// A sample is the linear interpolation of every node column between the two nodes
    /// around s, bit for bit (the sample reads a row table built from the columns).
    #[test]
    fn sample_interpolates_the_columns(k in 0usize..16, u in 0.0f64..1.0) {
        let names = builtin::names();
        let t = builtin::get(names[k % names.len()]).unwrap();
        let cols = t.nodes().columns();
        let s = t.wrap_s(u * t.length());
        let ns = cols[0];
        let i = ns.partition_point(|&x| x <= s).clamp(1, ns.len() - 1) - 1;
        let w = (s - ns[i]) / (ns[i + 1] - ns[i]);
        let a = t.sample(s);
        let got = [
            a.x, a.y, a.z, a.theta, a.mu, a.phi, a.dtheta, a.dmu, a.dphi, a.w_right, a.w_left,
            a.omega_x, a.omega_y, a.omega_z,
        ];
        for (q, &g) in got.iter().enumerate() {
            let c = cols[q + 1];
            let want = c[i] + w * (c[i + 1] - c[i]);
            prop_assert_eq!(g.to_bits(), want.to_bits(), "{}: column {} at s = {}", t.name(), q + 1, s);
        }
    }

    /// The frame is orthonormal and right-handed everywhere, and b points up.
    #[test]
    fn frame_is_orthonormal(u in 0.0f64..1.0) {
        let t = builtin::get("lvms_oval").unwrap();
        let [tt, nn, bb] = t.frame(u * t.length());
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        prop_assert!((dot(tt, tt) - 1.0).abs() < 1e-12 && (dot(nn, nn) - 1.0).abs() < 1e-12);
        prop_assert!(dot(tt, nn).abs() < 1e-12 && dot(tt, bb).abs() < 1e-12 && dot(nn, bb).abs() < 1e-12);
        let cross = [tt[1] * nn[2] - tt[2] * nn[1], tt[2] * nn[0] - tt[0] * nn[2], tt[0] * nn[1] - tt[1] * nn[0]];
        prop_assert!((cross[0] - bb[0]).abs() < 1e-12 && (cross[2] - bb[2]).abs() < 1e-12);
        prop_assert!(bb[2] > 0.9);
    }
}

#[test]
fn edges_lie_at_the_signed_widths() {
    for name in builtin::names() {
        let t = builtin::get(name).unwrap();
        for k in 0..50 {
            let s = t.length() * k as f64 / 50.0;
            let (l, r) = t.edges(s, 0.0);
            let fl = t.to_frenet(l);
            let fr = t.to_frenet(r);
            assert!((fl.n - t.w_left(s)).abs() < 1e-6, "{name} left edge at {s}");
            assert!(
                (fr.n - t.w_right(s)).abs() < 1e-6,
                "{name} right edge at {s}"
            );
            assert!((t.width(s) - (t.w_left(s) - t.w_right(s))).abs() < 1e-12);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    /// The hashed global projection returns exactly what the exhaustive search returns, on,
    /// beside and far away from the track.
    #[test]
    fn hashed_projection_equals_exhaustive(k in 0usize..16, u in 0.0f64..1.0, v in -3.0f64..4.0, h in -3.0f64..3.0) {
        let names = builtin::names();
        let t = builtin::get(names[k % names.len()]).unwrap();
        let s = u * t.length();
        let (wl, wr) = (t.w_left(s), t.w_right(s));
        let p = t.to_world_h(s, wr + v * (wl - wr), h);
        prop_assert_eq!(t.to_frenet(p), t.to_frenet_exhaustive(p));
    }
}

#[test]
fn circle_is_the_analytic_track() {
    let t = Track::circle(100.0, 360, 6.0).unwrap();
    assert!((t.length() - 200.0 * std::f64::consts::PI).abs() < 1e-9);
    let f = t.to_frenet([0.0, 104.0, 0.0]);
    // (0, 104) lies a quarter lap on, 4 m outside the centre line (right of travel).
    assert!(
        (f.s - t.length() / 4.0).abs() < 1e-6 && (f.n + 4.0).abs() < 1e-3,
        "{f:?}"
    );
    assert!((t.curvature(10.0) - 0.01).abs() < 1e-12);
    assert!(Track::circle(-1.0, 10, 1.0).is_err());
    assert!(Track::circle(10.0, 2, 1.0).is_err());
    assert!(
        Track::circle(10.0, 20, 10.0)
            .unwrap_err()
            .to_string()
            .contains("half_width")
    );
}
