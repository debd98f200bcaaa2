//! The fixed-path speed profile and the raceline CSV layout.

use crate::common;

use std::f64::consts::PI;

use griprace_agents::raceline::profile::grid;
use griprace_agents::raceline::{Raceline, RacelineOptions, SolveStatus, speed_profile};
use griprace_env_core::gg::{Edge, GgLookup, GgTables, Limits};
use griprace_env_core::gripmap::{Grid, GripMap, Zone};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::VehicleParams;

const LIM: Limits = Limits {
    ax_min: -12.0,
    ax_max: 5.0,
    ay_max: 15.0,
    p: 2.0,
};

fn uniform_gg() -> GgLookup {
    GgLookup::new(&GgTables::uniform(15.0, LIM).unwrap(), 0.0, Edge::Clamp).unwrap()
}

fn opts(v_max: f64) -> RacelineOptions {
    RacelineOptions {
        gg_margin: 0.0,
        v_max: Some(v_max),
        ..RacelineOptions::default()
    }
}

fn ring() -> Track {
    builtin::get("ring").unwrap()
}

fn zeros(track: &Track, o: &RacelineOptions) -> Vec<f64> {
    vec![0.0; grid(track, o.ds).len()]
}

#[test]
fn grid_is_uniform_without_closing_node() {
    let t = ring();
    let g = grid(&t, 2.0);
    let n = (t.length() / 2.0).ceil() as usize;
    assert_eq!(g.len(), n);
    assert_eq!(g[0], 0.0);
    let h = t.length() / n as f64;
    for (k, s) in g.iter().enumerate() {
        assert!((s - k as f64 * h).abs() < 1e-9);
    }
    assert!(grid(&t, f64::NAN).is_empty());
}

#[test]
fn circle_is_analytic() {
    let r = 100.0;
    let track = Track::circle(r, 400, 5.0).unwrap();
    let p = VehicleParams::av21();
    for v_max in [200.0, 20.0] {
        let o = opts(v_max);
        let rl = speed_profile(&track, &uniform_gg(), None, &p, &zeros(&track, &o), &o).unwrap();
        let v_exp = (LIM.ay_max * r).sqrt().min(v_max);
        for &v in &rl.v {
            assert!((v / v_exp - 1.0).abs() < 1e-6, "v = {v}, expected {v_exp}");
        }
        let t_exp = 2.0 * PI * r / v_exp;
        assert!(
            (rl.lap_time / t_exp - 1.0).abs() < 1e-6,
            "lap {} vs {t_exp}",
            rl.lap_time
        );
        assert!((rl.lap_time_on(&track) / t_exp - 1.0).abs() < 1e-6);
        assert!(rl.ax.iter().all(|a| a.abs() < 1e-6));
        assert!(rl.max_violation < 1e-9, "violation {}", rl.max_violation);
        assert_eq!(rl.status, SolveStatus::FixedPath);
    }
}

