//! World → Frenet projection: the hashed global search and the warm-started search (a car
//! tracked from its last s) against the exhaustive search over every segment (the baseline), on
//! the TUM Las Vegas track and on Yas Marina.
//!
//! `cargo bench -p griprace-env-core --bench core -- track_frenet`; the ratio is printed at the end.

use crate::common;

use criterion::{Criterion, criterion_group};
use griprace_env_core::track::Track;
use griprace_env_core::track::io::load;
use std::hint::black_box;
use std::time::Instant;

/// A car's path: 2000 points 0.9 m apart (90 m/s at 10 ms), weaving ±3 m.
fn path(t: &Track) -> Vec<[f64; 3]> {
    (0..2000)
        .map(|k| {
            let s = 0.9 * k as f64;
            t.to_world(s, 3.0 * (s / 80.0).sin())
        })
        .collect()
}

fn tracks() -> Vec<(&'static str, Track)> {
    let d = common::data_dir();
    vec![
        (
            "lvms",
            load(&d.join("tum3d/lvms_3d_smoothed.csv"), None).expect("LVMS data"),
        ),
        (
            "yas_marina",
            load(&d.join("racetrack_database/YasMarina.csv"), None).expect("Yas data"),
        ),
    ]
}

fn bench(c: &mut Criterion) {
    let mut c = c.benchmark_group("track_frenet");
    for (name, t) in tracks() {
        let pts = path(&t);
        c.bench_function(format!("frenet_exhaustive_{name}"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for p in &pts {
                    acc += t.to_frenet_exhaustive(black_box(*p)).n;
                }
                acc
            })
        });
        c.bench_function(format!("frenet_global_{name}"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for p in &pts {
                    acc += t.to_frenet(black_box(*p)).n;
                }
                acc
            })
        });
        c.bench_function(format!("frenet_warm_{name}"), |b| {
            b.iter(|| {
                let mut s = 0.0;
                let mut acc = 0.0;
                for p in &pts {
                    let f = t.to_frenet_near(black_box(*p), s);
                    s = f.s;
                    acc += f.n;
                }
                acc
            })
        });
    }
    c.finish();
}

fn ratios() {
    println!("\nratio (measured in this run, 2000 points per pass, best of 20 passes):");
    for (name, t) in tracks() {
        let pts = path(&t);
        let time = |f: &dyn Fn() -> f64| {
            (0..20)
                .map(|_| {
                    let t0 = Instant::now();
                    black_box(f());
                    t0.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
                / pts.len() as f64
        };
        let exhaustive = time(&|| pts.iter().map(|p| t.to_frenet_exhaustive(*p).n).sum());
        let global = time(&|| pts.iter().map(|p| t.to_frenet(*p).n).sum());
        let warm = time(&|| {
            let mut s = 0.0;
            pts.iter()
                .map(|p| {
                    let f = t.to_frenet_near(*p, s);
                    s = f.s;
                    f.n
                })
                .sum()
        });
        println!(
            "  {name:<11} ({} nodes): exhaustive {:8.1} ns/pt | hashed global {:6.1} ns/pt ({:5.1}x) | warm-started {:6.1} ns/pt ({:5.1}x)",
            t.nodes().len(),
            exhaustive * 1e9,
            global * 1e9,
            exhaustive / global,
            warm * 1e9,
            exhaustive / warm
        );
    }
}

criterion_group!(benches, bench);

/// Runs this benchmark (see the module docs).
pub fn run() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    ratios();
}
