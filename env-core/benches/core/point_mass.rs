//! Point-mass car-steps/s at dt = 10 ms on the built-in "lvms_oval" with a GripMap: single
//! thread and a rayon batch of 1024 cars, each against the constant-θ (no-GripMap) baseline.
//!
//! `cargo bench -p griprace-env-core --bench core -- point_mass`

use crate::common;

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use criterion::{Criterion, Throughput};
use griprace_env_core::gg::{GgLookup, Limits};
use griprace_env_core::gripmap::{Grid, GripMap};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::vehicle::point_mass::{
    PointMassCar, PointMassCommand, PointMassConfig, PointMassState,
};
use rayon::prelude::*;

const DT: f64 = 0.01;
const CARS: usize = 1024;

fn gg() -> Arc<GgLookup> {
    let lim = Limits {
        ax_min: -20.0,
        ax_max: 5.0,
        ay_max: 20.0,
        p: 1.5,
    };
    common::gg_or_uniform(20.0, lim)
}

/// A lap-following driver: steady cornering command a_y = V²Ω_z, a small speed controller.
fn command(track: &Track, st: &PointMassState, k: usize) -> PointMassCommand {
    let oz = track.curvature(st.s);
    PointMassCommand {
        ax: 0.5 * (60.0 - st.v) + 0.2 * ((k % 100) as f64 * 0.0628).sin(),
        ay: st.v * st.v * oz - 0.5 * st.n - 5.0 * st.chi,
    }
}

fn fleet(track: &Track, gg: &Arc<GgLookup>, n: usize) -> Vec<PointMassCar> {
    let p = Arc::new(VehicleParams::av21());
    (0..n)
        .map(|i| {
            let s = track.length() * i as f64 / n as f64;
            let st = PointMassState::new(s, 0.0, 0.0, 55.0 + (i % 10) as f64);
            PointMassCar::new(p.clone(), gg.clone(), PointMassConfig::default(), st).unwrap()
        })
        .collect()
}

fn step_map(c: &mut PointMassCar, track: &Track, map: &GripMap, k: usize) {
    let cmd = command(track, c.state(), k);
    c.step(track, map, None, cmd, DT).unwrap();
}

fn step_const(c: &mut PointMassCar, track: &Track, k: usize) {
    let cmd = command(track, c.state(), k);
    c.step_with_theta(track, 0.9, 0.9, cmd, DT).unwrap();
}

/// Car-steps/s of `f` over `steps` steps.
fn rate(steps: usize, mut f: impl FnMut(usize)) -> f64 {
    f(0); // warm-up
    let t = Instant::now();
    for k in 0..steps {
        f(k);
    }
    steps as f64 / t.elapsed().as_secs_f64()
}

/// Runs this benchmark (see the module docs).
pub fn run() {
    let track = builtin::get("lvms_oval").unwrap();
    let grid = Grid::for_track(&track, 5000, 40, None).unwrap();
    let map =
        GripMap::from_fn(grid, |s, n| 0.85 + 0.1 * (s / 83.0).sin() * (n / 4.0).cos()).unwrap();
    let gg = gg();

    // Manual report: single thread, then the rayon batch.
    let mut one = fleet(&track, &gg, 1);
    let n1 = 2_000_000;
    let r_map = rate(n1, |k| step_map(&mut one[0], &track, &map, k));
    let mut one = fleet(&track, &gg, 1);
    let r_const = rate(n1, |k| step_const(&mut one[0], &track, k));
    println!(
        "single thread: {:.3e} car-steps/s with GripMap, {:.3e} with constant θ (ratio {:.3})",
        r_map,
        r_const,
        r_map / r_const
    );
    let threads = rayon::current_num_threads();
    let mut cars = fleet(&track, &gg, CARS);
    let rounds = 2000;
    let r_batch = CARS as f64
        * rate(rounds, |k| {
            cars.par_iter_mut()
                .for_each(|c| step_map(c, &track, &map, k));
        });
    let mut cars = fleet(&track, &gg, CARS);
    let r_batch_c = CARS as f64
        * rate(rounds, |k| {
            cars.par_iter_mut().for_each(|c| step_const(c, &track, k));
        });
    println!(
        "rayon batch of {CARS} cars on {threads} threads: {:.3e} car-steps/s with GripMap ({:.3e}/thread), {:.3e} with constant θ (ratio {:.3})",
        r_batch,
        r_batch / threads as f64,
        r_batch_c,
        r_batch / r_batch_c
    );

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("point_mass");
    g.throughput(Throughput::Elements(1));
    let mut one = fleet(&track, &gg, 1);
    let mut k = 0;
    g.bench_function("step_gripmap", |b| {
        b.iter(|| {
            k += 1;
            step_map(black_box(&mut one[0]), &track, &map, k)
        })
    });
    let mut one = fleet(&track, &gg, 1);
    g.bench_function("step_const_theta", |b| {
        b.iter(|| {
            k += 1;
            step_const(black_box(&mut one[0]), &track, k)
        })
    });
    g.throughput(Throughput::Elements(CARS as u64));
    let mut cars = fleet(&track, &gg, CARS);
    g.bench_function("batch1024_gripmap_rayon", |b| {
        b.iter(|| {
            k += 1;
            cars.par_iter_mut()
                .for_each(|c| step_map(c, &track, &map, k));
        })
    });
    g.finish();
    c.final_summary();
}
