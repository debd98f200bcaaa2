//! Dynamic single-track car: car-steps per second at a 10 ms control step on the built-in
//! "lvms_oval" under a random-field GripMap (four contact-patch look-ups per derivative
//! evaluation), single thread and a rayon batch of 1024 cars, against a baseline measured in
//! the same run: constant θ without GripMap look-ups (`theta_override`).
//!
//! Run: `cargo bench -p griprace-env-core --bench single_track`.

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use griprace_env_core::gripmap::{Grid, GripMap, RandomField};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::vehicle::single_track::{
    SingleTrackCar, SingleTrackCommand, SingleTrackConfig, SingleTrackState,
};
use rayon::prelude::*;

const DT: f64 = 0.01;
const BATCH: usize = 1024;

fn cars(track: &Track, cfg: &SingleTrackConfig, count: usize) -> Vec<SingleTrackCar> {
    let params = Arc::new(VehicleParams::av21());
    (0..count)
        .map(|k| {
            let s = track.length() * k as f64 / count as f64;
            let v = 40.0 + 20.0 * (k % 7) as f64 / 6.0;
            let mut st = SingleTrackState::rolling(s, 0.0, v, params.chassis.r_e);
            st.r = v * track.sample(s).omega_z;
            SingleTrackCar::new(params.clone(), None, cfg.clone(), st).unwrap()
        })
        .collect()
}

/// A simple line-holding driver (keeps the cars on the oval at their speed).
#[inline]
fn drive(car: &SingleTrackCar, track: &Track) -> SingleTrackCommand {
    let st = car.state();
    let oz = track.sample(st.s).omega_z;
    let beta = st.vy.atan2(st.vx.max(1.0));
    SingleTrackCommand {
        steer: 2.971 * oz - 0.004 * st.n - 0.08 * (st.chi + beta),
        throttle: 0.3,
        brake: 0.0,
    }
}

fn step_one(car: &mut SingleTrackCar, track: &Track, map: &GripMap) {
    let cmd = drive(car, track);
    car.step(track, map, None, cmd, DT).unwrap();
}

/// Measured car-steps/s of `steps` steps of every car, serial or parallel.
fn rate(track: &Track, map: &GripMap, cfg: &SingleTrackConfig, n: usize, par: bool) -> f64 {
    let mut fleet = cars(track, cfg, n);
    let steps = if par { 100 } else { (200_000 / n).max(200) };
    // Warm up.
    for c in fleet.iter_mut() {
        step_one(c, track, map);
    }
    let t0 = Instant::now();
    for _ in 0..steps {
        if par {
            fleet.par_iter_mut().for_each(|c| step_one(c, track, map));
        } else {
            fleet.iter_mut().for_each(|c| step_one(c, track, map));
        }
    }
    let el = t0.elapsed().as_secs_f64();
    black_box(&fleet);
    (n * steps) as f64 / el
}

fn main() {
    let track = builtin::get("lvms_oval").unwrap();
    let grid = Grid::for_track(&track, (track.length() / 1.0) as usize, 10, None).unwrap();
    let map = GripMap::random_field(
        grid,
        &RandomField {
            seed: 1,
            corr_length: 20.0,
            mean: 0.95,
            std: 0.05,
            min: 0.7,
            max: 1.1,
        },
    )
    .unwrap();
    let threads = rayon::current_num_threads();
    println!(
        "single_track bench: track {} ({:.0} m), GripMap {}×{} cells, dt = {DT} s, {threads} rayon threads",
        track.name(),
        track.length(),
        grid.s_dim,
        grid.n_lat()
    );
    for substeps in [20usize, 10] {
        let cfg = SingleTrackConfig {
            substeps,
            ..Default::default()
        };
        let base = SingleTrackConfig {
            theta_override: Some(0.95),
            ..cfg.clone()
        };
        let h = DT / substeps as f64 * 1e3;
        let one = rate(&track, &map, &cfg, 1, false);
        let one_b = rate(&track, &map, &base, 1, false);
        let par = rate(&track, &map, &cfg, BATCH, true);
        let par_b = rate(&track, &map, &base, BATCH, true);
        println!(
            "substeps {substeps} (h = {h:.2} ms): single thread {one:.3e} car-steps/s (no-GripMap baseline {one_b:.3e}, ratio {:.3}); rayon batch {BATCH}: {par:.3e} car-steps/s = {:.3e} per thread (baseline {par_b:.3e}, ratio {:.3})",
            one / one_b,
            par / threads as f64,
            par / par_b
        );
    }

    let mut c = Criterion::default()
        .configure_from_args()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let cfg = SingleTrackConfig::default();
    let base = SingleTrackConfig {
        theta_override: Some(0.95),
        ..cfg.clone()
    };
    let mut g = c.benchmark_group("single_track_step");
    g.throughput(Throughput::Elements(1));
    for (name, cf) in [("gripmap", &cfg), ("no_gripmap", &base)] {
        let mut fleet = cars(&track, cf, 1);
        g.bench_function(format!("single_{name}_sub20"), |b| {
            b.iter(|| step_one(&mut fleet[0], &track, &map))
        });
    }
    g.throughput(Throughput::Elements(BATCH as u64));
    for (name, cf) in [("gripmap", &cfg), ("no_gripmap", &base)] {
        let mut fleet = cars(&track, cf, BATCH);
        g.bench_function(format!("rayon{BATCH}_{name}_sub20"), |b| {
            b.iter(|| {
                fleet
                    .par_iter_mut()
                    .for_each(|car| step_one(car, &track, &map))
            })
        });
    }
    g.finish();
    c.final_summary();
}
