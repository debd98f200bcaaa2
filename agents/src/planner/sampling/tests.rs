//! The planner's internals against plain per-candidate evaluations.

use griprace_env_core::gg::{GgLookup, Limits};
use griprace_env_core::gripmap::GripMap;

use super::fast::fast_kinematics;
use super::*;
use crate::planner::kinematics::frenet_to_velocity;
use crate::planner::racing_line::RacingLine;

/// The hot loop's kinematics equal the reference formulas of [`frenet_to_velocity`].
#[test]
fn fast_kinematics_match() {
    let mut seed = 99u64;
    let mut r = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..10_000 {
        let (sd, sdd, n, nd, ndd) = (
            40.0 + 40.0 * r(),
            10.0 * r(),
            8.0 * r(),
            5.0 * r(),
            5.0 * r(),
        );
        let (oz, doz) = (0.02 * r(), 1e-3 * r());
        let a = frenet_to_velocity(sd, sdd, n, nd, ndd, oz, doz);
        let b = fast_kinematics(sd, sdd, n, nd, ndd, oz, doz);
        let tol = |x: f64| 1e-9 * (1.0 + x.abs());
        assert!((a.v - b.v).abs() < tol(a.v));
        assert!((a.ax - b.ax).abs() < tol(a.ax), "{} {}", a.ax, b.ax);
        assert!((a.ay - b.ay).abs() < tol(a.ay), "{} {}", a.ay, b.ay);
        assert!((a.chi.cos() - b.cc).abs() < 1e-9 && (a.chi.sin() - b.sc).abs() < 1e-9);
        assert!((a.kappa - b.ay / b.v2).abs() < tol(a.kappa));
    }
}

