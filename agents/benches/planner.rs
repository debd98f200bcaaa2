//! One planning cycle of the sampling planner (1200 candidates × 30 points, one opponent) on
//! the TUM Las Vegas track at the ex2 overtake state, with the belief GripMap look-ups and
//! without them (θ ≡ 1), interleaved in one run on one core: the overhead ratio (paper:
//! 0.77 %) and the time per cycle (reference Python planner ≈ 115–120 ms on this machine).
//! Then the paper's protocol, in closed loop: the ego of `oval-pack` (built-in oval) races the
//! four cars of the pack for the scenario's 20 s, re-planning at its period, once with the
//! GripMap belief and once with the one global grip model (θ ≡ 1, no look-ups); neither run
//! spins, so both plan throughout. The mean and spread of its cycle times per variant, their
//! ratio and the absolute overhead, at our 1200 × 30 samples and at the paper's 1000 × 40.
//! (`lvms-outside-pass` does not serve: without the map the ego spins and stops planning.)
//! Run: `cargo bench -p griprace-agents --bench planner`.

#[path = "../../env-core/tests/core/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use griprace_agents::driver::PlannerAgent;
use griprace_agents::planner::{
    EgoState, GripSource, Opponent, Planner, PlannerConfig, Prediction, RacingLine, bench,
};
use griprace_agents::raceline::Raceline;
use griprace_agents::scenario::{self, Paths, Prepared, RunDriver};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::gripmap::{Grid, GripMap, Plateau, RefLine};
use griprace_env_core::race_loop::{Flow, Observer, StepView};
use griprace_env_core::track::io;

/// Collects the wall-clock time of each planning cycle of one car's planner agent.
struct CycleTimes {
    car: usize,
    seen: u64,
    seconds: Vec<f64>,
}

impl Observer<RunDriver> for CycleTimes {
    fn on_step(&mut self, step: &StepView<'_, RunDriver>) -> griprace_env_core::Result<Flow> {
        let agent = step.drivers[self.car]
            .as_any()
            .and_then(|a| a.downcast_ref::<PlannerAgent>());
        if let Some(a) = agent
            && a.cycles() > self.seen
        {
            self.seen = a.cycles();
            self.seconds.extend(a.last_cycle_seconds());
        }
        Ok(Flow::Continue)
    }
}

/// Mean and standard deviation.
fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt())
}

