//! Tests of the minimum-lap-time OCP (`griprace_agents::raceline::ocp`).

#[path = "../../env-core/tests/common/mod.rs"]
mod common;

use griprace_agents::raceline::ocp::{GgDiff, derivative_check, optimize, optimize_with_report};
use griprace_agents::raceline::{Raceline, RacelineOptions, SolveStatus};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::gripmap::{Grid, GripMap, Zone};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::VehicleParams;

fn tables() -> Option<GgTables> {
    let dir = common::data_dir()?;
    Some(GgTables::load_dir(&dir.join("gg/dallaraAV21")).expect("gg tables"))
}

fn ring() -> Track {
    builtin::get("ring").expect("ring track")
}

fn ring_opts() -> RacelineOptions {
    RacelineOptions {
        ds: 5.0,
        ..RacelineOptions::default()
    }
}

fn solve(track: &Track, t: &GgTables, map: Option<&GripMap>) -> Raceline {
    let (r, rep) = optimize_with_report(track, t, map, &VehicleParams::av21(), &ring_opts())
        .expect("ring OCP");
    eprintln!(
        "ring: lap {:.4} s, {} it, {:.2} s, dual inf {:.2e}, viol {:.2e}, profile start {}",
        r.lap_time, r.iterations, r.solve_time_s, rep.dual_inf, r.max_violation, rep.profile_start
    );
    r
}

#[test]
fn gg_diff_matches_lookup() {
    let Some(t) = tables() else { return };
    let look = GgLookup::new(&t, 0.1, Edge::Clamp).unwrap();
    let d = GgDiff::new(&t, 0.1).unwrap();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..2000 {
        let v = rnd() * 100.0 - 5.0;
        let g = rnd() * 40.0 - 2.0;
        let a = look.diamond(v, g);
        let [b0, b1, b2, b3] = d.diamond(v, g);
        for (x, y) in [(a.ax_min, b0), (a.ax_max, b1), (a.ay_max, b2), (a.p, b3)] {
            assert!(
                (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
                "({v}, {g}): {x} vs {y}"
            );
        }
    }
}

#[test]
fn derivatives_match_finite_differences() {
    let Some(t) = tables() else { return };
    let track = ring();
    let p = VehicleParams::av21();
    let grid = Grid::new(track.length(), 100, 4, 8.0).unwrap();
    let map = GripMap::uniform(grid, 1.0)
        .unwrap()
        .with_zones(&[Zone {
            s_start: 0.0,
            s_end: 40.0,
            n_min: -3.0,
            n_max: 1.0,
            value: 0.7,
            soft: 2.0,
        }])
        .unwrap();
    for m in [None, Some(&map)] {
        let e = derivative_check(&track, &t, m, &p, &ring_opts(), 0.05).unwrap();
        eprintln!("max relative derivative error {e:.2e}");
        assert!(e < 1e-5, "derivative error {e}");
    }
}

fn check_solution(r: &Raceline) {
    assert!(matches!(
        r.status,
        SolveStatus::Optimal | SolveStatus::Acceptable
    ));
    assert!(r.max_violation < 1e-4, "max violation {}", r.max_violation);
    assert!(r.lap_time.is_finite() && r.lap_time > 0.0);
}

/// One solve per test binary run is expensive in debug mode: the ring tests share this set.
#[test]
fn ring_solve_feasible_deterministic_and_theta_response() {
    let Some(t) = tables() else { return };
    let track = ring();
    let p = VehicleParams::av21();
    let (base, rep) = optimize_with_report(&track, &t, None, &p, &ring_opts()).expect("ring OCP");
    eprintln!(
        "ring θ≡1: lap {:.4} s, {} it, {:.2} s, dual inf {:.2e}, viol {:.2e}, profile start {}",
        base.lap_time,
        base.iterations,
        base.solve_time_s,
        rep.dual_inf,
        base.max_violation,
        rep.profile_start
    );
    check_solution(&base);
    assert!(rep.dual_inf < 1e-4, "dual infeasibility {}", rep.dual_inf);

    // Determinism.
    let again = optimize(&track, &t, None, &p, &ring_opts()).unwrap();
    assert_eq!(base.v, again.v);
    assert_eq!(base.n, again.n);

    // Uniformly higher θ never slower.
    let grid = Grid::new(track.length(), 400, 16, 8.0).unwrap();
    let hi = GripMap::uniform(grid, 1.1).unwrap();
    let fast = solve(&track, &t, Some(&hi));
    check_solution(&fast);
    assert!(
        fast.lap_time <= base.lap_time + 1e-6,
        "{} > {}",
        fast.lap_time,
        base.lap_time
    );
}
