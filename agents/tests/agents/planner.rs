//! Tests of the sampling planner (`griprace_agents::planner::sampling`).

use crate::common;

use griprace_agents::planner::{
    EgoState, GripSource, Opponent, Planner, PlannerConfig, Prediction, RacingLine, Trajectory,
};
use griprace_agents::raceline::{Raceline, RacelineOptions, speed_profile};
use griprace_env_core::gg::{Edge, GgLookup, GgTables, Limits};
use griprace_env_core::gripmap::{Grid, GripMap, Zone};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::VehicleParams;

const CAR_W: f64 = 1.93;
const CAR_L: f64 = 4.88;

/// Constant-friction tables (a_x −15…8, a_y 15 m/s², p = 1.6).
fn uniform_tables() -> GgTables {
    let l = Limits {
        ax_min: -15.0,
        ax_max: 8.0,
        ay_max: 15.0,
        p: 1.6,
    };
    GgTables::uniform(15.0, l).unwrap()
}

fn uniform_gg() -> GgLookup {
    GgLookup::new(&uniform_tables(), 0.0, Edge::Clamp).unwrap()
}

/// The ring (stadium) with the speed profile of its centre line as the racing line.
fn ring_setup() -> (Track, Raceline) {
    let track = builtin::get("ring").unwrap();
    let opts = RacelineOptions {
        ds: 2.0,
        v_max: Some(60.0),
        ..RacelineOptions::default()
    };
    let gg = GgLookup::new(&uniform_tables(), 0.1, Edge::Clamp).unwrap();
    let n0 = vec![0.0; (track.length() / 2.0).ceil() as usize];
    let line = speed_profile(&track, &gg, None, &VehicleParams::av21(), &n0, &opts).unwrap();
    (track, line)
}

fn planner(track: &Track, line: &Raceline, cfg: PlannerConfig) -> Planner {
    let rl = RacingLine::new(track, line).unwrap();
    Planner::new(track, rl, uniform_gg(), CAR_W, CAR_L, cfg).unwrap()
}

/// The ego exactly on the racing line at `s`.
fn on_line(track: &Track, p: &Planner, s: f64) -> EgoState {
    let r = p.racing_line().at(s);
    EgoState::from_velocity_frame(
        track,
        s,
        r.n,
        r.v,
        r.chi,
        0.0,
        r.v * r.v * track.sample(s).omega_z,
    )
}

fn all_finite(t: &Trajectory) -> bool {
    t.points.iter().all(|p| {
        [
            p.t, p.s, p.s_dot, p.s_ddot, p.n, p.n_dot, p.n_ddot, p.v, p.chi, p.ax, p.ay, p.kappa,
        ]
        .iter()
        .all(|x| x.is_finite())
    })
}

#[test]
fn solo_plan_follows_the_racing_line() {
    let (track, line) = ring_setup();
    let mut p = planner(&track, &line, PlannerConfig::default());
    // Mid-arc (constant speed on the line): the plan stays on the line.
    let ego = on_line(&track, &p, 300.0);
    let traj = p.plan(&ego, &[], GripSource::Uniform(1.0)).unwrap().clone();
    assert_eq!(traj.points.len(), 30);
    assert!(all_finite(&traj));
    assert_eq!(p.stats().candidates, 1200);
    for q in &traj.points {
        let r = p.racing_line().at(q.s);
        assert!(
            (q.n - r.n).abs() < 0.3,
            "n {} vs line {} at t = {}",
            q.n,
            r.n,
            q.t
        );
        assert!(
            (q.v - r.v).abs() < 1.5,
            "v {} vs line {} at t = {}",
            q.v,
            r.v,
            q.t
        );
    }
    // The first sample is the ego state.
    let q0 = traj.points[0];
    assert!((q0.s - ego.s).abs() < 1e-9 && (q0.n - ego.n).abs() < 1e-9);
    assert!((traj.duration() - 3.0).abs() < 1e-12);
}