/// The closed-loop protocol (see the crate docs above): `oval-pack`'s runs "uniform" and
/// "gripmap", the ego's planner at `v × n × 2` candidates of `points` points.
fn closed_loop(v_samples: usize, n_samples: usize, points: usize) {
    let mut sc = scenario::builtin("oval-pack").unwrap();
    let ego = sc.cars.iter().position(|c| c.name == "ego").unwrap();
    sc.cars[ego].planner.v_samples = v_samples;
    sc.cars[ego].planner.n_samples = n_samples;
    sc.cars[ego].planner.num_samples = points;
    let candidates = sc.cars[ego].planner.candidates();
    let duration = sc.duration;
    let paths = Paths {
        base: None,
        data: None,
    };
    let p = Prepared::new(sc, &paths, None).unwrap();
    // The two variants alternate, three times each, so that the VM's speed swings fall on both.
    let runs = ["uniform", "gripmap"];
    let mut ms: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut ratios = Vec::new();
    for _ in 0..3 {
        let mut means = [0.0; 2];
        for (k, run) in runs.iter().enumerate() {
            let mut times = CycleTimes {
                car: ego,
                seen: 0,
                seconds: Vec::new(),
            };
            let observers: &mut [&mut dyn Observer<RunDriver>] = &mut [&mut times];
            p.run_with(run, Default::default(), observers, &mut |_| {})
                .unwrap();
            let x: Vec<f64> = times.seconds.iter().map(|t| t * 1e3).collect();
            means[k] = mean_std(&x).0;
            ms[k].extend(x);
        }
        ratios.push(means[1] / means[0]);
    }
    let (u, g) = (mean_std(&ms[0]), mean_std(&ms[1]));
    println!(
        "closed loop, {candidates} × {points}, {duration} s simulated × 3 alternations: one global \
         model (θ ≡ 1) {:.3} ± {:.3} ms over {} cycles, GripMap belief {:.3} ± {:.3} ms over {} \
         cycles; GripMap / global {:.4} ({:+.2} %, {:+.0} µs per cycle; per alternation {}; \
         paper +0.77 %). The two runs drive different trajectories: this includes the \
         situations' difference.",
        u.0,
        u.1,
        ms[0].len(),
        g.0,
        g.1,
        ms[1].len(),
        g.0 / u.0,
        100.0 * (g.0 / u.0 - 1.0),
        1e3 * (g.0 - u.0),
        ratios
            .iter()
            .map(|r| format!("{r:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

fn main() {
    closed_loop(40, 15, 30);
    // The paper's 1000 candidates × 40 points (20 end speeds × 25 offsets × 2 sets).
    closed_loop(20, 25, 40);
    let Some(dir) = common::data_dir() else {
        return;
    };
    let track = io::load(&dir.join("tum3d/lvms_3d_rl_as_ref_smoothed.csv"), None).unwrap();
    let line =
        Raceline::load_csv(&dir.join("tum3d/lvms_3d_rl_as_ref_dallaraAV21_gg_0.1.csv")).unwrap();
    let tables = GgTables::load_dir(&dir.join("gg/dallaraAV21")).unwrap();
    let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
    let rl = RacingLine::new(&track, &line).unwrap();
    let cfg = PlannerConfig::default();
    let mut p = Planner::new(&track, rl, gg, 1.93, 4.88, cfg.clone()).unwrap();
    // The paper's Las Vegas belief: full grip on the line, −35 % at the outside.
    let grid = Grid::for_track(&track, (track.length() / 2.0) as usize, 40, None).unwrap();
    let plateau = Plateau {
        peak: 1.0,
        floor: 0.65,
        half_width: 3.0,
        falloff: 4.0,
    };
    let map = GripMap::plateau(grid, &RefLine::constant(0.0), &plateau).unwrap();
    let ego =
        EgoState::from_velocity_frame(&track, 1109.317658, 0.102435, 90.0, 0.000306, 0.0, 2.183784);
    let opp = [Opponent {
        prediction: Prediction::ConstantSpeed {
            s: 1250.0,
            n: 0.0,
            v: 70.0,
        },
        length: 4.88,
        width: 1.93,
    }];
    let (nc, np) = (cfg.candidates(), cfg.num_samples);
    let timed = |p: &mut Planner, m: &GripMap| {
        bench::time_cycles(p, m, &ego, &opp, 41, 10, nc, np).unwrap()
    };
    let b = timed(&mut p, &map);
    let (a, b0) = (b.cycle_ms_with_gripmap, b.cycle_ms_without_gripmap);
    println!(
        "planner cycle ({} candidates × {} points, 1 opponent, one core): with GripMap {a:.3} ms, \
         without {b0:.3} ms, overhead {:+.2} % (median of paired rounds; paper 0.77 %); vs the \
         reference Python planner's ≈ 117 ms: {:.0}× faster",
        cfg.candidates(),
        cfg.num_samples,
        100.0 * (b.overhead_ratio - 1.0),
        117.0 / a
    );
    println!("stats of the last cycle: {:?}", p.stats());
    // The same map's grid holding θ ≡ 1: the look-up mechanics alone (the same samples reach
    // the exact test as without the map); the rest of the overhead is the belief's lower θ
    // putting more samples near the limits.
    let flat = GripMap::uniform(*map.grid(), 1.0).unwrap();
    let m = timed(&mut p, &flat);
    println!(
        "look-up mechanics (a θ ≡ 1 map on the same grid vs θ ≡ 1 without a map): {:.3} ms vs \
         {:.3} ms, {:+.2} %",
        m.cycle_ms_with_gripmap,
        m.cycle_ms_without_gripmap,
        100.0 * (m.overhead_ratio - 1.0)
    );

    // The price of the soft grip cost: the default planner against the reference's hard
    // friction filter (its early exit skips the rest of a failing candidate), the same state
    // and map, alternated round by round.
    let hard_cfg = PlannerConfig {
        friction_filter: true,
        ..cfg.clone()
    };
    let mut hard = Planner::new(
        &track,
        RacingLine::new(&track, &line).unwrap(),
        GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap(),
        1.93,
        4.88,
        hard_cfg,
    )
    .unwrap();
    let per = |q: &mut Planner| {
        let t0 = Instant::now();
        for _ in 0..10 {
            black_box(q.plan(&ego, &opp, GripSource::Map(&map)).unwrap());
        }
        t0.elapsed().as_secs_f64() * 1e2
    };
    let (mut soft_ms, mut hard_ms, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..21 {
        let (x, y) = (per(&mut p), per(&mut hard));
        soft_ms.push(x);
        hard_ms.push(y);
        ratios.push(x / y);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "soft grip cost (default) vs the reference's hard friction filter, 1200 × 30 with the \
         GripMap: {:.3} ms vs {:.3} ms, soft / hard {:.3} (median of 21 paired rounds)",
        median(&mut soft_ms),
        median(&mut hard_ms),
        median(&mut ratios)
    );

    // The paired figure's spread, at ours and at the paper's 1000 × 40 (20 end speeds × 25
    // offsets × 2 sets): three more runs of the same paired measurement each.
    for (v_samples, n_samples, num_samples) in [(40, 15, 30), (20, 25, 40)] {
        let c = PlannerConfig {
            v_samples,
            n_samples,
            num_samples,
            ..cfg.clone()
        };
        let rl = RacingLine::new(&track, &line).unwrap();
        let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
        let mut q = Planner::new(&track, rl, gg, 1.93, 4.88, c.clone()).unwrap();
        let runs: Vec<bench::PlannerBench> = (0..3)
            .map(|_| {
                bench::time_cycles(
                    &mut q,
                    &map,
                    &ego,
                    &opp,
                    41,
                    10,
                    c.candidates(),
                    num_samples,
                )
                .unwrap()
            })
            .collect();
        let show = |f: &dyn Fn(&bench::PlannerBench) -> String| {
            runs.iter().map(f).collect::<Vec<_>>().join(", ")
        };
        println!(
            "paired, {} × {num_samples}, 3 runs: with GripMap {} ms, without {} ms, overhead {} \
             ({} µs per cycle)",
            c.candidates(),
            show(&|b| format!("{:.3}", b.cycle_ms_with_gripmap)),
            show(&|b| format!("{:.3}", b.cycle_ms_without_gripmap)),
            show(&|b| format!("{:+.2} %", 100.0 * (b.overhead_ratio - 1.0))),
            show(&|b| format!(
                "{:+.0}",
                1e3 * (b.cycle_ms_with_gripmap - b.cycle_ms_without_gripmap)
            )),
        );
    }

    // The rayon-parallel mode on a larger sampling (80 end speeds × 30 offsets × 2 sets).
    let big = PlannerConfig {
        v_samples: 80,
        n_samples: 30,
        ..cfg.clone()
    };
    let threads = rayon::current_num_threads();
    let mut ms = [0.0; 2];
    for (k, parallel) in [false, true].into_iter().enumerate() {
        let c = PlannerConfig {
            parallel,
            ..big.clone()
        };
        let rl = RacingLine::new(&track, &line).unwrap();
        let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
        let mut q = Planner::new(&track, rl, gg, 1.93, 4.88, c).unwrap();
        let mut v = Vec::new();
        for _ in 0..5 {
            let t0 = Instant::now();
            for _ in 0..20 {
                black_box(q.plan(&ego, &opp, GripSource::Map(&map)).unwrap());
            }
            v.push(t0.elapsed().as_secs_f64() * 1e3 / 20.0);
        }
        v.sort_by(f64::total_cmp);
        ms[k] = v[v.len() / 2];
    }
    println!(
        "larger sampling ({} candidates × {} points): one thread {:.3} ms, rayon ({threads} threads) {:.3} ms: {:.2}× faster",
        big.candidates(),
        big.num_samples,
        ms[0],
        ms[1],
        ms[0] / ms[1]
    );
}
