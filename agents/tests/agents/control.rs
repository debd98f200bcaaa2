//! Tracking controllers on the built-in LVMS oval at 80 m/s, with one point-mass and one
//! single-track (Pacejka) car in one world: a constant-offset lap, a lane change, plans
//! re-anchored at the car across the lap seam, determinism, and the reference look-up.

use std::sync::Arc;

use griprace_agents::control::{
    PointMassTracker, PointMassTrackerConfig, Reference, SingleTrackTracker,
    SingleTrackTrackerConfig, Tracker, locate, point_at_s, unwrap_near,
};
use griprace_agents::planner::kinematics::frenet_to_velocity;
use griprace_agents::planner::{TrajPoint, Trajectory};
use griprace_env_core::gg::generate::{GenerateOptions, generate, linspace};
use griprace_env_core::gg::{Edge, GgLookup};
use griprace_env_core::gripmap::{Grid, GripMap};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::{G, VehicleParams};
use griprace_env_core::world::start::{Placement, StartConfig};
use griprace_env_core::world::{Car, CarSpec, CarState, Command, World, WorldConfig};

const V: f64 = 80.0;
/// Plan sample spacing [s].
const PLAN_DT: f64 = 0.01;
/// Settling time excluded from the error statistics [s].
const SETTLE: f64 = 2.0;
/// Start arc lengths: the point-mass car at the start/finish line, the single-track car half a
/// lap later on the back straight.
const S0_PM: f64 = 0.0;
const S0_ST: f64 = 1208.0;

/// The AV21's g-g-g-v limits on a coarse grid (the point-mass car's truth).
fn av21_gg() -> Arc<GgLookup> {
    let opts = GenerateOptions {
        v: linspace(10.0, 90.0, 9),
        g: linspace(0.5 * G, 3.5 * G, 7),
        n_alpha: 73,
        n_half: 37,
        ..GenerateOptions::default()
    };
    let t = generate(&VehicleParams::av21(), &opts).unwrap();
    Arc::new(GgLookup::new(&t.to_tables().unwrap(), 0.0, Edge::Clamp).unwrap())
}

fn oval() -> Arc<Track> {
    Arc::new(builtin::get("lvms_oval").unwrap())
}

/// A world on `track` (uniform θ = 1) with a point-mass car (0) and a single-track car (1)
/// placed at `starts`.
fn world(track: &Arc<Track>, gg: &Arc<GgLookup>, starts: [Placement; 2]) -> World {
    let truth = GripMap::uniform(Grid::for_track(track, 1208, 10, None).unwrap(), 1.0).unwrap();
    let cfg = WorldConfig {
        start: StartConfig::Given(starts.to_vec()),
        ..WorldConfig::default()
    };
    World::new(
        track.clone(),
        Arc::new(truth),
        gg.clone(),
        cfg,
        vec![CarSpec::point_mass(), CarSpec::single_track()],
    )
    .unwrap()
}

/// The single-track tracker for car 1 of `w`, with the default gains.
fn st_tracker(w: &World) -> SingleTrackTracker {
    let Car::SingleTrack(car) = w.car(1) else {
        panic!("car 1 is the single-track car")
    };
    SingleTrackTracker::for_car(car, SingleTrackTrackerConfig::default())
}