/// A uniform map at θ 1 on the ring, and the same with a zone of θ 0.5 on s 330–420 m.
fn ring_maps(track: &Track) -> (GripMap, GripMap) {
    let grid = Grid::new(track.length(), 400, 16, 8.0).unwrap();
    let uniform = GripMap::uniform(grid, 1.0).unwrap();
    let zone = uniform
        .clone()
        .with_zones(&[Zone {
            s_start: 330.0,
            s_end: 420.0,
            n_min: -8.0,
            n_max: 8.0,
            value: 0.5,
            soft: 2.0,
        }])
        .unwrap();
    (uniform, zone)
}

#[test]
fn low_theta_zone_raises_the_cost_of_the_same_candidate() {
    let (track, line) = ring_setup();
    let mut p = planner(&track, &line, PlannerConfig::default());
    // Mid-arc at the line's (grip-limited) speed; the racing-line candidate crosses the zone.
    let ego = on_line(&track, &p, 300.0);
    let (uniform, zone) = ring_maps(&track);
    let cfg = p.config().clone();
    let rl_candidate = (cfg.v_samples - 1) * cfg.n_samples + cfg.n_samples - 1;
    p.plan(&ego, &[], GripSource::Map(&uniform)).unwrap();
    let (c0, u0) = (
        p.candidate_cost(rl_candidate).unwrap(),
        p.candidate_utilisation(rl_candidate, GripSource::Map(&uniform))
            .unwrap(),
    );
    p.plan(&ego, &[], GripSource::Map(&zone)).unwrap();
    let (c1, u1) = (
        p.candidate_cost(rl_candidate).unwrap(),
        p.candidate_utilisation(rl_candidate, GripSource::Map(&zone))
            .unwrap(),
    );
    eprintln!(
        "racing-line candidate: uniform cost {c0:?} (u {u0:.3}), zone cost {c1:?} (u {u1:.3})"
    );
    assert!(u1 > 1.0 && u0 < 1.0, "utilisation {u0} → {u1}");
    assert!(c1[4] > c0[4] && c1[0] > c0[0], "{c0:?} vs {c1:?}");
    // The planner answers the zone by slowing down.
    let slow = p.trajectory().points.last().unwrap().v;
    p.plan(&ego, &[], GripSource::Map(&uniform)).unwrap();
    let fast = p.trajectory().points.last().unwrap().v;
    assert!(
        slow < fast - 1.0,
        "end speed {slow} with the zone vs {fast}"
    );
    // The global-model baseline (one θ everywhere) equals the uniform map.
    p.plan(&ego, &[], GripSource::Uniform(1.0)).unwrap();
    assert_eq!(p.candidate_cost(rl_candidate).unwrap(), c0);
}

/// A target asks; the grip bounds: with a target of top speed into a low-θ zone the planner
/// picks the candidate that minimises the distance to the target plus its grip cost, within
/// the belief's grip when a candidate is; the nearest by distance alone overuses the grip.
#[test]
fn a_target_does_not_overrule_the_grip() {
    let (track, line) = ring_setup();
    let mut p = planner(&track, &line, PlannerConfig::default());
    // 130 m before the zone: slowing down in time is possible.
    let ego = on_line(&track, &p, 200.0);
    let (_, zone) = ring_maps(&track);
    let (n_t, v_t) = (ego.n, 95.0);
    p.set_target(Some((n_t, v_t))).unwrap();
    p.plan(&ego, &[], GripSource::Map(&zone)).unwrap();
    let nc = p.config().candidates();
    let dist = |p: &Planner, c: usize| {
        let e = p.candidate_end(c).unwrap();
        (e.n - n_t).powi(2) + ((e.v - v_t) / 5.0).powi(2)
    };
    let u = |p: &Planner, c: usize| p.candidate_utilisation(c, GripSource::Map(&zone)).unwrap();
    let chosen = p.stats().chosen;
    // The choice is the minimum of distance plus grip cost, recomputed from the parts.
    let score = |c: usize| dist(&p, c) + p.candidate_cost(c).unwrap()[4];
    let best = (0..nc)
        .min_by(|&a, &b| score(a).total_cmp(&score(b)))
        .unwrap();
    assert_eq!(score(chosen), score(best));
    let u_min = (0..nc).map(|c| u(&p, c)).fold(f64::INFINITY, f64::min);
    assert!(u_min <= 1.0, "no candidate within the grip (u ≥ {u_min})");
    assert!(
        u(&p, chosen) <= 1.0,
        "the target's plan overuses the grip: u {}",
        u(&p, chosen)
    );
    // The nearest by distance alone overuses it: the grip cost decided.
    let nearest = (0..nc)
        .min_by(|&a, &b| dist(&p, a).total_cmp(&dist(&p, b)))
        .unwrap();
    assert!(u(&p, nearest) > 1.0 && dist(&p, nearest) < dist(&p, chosen));
}

