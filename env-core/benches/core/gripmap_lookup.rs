//! GripMap look-up versus a Cartesian nearest-neighbour friction map (Christ et al. 2021 style,
//! kiddo k-d tree over the centres of the Cartesian cells covering the track).
//!
//! 40 000 random (s, n) points on a 2.41 km oval (the paper: 1000 candidates × 40 points).
//! Run: `cargo bench -p griprace-env-core --bench core -- gripmap_lookup`.

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use griprace_env_core::gripmap::{Grid, GripMap, RandomField, covered_cells};
use griprace_env_core::track::{Origin, Track, TrackNodes};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const POINTS: usize = 40_000;

/// A stadium oval: straights of `a` m, semicircles of radius `r` m, edges at ±`w` m, 1 m nodes.
fn oval(a: f64, r: f64, w: f64) -> Track {
    let l = 2.0 * a + 2.0 * PI * r;
    let rows = l.round() as usize + 1;
    let mut t = TrackNodes::with_rows(rows);
    for k in 0..rows {
        let s = l * k as f64 / (rows - 1) as f64;
        let (x, y, th, kappa) = if s < a {
            (-a / 2.0 + s, -r, 0.0, 0.0)
        } else if s < a + PI * r {
            let phi = (s - a) / r;
            (a / 2.0 + r * phi.sin(), -r * phi.cos(), phi, 1.0 / r)
        } else if s < 2.0 * a + PI * r {
            (a / 2.0 - (s - a - PI * r), r, PI, 0.0)
        } else {
            let phi = (s - 2.0 * a - PI * r) / r;
            (-a / 2.0 - r * phi.sin(), r * phi.cos(), PI + phi, 1.0 / r)
        };
        t.s[k] = s;
        t.x[k] = x;
        t.y[k] = y;
        t.theta[k] = th;
        t.dtheta[k] = kappa;
        t.w_left[k] = w;
        t.w_right[k] = -w;
    }
    t.omega_from_euler();
    Track::from_nodes("bench_oval", t, Origin::named("bench:oval")).expect("valid oval")
}

struct Setup {
    gm: GripMap,
    s: Vec<f64>,
    n: Vec<f64>,
    xy: Vec<[f64; 2]>,
    tree: ImmutableKdTree<f64, 2>,
    values: Vec<f64>,
    cells: usize,
    cell_size: f64,
}

fn setup() -> Setup {
    let track = oval(420.0, 250.0, 10.0);
    let l = track.length();
    // Δs ≈ 1 m, Δn = 0.5 m.
    let grid = Grid::for_track(&track, l.round() as usize, 20, None).expect("grid");
    let gm = GripMap::random_field(
        grid,
        &RandomField {
            seed: 1,
            corr_length: 30.0,
            mean: 1.0,
            std: 0.1,
            min: 0.5,
            max: 1.5,
        },
    )
    .expect("map");
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut s = Vec::with_capacity(POINTS);
    let mut n = Vec::with_capacity(POINTS);
    let mut xy = Vec::with_capacity(POINTS);
    for _ in 0..POINTS {
        let sk = rng.random_range(0.0..l);
        let nk = rng.random_range(track.w_right(sk)..track.w_left(sk));
        let p = track.to_world(sk, nk);
        s.push(sk);
        n.push(nk);
        xy.push([p[0], p[1]]);
    }
    // Cartesian friction map of equal cell area: cell centres of the covered cells.
    let cell_size = (grid.ds() * grid.dn()).sqrt();
    let (cells, _) = covered_cells(&track, cell_size);
    let centres: Vec<[f64; 2]> = cells.iter().map(|c| c.center(cell_size)).collect();
    let values: Vec<f64> = cells.iter().map(|c| gm.lookup(c.s, c.n)).collect();
    let tree = ImmutableKdTree::new_from_slice(&centres).expect("k-d tree");
    Setup {
        gm,
        s,
        n,
        xy,
        tree,
        values,
        cells: cells.len(),
        cell_size,
    }
}

fn gripmap_scalar(st: &Setup) -> f64 {
    let gm = black_box(&st.gm);
    let mut acc = 0.0;
    for (&s, &n) in st.s.iter().zip(&st.n) {
        acc += gm.lookup(black_box(s), black_box(n));
    }
    acc
}

fn gripmap_batch(st: &Setup, out: &mut [f64]) {
    black_box(&st.gm)
        .lookup_batch(black_box(&st.s), black_box(&st.n), out)
        .expect("same lengths");
    black_box(out);
}

fn kdtree(st: &Setup) -> f64 {
    let mut acc = 0.0;
    for p in &st.xy {
        let nn = st
            .tree
            .query(black_box(p))
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        acc += st.values[nn.item as usize];
    }
    acc
}

/// Median nanoseconds per point over `reps` timed passes.
fn ns_per_point(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e9 / POINTS as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

/// Runs this benchmark (see the module docs).
pub fn run() {
    let st = setup();
    let g = *st.gm.grid();
    println!(
        "GripMap: s_dim = {}, N = {}, Δs = {:.3} m, Δn = {:.3} m; k-d tree: {} Cartesian cells of {:.3} m; {POINTS} points",
        g.s_dim,
        g.n_lat(),
        g.ds(),
        g.dn(),
        st.cells,
        st.cell_size
    );
    let mut c = Criterion::default()
        .configure_from_args()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    let mut out = vec![0.0; POINTS];
    {
        let mut group = c.benchmark_group("gripmap_lookup_40k");
        group.throughput(Throughput::Elements(POINTS as u64));
        group.bench_function("gripmap_scalar", |b| b.iter(|| gripmap_scalar(&st)));
        group.bench_function("gripmap_batch", |b| b.iter(|| gripmap_batch(&st, &mut out)));
        group.bench_function("kdtree_nearest_one", |b| b.iter(|| kdtree(&st)));
        group.finish();
    }
    c.final_summary();

    // Same-run comparison pass (median of timed repetitions).
    let reps = 41;
    let scalar = ns_per_point(reps, || {
        black_box(gripmap_scalar(&st));
    });
    let batch = ns_per_point(reps, || gripmap_batch(&st, &mut out));
    let kd = ns_per_point(reps / 4 + 1, || {
        black_box(kdtree(&st));
    });
    // Both maps must agree where the cell centres coincide closely; report the agreement.
    let mut same = 0;
    for (k, p) in st.xy.iter().enumerate() {
        let nn = st
            .tree
            .query(p)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        if (st.values[nn.item as usize] - out[k]).abs() < 0.02 {
            same += 1;
        }
    }
    #[cfg(target_arch = "x86_64")]
    let simd = if std::arch::is_x86_feature_detected!("avx512f") {
        "AVX-512"
    } else if std::arch::is_x86_feature_detected!("avx2") {
        "AVX2"
    } else {
        "SSE2"
    };
    #[cfg(not(target_arch = "x86_64"))]
    let simd = "baseline";
    println!("\nsame-run pass (median ns per point, {POINTS} points; batch kernel: {simd}):");
    println!("  gripmap scalar : {scalar:8.3} ns");
    println!("  gripmap batch  : {batch:8.3} ns");
    println!("  kd-tree NN     : {kd:8.3} ns");
    println!("  ratio kd-tree / gripmap batch  = {:.1}×", kd / batch);
    println!("  ratio kd-tree / gripmap scalar = {:.1}×", kd / scalar);
    println!(
        "  values within 0.02 of each other: {:.1} % of points",
        100.0 * same as f64 / POINTS as f64
    );
}