/// A plan at the constant speed `v` from `s0` with the lateral profile
/// `lat(t) = (n, ṅ, n̈)`: ṡ = √(V² − ṅ²)/(1 − nΩ_z) integrated by RK4, s̈ by the chain rule,
/// the velocity-frame kinematics by `frenet_to_velocity`.
fn plan_at_speed(
    track: &Track,
    v: f64,
    s0: f64,
    duration: f64,
    lat: impl Fn(f64) -> (f64, f64, f64),
) -> Trajectory {
    let s_dot = |t: f64, s: f64| {
        let (n, nd, _) = lat(t);
        (v * v - nd * nd).sqrt() / (1.0 - n * track.sample(s).omega_z)
    };
    let steps = (duration / PLAN_DT).round() as usize;
    let mut points = Vec::with_capacity(steps + 1);
    let mut s = s0;
    for k in 0..=steps {
        let t = k as f64 * PLAN_DT;
        let (n, nd, ndd) = lat(t);
        let tr = track.sample(s);
        let (oz, doz) = (tr.omega_z, tr.domega_z);
        let q = 1.0 - n * oz;
        let w = (v * v - nd * nd).sqrt();
        let sd = w / q;
        let w_dot = -nd * ndd / w;
        let q_dot = -(nd * oz + n * doz * sd);
        let sdd = (w_dot * q - w * q_dot) / (q * q);
        let vf = frenet_to_velocity(sd, sdd, n, nd, ndd, oz, doz);
        points.push(TrajPoint {
            t,
            s,
            s_dot: sd,
            s_ddot: sdd,
            n,
            n_dot: nd,
            n_ddot: ndd,
            v: vf.v,
            chi: vf.chi,
            ax: vf.ax,
            ay: vf.ay,
            kappa: vf.kappa,
        });
        let h = PLAN_DT;
        let k1 = s_dot(t, s);
        let k2 = s_dot(t + 0.5 * h, s + 0.5 * h * k1);
        let k3 = s_dot(t + 0.5 * h, s + 0.5 * h * k2);
        let k4 = s_dot(t + h, s + h * k3);
        s += h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4);
    }
    Trajectory { points }
}

/// [`plan_at_speed`] at 80 m/s.
fn plan(track: &Track, s0: f64, duration: f64, lat: impl Fn(f64) -> (f64, f64, f64)) -> Trajectory {
    plan_at_speed(track, V, s0, duration, lat)
}

/// Lane change: n from `n_from` to `n_to` over `dur` seconds from `t0` (quintic, zero ṅ, n̈ at
/// both ends).
fn lane_change(t: f64, t0: f64, dur: f64, n_from: f64, n_to: f64) -> (f64, f64, f64) {
    let d = n_to - n_from;
    let u = ((t - t0) / dur).clamp(0.0, 1.0);
    if u <= 0.0 || u >= 1.0 {
        return (if u <= 0.0 { n_from } else { n_to }, 0.0, 0.0);
    }
    let (u2, u3) = (u * u, u * u * u);
    let n = n_from + d * u3 * (10.0 - 15.0 * u + 6.0 * u2);
    let nd = d * 30.0 * u2 * (1.0 - u) * (1.0 - u) / dur;
    let ndd = d * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (dur * dur);
    (n, nd, ndd)
}

/// Error statistics of one car after the settling time.
#[derive(Debug, Default, Clone, Copy)]
struct Stats {
    max_n: f64,
    rms_n: f64,
    max_v: f64,
    rms_v: f64,
    /// Arc length covered after the settling time [m].
    distance: f64,
    spun: bool,
    samples: usize,
}

/// Everything a run produces, for the determinism check.
struct Run {
    stats: [Stats; 2],
    states: Vec<[CarState; 2]>,
    commands: Vec<[Command; 2]>,
}

/// The plan's n and V at the unwrapped arc length `s` (an independent look-up: linear in s).
fn plan_at(plan: &Trajectory, s: f64) -> (f64, f64) {
    let p = &plan.points;
    let i = p.partition_point(|q| q.s <= s).clamp(1, p.len() - 1);
    let (a, b) = (&p[i - 1], &p[i]);
    let w = ((s - a.s) / (b.s - a.s)).clamp(0.0, 1.0);
    (a.n + w * (b.n - a.n), a.v + w * (b.v - a.v))
}