#[test]
fn avoids_a_static_car_on_the_line() {
    let (track, line) = ring_setup();
    let mut p = planner(&track, &line, PlannerConfig::default());
    let s0 = 20.0;
    let ego = on_line(&track, &p, s0);
    let so = s0 + 70.0;
    let no = p.racing_line().at(so).n;
    let opp = Opponent {
        prediction: Prediction::ConstantSpeed {
            s: so,
            n: no,
            v: 0.0,
        },
        length: CAR_L,
        width: CAR_W,
    };
    let traj = p
        .plan(&ego, &[opp], GripSource::Uniform(1.0))
        .unwrap()
        .clone();
    assert!(all_finite(&traj));
    let mut min_gap = f64::INFINITY;
    for q in &traj.points {
        let (ds, dn) = (q.s - so, q.n - no);
        if ds.abs() < CAR_L {
            min_gap = min_gap.min(dn.abs());
        }
        assert!(
            ds.abs() >= CAR_L || dn.abs() >= CAR_W,
            "overlap at t = {}: Δs = {ds}, Δn = {dn}",
            q.t
        );
    }
    eprintln!(
        "static car: lateral gap while alongside {min_gap:.2} m, stats {:?}",
        p.stats()
    );
    assert!(p.stats().valid[3] > 0);
}

#[test]
fn plans_across_the_lap_seam() {
    let (track, line) = ring_setup();
    let mut p = planner(&track, &line, PlannerConfig::default());
    let l = track.length();
    let ego = on_line(&track, &p, l - 20.0);
    let opp = Opponent {
        prediction: Prediction::ConstantSpeed {
            s: 30.0,
            n: p.racing_line().at(30.0).n,
            v: 10.0,
        },
        length: CAR_L,
        width: CAR_W,
    };
    let traj = p
        .plan(&ego, &[opp], GripSource::Uniform(1.0))
        .unwrap()
        .clone();
    assert!(all_finite(&traj));
    assert!(
        traj.points.windows(2).all(|w| w[1].s > w[0].s),
        "s must increase"
    );
    assert!(
        traj.points.last().unwrap().s > l,
        "crosses the seam unwrapped"
    );
    // The opponent just past the seam is seen: the proximity cost is non-zero.
    assert!(p.stats().cost[3] > 0.0, "{:?}", p.stats());
}

