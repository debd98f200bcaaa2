//! The env-core benchmarks in one binary: one build and one link instead of seven (CI builds every
//! benchmark). Each module is one benchmark with its own same-run baseline (see its docs).
//!
//! `cargo bench -p griprace-env-core --bench core` runs them all in turn; a first argument naming
//! one (`-- point_mass`), or a criterion filter that starts with its name
//! (`-- single_track_step/single`), runs that one. Criterion sees the same argument as its
//! filter, and every benchmark's criterion ids start with its name, so a name selects all of
//! its criterion benchmarks. Criterion's options follow as usual
//! (`-- point_mass --warm-up-time 1 --measurement-time 3`).

mod common;
mod gg_generate;
mod gripmap_lookup;
mod lidar;
mod point_mass;
mod single_track;
mod tire;
mod track_frenet;
mod world;

/// The benchmarks by name, in the order they run.
const BENCHES: [(&str, fn()); 8] = [
    ("gripmap_lookup", gripmap_lookup::run),
    ("track_frenet", track_frenet::run),
    ("gg_generate", gg_generate::run),
    ("point_mass", point_mass::run),
    ("single_track", single_track::run),
    ("tire", tire::run),
    ("world", world::run),
    ("lidar", lidar::run),
];

/// Criterion's options that take a value (the filter is the first free argument besides them).
const VALUE_OPTIONS: [&str; 21] = [
    "-c",
    "--color",
    "-s",
    "--save-baseline",
    "-b",
    "--baseline",
    "--baseline-lenient",
    "--load-baseline",
    "--sample-size",
    "--warm-up-time",
    "--measurement-time",
    "--nresamples",
    "--noise-threshold",
    "--confidence-level",
    "--significance-level",
    "--profile-time",
    "--output-format",
    "--plotting-backend",
    "--format",
    "--logfile",
    "--test-threads",
];

/// The first free argument: the benchmark filter.
fn filter(args: &[String]) -> Option<&str> {
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if VALUE_OPTIONS.contains(&a.as_str()) {
            it.next();
        } else if !a.starts_with('-') {
            return Some(a);
        }
    }
    None
}

/// Whether the benchmark `name` runs under `filter`.
fn selected(name: &str, filter: Option<&str>) -> bool {
    filter.is_none_or(|f| f.starts_with(name) || name.contains(f))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let f = filter(&args);
    let mut ran = 0;
    for (name, run) in BENCHES {
        if selected(name, f) {
            println!("== {name}");
            run();
            ran += 1;
        }
    }
    if ran == 0 {
        let names: Vec<&str> = BENCHES.iter().map(|b| b.0).collect();
        eprintln!(
            "no benchmark matches {f:?}; the benchmarks: {}",
            names.join(", ")
        );
        std::process::exit(2);
    }
}