#[test]
fn stadium_brakes_and_accelerates() {
    let track = ring();
    let p = VehicleParams::av21();
    let o = opts(80.0);
    let rl = speed_profile(&track, &uniform_gg(), None, &p, &zeros(&track, &o), &o).unwrap();
    let nn = rl.s.len();
    assert!(rl.max_violation < 1e-6, "violation {}", rl.max_violation);
    assert!(rl.iterations >= 2 && rl.iterations < 40);
    // Cornering limit on the flat track, n = 0: V²|Ω_z| ≤ a_y,max.
    for k in 0..nn {
        let oz = track.sample(rl.s[k]).omega_z;
        assert!(rl.v[k] * rl.v[k] * oz.abs() <= LIM.ay_max * (1.0 + 1e-9));
        assert!(rl.v[k] <= 80.0 + 1e-12);
        assert!(rl.ax[k] >= LIM.ax_min - 1e-9 && rl.ax[k] <= LIM.ax_max + 1e-9);
        // ṡ-consistency of a_x with consecutive speeds (flat, n = χ = 0: Δσ = Δs).
        let k1 = (k + 1) % nn;
        let ds = track.length() / nn as f64;
        let dv2 = rl.v[k1] * rl.v[k1] - rl.v[k] * rl.v[k];
        assert!((dv2 - 2.0 * rl.ax[k] * ds).abs() < 1e-9);
    }
    // Straight a: 0..200 m, arc a from 200 m. Full braking somewhere before the arc, full
    // acceleration after it.
    let at = |s: f64| ((s / track.length() * nn as f64).round() as usize) % nn;
    let v_arc = (LIM.ay_max * 100.0).sqrt();
    let mid_arc = at(200.0 + 50.0 * PI);
    assert!((rl.v[mid_arc] - v_arc).abs() < 1e-6 * v_arc);
    let brake = (at(100.0)..at(200.0)).map(|k| rl.ax[k]).fold(0.0, f64::min);
    assert!(brake < -11.0, "max braking {brake}");
    let after = at(200.0 + 100.0 * PI + 60.0);
    assert!(rl.ax[after] > 4.0, "ax after arc {}", rl.ax[after]);
    assert!(rl.v[at(100.0)] > rl.v[mid_arc] + 10.0);
    // Periodic: the wrap step N−1 → 0 obeys the same a_x relation (checked above), and the lap
    // of two identical halves gives two identical halves of the profile.
    let half = nn / 2;
    if nn.is_multiple_of(2) {
        for k in 0..half {
            assert!((rl.v[k] - rl.v[k + half]).abs() < 1e-6);
        }
    }
    let dt: f64 = rl.lap_time - rl.t[nn - 1];
    assert!(dt > 0.0 && (rl.lap_time_on(&track) / rl.lap_time - 1.0).abs() < 1e-9);
}

#[test]
fn theta_zone_lowers_speed_and_theta_is_monotonic() {
    let track = ring();
    let p = VehicleParams::av21();
    let o = opts(80.0);
    let gg = uniform_gg();
    let n0 = zeros(&track, &o);
    let g = Grid::for_track(&track, 400, 12, None).unwrap();
    let base = GripMap::uniform(g, 1.0).unwrap();
    let zone = base
        .clone()
        .with_zones(&[Zone {
            s_start: 260.0,
            s_end: 400.0,
            n_min: -10.0,
            n_max: 10.0,
            value: 0.6,
            soft: 0.0,
        }])
        .unwrap();
    let none = speed_profile(&track, &gg, None, &p, &n0, &o).unwrap();
    let r_base = speed_profile(&track, &gg, Some(&base), &p, &n0, &o).unwrap();
    assert_eq!(none.v, r_base.v);
    let r_zone = speed_profile(&track, &gg, Some(&zone), &p, &n0, &o).unwrap();
    assert!(r_zone.max_violation < 1e-6);
    let nn = none.s.len();
    let k = ((330.0 / track.length()) * nn as f64) as usize;
    let v_exp = (0.6 * LIM.ay_max * 100.0).sqrt();
    assert!(
        (r_zone.v[k] - v_exp).abs() < 1e-3,
        "{} vs {v_exp}",
        r_zone.v[k]
    );
    assert!(r_zone.lap_time > r_base.lap_time);
    for k in 0..nn {
        assert!(r_zone.v[k] <= r_base.v[k] + 1e-9);
    }
    // Raising θ never lowers any speed.
    let mut prev: Option<Raceline> = None;
    for th in [0.5, 0.7, 0.9, 1.0, 1.2] {
        let m = GripMap::uniform(g, th).unwrap();
        let r = speed_profile(&track, &gg, Some(&m), &p, &n0, &o).unwrap();
        if let Some(q) = &prev {
            for k in 0..nn {
                assert!(r.v[k] >= q.v[k] - 1e-9, "θ = {th}, node {k}");
            }
            assert!(r.lap_time <= q.lap_time + 1e-12);
        }
        prev = Some(r);
    }
}