#[test]
fn deterministic_and_rejects_bad_input() {
    let (track, line) = ring_setup();
    let mut a = planner(&track, &line, PlannerConfig::default());
    let mut b = planner(&track, &line, PlannerConfig::default());
    let ego = on_line(&track, &a, 333.0);
    let ta = a.plan(&ego, &[], GripSource::Uniform(0.9)).unwrap().clone();
    let tb = b.plan(&ego, &[], GripSource::Uniform(0.9)).unwrap().clone();
    assert_eq!(ta, tb);
    // The rayon-parallel mode gives the same plan bit for bit.
    let mut par = planner(
        &track,
        &line,
        PlannerConfig {
            parallel: true,
            ..PlannerConfig::default()
        },
    );
    let tp = par
        .plan(&ego, &[], GripSource::Uniform(0.9))
        .unwrap()
        .clone();
    assert_eq!(ta, tp);
    assert_eq!(a.stats(), par.stats());
    let bad = EgoState { n: f64::NAN, ..ego };
    assert!(a.plan(&bad, &[], GripSource::Uniform(1.0)).is_err());
    assert!(a.plan(&ego, &[], GripSource::Uniform(0.0)).is_err());
    let cfg = PlannerConfig {
        horizon: -1.0,
        ..PlannerConfig::default()
    };
    let rl = RacingLine::new(&track, &line).unwrap();
    let e = Planner::new(&track, rl, uniform_gg(), CAR_W, CAR_L, cfg).unwrap_err();
    assert!(e.to_string().contains("planner.horizon"), "{e}");
    let cfg: Result<PlannerConfig, _> = serde_json::from_str(r#"{"horizon": 2.0, "bogus": 1}"#);
    assert!(cfg.is_err());
}

/// The reference's ex2 overtake on the TUM Las Vegas track (its `ex2_overtake_lvms_3d`), with
/// perfect tracking: ego at 90 m/s on the racing line, an opponent 140 m ahead on the line at
/// a constant 70 m/s, 3D friction check, 130 cycles of 0.1 s. The reference passes at
/// t ≈ 7.6 s with a closest approach of 4.13 m.
#[test]
fn ex2_overtake_on_las_vegas_perfect_tracking() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let track =
        griprace_env_core::track::io::load(&dir.join("tum3d/lvms_3d_rl_as_ref_smoothed.csv"), None)
            .unwrap();
    let line =
        Raceline::load_csv(&dir.join("tum3d/lvms_3d_rl_as_ref_dallaraAV21_gg_0.1.csv")).unwrap();
    let tables = GgTables::load_dir(&dir.join("gg/dallaraAV21")).unwrap();
    let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
    let rl = RacingLine::new(&track, &line).unwrap();
    let mut p = Planner::new(&track, rl, gg, CAR_W, CAR_L, PlannerConfig::default()).unwrap();
    let l = track.length();
    let mut ego =
        EgoState::from_velocity_frame(&track, 1109.317658, 0.102435, 90.0, 0.000306, 0.0, 2.183784);
    let (mut s_ego, mut s_opp) = (ego.s, 1250.0);
    let (v_opp, n_opp) = (70.0, 0.0);
    let (mut pass_t, mut min_d) = (None, f64::INFINITY);
    for cycle in 0..130 {
        let t = cycle as f64 * 0.1;
        let opp = Opponent {
            prediction: Prediction::ConstantSpeed {
                s: s_opp % l,
                n: n_opp,
                v: v_opp,
            },
            length: CAR_L,
            width: CAR_W,
        };
        let traj = p.plan(&ego, &[opp], GripSource::Uniform(1.0)).unwrap();
        let q = traj.sample(0.1).unwrap();
        let ds_step = q.s - traj.points[0].s;
        s_ego += ds_step;
        s_opp += v_opp * 0.1;
        ego = EgoState {
            s: q.s % l,
            s_dot: q.s_dot,
            s_ddot: q.s_ddot,
            n: q.n,
            n_dot: q.n_dot,
            n_ddot: q.n_ddot,
        };
        let d = ((s_ego - s_opp).powi(2) + (q.n - n_opp).powi(2)).sqrt();
        min_d = min_d.min(d);
        if pass_t.is_none() && s_ego > s_opp {
            pass_t = Some(t + 0.1);
        }
    }
    eprintln!(
        "ex2 (perfect tracking): passed at {pass_t:?} s, closest approach {min_d:.2} m, final gap {:.1} m",
        s_ego - s_opp
    );
    let t_pass = pass_t.expect("the ego must pass");
    assert!(t_pass < 12.0, "pass at {t_pass} s");
    assert!(min_d > 2.0, "closest approach {min_d} m");
}

