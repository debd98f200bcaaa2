//! Full-grid g-g-g-v generation: times `generate` on the shipped 20 × 20 × 250 grid (all
//! threads), compares ρ and the diamonds with the shipped AV21 tables, and measures a
//! single-threaded baseline on one V row in the same run.
//!
//! `cargo bench -p griprace-env-core --bench core -- gg_generate`
//! (`GG_N_HALF=…` overrides the rays per half diagram.)

use crate::common;

use std::path::PathBuf;
use std::time::Instant;

use griprace_env_core::gg::GgTables;
use griprace_env_core::gg::generate::{GenerateOptions, compare, compare_diamond, generate};
use griprace_env_core::vehicle::params::VehicleParams;

/// Seconds per (V, g̃) pair of the reference IPOPT generation on one core
/// (the reference's g-g-g-v generation script, measured here).
const REFERENCE_SECONDS_PER_PAIR: f64 = 41.0;

fn data_dir() -> Option<PathBuf> {
    let dir = common::data_dir();
    dir.join(common::shared::AV21_GG).is_dir().then_some(dir)
}

/// Runs this benchmark (see the module docs).
pub fn run() {
    // Ignore the harness's own arguments (`--bench`).
    let Some(dir) = data_dir() else {
        eprintln!("SKIPPED: shipped gg tables not found (set GRIPRACE_DATA)");
        return;
    };
    let reference = GgTables::load_dir(&dir.join(common::shared::AV21_GG)).expect("shipped tables");
    let params = VehicleParams::av21();
    let mut opts = GenerateOptions {
        v: reference.v().to_vec(),
        g: reference.g().to_vec(),
        n_alpha: reference.alpha().len(),
        ..GenerateOptions::default()
    };
    if let Some(n) = std::env::var("GG_N_HALF").ok().and_then(|s| s.parse().ok()) {
        opts.n_half = n;
    }
    let threads = rayon::current_num_threads();
    let ours = generate(&params, &opts).expect("generation");
    let cmp = compare(&ours, reference_rho(&reference).as_slice()).expect("same layout");
    let (iv, ig, ia) = cmp.worst_cell;
    println!(
        "gg_generate: {}×{}×{} grid, {} rays per half, {} threads: {:.2} s ({} failed rays)",
        ours.v.len(),
        ours.g.len(),
        ours.alpha.len(),
        opts.n_half,
        threads,
        ours.seconds,
        ours.failed
    );
    println!(
        "  rho vs shipped: RMS rel {:.3} %, RMS abs {:.3} m/s², max abs {:.3} m/s²",
        100.0 * cmp.rms_rel,
        cmp.rms_abs,
        cmp.max_abs
    );
    println!(
        "  worst cell (iv {iv}, ig {ig}, ia {ia}) = (V {:.2}, g̃ {:.3}, α {:+.4}): ours {:.3}, \
         shipped {:.3} ({:+.2} %)",
        ours.v[iv],
        ours.g[ig],
        ours.alpha[ia],
        cmp.worst_ours,
        cmp.worst_ref,
        100.0 * (cmp.worst_ours / cmp.worst_ref - 1.0)
    );
    // Per-V RMS, to see where the differences live.
    let (ng, na) = (ours.g.len(), ours.alpha.len());
    let refr = reference_rho(&reference);
    let mut line = String::from("  RMS rel per V row [%]:");
    for iv in 0..ours.v.len() {
        let span = iv * ng * na..(iv + 1) * ng * na;
        let s: f64 = ours.rho[span.clone()]
            .iter()
            .zip(&refr[span])
            .map(|(o, r)| ((o - r) / r).powi(2))
            .sum();
        line.push_str(&format!(" {:.2}", 100.0 * (s / (ng * na) as f64).sqrt()));
    }
    println!("{line}");
    let d = compare_diamond(&ours, &reference).expect("same grid");
    println!(
        "  diamond RMS vs shipped: ax_min {:.3} m/s², ax_max {:.3} m/s², ay_max {:.3} m/s², p {:.3}",
        d.ax_min, d.ax_max, d.ay_max, d.p
    );
    // Baseline in the same run: one V row (ng pairs) on a single thread.
    let row = GenerateOptions {
        v: vec![opts.v[opts.v.len() / 2]],
        threads: Some(1),
        ..opts.clone()
    };
    let t = Instant::now();
    let single = generate(&params, &row).expect("single-thread row");
    let per_pair = t.elapsed().as_secs_f64() / row.g.len() as f64;
    let pairs = (opts.v.len() * opts.g.len()) as f64;
    println!(
        "  baseline: {:.3} s per (V, g̃) pair single-threaded (V = {:.2}, {} failed) ⇒ \
         serial estimate {:.1} s, parallel speed-up {:.2}× on {threads} threads; \
         vs the reference IPOPT (41 s per pair, 1 core): {:.0}× faster per pair, full grid \
         {:.0}× faster",
        per_pair,
        row.v[0],
        single.failed,
        per_pair * pairs,
        per_pair * pairs / ours.seconds,
        REFERENCE_SECONDS_PER_PAIR / per_pair,
        REFERENCE_SECONDS_PER_PAIR * pairs / ours.seconds
    );
}

fn reference_rho(t: &GgTables) -> Vec<f64> {
    let (nv, ng, na) = (t.v().len(), t.g().len(), t.alpha().len());
    let mut out = Vec::with_capacity(nv * ng * na);
    for iv in 0..nv {
        for ig in 0..ng {
            for ia in 0..na {
                out.push(t.rho_at(iv, ig, ia));
            }
        }
    }
    out
}