/// Drives both cars along their plans for `t_end` seconds (one long plan per car, tracked with
/// the world time as the plan time).
fn run(
    track: &Arc<Track>,
    gg: &Arc<GgLookup>,
    plans: &[Trajectory; 2],
    t_end: f64,
    record: bool,
) -> Run {
    let start = |p: &TrajPoint| Placement {
        s: p.s,
        n: p.n,
        speed: p.v,
    };
    let mut w = world(
        track,
        gg,
        [start(&plans[0].points[0]), start(&plans[1].points[0])],
    );
    let mut pm = PointMassTracker::new(PointMassTrackerConfig::default());
    let mut st = st_tracker(&w);
    let len = track.length();
    let mut s_unwrapped = [plans[0].points[0].s, plans[1].points[0].s];
    let mut s_prev = s_unwrapped;
    let mut s_settled = [f64::NAN; 2];
    let mut sums = [(0.0, 0.0); 2];
    let mut stats = [Stats::default(); 2];
    let (mut states, mut commands) = (Vec::new(), Vec::new());
    while w.time() < t_end - 1e-9 {
        let t = w.time();
        let cmds = [
            pm.command(track, w.car(0).signals(), &plans[0], t),
            st.command(track, w.car(1).signals(), &plans[1], t),
        ];
        w.step(&cmds).unwrap();
        if record {
            commands.push(cmds);
            states.push([w.car(0).state(), w.car(1).state()]);
        }
        for i in 0..2 {
            let sig = w.car(i).signals();
            let mut ds = sig.s - s_prev[i];
            if ds < -0.5 * len {
                ds += len;
            }
            s_prev[i] = sig.s;
            s_unwrapped[i] += ds;
            let st = &mut stats[i];
            st.spun |= w.car(i).spun();
            if w.time() < SETTLE - 1e-9 {
                continue;
            }
            if s_settled[i].is_nan() {
                s_settled[i] = s_unwrapped[i];
            }
            let (n_ref, v_ref) = plan_at(&plans[i], s_unwrapped[i]);
            let (en, ev) = (sig.n - n_ref, sig.speed - v_ref);
            st.max_n = st.max_n.max(en.abs());
            st.max_v = st.max_v.max(ev.abs());
            sums[i].0 += en * en;
            sums[i].1 += ev * ev;
            st.samples += 1;
            st.distance = s_unwrapped[i] - s_settled[i];
        }
    }
    for i in 0..2 {
        let k = stats[i].samples.max(1) as f64;
        stats[i].rms_n = (sums[i].0 / k).sqrt();
        stats[i].rms_v = (sums[i].1 / k).sqrt();
    }
    Run {
        stats,
        states,
        commands,
    }
}

/// Laps: 2 s of settling plus one full lap (≈ 30.2 s at 80 m/s) and a margin.
const LAP_RUN: f64 = SETTLE + 31.0;

#[test]
fn constant_offset_lap_at_80() {
    let track = oval();
    let gg = av21_gg();
    for n0 in [0.0, 2.0] {
        let plans = [
            plan(&track, S0_PM, LAP_RUN + 1.0, |_| (n0, 0.0, 0.0)),
            plan(&track, S0_ST, LAP_RUN + 1.0, |_| (n0, 0.0, 0.0)),
        ];
        let r = run(&track, &gg, &plans, LAP_RUN, false);
        let [pm, st] = r.stats;
        eprintln!("n = {n0} m: point mass {pm:?}\nn = {n0} m: single track {st:?}");
        for s in &r.stats {
            assert!(s.distance >= track.length(), "a full lap: {s:?}");
            assert!(!s.spun, "{s:?}");
        }
        assert!(pm.max_n <= 0.1, "point mass lateral: {pm:?}");
        assert!(pm.max_v <= 1.0, "point mass speed: {pm:?}");
        assert!(st.max_n <= 0.3, "single track lateral: {st:?}");
        assert!(st.max_v <= 1.0, "single track speed: {st:?}");
    }
}