/// The three prediction modes place the opponent where they say: a static car given as a
/// constant-speed prediction, as a trajectory and as a zero-speed racing-line prediction give
/// the same plan; a moving racing-line prediction changes it.
#[test]
fn prediction_modes_agree() {
    let (track, line) = ring_setup();
    let mut p = planner(&track, &line, PlannerConfig::default());
    let ego = on_line(&track, &p, 20.0);
    let so = 80.0;
    let r = p.racing_line().at(so);
    let opp = |prediction| Opponent {
        prediction,
        length: CAR_L,
        width: CAR_W,
    };
    let still = Trajectory {
        points: (0..4)
            .map(|k| griprace_agents::planner::TrajPoint {
                t: k as f64,
                s: so,
                n: r.n,
                ..Default::default()
            })
            .collect(),
    };
    let plans: Vec<Trajectory> = [
        Prediction::ConstantSpeed {
            s: so,
            n: r.n,
            v: 0.0,
        },
        Prediction::Given(still),
        Prediction::Raceline {
            s: so,
            n_offset: 0.0,
            speed_scale: 0.0,
        },
    ]
    .into_iter()
    .map(|pr| {
        p.plan(&ego, &[opp(pr)], GripSource::Uniform(1.0))
            .unwrap()
            .clone()
    })
    .collect();
    assert_eq!(plans[0], plans[1]);
    assert_eq!(plans[0], plans[2]);
    let moving = p
        .plan(
            &ego,
            &[opp(Prediction::Raceline {
                s: so,
                n_offset: 0.0,
                speed_scale: 0.9,
            })],
            GripSource::Uniform(1.0),
        )
        .unwrap()
        .clone();
    assert_ne!(moving, plans[0]);
}

/// The racing line's Frenet quantities reproduce the line's own V and accelerations anywhere
/// between its nodes (the reference's global-raceline provider: interpolate the line, derive ṡ,
/// s̈, ṅ, n̈ with the track's Ω_z there), also where the track's curvature changes within a node
/// interval (the stadium's straight-to-bend joints) and the line weaves across the track.
#[test]
fn racing_line_kinematics_match_the_line_between_nodes() {
    use griprace_agents::planner::kinematics::frenet_to_velocity;
    let track = builtin::get("ring").unwrap();
    let opts = RacelineOptions {
        ds: 4.0,
        v_max: Some(60.0),
        ..RacelineOptions::default()
    };
    let gg = GgLookup::new(&uniform_tables(), 0.1, Edge::Clamp).unwrap();
    let nn = (track.length() / 4.0).ceil() as usize;
    let h = track.length() / nn as f64;
    let n_path: Vec<f64> = (0..nn)
        .map(|k| 3.0 * (std::f64::consts::TAU * k as f64 * h / 250.0).sin())
        .collect();
    let line = speed_profile(&track, &gg, None, &VehicleParams::av21(), &n_path, &opts).unwrap();
    let rl = RacingLine::new(&track, &line).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..(4 * nn) {
        let s = (k as f64 + 0.37) * h / 4.0;
        let r = rl.at(s);
        let tr = track.sample(s);
        let nd = r.dn * r.s_dot;
        let ndd = r.ddn * r.s_dot * r.s_dot + r.dn * r.s_ddot;
        let f = frenet_to_velocity(r.s_dot, r.s_ddot, r.n, nd, ndd, tr.omega_z, tr.domega_z);
        let i = ((s / h).floor() as usize).min(nn - 1);
        let (j, w) = ((i + 1) % nn, s / h - i as f64);
        let lerp = |c: &[f64]| c[i] + w * (c[j] - c[i]);
        assert!(
            (f.v - r.v).abs() < 1e-9 * r.v,
            "V at s = {s}: {} vs {}",
            f.v,
            r.v
        );
        assert!((f.chi - r.chi).abs() < 1e-9, "χ at s = {s}");
        worst = worst
            .max((f.ax - lerp(&line.ax)).abs())
            .max((f.ay - lerp(&line.ay)).abs());
    }
    assert!(worst < 1e-6, "worst acceleration mismatch {worst} m/s²");
    // The time law: ṡ integrates to the lap time, and s_at_time inverts time_at.
    assert!((rl.lap_time() - line.lap_time).abs() < 2e-3 * line.lap_time);
    for s in [0.0, 123.4, 0.5 * track.length(), track.length() - 1.0] {
        assert!((rl.s_at_time(rl.time_at(s)) - s).abs() < 1e-6, "s = {s}");
    }
}
