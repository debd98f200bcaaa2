//! Track loading against the real public data in `../shared/data`.

mod common;

use griprace_env_core::track::io::{TrackFormat, load};
use griprace_env_core::track::{COLUMNS, Track, omega};
use proptest::prelude::*;
use std::sync::OnceLock;

/// Loads `rel` under the data folder once per test binary.
fn cached(cell: &'static OnceLock<Option<Track>>, rel: &str) -> Option<&'static Track> {
    cell.get_or_init(|| common::data_dir().map(|d| load(&d.join(rel), None).unwrap()))
        .as_ref()
}

fn lvms() -> Option<&'static Track> {
    static T: OnceLock<Option<Track>> = OnceLock::new();
    cached(&T, "tum3d/lvms_3d_smoothed.csv")
}

fn yas() -> Option<&'static Track> {
    static T: OnceLock<Option<Track>> = OnceLock::new();
    cached(&T, "racetrack_database/YasMarina.csv")
}

fn bounds() -> Option<&'static Track> {
    static T: OnceLock<Option<Track>> = OnceLock::new();
    cached(&T, "tum3d/lvms_bounds_3d.csv")
}

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .trim_start_matches('#')
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn tum3d_matches_its_own_columns_at_the_nodes() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let path = dir.join("tum3d/lvms_3d_smoothed.csv");
    let t = load(&path, Some(TrackFormat::Tum3d)).unwrap();
    let (header, rows) = read_csv(&path);
    assert_eq!(rows.len(), 1237);
    assert!((t.length() - 2471.764894).abs() < 1e-9);
    for row in rows.iter().take(rows.len() - 1) {
        let smp = t.sample(row[0]);
        let got = [
            smp.s,
            smp.x,
            smp.y,
            smp.z,
            smp.theta,
            smp.mu,
            smp.phi,
            smp.dtheta,
            smp.dmu,
            smp.dphi,
            smp.w_right,
            smp.w_left,
            smp.omega_x,
            smp.omega_y,
            smp.omega_z,
        ];
        for (k, name) in COLUMNS.iter().enumerate() {
            let col = header.iter().position(|h| h == name).unwrap();
            assert!(
                (got[k] - row[col]).abs() < 1e-9,
                "{name} at s = {}: {} vs {}",
                row[0],
                got[k],
                row[col]
            );
        }
        // Ω is the Euler-rate matrix applied to the file's own derivatives (CSV rounding 1e-6).
        let o = omega(smp.mu, smp.phi, smp.dtheta, smp.dmu, smp.dphi);
        assert!((o[0] - smp.omega_x).abs() < 2e-6);
        assert!((o[1] - smp.omega_y).abs() < 2e-6);
        assert!((o[2] - smp.omega_z).abs() < 2e-6);
    }
    // s = length wraps to s = 0.
    assert_eq!(t.sample(t.length()).x, t.sample(0.0).x);
    assert!((t.sample(-1.0).s - (t.length() - 1.0)).abs() < 1e-9);
}

#[test]
fn racing_line_reference_track_loads() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let t = load(&dir.join("tum3d/lvms_3d_rl_as_ref_smoothed.csv"), None).unwrap();
    assert!((t.length() - 2440.499).abs() < 1e-2, "{}", t.length());
}

#[test]
fn bounds_ribbon_passes_through_the_bounds() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let t = bounds().unwrap();
    let (_, rows) = read_csv(&dir.join("tum3d/lvms_bounds_3d.csv"));
    assert_eq!(t.nodes().len(), rows.len());
    // The raw boundary polyline is longer than the smoothed reference line, but not by much.
    let smooth = lvms().unwrap().length();
    assert!(
        (t.length() / smooth - 1.0).abs() < 0.01,
        "{} vs {smooth}",
        t.length()
    );
    for (r, row) in rows.iter().enumerate().step_by(37) {
        let s = t.nodes().s[r];
        let (l, rt) = t.edges(s, 0.0);
        for k in 0..3 {
            assert!((rt[k] - row[k]).abs() < 1e-9, "right bound row {r}");
            assert!((l[k] - row[3 + k]).abs() < 1e-9, "left bound row {r}");
        }
    }
    // Banked like the smoothed track: φ within the published −0.35…−0.10 rad on average.
    let mean_phi: f64 = t.nodes().phi.iter().sum::<f64>() / t.nodes().len() as f64;
    assert!((-0.36..-0.10).contains(&mean_phi), "{mean_phi}");
}

