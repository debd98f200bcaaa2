//! Tests of the planner agent (`griprace_agents::driver::PlannerAgent`) on the race loop: the reference's ex2 overtake on the
//! TUM Las Vegas track with real vehicle dynamics (single-track and point-mass ego), a solo
//! lap of the built-in oval for both models with determinism, the opponent predictions and
//! the configuration checks.

use crate::common;

use std::sync::Arc;

use griprace_agents::control::{PointMassTracker, PointMassTrackerConfig, Tracker};
use griprace_agents::driver::{AgentConfig, EgoAccel, PlannerAgent, PredictionMode};
use griprace_agents::planner::kinematics::frenet_to_velocity;
use griprace_agents::planner::{PlannerConfig, Prediction, RacingLine, TrajPoint, Trajectory};
use griprace_agents::raceline::{Raceline, RacelineOptions, speed_profile};
use griprace_env_core::gg::{Edge, GgLookup, GgTables, Limits};
use griprace_env_core::gripmap::{Grid, GripMap};
use griprace_env_core::race_loop::{Driver, DriverView, Flow, Observer, RaceLoop, StepView};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::world::start::{Placement, StartConfig};
use griprace_env_core::world::{CarSpec, CarState, Command, EventKind, World, WorldConfig};

/// A test car's driver: a planner agent or a closure.
enum TestDriver<'a> {
    Agent(Box<PlannerAgent>),
    Other(Box<dyn FnMut(&DriverView<'_>) -> Command + 'a>),
}

impl Driver for TestDriver<'_> {
    fn act(&mut self, v: &DriverView<'_>) -> griprace_env_core::Result<Command> {
        match self {
            TestDriver::Agent(a) => a.drive(v),
            TestDriver::Other(f) => Ok(f(v)),
        }
    }
}

impl TestDriver<'_> {
    fn agent(&self) -> &PlannerAgent {
        match self {
            TestDriver::Agent(a) => a,
            TestDriver::Other(_) => panic!("not an agent"),
        }
    }
}

/// Sees every step of the loop.
struct Watch<F>(F);

impl<'a, F: FnMut(&World, &[TestDriver<'a>])> Observer<TestDriver<'a>> for Watch<F> {
    fn on_step(&mut self, st: &StepView<'_, TestDriver<'a>>) -> griprace_env_core::Result<Flow> {
        (self.0)(st.world, st.drivers);
        Ok(Flow::Continue)
    }
}

