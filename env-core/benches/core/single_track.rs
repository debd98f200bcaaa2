//! Dynamic single-track car: car-steps per second at a 10 ms control step on the built-in
//! "lvms_oval" under a random-field GripMap (four contact-patch look-ups per sub-step), single
//! thread and a rayon batch of 1024 cars, for the default configuration (adaptive sub-steps)
//! and the old fixed 20-sub-step configuration measured in the same run (their ratio), each
//! against a no-GripMap baseline (constant θ via `theta_override`). Also prints the
//! distribution of the adaptive sub-step counts over the measured steps.
//!
//! Run: `cargo bench -p griprace-env-core --bench core -- single_track` (or `-- single_track/none`
//! for the summary only: a criterion filter that matches none of its benchmarks).

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use griprace_env_core::gripmap::{Grid, GripMap, RandomField};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::vehicle::single_track::{
    SingleTrackCar, SingleTrackCommand, SingleTrackConfig, SingleTrackState, Substepping,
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

/// Sub-step histogram (index = count, last bin = 64 and more).
type Hist = [u64; 65];

/// Measured car-steps/s of `steps` steps of every car, serial or parallel, and the
/// sub-step histogram of the measured steps.
fn rate(track: &Track, map: &GripMap, cfg: &SingleTrackConfig, n: usize, par: bool) -> (f64, Hist) {
    let mut fleet = cars(track, cfg, n);
    let fixed = cfg.substepping == Substepping::Fixed;
    let steps = if par {
        if fixed { 100 } else { 500 }
    } else if fixed {
        (200_000 / n).max(200)
    } else {
        (1_000_000 / n).max(200)
    };
    // Warm up.
    for c in fleet.iter_mut() {
        step_one(c, track, map);
    }
    let mut hist = [0u64; 65];
    let mut el = 0.0;
    // Timed in chunks; the histogram is collected between chunks (not timed).
    let chunk = 100.min(steps);
    let mut done = 0;
    while done < steps {
        let m = chunk.min(steps - done);
        let t0 = Instant::now();
        for _ in 0..m {
            if par {
                fleet.par_iter_mut().for_each(|c| step_one(c, track, map));
            } else {
                fleet.iter_mut().for_each(|c| step_one(c, track, map));
            }
        }
        el += t0.elapsed().as_secs_f64();
        for c in &fleet {
            hist[c.last_substeps().min(64)] += m as u64;
        }
        done += m;
    }
    black_box(&fleet);
    ((n * steps) as f64 / el, hist)
}

fn describe(hist: &Hist) -> String {
    let total: u64 = hist.iter().sum();
    let mean = hist
        .iter()
        .enumerate()
        .map(|(k, c)| k as f64 * *c as f64)
        .sum::<f64>()
        / total as f64;
    let bins: Vec<String> = hist
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(k, c)| format!("{k}: {:.1} %", 100.0 * *c as f64 / total as f64))
        .collect();
    format!("mean {mean:.2} [{}]", bins.join(", "))
}

/// Runs this benchmark (see the module docs).
pub fn run() {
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
    let default = SingleTrackConfig::default();
    let fixed20 = SingleTrackConfig {
        substepping: Substepping::Fixed,
        substeps: 20,
        ..Default::default()
    };
    let mut results = Vec::new();
    for (name, cfg) in [
        ("default (adaptive)", &default),
        ("fixed 20 (h = 0.5 ms)", &fixed20),
    ] {
        let base = SingleTrackConfig {
            theta_override: Some(0.95),
            ..cfg.clone()
        };
        let (one, h1) = rate(&track, &map, cfg, 1, false);
        let (one_b, _) = rate(&track, &map, &base, 1, false);
        let (par, hp) = rate(&track, &map, cfg, BATCH, true);
        let (par_b, _) = rate(&track, &map, &base, BATCH, true);
        println!(
            "{name}: single thread {one:.3e} car-steps/s (no-GripMap baseline {one_b:.3e}, ratio {:.3}); rayon batch {BATCH}: {par:.3e} car-steps/s = {:.3e} per thread (baseline {par_b:.3e}, ratio {:.3})",
            one / one_b,
            par / threads as f64,
            par / par_b
        );
        println!(
            "    sub-steps per control step, single car: {}",
            describe(&h1)
        );
        println!(
            "    sub-steps per control step, batch {BATCH}: {}",
            describe(&hp)
        );
        results.push((one, par));
    }
    let ((a1, ap), (f1, fp)) = (results[0], results[1]);
    println!(
        "speed-up default / fixed 20: single thread {:.2}×, rayon batch {BATCH} {:.2}×",
        a1 / f1,
        ap / fp
    );

    let mut c = Criterion::default()
        .configure_from_args()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let mut g = c.benchmark_group("single_track_step");
    let variants = |cfg: &SingleTrackConfig, tag: &str| {
        let base = SingleTrackConfig {
            theta_override: Some(0.95),
            ..cfg.clone()
        };
        [
            (format!("gripmap_{tag}"), cfg.clone()),
            (format!("no_gripmap_{tag}"), base),
        ]
    };
    let all: Vec<(String, SingleTrackConfig)> = variants(&default, "adaptive")
        .into_iter()
        .chain(variants(&fixed20, "sub20"))
        .collect();
    g.throughput(Throughput::Elements(1));
    for (name, cf) in &all {
        let mut fleet = cars(&track, cf, 1);
        g.bench_function(format!("single_{name}"), |b| {
            b.iter(|| step_one(&mut fleet[0], &track, &map))
        });
    }
    g.throughput(Throughput::Elements(BATCH as u64));
    for (name, cf) in &all {
        let mut fleet = cars(&track, cf, BATCH);
        g.bench_function(format!("rayon{BATCH}_{name}"), |b| {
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