#[test]
fn deterministic_and_rejects_bad_input() {
    let track = ring();
    let p = VehicleParams::av21();
    let o = opts(80.0);
    let gg = uniform_gg();
    let n0 = zeros(&track, &o);
    let mut a = speed_profile(&track, &gg, None, &p, &n0, &o).unwrap();
    let mut b = speed_profile(&track, &gg, None, &p, &n0, &o).unwrap();
    a.solve_time_s = 0.0;
    b.solve_time_s = 0.0;
    assert_eq!(a, b);

    let err = |n: &[f64], o: &RacelineOptions| {
        speed_profile(&track, &gg, None, &p, n, o)
            .unwrap_err()
            .to_string()
    };
    let e = err(&n0[1..], &o);
    assert!(e.contains("n_path has") && e.contains("nodes"), "{e}");
    let mut bad = n0.clone();
    bad[7] = f64::NAN;
    assert!(err(&bad, &o).contains("n_path[7]"), "{}", err(&bad, &o));
    bad[7] = 50.0;
    let e = err(&bad, &o);
    assert!(
        e.contains("n_path[7]") && e.contains("outside the track"),
        "{e}"
    );
    let o2 = RacelineOptions {
        ds: -1.0,
        ..o.clone()
    };
    assert!(err(&n0, &o2).contains("raceline.ds"));
    let g = Grid::for_track(&track, 100, 8, None).unwrap();
    let zero = GripMap::uniform(g, 0.0);
    if let Ok(m) = zero {
        let e = speed_profile(&track, &gg, Some(&m), &p, &n0, &o).unwrap_err();
        assert!(e.to_string().contains("θ"), "{e}");
    }
}

