//! The 2D lidar: a 1080-beam, 270°, 100 m scan (the defaults, after f1tenth_gym) with the
//! indexed, interval-per-segment scan against the exhaustive one (every beam against every edge
//! segment and car side: the baseline, same arithmetic per pair) and against the same scan on
//! the edges through every node (unsimplified), on the built-in oval and the built-in road
//! course, with 0 and 3 cars around.
//!
//! 200 poses spread over the lap, weaving across the road and yawing ±0.2 rad about the
//! heading; the 3 cars 12 m and 35 m ahead and 9 m behind.
//! Run: `cargo bench -p griprace-env-core --bench core -- lidar`; the same-run pass at the end
//! prints µs per scan and the ratios.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use griprace_env_core::lidar::{EDGE_TOLERANCE, Lidar, LidarConfig, Obstacle};
use griprace_env_core::track::{Track, builtin};

/// The goal for one 1080-beam scan on the road course with cars around [µs].
const GOAL_US: f64 = 5.0;
const POSES: usize = 200;

/// A scan's inputs.
struct Pose {
    x: f64,
    y: f64,
    yaw: f64,
    cars: Vec<Obstacle>,
}

fn car_at(t: &Track, s: f64, n: f64) -> Obstacle {
    let p = t.to_world(s, n);
    Obstacle {
        x: p[0],
        y: p[1],
        yaw: t.sample(s).theta,
        length: 4.9,
        width: 1.93,
    }
}

fn poses(t: &Track, cars: bool) -> Vec<Pose> {
    (0..POSES)
        .map(|k| {
            let s = (k as f64 + 0.5) * t.length() / POSES as f64;
            let w = t.w_left(s).min(-t.w_right(s));
            let n = 0.4 * w * (1.3 * k as f64).sin();
            let p = t.to_world(s, n);
            let cars = if cars {
                vec![
                    car_at(t, s + 12.0, 2.0),
                    car_at(t, s + 35.0, -3.0),
                    car_at(t, s - 9.0, 1.0),
                ]
            } else {
                Vec::new()
            };
            Pose {
                x: p[0],
                y: p[1],
                yaw: t.sample(s).theta + 0.2 * (0.7 * k as f64).sin(),
                cars,
            }
        })
        .collect()
}

fn scan_all(l: &Lidar, poses: &[Pose], out: &mut [f32]) {
    for p in poses {
        l.scan(black_box(p.x), p.y, p.yaw, &p.cars, out)
            .expect("valid scan");
        black_box(&*out);
    }
}

fn reference_all(l: &Lidar, poses: &[Pose], out: &mut [f32]) {
    for p in poses {
        l.scan_reference(black_box(p.x), p.y, p.yaw, &p.cars, out)
            .expect("valid scan");
        black_box(&*out);
    }
}

/// Median microseconds per scan over `reps` timed passes over `poses`.
fn us_per_scan(reps: usize, poses: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e6 / poses as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

/// Runs this benchmark (see the module docs).
pub fn run() {
    let cfg = LidarConfig::default();
    // (track name, lidar index, cars around, poses)
    let mut lidars = Vec::new();
    let mut cases = Vec::new();
    for name in ["lvms_oval", "road_course"] {
        let track = builtin::get(name).expect("built-in track");
        let t0 = Instant::now();
        let lidar = Lidar::new(&track, cfg).expect("lidar");
        let built = t0.elapsed().as_secs_f64() * 1e3;
        let exact = Lidar::with_edge_tolerance(&track, cfg, 0.0).expect("lidar");
        let kept: usize = lidar.edges().iter().map(|e| e.len() - 1).sum();
        println!(
            "{name}: {:.0} m, {} edge segments through the nodes, {kept} simplified \
             (within {EDGE_TOLERANCE} m), grid cells of {:.1} m, built in {built:.1} ms",
            track.length(),
            2 * track.n_segments(),
            lidar.cell_size(),
        );
        for cars in [false, true] {
            let n_cars = if cars { 3 } else { 0 };
            cases.push((name, lidars.len(), n_cars, poses(&track, cars)));
        }
        lidars.push((lidar, exact));
    }

    let mut c = Criterion::default()
        .configure_from_args()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2));
    let mut out = vec![0.0f32; cfg.beams];
    {
        let mut group = c.benchmark_group("lidar");
        for (name, i, cars, poses) in &cases {
            let l = &lidars[*i].0;
            group.bench_function(format!("scan_{name}_{cars}cars_{POSES}poses"), |b| {
                b.iter(|| scan_all(l, poses, &mut out))
            });
        }
        group.finish();
    }
    c.final_summary();

    // Same-run comparison pass (medians of timed repetitions).
    println!(
        "\nsame-run pass ({} beams, fov {:.0}°, range {} m; µs per scan, median):",
        cfg.beams,
        cfg.fov.to_degrees(),
        cfg.range
    );
    let mut goal = f64::NAN;
    let mut want = vec![0.0f32; cfg.beams];
    for (name, i, cars, poses) in &cases {
        let (l, e) = (&lidars[*i].0, &lidars[*i].1);
        let fast = us_per_scan(31, poses.len(), || scan_all(l, poses, &mut out));
        let every = us_per_scan(31, poses.len(), || scan_all(e, poses, &mut out));
        let few = &poses[..10];
        let brute = us_per_scan(3, few.len(), || reference_all(l, few, &mut out));
        let mut same = true;
        for p in poses.iter().step_by(10) {
            l.scan(p.x, p.y, p.yaw, &p.cars, &mut out).unwrap();
            l.scan_reference(p.x, p.y, p.yaw, &p.cars, &mut want)
                .unwrap();
            same &= out
                .iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        }
        println!(
            "  {name:<11} {cars} cars: fast {fast:7.2} µs, brute force {brute:9.1} µs, ratio {:7.0}×, bit-identical: {}; \
             edges through every node {every:6.2} µs (simplified {:.2}× faster)",
            brute / fast,
            if same { "yes" } else { "NO" },
            every / fast
        );
        if *name == "road_course" && *cars == 3 {
            goal = fast;
        }
    }
    println!(
        "goal ≤ {GOAL_US} µs per 1080-beam scan (road course, 3 cars: {goal:.2} µs): {}",
        if goal <= GOAL_US { "met" } else { "not met" }
    );
}