#[test]
fn lane_change_at_80() {
    let track = oval();
    let gg = av21_gg();
    let (t0, dur, t_end) = (3.0, 3.0, 10.0);
    let lc = |t: f64| lane_change(t, t0, dur, 0.0, 3.0);
    let plans = [
        plan(&track, S0_PM, t_end + 1.0, lc),
        plan(&track, S0_ST, t_end + 1.0, lc),
    ];
    let r = run(&track, &gg, &plans, t_end, false);
    let [pm, st] = r.stats;
    eprintln!("lane change: point mass {pm:?}\nlane change: single track {st:?}");
    assert!(!pm.spun && !st.spun);
    assert!(pm.max_n <= 0.1, "point mass lateral: {pm:?}");
    assert!(st.max_n <= 0.3, "single track lateral: {st:?}");
    assert!(pm.max_v <= 1.0 && st.max_v <= 1.0, "speed: {pm:?} {st:?}");
}

#[test]
fn identical_runs_are_bit_identical() {
    let track = oval();
    let gg = av21_gg();
    let lc = |t: f64| lane_change(t, 1.0, 3.0, 0.0, 3.0);
    let plans = [plan(&track, S0_PM, 7.0, lc), plan(&track, S0_ST, 7.0, lc)];
    let a = run(&track, &gg, &plans, 6.0, true);
    let b = run(&track, &gg, &plans, 6.0, true);
    assert_eq!(a.states.len(), 600);
    assert_eq!(format!("{:?}", a.states), format!("{:?}", b.states));
    assert_eq!(format!("{:?}", a.commands), format!("{:?}", b.commands));
}

/// Short plans re-anchored every 0.5 s at the car's current (wrapped) arc length, so the plan's
/// `s` runs past the lap length while the car's wraps to 0; the point-mass car tracks by time
/// ([`Reference::Time`]), the single-track car by arc length (the default).
#[test]
fn reanchored_plans_across_the_seam() {
    let track = oval();
    let gg = av21_gg();
    let len = track.length();
    let n0 = 1.0;
    let starts = [
        Placement {
            s: len - 150.0,
            n: n0,
            speed: V,
        },
        Placement {
            s: len - 300.0,
            n: n0,
            speed: V,
        },
    ];
    let mut w = world(&track, &gg, starts);
    let mut pm = PointMassTracker::new(PointMassTrackerConfig {
        reference: Reference::Time,
        ..PointMassTrackerConfig::default()
    });
    let mut st = st_tracker(&w);
    let mut plans = [Trajectory::default(), Trajectory::default()];
    let mut anchor = 0.0;
    let mut stats = [Stats::default(); 2];
    let mut wrapped = [false; 2];
    let t_end = 8.0;
    while w.time() < t_end - 1e-9 {
        let t = w.time();
        if w.steps().is_multiple_of(50) {
            anchor = t;
            for (i, p) in plans.iter_mut().enumerate() {
                *p = plan(&track, w.car(i).signals().s, 3.0, |_| (n0, 0.0, 0.0));
            }
        }
        let cmds = [
            pm.command(&track, w.car(0).signals(), &plans[0], t - anchor),
            st.command(&track, w.car(1).signals(), &plans[1], t - anchor),
        ];
        w.step(&cmds).unwrap();
        for (i, st) in stats.iter_mut().enumerate() {
            let sig = w.car(i).signals();
            wrapped[i] |= sig.s < 100.0;
            st.spun |= w.car(i).spun();
            if w.time() >= SETTLE - 1e-9 {
                st.max_n = st.max_n.max((sig.n - n0).abs());
                st.max_v = st.max_v.max((sig.speed - V).abs());
            }
        }
    }
    let [pm_s, st_s] = stats;
    eprintln!(
        "re-anchored: point mass max |e_n| {:.4} m, |e_V| {:.4} m/s; single track {:.4} m, {:.4} m/s",
        pm_s.max_n, pm_s.max_v, st_s.max_n, st_s.max_v
    );
    assert!(wrapped[0] && wrapped[1], "both cars crossed the seam");
    assert!(!pm_s.spun && !st_s.spun);
    assert!(
        pm_s.max_n <= 0.1 && pm_s.max_v <= 1.0,
        "point mass: {pm_s:?}"
    );
    assert!(
        st_s.max_n <= 0.3 && st_s.max_v <= 1.0,
        "single track: {st_s:?}"
    );
}