/// The fused, lane-wise pass gives what a plain per-candidate evaluation gives: geometry and
/// costs from the reference kinematics (to rounding), friction and grip cost bit for bit
/// equal to [`Planner::evaluate_friction`], under a map, a uniform θ, with and without the
/// filter, with an opponent near the line.
#[test]
fn fused_pass_matches_per_candidate_evaluation() {
    use crate::raceline::{RacelineOptions, speed_profile};
    use griprace_env_core::gg::{Edge, GgTables};
    use griprace_env_core::gripmap::{Grid, Zone};
    use griprace_env_core::track::builtin;
    use griprace_env_core::vehicle::VehicleParams;

    let lim = Limits {
        ax_min: -15.0,
        ax_max: 8.0,
        ay_max: 15.0,
        p: 1.6,
    };
    let tables = GgTables::uniform(15.0, lim).unwrap();
    let track = builtin::get("ring").unwrap();
    let opts = RacelineOptions {
        ds: 2.0,
        v_max: Some(60.0),
        ..RacelineOptions::default()
    };
    let gg_line = GgLookup::new(&tables, 0.1, Edge::Clamp).unwrap();
    let n0 = vec![0.0; (track.length() / 2.0).ceil() as usize];
    let line = speed_profile(&track, &gg_line, None, &VehicleParams::av21(), &n0, &opts).unwrap();
    let grid = Grid::new(track.length(), 400, 16, 8.0).unwrap();
    let map = GripMap::uniform(grid, 1.0)
        .unwrap()
        .with_zones(&[Zone {
            s_start: 330.0,
            s_end: 420.0,
            n_min: -8.0,
            n_max: 2.0,
            value: 0.5,
            soft: 2.0,
        }])
        .unwrap();
    for filter in [true, false] {
        let cfg = PlannerConfig {
            friction_filter: filter,
            ..PlannerConfig::default()
        };
        let rl = RacingLine::new(&track, &line).unwrap();
        let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
        let mut p = Planner::new(&track, rl, gg, 1.93, 4.88, cfg.clone()).unwrap();
        let r = p.racing_line().at(300.0);
        let oz = track.sample(300.0).omega_z;
        let ego =
            EgoState::from_velocity_frame(&track, 300.0, r.n, r.v, r.chi, 0.0, r.v * r.v * oz);
        let opp = [Opponent {
            prediction: Prediction::ConstantSpeed {
                s: 330.0,
                n: p.racing_line().at(330.0).n,
                v: 0.7 * r.v,
            },
            length: 4.88,
            width: 1.93,
        }];
        for grip in [GripSource::Map(&map), GripSource::Uniform(0.8)] {
            p.plan(&ego, &opp, grip).unwrap();
            let (nt, nl, nlat) = (cfg.num_samples, cfg.v_samples, cfg.n_samples);
            // The baseline build of the kernel equals the dispatched (vector) one.
            let per = 2 * nlat;
            let mut base = vec![CandStat::default(); per];
            for i in 0..nl {
                p.evaluate_profile_kernel(i, &grip, track.length(), filter, filter, &mut base);
                let bits = |s: &CandStat| {
                    [s.kappa, s.band, s.friction, s.j_v, s.j_n, s.j_p, s.j_grip].map(f64::to_bits)
                };
                for (a, b) in base.iter().zip(&p.block[i * per..(i + 1) * per]) {
                    assert_eq!(bits(a), bits(b), "profile {i}");
                    assert_eq!(
                        (a.collisions, a.friction_done),
                        (b.collisions, b.friction_done)
                    );
                }
            }
            // The full evaluations below need every profile's friction terms (the cycle
            // fills them only where a friction test ran).
            for i in 0..nl {
                p.ensure_friction_terms(i, &grip);
            }
            let length = track.length();
            let (mut done, mut collided, mut stopped) = (0, 0, 0);
            for c in 0..cfg.candidates() {
                let st = p.stats[c];
                let (i, relative) = ((c / nlat) % nl, c >= nl * nlat);
                let poly = p.lat_polys[c];
                let (mut kappa, mut band, mut jv, mut jn, mut jp, mut coll) =
                    (0.0f64, f64::NEG_INFINITY, 0.0, 0.0, 0.0, 0u32);
                for j in 0..nt {
                    let q = p.point(i, j, &poly, relative);
                    let lp = &p.long[i * nt + j];
                    let tr = &track.sample(lp.s_wrapped);
                    kappa = kappa.max(q.kappa.abs());
                    let hw = 0.5 * 1.93 + cfg.safety_distance;
                    band = band.max((tr.w_right + hw - q.n).max(q.n - (tr.w_left - hw)));
                    let (so, no, hl, hwo) = p.preds[j];
                    let ds = wrap_half(tr.s - so, length);
                    if j + 1 < nt {
                        let dt = p.times[j + 1] - p.times[j];
                        let dv = (q.v - lp.v_rl) / lp.v_rl.max(1.0);
                        jv += cfg.w_v * dv * dv * dt;
                        jn += cfg.w_n * (lp.n_rl - q.n).powi(2) * dt;
                        let arg = -cfg.k_s * ds * ds - cfg.k_n * (q.n - no).powi(2);
                        if arg > -60.0 {
                            jp += cfg.w_p * arg.exp() * dt;
                        }
                    }
                    if ds.abs() < hl + 0.5 * 4.88 + cfg.collision_margin
                        && (q.n - no).abs() < hwo + 0.5 * 1.93 + cfg.collision_margin
                    {
                        coll += 1;
                    }
                }
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
                assert!(close(st.kappa, kappa), "c {c}: κ {} vs {kappa}", st.kappa);
                assert!(close(st.band, band), "c {c}: band {} vs {band}", st.band);
                assert!(close(st.j_v, jv) && close(st.j_n, jn), "c {c}: {st:?}");
                assert!(close(st.j_p, jp), "c {c}: j_p {} vs {jp}", st.j_p);
                assert_eq!(st.collisions, coll, "c {c}");
                collided += usize::from(coll > 0);
                if st.friction_done && filter {
                    done += 1;
                    // Stopped at a failing point, or complete (also when the filter's
                    // fallback re-evaluated every candidate in full).
                    let early = st.j_grip.is_infinite();
                    stopped += usize::from(early);
                    let (fr, jg) = p.evaluate_friction(c, &grip, early);
                    assert_eq!(
                        (st.friction.to_bits(), st.j_grip.to_bits()),
                        (fr.to_bits(), jg.to_bits()),
                        "c {c}"
                    );
                } else if st.friction_done {
                    // The bounded choice summed this one's grip cost in full.
                    done += 1;
                    let (_, jg) = p.evaluate_friction(c, &grip, false);
                    assert_eq!(st.j_grip.to_bits(), jg.to_bits(), "c {c}");
                }
            }
            eprintln!(
                "filter {filter}: {done} complete, {stopped} stopped early, {collided} collide"
            );
            assert!(collided > 0, "collided {collided}");
            if filter {
                assert!(done > cfg.candidates() / 2, "done {done}");
            } else {
                // The bounded choice is the cheapest valid candidate on fully summed costs
                // (ties to the lower index), having summed few of them.
                let mut best = (f64::INFINITY, usize::MAX);
                for c in (0..cfg.candidates()).filter(|&c| p.valid[c]) {
                    let st = p.stats[c];
                    let (_, jg) = p.evaluate_friction(c, &grip, false);
                    let total = st.j_v + st.j_n + st.j_p + jg;
                    if best.1 == usize::MAX || total < best.0 {
                        best = (total, c);
                    }
                }
                assert_eq!(p.stats().chosen, best.1);
                assert_eq!(p.stats().cost[0].to_bits(), best.0.to_bits());
                assert!(done < cfg.candidates() / 4, "done {done}");
            }
            assert_eq!(stopped > 0, filter && p.stats().valid[2] > 0);
        }
    }
}