/// Runs `steps` steps of the race loop with `drivers`, `observe(world, drivers)` after each.
fn run_loop<'a>(
    w: &mut World,
    drivers: &mut [TestDriver<'a>],
    steps: usize,
    observe: impl FnMut(&World, &[TestDriver<'a>]),
) {
    let mut watch = Watch(observe);
    RaceLoop::new()
        .run(w, drivers, &mut [&mut watch], steps as u64)
        .unwrap();
}

/// A world on `track` (uniform true θ = 1, no belief maps) with `cars` placed at `starts`.
fn world(
    track: &Arc<Track>,
    gg: &Arc<GgLookup>,
    cars: Vec<CarSpec>,
    starts: Vec<Placement>,
) -> World {
    let s_dim = (track.length() / 2.0).ceil() as usize;
    let truth = GripMap::uniform(Grid::for_track(track, s_dim, 10, None).unwrap(), 1.0).unwrap();
    let cfg = WorldConfig {
        start: StartConfig::Given(starts),
        ..WorldConfig::default()
    };
    World::new(track.clone(), Arc::new(truth), gg.clone(), cfg, cars).unwrap()
}

/// A centre-line (n = 0) plan at the constant speed `v` from `s0` over `duration` seconds.
fn centre_plan(track: &Track, v: f64, s0: f64, duration: f64) -> Trajectory {
    let dt = 0.05;
    let steps = (duration / dt).ceil() as usize;
    let points = (0..=steps)
        .map(|k| {
            let t = k as f64 * dt;
            let s = s0 + v * t;
            let tr = track.sample(track.wrap_s(s));
            let f = frenet_to_velocity(v, 0.0, 0.0, 0.0, 0.0, tr.omega_z, tr.domega_z);
            TrajPoint {
                t,
                s,
                s_dot: v,
                v: f.v,
                chi: f.chi,
                ax: f.ax,
                ay: f.ay,
                kappa: f.kappa,
                ..TrajPoint::default()
            }
        })
        .collect();
    Trajectory { points }
}

/// Arc lengths unwrapped step by step.
struct Unwrap {
    s: f64,
    prev: f64,
    length: f64,
}

impl Unwrap {
    fn new(s: f64, length: f64) -> Self {
        Unwrap { s, prev: s, length }
    }
    fn update(&mut self, s: f64) -> f64 {
        let mut ds = s - self.prev;
        if ds < -0.5 * self.length {
            ds += self.length;
        } else if ds > 0.5 * self.length {
            ds -= self.length;
        }
        self.prev = s;
        self.s += ds;
        self.s
    }
}

/// What an ex2 run measured.
#[derive(Debug, Default)]
struct Ex2 {
    pass_t: Option<f64>,
    min_centre_distance: f64,
    collisions: usize,
    spun: bool,
    max_tracking_n: f64,
    max_tracking_v: f64,
    peak_utilisation_true: f64,
    v_min: f64,
    v_end: f64,
    /// Mean speed over the last 3 s (back on the line after the pass).
    v_last3: f64,
    fallback_cycles: u64,
    cycles: u64,
    n_min: f64,
    final_gap: f64,
    opp_v_range: (f64, f64),
}

const EX2_S0: f64 = 1109.317658;
const EX2_N0: f64 = 0.102435;
const EX2_V0: f64 = 90.0;
const OPP_S0: f64 = 1250.0;
const OPP_V: f64 = 70.0;
const EX2_T: f64 = 13.0;

/// The reference's ex2 overtake experiment (`ex2_overtake_lvms_3d`) in the world: the ego (`ego`,
/// car 0) driven by a `PlannerAgent` with planner speed cap `v_max`, the opponent (point mass,
/// car 1) held at 70 m/s on the centre line by a `PointMassTracker`. `None` without the data.
fn ex2(ego: CarSpec, v_max: f64, cfg: AgentConfig) -> Option<Ex2> {
    let dir = common::data_dir()?;
    let track = Arc::new(
        griprace_env_core::track::io::load(&dir.join("tum3d/lvms_3d_rl_as_ref_smoothed.csv"), None)
            .unwrap(),
    );
    let line =
        Raceline::load_csv(&dir.join("tum3d/lvms_3d_rl_as_ref_dallaraAV21_gg_0.1.csv")).unwrap();
    let tables = GgTables::load_dir(&dir.join("gg/dallaraAV21")).unwrap();
    let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
    let mut w = world(
        &track,
        &Arc::new(gg.clone()),
        vec![ego, CarSpec::point_mass()],
        vec![
            Placement {
                s: EX2_S0,
                n: EX2_N0,
                speed: EX2_V0,
            },
            Placement {
                s: OPP_S0,
                n: 0.0,
                speed: OPP_V,
            },
        ],
    );
    let rl = RacingLine::new(&track, &line).unwrap();
    let pcfg = PlannerConfig {
        v_max,
        ..PlannerConfig::default()
    };
    let agent = PlannerAgent::new(&w, 0, rl, gg, pcfg, cfg).unwrap();
    let opp_plan = centre_plan(&track, OPP_V, OPP_S0, EX2_T + 1.0);
    let mut opp = PointMassTracker::new(PointMassTrackerConfig::default());
    let other = move |v: &DriverView<'_>| {
        assert_eq!(v.car(), 1);
        opp.command(v.track(), &v.signals(), &opp_plan, v.time())
    };
    let mut agents = [
        TestDriver::Agent(Box::new(agent)),
        TestDriver::Other(Box::new(other)),
    ];
    let len = track.length();
    let (mut ue, mut uo) = (Unwrap::new(EX2_S0, len), Unwrap::new(OPP_S0, len));
    let mut r = Ex2 {
        min_centre_distance: f64::INFINITY,
        v_min: f64::INFINITY,
        n_min: f64::INFINITY,
        opp_v_range: (f64::INFINITY, 0.0),
        ..Ex2::default()
    };
    let steps = (EX2_T / w.dt()).round() as usize;
    let (mut last_cycle, mut v3) = (0, (0.0, 0usize));
    run_loop(&mut w, &mut agents, steps, |w, agents| {
        let (e, o) = (w.car(0).signals(), w.car(1).signals());
        let (se, so) = (ue.update(e.s), uo.update(o.s));
        let d = ((se - so).powi(2) + (e.n - o.n).powi(2)).sqrt();
        r.min_centre_distance = r.min_centre_distance.min(d);
        if r.pass_t.is_none() && se > so {
            r.pass_t = Some(w.time());
        }
        r.final_gap = se - so;
        r.collisions += w
            .events()
            .iter()
            .filter(|ev| matches!(ev.kind, EventKind::Collision { .. }))
            .count();
        r.spun |= w.car(0).spun();
        let a = agents[0].agent();
        r.max_tracking_n = r.max_tracking_n.max(a.tracking_errors().n.abs());
        r.max_tracking_v = r.max_tracking_v.max(a.tracking_errors().v.abs());
        if a.cycles() != last_cycle {
            last_cycle = a.cycles();
            r.fallback_cycles += a.stats().fallback as u64;
        }
        if w.time() > EX2_T - 3.0 {
            v3 = (v3.0 + e.speed, v3.1 + 1);
        }
        r.v_end = e.speed;
        r.peak_utilisation_true = r.peak_utilisation_true.max(e.utilisation_true);
        r.v_min = r.v_min.min(e.speed);
        r.n_min = r.n_min.min(e.n);
        r.opp_v_range = (r.opp_v_range.0.min(o.speed), r.opp_v_range.1.max(o.speed));
    });
    r.cycles = last_cycle;
    r.v_last3 = v3.0 / v3.1.max(1) as f64;
    Some(r)
}

fn check_ex2(name: &str, r: &Ex2, width: f64) {
    eprintln!(
        "ex2 ({name}): passed at {:?} s, closest centre distance {:.2} m, collisions {}, spun {}, \
         max tracking error |e_n| {:.3} m |e_V| {:.2} m/s, peak true utilisation {:.3}, ego V \
         min {:.1} / end {:.2} / mean of the last 3 s {:.2} m/s, n_min {:.2} m, final gap {:.1} m, \
         {} of {} cycles fell back, opponent V {:.2}…{:.2} m/s",
        r.pass_t,
        r.min_centre_distance,
        r.collisions,
        r.spun,
        r.max_tracking_n,
        r.max_tracking_v,
        r.peak_utilisation_true,
        r.v_min,
        r.v_end,
        r.v_last3,
        r.n_min,
        r.final_gap,
        r.fallback_cycles,
        r.cycles,
        r.opp_v_range.0,
        r.opp_v_range.1
    );
    let t = r
        .pass_t
        .unwrap_or_else(|| panic!("{name}: the ego must pass within {EX2_T} s"));
    assert!(t < EX2_T, "{name}: pass at {t} s");
    assert!(!r.spun, "{name}: spun");
    assert_eq!(r.collisions, 0, "{name}: contact");
    assert!(
        r.min_centre_distance > width,
        "{name}: closest centre distance {} m",
        r.min_centre_distance
    );
    assert!((r.opp_v_range.0 - OPP_V).abs() < 1.0 && (r.opp_v_range.1 - OPP_V).abs() < 1.0);
}

/// [`AgentConfig`] with the ego state's accelerations measured instead of the plan's.
fn measured() -> AgentConfig {
    AgentConfig {
        ego_accel: EgoAccel::Measured,
        ..AgentConfig::default()
    }
}

/// The ex2 overtake with the Pacejka (single-track) AV21 as the ego.
///
/// The car cannot hold 90 m/s here: at full throttle it loses ≈ 0.6–0.8 m/s² through the banked
/// turns (357 kW against the drag, 324 kW at 90 m/s, plus the cornering drag of the tyres), and
/// the g-g-g-v tables give a_x,max of only 0.2–0.35 m/s² at 85–90 m/s, so once it has slowed no
/// end-speed candidate back to 90 m/s passes the friction filter. Measured: it drops to ≈ 83 m/s
/// and stays there (the planner alone with perfect tracking settles at 85.3 m/s after the pass).
/// It still passes at 7.8 s, because every plan starts from the car's measured speed. The run
/// is repeated with the planner's `v_max` capped at 84 m/s, a speed the car holds (it ends at
/// 84.0 m/s), and with the measured accelerations in the ego state; all three must pass.
#[test]
fn ex2_overtake_single_track_ego() {
    let Some(r) = ex2(CarSpec::single_track(), 90.0, AgentConfig::default()) else {
        return;
    };
    check_ex2("single-track ego", &r, 1.93);
    let r = ex2(CarSpec::single_track(), 84.0, AgentConfig::default()).unwrap();
    check_ex2("single-track ego, v_max 84 m/s", &r, 1.93);
    assert!(r.v_last3 > 83.0, "holds the capped speed: {r:?}");
    let r = ex2(CarSpec::single_track(), 90.0, measured()).unwrap();
    check_ex2("single-track ego, measured accelerations", &r, 1.93);
}

/// The ex2 overtake with the point-mass AV21 as the ego (its limits are the g-g-g-v tables):
/// it follows the perfect-tracking run closely (pass ≈ 7.7 s, ≈ 4.1 m, settling at 85.3 m/s).
#[test]
fn ex2_overtake_point_mass_ego() {
    let Some(r) = ex2(CarSpec::point_mass(), 90.0, AgentConfig::default()) else {
        return;
    };
    check_ex2("point-mass ego", &r, 1.93);
    let r = ex2(CarSpec::point_mass(), 90.0, measured()).unwrap();
    check_ex2("point-mass ego, measured accelerations", &r, 1.93);
}

/// The built-in oval with the speed profile of its centre line (uniform g-g limits) as the
/// racing line, capped at 80 m/s.
fn oval_setup() -> (Arc<Track>, Arc<GgLookup>, Raceline) {
    let track = Arc::new(builtin::get("lvms_oval").unwrap());
    let l = Limits {
        ax_min: -15.0,
        ax_max: 8.0,
        ay_max: 15.0,
        p: 1.6,
    };
    let tables = GgTables::uniform(15.0, l).unwrap();
    let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
    // The line 10 % inside the limits (as the reference's offline line), the planner and the
    // world's cars on the full limits.
    let gg_line = GgLookup::new(&tables, 0.1, Edge::Clamp).unwrap();
    let opts = RacelineOptions {
        ds: 2.0,
        v_max: Some(80.0),
        ..RacelineOptions::default()
    };
    let n0 = vec![0.0; (track.length() / 2.0).ceil() as usize];
    let line = speed_profile(&track, &gg_line, None, &VehicleParams::av21(), &n0, &opts).unwrap();
    (track, Arc::new(gg), line)
}

/// What a solo lap measured.
#[derive(Debug, Default)]
struct Solo {
    /// The car state after every step.
    states: Vec<CarState>,
    lap_time: Option<f64>,
    spun: bool,
    peak_utilisation_true: f64,
    max_tracking_n: f64,
    max_tracking_v: f64,
    fallback_cycles: u64,
    cycles: u64,
}

/// A solo lap of `spec` on the oval from 30 m before the line (the first crossing starts the
/// timed lap), for the line's lap time plus 3 s.
fn solo_lap(spec: CarSpec) -> (Solo, f64) {
    let (track, gg, line) = oval_setup();
    let k0 = line.s.len() - 15;
    let start = Placement {
        s: line.s[k0],
        n: 0.0,
        speed: line.v[k0],
    };
    let mut w = world(&track, &gg, vec![spec], vec![start]);
    let rl = RacingLine::new(&track, &line).unwrap();
    let agent = PlannerAgent::new(
        &w,
        0,
        rl,
        (*gg).clone(),
        PlannerConfig::default(),
        AgentConfig::default(),
    )
    .unwrap();
    let mut agents = [TestDriver::Agent(Box::new(agent))];
    let mut r = Solo::default();
    let steps = ((line.lap_time + 3.0) / w.dt()).ceil() as usize;
    let mut last_cycle = 0;
    run_loop(&mut w, &mut agents, steps, |w, agents| {
        let a = agents[0].agent();
        let sig = w.car(0).signals();
        r.spun |= w.car(0).spun();
        r.peak_utilisation_true = r.peak_utilisation_true.max(sig.utilisation_true);
        r.max_tracking_n = r.max_tracking_n.max(a.tracking_errors().n.abs());
        r.max_tracking_v = r.max_tracking_v.max(a.tracking_errors().v.abs());
        if a.cycles() != last_cycle {
            last_cycle = a.cycles();
            r.fallback_cycles += a.stats().fallback as u64;
        }
        r.states.push(w.car(0).state());
    });
    r.cycles = last_cycle;
    r.lap_time = w.race().lap_times(0).first().copied();
    (r, line.lap_time)
}

#[test]
fn solo_lap_on_the_oval_both_models_deterministic() {
    for (name, spec) in [
        ("point mass", CarSpec::point_mass()),
        ("single track", CarSpec::single_track()),
    ] {
        let (a, line_lap) = solo_lap(spec.clone());
        eprintln!(
            "solo lap ({name}): lap time {:?} s (line {line_lap:.3} s), spun {}, peak true \
             utilisation {:.3}, max tracking |e_n| {:.3} m, |e_V| {:.3} m/s, {} of {} cycles \
             fell back",
            a.lap_time,
            a.spun,
            a.peak_utilisation_true,
            a.max_tracking_n,
            a.max_tracking_v,
            a.fallback_cycles,
            a.cycles
        );
        let lap = a
            .lap_time
            .unwrap_or_else(|| panic!("{name}: no lap completed"));
        assert!(
            (lap - line_lap).abs() < 1.0,
            "{name}: lap {lap} s vs line {line_lap} s"
        );
        assert!(!a.spun, "{name}: spun");
        let (b, _) = solo_lap(spec);
        assert_eq!(a.states.len(), b.states.len());
        assert!(
            a.states == b.states,
            "{name}: two identical runs must give bit-identical states"
        );
        assert_eq!(format!("{:?}", a.states), format!("{:?}", b.states));
    }
}

#[test]
fn opponent_predictions_and_timing() {
    let (track, gg, line) = oval_setup();
    let len = track.length();
    let starts = vec![
        Placement {
            s: 100.0,
            n: 0.0,
            speed: 60.0,
        },
        Placement {
            s: 160.0,
            n: 2.0,
            speed: 50.0,
        },
        // Behind the ego across the seam, within range.
        Placement {
            s: len - 50.0,
            n: -2.0,
            speed: 40.0,
        },
        // Out of the sensor range.
        Placement {
            s: 600.0,
            n: 0.0,
            speed: 40.0,
        },
    ];
    let cars = vec![
        CarSpec::single_track(),
        CarSpec::point_mass(),
        CarSpec::point_mass(),
        CarSpec::point_mass(),
    ];
    let mut w = world(&track, &gg, cars, starts);
    let rl = RacingLine::new(&track, &line).unwrap();
    let mk = |w: &World, prediction| {
        let cfg = AgentConfig {
            prediction,
            period: 0.05,
            ..AgentConfig::default()
        };
        PlannerAgent::new(
            w,
            0,
            rl.clone(),
            (*gg).clone(),
            PlannerConfig::default(),
            cfg,
        )
        .unwrap()
    };
    let mut a = mk(&w, PredictionMode::ConstantSpeed);
    let cmd = a.act(&w, 0).unwrap();
    assert!(matches!(cmd, Command::Actuator { .. }));
    assert_eq!(a.cycles(), 1);
    assert_eq!(a.plan().points.len(), 30);
    let opp = a.opponents();
    assert_eq!(opp.len(), 2, "{opp:?}");
    match opp[0].prediction {
        Prediction::ConstantSpeed { s, n, v } => {
            assert!((s - 160.0).abs() < 1e-9 && (n - 2.0).abs() < 1e-9);
            let oz = track.sample(160.0).omega_z;
            assert!((v - 50.0 / (1.0 - 2.0 * oz)).abs() < 1e-9, "{v}");
        }
        ref p => panic!("{p:?}"),
    }
    assert!((opp[0].length - 4.9).abs() < 1e-12 && (opp[0].width - 1.93).abs() < 1e-12);
    let mut r = mk(&w, PredictionMode::Raceline { speed_scale: None });
    r.act(&w, 0).unwrap();
    match r.opponents()[1].prediction {
        Prediction::Raceline {
            s,
            n_offset,
            speed_scale,
        } => {
            let p = r.planner().racing_line().at(len - 50.0);
            assert!((s - (len - 50.0)).abs() < 1e-9);
            assert!((n_offset - (-2.0 - p.n)).abs() < 1e-9);
            let oz = track.sample(len - 50.0).omega_z;
            let want = 40.0 / (1.0 + 2.0 * oz) / p.s_dot;
            assert!((speed_scale - want).abs() < 1e-9, "{speed_scale} vs {want}");
        }
        ref p => panic!("{p:?}"),
    }
    // Replans every 0.05 s = 5 steps; t_in_plan is the time since the plan.
    let idle = || TestDriver::Other(Box::new(|_: &DriverView<'_>| Command::Idle));
    let mut agents = [TestDriver::Agent(Box::new(a)), idle(), idle(), idle()];
    let mut race = RaceLoop::new();
    for k in 1..=12 {
        race.step(&mut w, &mut agents, &mut []).unwrap();
        let a = agents[0].agent();
        // The k-th step acted at t = (k − 1)·0.01 s.
        assert_eq!(a.cycles(), 1 + (k - 1) / 5, "after {k} steps");
        assert!((a.plan_age() - 0.01 * ((k - 1) % 5) as f64).abs() < 1e-9);
    }
    // A world reset (time back to 0) replans at once; so does `reset`.
    let TestDriver::Agent(a) = &mut agents[0] else {
        unreachable!()
    };
    let a: &mut PlannerAgent = a;
    w.reset(None).unwrap();
    let c0 = a.cycles();
    a.act(&w, 0).unwrap();
    assert_eq!(a.cycles(), c0 + 1);
    a.reset();
    a.act(&w, 0).unwrap();
    assert_eq!(a.cycles(), 1);
    // The wrong car model or index is rejected; so is a wrong number of agent slots.
    assert!(
        a.act(&w, 1)
            .unwrap_err()
            .to_string()
            .contains("single-track")
    );
    assert!(a.act(&w, 9).is_err());
    let mut two = [idle(), idle()];
    assert!(race.step(&mut w, &mut two, &mut []).is_err());
}

#[test]
fn rejects_bad_config() {
    let (track, gg, line) = oval_setup();
    let w = world(
        &track,
        &gg,
        vec![CarSpec::point_mass()],
        vec![Placement {
            s: 0.0,
            n: 0.0,
            speed: 50.0,
        }],
    );
    let rl = RacingLine::new(&track, &line).unwrap();
    let build = |cfg: AgentConfig| {
        PlannerAgent::new(
            &w,
            0,
            rl.clone(),
            (*gg).clone(),
            PlannerConfig::default(),
            cfg,
        )
    };
    for period in [0.0, -0.1, f64::NAN, f64::INFINITY, 0.005, 11.0] {
        let e = build(AgentConfig {
            period,
            ..AgentConfig::default()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("agent.period"), "{period}: {e}");
        if period == 0.005 {
            assert!(e.contains("control step"), "{e}");
        }
    }
    // One control step is the shortest period.
    assert!(
        build(AgentConfig {
            period: 0.01,
            ..AgentConfig::default()
        })
        .is_ok()
    );
    for bad in [f64::NAN, 0.0, -1.0] {
        let e = build(AgentConfig {
            sensor_range: bad,
            ..AgentConfig::default()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("agent.sensor_range"), "{e}");
    }
    for bad in [f64::NAN, -0.5, 4.0] {
        let e = build(AgentConfig {
            prediction: PredictionMode::Raceline {
                speed_scale: Some(bad),
            },
            ..AgentConfig::default()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("agent.prediction.speed_scale"), "{e}");
    }
    let e = PlannerAgent::new(
        &w,
        3,
        rl.clone(),
        (*gg).clone(),
        PlannerConfig::default(),
        AgentConfig::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("car 3"), "{e}");
    let e = build_with_planner(&w, &rl, &gg).unwrap_err().to_string();
    assert!(e.contains("planner.horizon"), "{e}");
    // The agent can move to another thread (the env's batches).
    fn send<T: Send>(_: &T) {}
    send(&build(AgentConfig::default()).unwrap());
}

fn build_with_planner(
    w: &World,
    rl: &RacingLine,
    gg: &GgLookup,
) -> griprace_env_core::error::Result<PlannerAgent> {
    let pcfg = PlannerConfig {
        horizon: f64::NAN,
        ..PlannerConfig::default()
    };
    PlannerAgent::new(w, 0, rl.clone(), gg.clone(), pcfg, AgentConfig::default())
}