#[test]
fn racetrack_db_is_a_smooth_flat_ribbon_through_the_points() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let t = yas().unwrap();
    let (_, rows) = read_csv(&dir.join("racetrack_database/YasMarina.csv"));
    // Yas Marina (2009 layout) is about 5.55 km.
    assert!((5400.0..5700.0).contains(&t.length()), "{}", t.length());
    // Every file point is a node: the centre line passes through it exactly.
    let nodes = t.nodes();
    let mut hits = 0;
    for row in &rows {
        if let Some(r) = (0..nodes.len()).find(|&r| nodes.x[r] == row[0] && nodes.y[r] == row[1]) {
            assert!((nodes.w_right[r] + row[2]).abs() < 1e-12);
            assert!((nodes.w_left[r] - row[3]).abs() < 1e-12);
            hits += 1;
        }
    }
    assert_eq!(hits, rows.len());
    // Heading is smooth: consecutive nodes differ by less than curvature·Δs allows.
    for r in 1..nodes.len() {
        let ds = nodes.s[r] - nodes.s[r - 1];
        assert!(ds <= 1.0 + 1e-9);
        let dth = nodes.theta[r] - nodes.theta[r - 1];
        let k = 0.5 * (nodes.dtheta[r].abs() + nodes.dtheta[r - 1].abs());
        assert!(
            dth.abs() <= k * ds * 1.5 + 1e-4,
            "heading jump at node {r}: {dth}"
        );
    }
    assert!(nodes.z.iter().all(|&z| z == 0.0));
    // Total turning of a closed loop is one full turn.
    let turn = nodes.theta[nodes.len() - 1] - nodes.theta[0];
    assert!((turn.abs() - std::f64::consts::TAU).abs() < 1e-9);
}

fn round_trip(t: &Track, u: f64, v: f64) {
    let s = u * t.length();
    let (wl, wr) = (t.w_left(s), t.w_right(s));
    let n = wr + v * (wl - wr);
    let p = t.to_world(s, n);
    let f = t.to_frenet(p);
    let back = t.to_world(f.s, f.n);
    let err =
        ((back[0] - p[0]).powi(2) + (back[1] - p[1]).powi(2) + (back[2] - p[2]).powi(2)).sqrt();
    let mut ds = (f.s - s).abs();
    ds = ds.min(t.length() - ds);
    assert!(ds < 1e-3, "s: {s} → {}", f.s);
    assert!((f.n - n).abs() < 1e-3, "n: {n} → {}", f.n);
    assert!(f.h.abs() < 1e-3, "h = {}", f.h);
    assert!(err < 1e-3);
    // Warm start from a guess 30 m off gives the same answer.
    let g = t.to_frenet_near(p, s + 30.0);
    assert!(
        (g.n - f.n).abs() < 1e-6 && (g.s - f.s).abs().min(t.length() - (g.s - f.s).abs()) < 1e-6
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn frenet_round_trip_lvms(u in 0.0f64..1.0, v in 0.0f64..=1.0) {
        if let Some(t) = lvms() { round_trip(t, u, v) }
    }
    #[test]
    fn frenet_round_trip_yas_marina_hairpins(u in 0.0f64..1.0, v in 0.0f64..=1.0) {
        if let Some(t) = yas() { round_trip(t, u, v) }
    }
    #[test]
    fn frenet_round_trip_bounds_ribbon(u in 0.0f64..1.0, v in 0.0f64..=1.0) {
        if let Some(t) = bounds() { round_trip(t, u, v) }
    }
}

#[test]
fn warm_started_tracking_follows_a_moving_point() {
    let Some(t) = lvms() else { return };
    let mut s_last = 0.0;
    let mut s = 0.0;
    while s < 2.0 * t.length() {
        let n = 3.0 * (s / 97.0).sin();
        let p = t.to_world(s, n);
        let f = t.to_frenet_near(p, s_last);
        assert!((f.n - n).abs() < 1e-6);
        assert!((f.s - t.wrap_s(s)).abs() < 1e-6 || (f.s - t.wrap_s(s)).abs() > t.length() - 1e-6);
        s_last = f.s;
        s += 2.3;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// Points up to 3 m outside the edges (run-off) still project back to themselves.
    #[test]
    fn frenet_round_trip_outside_the_edges(u in 0.0f64..1.0, v in -0.2f64..=1.2) {
        if let Some(t) = lvms() { round_trip(t, u, v) }
        if let Some(t) = yas() { round_trip(t, u, v) }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// The hashed global projection equals the exhaustive search on the real tracks.
    #[test]
    fn hashed_projection_equals_exhaustive_on_data(u in 0.0f64..1.0, v in -2.0f64..3.0, h in -2.0f64..2.0) {
        for t in [lvms(), yas(), bounds()].into_iter().flatten() {
            let s = u * t.length();
            let (wl, wr) = (t.w_left(s), t.w_right(s));
            let p = t.to_world_h(s, wr + v * (wl - wr), h);
            prop_assert_eq!(t.to_frenet(p), t.to_frenet_exhaustive(p));
        }
    }
}

/// A point exactly abreast of the first node (the seam) on the right edge projects back to it:
/// the tangential distance there is ±1e-15, and both segments at the node must accept it.
#[test]
fn frenet_round_trip_at_the_seam_on_the_edges() {
    for t in [lvms(), yas(), bounds()].into_iter().flatten() {
        for v in [0.0, 0.5, 1.0, -0.2, 1.2] {
            round_trip(t, 0.0, v);
        }
    }
}