#[test]
fn csv_round_trip_and_errors() {
    let track = ring();
    let p = VehicleParams::av21();
    let o = opts(80.0);
    // A wavy path so that every column is non-trivial.
    let s = grid(&track, o.ds);
    let n: Vec<f64> = s
        .iter()
        .map(|&x| 2.0 * (2.0 * PI * 3.0 * x / track.length()).sin())
        .collect();
    let rl = speed_profile(&track, &uniform_gg(), None, &p, &n, &o).unwrap();
    let text = rl.to_csv();
    assert!(text.starts_with(",s_opt,v_opt,n_opt,chi_opt,ax_opt,ay_opt,jx_opt,jy_opt,t_opt\n0,"));
    assert_eq!(text.lines().count(), rl.s.len() + 2);
    let back = Raceline::from_csv(&text, "mem.csv").unwrap();
    assert_eq!(back.s.len(), rl.s.len());
    let cols = |r: &Raceline| {
        [
            r.s.clone(),
            r.v.clone(),
            r.n.clone(),
            r.chi.clone(),
            r.ax.clone(),
            r.ay.clone(),
            r.jx.clone(),
            r.jy.clone(),
            r.t.clone(),
        ]
    };
    for (a, b) in cols(&rl).iter().zip(cols(&back).iter()) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 5e-7 * (1.0 + x.abs() * 1e-6), "{x} vs {y}");
        }
    }
    assert!((back.lap_time - rl.lap_time).abs() <= 5e-7);
    assert_eq!(back.to_csv(), text);
    let dir = std::env::temp_dir().join(format!("griprace_rl_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("rl.csv");
    rl.save_csv(&f).unwrap();
    assert_eq!(Raceline::load_csv(&f).unwrap().to_csv(), text);
    std::fs::remove_dir_all(&dir).ok();

    // Errors name the file, the line and the column.
    let e = Raceline::from_csv(",s_opt,v_opt\n0,1,2\n", "x.csv").unwrap_err();
    assert!(
        e.to_string().contains("x.csv:1") && e.to_string().contains("n_opt"),
        "{e}"
    );
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[3] = lines[3].replacen(",", ",abc", 2).replacen(",abc", ",", 1);
    let e = Raceline::from_csv(&lines.join("\n"), "y.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("y.csv:4") && e.contains("v_opt"), "{e}");
    let e = Raceline::from_csv("", "z.csv").unwrap_err().to_string();
    assert!(e.contains("z.csv"), "{e}");
    let e = Raceline::load_csv(std::path::Path::new("/nonexistent/rl.csv")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/rl.csv"));
}

#[test]
fn las_vegas_reference_path_is_flat_out() {
    let Some(data) = common::data_dir() else {
        return;
    };
    let track =
        griprace_env_core::track::io::load(&data.join("tum3d/lvms_3d_smoothed.csv"), None).unwrap();
    let tables = GgTables::load_dir(&data.join("gg/dallaraAV21")).unwrap();
    let gg = GgLookup::new(&tables, 0.1, Edge::Clamp).unwrap();
    let reference = Raceline::load_csv(&data.join("tum3d/lvms_3d_dallaraAV21_gg_0.1.csv")).unwrap();
    assert_eq!(reference.s.len(), 1236);
    assert!((reference.lap_time - 27.116573).abs() < 1e-9);
    let lt = reference.lap_time_on(&track);
    assert!((lt - 27.1166).abs() < 1e-3, "reference lap_time_on = {lt}");

    let o = RacelineOptions::default();
    let s = grid(&track, o.ds);
    assert_eq!(s.len(), reference.s.len());
    // n_opt interpolated (linearly, periodic) onto the grid.
    let l = track.length();
    let rs = &reference.s;
    let n: Vec<f64> = s
        .iter()
        .map(|&x| {
            let j = rs.partition_point(|&r| r <= x).max(1) - 1;
            let (s1, n1) = if j + 1 < rs.len() {
                (rs[j + 1], reference.n[j + 1])
            } else {
                (l + rs[0], reference.n[0])
            };
            let w = (x - rs[j]) / (s1 - rs[j]);
            reference.n[j] + w * (n1 - reference.n[j])
        })
        .collect();
    let p = VehicleParams::av21();
    let rl = speed_profile(&track, &gg, None, &p, &n, &o).unwrap();
    let vmin = rl.v.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!(
        "LVMS profile: lap {:.6} s (lap_time_on {:.6}), v_min {vmin:.6}, passes {}, violation {:.3e}, {:.3} s",
        rl.lap_time,
        rl.lap_time_on(&track),
        rl.iterations,
        rl.max_violation,
        rl.solve_time_s
    );
    // Flat out at v_max except where the reference's own lateral row is active (nodes ≈263 and
    // ≈910, where g̃ dips): there the path curvature of the interpolated n differs from the
    // OCP's a_y by ~0.1 % and the profile lifts by < 0.1 m/s.
    assert!(vmin > 89.9, "v_min {vmin}");
    let flat = rl.v.iter().filter(|&&v| v > 90.0 - 1e-9).count();
    assert!(
        flat as f64 > 0.95 * rl.v.len() as f64,
        "{flat} nodes at 90 m/s"
    );
    assert!(
        (rl.lap_time / 27.1166 - 1.0).abs() < 1e-3,
        "lap {}",
        rl.lap_time
    );
    assert!((rl.lap_time_on(&track) / rl.lap_time - 1.0).abs() < 1e-9);
    assert!(rl.max_violation < 1e-3, "violation {}", rl.max_violation);
    // a_y of the path against the reference.
    let worst_ay = rl
        .ay
        .iter()
        .zip(&reference.ay)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!("LVMS |a_y − a_y,ref| max {worst_ay:.4}");
    // CSV round trip of a real profile.
    let back = Raceline::from_csv(&rl.to_csv(), "lvms").unwrap();
    for (a, b) in rl.v.iter().zip(&back.v) {
        assert!((a - b).abs() <= 5e-7);
    }
    assert!((back.lap_time - rl.lap_time).abs() <= 5e-7);
}
