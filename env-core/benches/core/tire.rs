//! The Pacejka tyre in a slip search: the lateral slip at which an axle's two tyres deliver a
//! demanded force, by 48 bisection steps (what the single-track tracker does three times per
//! axle and control step), with the lateral force computed alone (`TireState::force_y`)
//! against taking it from the pair (`TireState::forces`, the baseline), in one run; the two
//! searches must agree bit for bit. Release builds drop the unused half of the pair themselves
//! (ratio ≈ 1, BENCHMARKS.md); the dev profile that the tests and the editable install use
//! gains (about 1.1× here, a quarter of a learning session's CPU time in the tracker's search).
//!
//! `cargo bench -p griprace-env-core --bench core -- tire`

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::vehicle::tire::TireState;

/// Bisection for `f(σ) = goal` on `[0, max]` (f increasing there), 48 steps.
#[inline]
fn bisect(f: impl Fn(f64) -> f64, goal: f64, max: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, max);
    for _ in 0..48 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < goal {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The axle's lateral slip for each demanded force, lateral force taken from the pair.
fn search_pair(ts: &[TireState; 2], sx: f64, goals: &[f64], out: &mut [f64]) {
    for (o, &g) in out.iter_mut().zip(goals) {
        *o = bisect(|y| ts[0].forces(sx, y).fy + ts[1].forces(sx, y).fy, g, 0.1);
    }
}

/// The same search with the lateral force computed alone.
fn search_alone(ts: &[TireState; 2], sx: f64, goals: &[f64], out: &mut [f64]) {
    for (o, &g) in out.iter_mut().zip(goals) {
        *o = bisect(|y| ts[0].force_y(sx, y) + ts[1].force_y(sx, y), g, 0.1);
    }
}

/// Median seconds per call of `f` over `reps` timed calls.
fn median_s(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

/// Runs this benchmark (see the module docs).
pub fn run() {
    let p = VehicleParams::av21().tire;
    let mut ts = [p.state(3114.0, 0.9, 0.9), p.state(2900.0, 0.85, 0.85)];
    for t in &mut ts {
        t.floor = 0.6;
    }
    let sx = 0.01;
    // Demanded axle forces from 5 % to 95 % of the axle's peak at this σ_x.
    let peak = ts[0].fy_pure(0.1) + ts[1].fy_pure(0.1);
    let goals: Vec<f64> = (0..1000)
        .map(|k| peak * (0.05 + 0.9 * k as f64 / 999.0))
        .collect();
    let (mut a, mut b) = (vec![0.0; goals.len()], vec![0.0; goals.len()]);
    search_pair(&ts, sx, &goals, &mut a);
    search_alone(&ts, sx, &goals, &mut b);
    assert!(
        a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
        "the searches differ"
    );
    let n = goals.len() as f64;
    let pair = median_s(21, || search_pair(black_box(&ts), sx, &goals, &mut a)) / n;
    let alone = median_s(21, || search_alone(black_box(&ts), sx, &goals, &mut b)) / n;
    println!(
        "axle slip search (48 bisection steps, 2 tyres): lateral force alone {:.2} µs, from the pair {:.2} µs (ratio pair / alone {:.2}), results bit-identical",
        alone * 1e6,
        pair * 1e6,
        pair / alone
    );

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("tire");
    g.bench_function("slip_search_force_y_alone_1000", |bch| {
        bch.iter(|| search_alone(black_box(&ts), sx, &goals, &mut b))
    });
    g.bench_function("slip_search_from_pair_1000", |bch| {
        bch.iter(|| search_pair(black_box(&ts), sx, &goals, &mut a))
    });
    g.finish();
    c.final_summary();
}