#[test]
fn reference_lookup_and_edge_cases() {
    let track = oval();
    let len = track.length();
    // A plan across the seam: s from L − 40 to L + 40 at 80 m/s, n = 0.5 s⁻¹·t.
    let p = plan(&track, len - 40.0, 1.0, |t| (0.5 * t, 0.5, 0.0));
    assert!(p.points.last().unwrap().s > len);
    // The car just past the line (wrapped s = 10) is 50 m into the plan.
    assert!((unwrap_near(&track, 10.0, len - 5.0) - (len + 10.0)).abs() < 1e-9);
    let loc = locate(&track, &p, 10.0, 0.3, Reference::Arc).unwrap();
    assert!((loc.s_car - (len + 10.0)).abs() < 1e-9);
    assert!((loc.point.s - (len + 10.0)).abs() < 1e-9);
    assert!((loc.t - 50.0 / V).abs() < 2e-3, "{}", loc.t);
    assert!((loc.point.n - 0.5 * loc.t).abs() < 1e-3);
    // By time: the sample at t_in_plan; the along-track error is the schedule's lead.
    let loc_t = locate(&track, &p, 10.0, 0.3, Reference::Time).unwrap();
    assert_eq!(loc_t.t, 0.3);
    assert!((loc_t.scheduled.s - loc_t.s_car - (0.3 * V - 50.0)).abs() < 0.05);
    // Clamped at both ends.
    let (t0, first) = point_at_s(&p, len - 100.0).unwrap();
    assert_eq!((t0, first), (0.0, p.points[0]));
    let (t1, last) = point_at_s(&p, len + 500.0).unwrap();
    assert_eq!((t1, last), (1.0, *p.points.last().unwrap()));
    // An empty plan gives Idle; reset clears the errors.
    let empty = Trajectory::default();
    assert!(locate(&track, &empty, 0.0, 0.0, Reference::Arc).is_none());
    let gg = av21_gg();
    let starts = [
        Placement {
            s: 0.0,
            n: 0.0,
            speed: V,
        },
        Placement {
            s: 1208.0,
            n: 0.0,
            speed: V,
        },
    ];
    let w = world(&track, &gg, starts);
    let mut pm = PointMassTracker::new(PointMassTrackerConfig::default());
    let mut st = st_tracker(&w);
    assert_eq!(
        pm.command(&track, w.car(0).signals(), &empty, 0.0),
        Command::Idle
    );
    assert_eq!(
        st.command(&track, w.car(1).signals(), &empty, 0.0),
        Command::Idle
    );
    let p0 = plan(&track, 0.0, 2.0, |_| (1.0, 0.0, 0.0));
    let Command::Accel { .. } = pm.command(&track, w.car(0).signals(), &p0, 0.0) else {
        panic!("the point-mass tracker commands accelerations")
    };
    assert!((pm.errors().n - 1.0).abs() < 1e-9);
    let Command::Actuator {
        steer,
        throttle,
        brake,
    } = st.command(&track, w.car(1).signals(), &p0, 0.0)
    else {
        panic!("the single-track tracker commands actuators")
    };
    // Valid actuators (the car starts at its placed speed, the plan's speed differs).
    assert!(steer.abs() <= 0.43 && (0.0..=1.0).contains(&throttle) && (0.0..=1.0).contains(&brake));
    assert!(
        throttle == 0.0 || brake == 0.0,
        "throttle {throttle} and brake {brake} together"
    );
    pm.reset();
    st.reset();
    assert_eq!(pm.errors().n, 0.0);
    assert_eq!(st.errors().n, 0.0);
}
