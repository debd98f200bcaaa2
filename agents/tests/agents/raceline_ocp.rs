//! Tests of the minimum-lap-time OCP (`griprace_agents::raceline::ocp`).

use crate::common;

use griprace_agents::raceline::ocp::{
    GgDiff, OcpReport, derivative_check, optimize, optimize_from, optimize_with_report,
};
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

#[test]
fn gg_diff_interpolates_smoothly_without_overshoot() {
    let Some(t) = tables() else { return };
    let look = GgLookup::new(&t, 0.1, Edge::Clamp).unwrap();
    let d = GgDiff::new(&t, 0.1).unwrap();
    let (vs, gs) = (t.v().to_vec(), t.g().to_vec());
    let q4 = |l: griprace_env_core::gg::Limits| [l.ax_min, l.ax_max, l.ay_max, l.p];
    // Nodes: equal to the bilinear look-up (which is exact there).
    for &v in &vs {
        for &g in &gs {
            let a = q4(look.diamond(v, g));
            let b = d.diamond(v, g);
            for q in 0..4 {
                assert!(
                    (a[q] - b[q]).abs() <= 1e-9 * (1.0 + a[q].abs()),
                    "node ({v}, {g}) q{q}: {} vs {}",
                    a[q],
                    b[q]
                );
            }
        }
    }
    // C1: one-sided slopes agree at interior grid lines (both directions).
    let h = 1e-6;
    let slope = |v: f64, g: f64, dv: f64, dg: f64, q: usize| {
        (d.diamond(v + dv, g + dg)[q] - d.diamond(v, g)[q]) / (dv + dg)
    };
    for iv in 1..vs.len() - 1 {
        for ig in 1..gs.len() - 1 {
            let (v, g) = (vs[iv], gs[ig] + 0.41 * (gs[ig + 1] - gs[ig]));
            for q in 0..4 {
                let (l, r) = (slope(v - h, g, h, 0.0, q), slope(v, g, h, 0.0, q));
                assert!(
                    (l - r).abs() <= 1e-3 * (1.0 + l.abs()),
                    "∂/∂V jumps at V = {v}, g = {g}, q{q}: {l} vs {r}"
                );
            }
            let (v, g) = (vs[iv] + 0.37 * (vs[iv + 1] - vs[iv]), gs[ig]);
            for q in 0..4 {
                let (l, r) = (slope(v, g - h, 0.0, h, q), slope(v, g, 0.0, h, q));
                assert!(
                    (l - r).abs() <= 1e-3 * (1.0 + l.abs()),
                    "∂/∂g jumps at V = {v}, g = {g}, q{q}: {l} vs {r}"
                );
            }
        }
    }
    // Between nodes: within the corners' range (plus 1 % of it).
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..5000 {
        let v = vs[0] + rnd() * (vs[vs.len() - 1] - vs[0]);
        let g = gs[0] + rnd() * (gs[gs.len() - 1] - gs[0]);
        let iv = vs.partition_point(|&x| x <= v).clamp(1, vs.len() - 1) - 1;
        let ig = gs.partition_point(|&x| x <= g).clamp(1, gs.len() - 1) - 1;
        let c: Vec<[f64; 4]> = [(iv, ig), (iv, ig + 1), (iv + 1, ig), (iv + 1, ig + 1)]
            .iter()
            .map(|&(a, b)| q4(look.diamond(vs[a], gs[b])))
            .collect();
        let b = d.diamond(v, g);
        for q in 0..4 {
            let lo = c.iter().map(|x| x[q]).fold(f64::INFINITY, f64::min);
            let hi = c.iter().map(|x| x[q]).fold(f64::NEG_INFINITY, f64::max);
            let tol = 0.01 * (hi - lo) + 1e-9;
            assert!(
                b[q] >= lo - tol && b[q] <= hi + tol,
                "({v}, {g}) q{q}: {} outside [{lo}, {hi}]",
                b[q]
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

fn check_kkt(r: &Raceline, rep: &OcpReport) {
    check_solution(r);
    assert!(rep.dual_inf < 1e-4, "dual infeasibility {}", rep.dual_inf);
    assert!(rep.compl < 1e-4, "complementarity {}", rep.compl);
    assert!(
        rep.constr_viol < 1e-6,
        "constraint violation {}",
        rep.constr_viol
    );
}

/// Mean of `x` over the nodes with `s` in `[a, b]`.
fn mean_in(r: &Raceline, x: &[f64], a: f64, b: f64) -> f64 {
    let v: Vec<f64> =
        r.s.iter()
            .zip(x)
            .filter(|(s, _)| (a..=b).contains(*s))
            .map(|(_, x)| *x)
            .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// A 400 × 16 map of the ring, θ = 1 but for a zone of θ = `value` over the first arc's apex
/// (s ∈ [300, 420] m) for n from `n_min` to the left edge, 2 m soft edges.
fn zone_map(track: &Track, value: f64, n_min: f64) -> GripMap {
    let grid = Grid::new(track.length(), 400, 16, 8.0).unwrap();
    let zone = Zone {
        s_start: 300.0,
        s_end: 420.0,
        n_min,
        n_max: 8.0,
        value,
        soft: 2.0,
    };
    GripMap::uniform(grid, 1.0)
        .unwrap()
        .with_zones(&[zone])
        .unwrap()
}

/// Ring (stadium, left arcs of radius 100 m over s ∈ [200, 514] m and [714, 1028] m): the
/// solve is optimal with small KKT residuals and deterministic; a low-θ zone over the apex
/// side of the first arc (where the line runs) slows the car there, moves the line toward
/// the grippy side and costs lap time; raising θ anywhere never costs lap time.
#[test]
fn ring_kkt_determinism_and_theta_response() {
    let Some(t) = tables() else { return };
    let track = ring();
    let p = VehicleParams::av21();
    let (base, rep) = optimize_with_report(&track, &t, None, &p, &ring_opts()).expect("ring OCP");
    eprintln!(
        "ring θ≡1: lap {:.4} s, {} it, {:.2} s, dual inf {:.2e}, viol {:.2e}",
        base.lap_time, base.iterations, base.solve_time_s, rep.dual_inf, base.max_violation
    );
    check_kkt(&base, &rep);
    let again = optimize(&track, &t, None, &p, &ring_opts()).unwrap();
    assert_eq!(base.v, again.v);
    assert_eq!(base.n, again.n);
    assert_eq!(base.lap_time.to_bits(), again.lap_time.to_bits());

    // The unconstrained line hugs the inside (n > 0) at the apex of the left arc.
    let (za, zb) = (300.0, 420.0);
    let n_apex = mean_in(&base, &base.n, za, zb);
    assert!(n_apex > 1.0, "apex offset {n_apex}");
    // A zone over the apex half of the track: the line moves to the grippy half.
    let half = zone_map(&track, 0.6, 0.0);
    let (moved, rep) =
        optimize_with_report(&track, &t, Some(&half), &p, &ring_opts()).expect("zone OCP");
    check_kkt(&moved, &rep);
    let n1 = mean_in(&moved, &moved.n, za, zb);
    // A zone over the whole width: no way around it, the speed drops.
    let full = zone_map(&track, 0.6, -8.0);
    let (slow, rep) =
        optimize_with_report(&track, &t, Some(&full), &p, &ring_opts()).expect("zone OCP");
    check_kkt(&slow, &rep);
    let (v0, v1) = (
        mean_in(&base, &base.v, za, zb),
        mean_in(&slow, &slow.v, za, zb),
    );
    eprintln!(
        "ring low-θ zones: apex half: lap {:.4} s, offset {n1:.2} m (θ≡1 {:.4} s, {n_apex:.2} m); \
         full width: lap {:.4} s, zone speed {v1:.2} m/s (θ≡1 {v0:.2})",
        moved.lap_time, base.lap_time, slow.lap_time
    );
    assert!(moved.lap_time > base.lap_time + 0.05);
    assert!(
        n1 < n_apex - 2.0,
        "line did not move toward the grip: {n1} vs {n_apex}"
    );
    assert!(slow.lap_time > moved.lap_time);
    assert!(v1 < 0.9 * v0, "zone speed {v1} vs {v0}");

    // Raising θ never makes the lap slower: a grippier zone, and 10 % more grip everywhere.
    let hi_zone = zone_map(&track, 1.2, -8.0);
    let hi_all = GripMap::uniform(Grid::new(track.length(), 400, 16, 8.0).unwrap(), 1.1).unwrap();
    let mut last = base.lap_time;
    for m in [&hi_zone, &hi_all] {
        let (r, rep) = optimize_with_report(&track, &t, Some(m), &p, &ring_opts()).expect("OCP");
        check_kkt(&r, &rep);
        eprintln!("ring higher θ: lap {:.4} s", r.lap_time);
        assert!(
            r.lap_time <= base.lap_time + 1e-6,
            "{} > {}",
            r.lap_time,
            base.lap_time
        );
        last = last.min(r.lap_time);
    }
    assert!(last < base.lap_time);
}

/// Las Vegas at 2 m against the reference solver's lap times (CasADi + Ipopt on the same
/// track, tables and margins): 27.1166 s on the centre-line track and 27.1155 s on the
/// racing-line track, within 0.1 %.
#[test]
fn las_vegas_matches_the_reference_lap_times() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let t = GgTables::load_dir(&dir.join("gg/dallaraAV21")).unwrap();
    let p = VehicleParams::av21();
    for (file, reference) in [
        ("lvms_3d_smoothed.csv", 27.1166),
        ("lvms_3d_rl_as_ref_smoothed.csv", 27.1155),
    ] {
        let track =
            griprace_env_core::track::io::load(&dir.join("tum3d").join(file), None).unwrap();
        let (r, rep) = optimize_with_report(&track, &t, None, &p, &RacelineOptions::default())
            .expect("LVMS OCP");
        eprintln!(
            "{file}: lap {:.4} s (reference {reference}), {} it, {:.2} s",
            r.lap_time, r.iterations, r.solve_time_s
        );
        check_kkt(&r, &rep);
        assert!(
            (r.lap_time / reference - 1.0).abs() < 1e-3,
            "{file}: {} vs {reference}",
            r.lap_time
        );
    }
}

/// The paper's Yas Marina comparison on the raw racetrack-database centre line (flat, not
/// smoothed), at 16 m nodes: a seeded random GripMap between 0.75 and 1.0 against a uniform
/// 0.75, both solutions KKT-checked. The map can only help. The paper's 5.2 % is held at the
/// paper's finer set-up by the `yas-lap` scenario's test (4 m, smoothed line, flying laps), and
/// the 2 m figures are in BENCHMARKS.md.
#[test]
fn yas_marina_gripmap_beats_uniform_075() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let t = GgTables::load_dir(&dir.join("gg/dallaraAV21")).unwrap();
    let p = VehicleParams::av21();
    let track =
        griprace_env_core::track::io::load(&dir.join("racetrack_database/YasMarina.csv"), None)
            .unwrap();
    let opts = RacelineOptions {
        ds: 16.0,
        ..RacelineOptions::default()
    };
    let (uniform, map) = griprace_agents::raceline::yas_marina_maps(&track).unwrap();
    let (a, ra) = optimize_with_report(&track, &t, Some(&uniform), &p, &opts).expect("uniform OCP");
    let (b, rb) = optimize_with_report(&track, &t, Some(&map), &p, &opts).expect("map OCP");
    check_kkt(&a, &ra);
    check_kkt(&b, &rb);
    let gain = 100.0 * (1.0 - b.lap_time / a.lap_time);
    eprintln!(
        "Yas Marina (16 m): uniform 0.75 {:.3} s ({} it, {:.1} s), map {:.3} s ({} it, {:.1} s): gain {gain:.2} %",
        a.lap_time, a.iterations, a.solve_time_s, b.lap_time, b.iterations, b.solve_time_s
    );
    assert!((2.0..12.0).contains(&gain), "gain {gain} %");
}

/// `optimize_from`: started from a raceline's lateral path (any node spacing), the OCP solves
/// the same problem: from that problem's own solution (at 5 m, and at 2.5 m) to the lap time
/// of the band-centre start, in fewer iterations. From the θ ≡ 1 line, which runs through the
/// zone, it ends at a KKT point too (measured: another local optimum, 25.35 vs 23.77 s, the
/// line kept on the zone side). A bad start path is an error naming it.
#[test]
fn ocp_started_from_a_line_reaches_the_same_lap_in_fewer_iterations() {
    let Some(t) = tables() else { return };
    let track = ring();
    let p = VehicleParams::av21();
    let map = zone_map(&track, 0.6, 0.0);
    let (centre, rc) = optimize_with_report(&track, &t, Some(&map), &p, &ring_opts()).unwrap();
    check_kkt(&centre, &rc);
    let from = |line: &Raceline| {
        let (r, rep) =
            optimize_from(&track, &t, Some(&map), &p, &ring_opts(), &line.s, &line.n).unwrap();
        check_kkt(&r, &rep);
        r
    };
    let own = from(&centre);
    let fine = RacelineOptions {
        ds: 2.5,
        ..ring_opts()
    };
    let own_fine = from(&optimize(&track, &t, Some(&map), &p, &fine).unwrap());
    let free = from(&optimize(&track, &t, None, &p, &ring_opts()).unwrap());
    eprintln!(
        "ring zone: centre start {:.5} s in {} it; own line {:.5} s in {} it; own 2.5 m line {:.5} s in {} it; θ≡1 line {:.5} s in {} it",
        centre.lap_time,
        centre.iterations,
        own.lap_time,
        own.iterations,
        own_fine.lap_time,
        own_fine.iterations,
        free.lap_time,
        free.iterations
    );
    for r in [&own, &own_fine] {
        assert!(
            (r.lap_time - centre.lap_time).abs() < 1e-4 * centre.lap_time,
            "{} vs {}",
            r.lap_time,
            centre.lap_time
        );
    }
    assert!(own.iterations < centre.iterations && own_fine.iterations < centre.iterations);
    // Bad paths: lengths differ, s not increasing, s beyond the lap.
    let l = track.length();
    for (s, n, what) in [
        (vec![0.0, 10.0], vec![0.0], "1 given"),
        (vec![10.0, 5.0], vec![0.0, 0.0], "increasing"),
        (vec![0.0, l + 1.0], vec![0.0, 0.0], "increasing"),
    ] {
        let e = optimize_from(&track, &t, Some(&map), &p, &ring_opts(), &s, &n).unwrap_err();
        assert!(e.to_string().contains(what), "{e}");
    }
}
