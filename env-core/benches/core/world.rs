//! World steps/s: 1 world × 4 cars and a rayon batch of 256 worlds × 4 cars, for point-mass and
//! single-track cars, on the built-in "lvms_oval" with a GripMap, dt = 10 ms. Prints a same-run
//! summary in car-steps/s against f1tenth_gym v1.0.0 (1161 car-steps/s with 2 cars, rk4/st,
//! measured on this machine, github.com/f1tenth/f1tenth_gym; see BENCHMARKS.md), then runs
//! criterion.
//!
//! `cargo bench -p griprace-env-core --bench core -- world`

use crate::common;

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use griprace_env_core::gg::GgLookup;
use griprace_env_core::gripmap::{Grid, GripMap};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::world::batch::WorldBatch;
use griprace_env_core::world::obs::{ObsConfig, ObsLayout};
use griprace_env_core::world::start::StartConfig;
use griprace_env_core::world::{Car, CarSpec, Command, World, WorldConfig};

/// f1tenth_gym v1.0.0, 2 agents, rk4 / st: median car-steps/s measured here (BENCHMARKS.md).
const F1TENTH_CAR_STEPS: f64 = 1161.0;
const CARS: usize = 4;
const WORLDS: usize = 256;

struct Scene {
    track: Arc<Track>,
    truth: Arc<GripMap>,
    gg: Arc<GgLookup>,
}

impl Scene {
    fn new() -> Scene {
        let track = Arc::new(builtin::get("lvms_oval").unwrap());
        let grid = Grid::for_track(&track, 5000, 40, None).unwrap();
        let truth = Arc::new(
            GripMap::from_fn(grid, |s, n| 0.85 + 0.1 * (s / 83.0).sin() * (n / 4.0).cos()).unwrap(),
        );
        Scene {
            track,
            truth,
            gg: common::gg_or_uniform(15.0, common::shared::FLAT_LIMITS),
        }
    }

    fn world(&self, single_track: bool, seed: u64) -> World {
        let spec = if single_track {
            CarSpec::single_track()
        } else {
            CarSpec::point_mass()
        };
        World::new(
            self.track.clone(),
            self.truth.clone(),
            self.gg.clone(),
            // A rolling start at 40 m/s: the cars race from the first step.
            WorldConfig {
                seed,
                start: StartConfig::rolling(),
                ..WorldConfig::default()
            },
            vec![spec; CARS],
        )
        .unwrap()
    }
}

/// A lap-following driver for either model, written into `out` (no allocation).
fn drive(w: &World, k: usize, out: &mut [Command]) {
    let track = w.track();
    for (i, c) in out.iter_mut().enumerate() {
        let car = w.car(i);
        let p = car.pose();
        let v = p.v_t.hypot(p.v_n);
        let oz = track.curvature(p.s);
        let target = 40.0 + 2.0 * i as f64;
        *c = match car {
            Car::PointMass(_) => Command::Accel {
                ax: 0.5 * (target - v) + 0.2 * ((k % 100) as f64 * 0.0628).sin(),
                ay: v * v * oz - 0.5 * p.n - 5.0 * p.heading,
            },
            Car::SingleTrack(_) => Command::Actuator {
                steer: 2.971 * oz - 0.004 * p.n - 0.08 * p.heading,
                throttle: if v < target { 0.4 } else { 0.0 },
                brake: 0.0,
            },
        };
    }
}

fn batch_drive(b: &WorldBatch, k: usize, out: &mut [Command]) {
    for (wi, chunk) in out.chunks_exact_mut(CARS).enumerate() {
        drive(b.world(wi), k, chunk);
    }
}

/// Car-steps/s of stepping `b` for about `secs` seconds (only `step` is timed).
fn measure(b: &mut WorldBatch, secs: f64) -> f64 {
    let mut cmds = vec![Command::Idle; b.len() * CARS];
    for k in 0..300 {
        batch_drive(b, k, &mut cmds);
        b.step(&cmds).unwrap();
    }
    let mut timed = Duration::ZERO;
    let mut steps = 0usize;
    let wall = Instant::now();
    while wall.elapsed().as_secs_f64() < secs {
        batch_drive(b, steps, &mut cmds);
        let t = Instant::now();
        b.step(&cmds).unwrap();
        timed += t.elapsed();
        steps += 1;
    }
    (steps * b.len() * CARS) as f64 / timed.as_secs_f64()
}

fn batch(scene: &Scene, single_track: bool, n: usize) -> WorldBatch {
    WorldBatch::new(
        (0..n as u64)
            .map(|s| scene.world(single_track, s))
            .collect(),
    )
    .unwrap()
}

/// Runs this benchmark (see the module docs).
pub fn run() {
    let scene = Scene::new();
    let threads = rayon::current_num_threads();
    println!(
        "world bench: {CARS} cars per world, dt 10 ms, lvms_oval, {threads} rayon threads; \
         baseline f1tenth_gym v1.0.0 = {F1TENTH_CAR_STEPS} car-steps/s (2 cars, measured on this kind of machine, see BENCHMARKS.md)"
    );
    println!(
        "{:<14} {:>7} {:>14} {:>16} {:>12}",
        "model", "worlds", "world-steps/s", "car-steps/s", "vs f1tenth"
    );
    for (name, st) in [("point_mass", false), ("single_track", true)] {
        for (n, transactional) in [(1, true), (WORLDS, true), (WORLDS, false)] {
            let mut b = batch(&scene, st, n);
            b.set_transactional(transactional);
            let r = measure(&mut b, 2.0);
            let label = if transactional {
                format!("{n}")
            } else {
                format!("{n} (no rollback)")
            };
            println!(
                "{:<14} {:>7} {:>14.3e} {:>16.3e} {:>11.0}×",
                name,
                label,
                r / CARS as f64,
                r,
                r / F1TENTH_CAR_STEPS
            );
        }
    }
    // Observation cost: the default layout for every car of the big batch.
    let b = batch(&scene, false, WORLDS);
    let layout = ObsLayout::new(ObsConfig::default()).unwrap();
    let mut obs = vec![0.0f32; WORLDS * CARS * layout.len()];
    let t = Instant::now();
    let reps = 200;
    for _ in 0..reps {
        b.observe(&layout, &mut obs).unwrap();
    }
    let per = t.elapsed().as_secs_f64() / (reps * WORLDS * CARS) as f64;
    println!(
        "observe: {} floats per car, {:.0} ns per car observation (batch of {WORLDS}×{CARS})",
        layout.len(),
        per * 1e9
    );

    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .configure_from_args();
    let mut g = c.benchmark_group("world");
    for (name, st) in [("point_mass", false), ("single_track", true)] {
        for n in [1, WORLDS] {
            let mut b = batch(&scene, st, n);
            let mut cmds = vec![Command::Idle; n * CARS];
            g.throughput(Throughput::Elements((n * CARS) as u64));
            let mut k = 0;
            g.bench_function(format!("{name}_{n}x{CARS}"), |bch| {
                bch.iter(|| {
                    k += 1;
                    batch_drive(&b, k, &mut cmds);
                    b.step(black_box(&cmds)).unwrap();
                })
            });
        }
    }
    g.finish();
    c.final_summary();
}
