//! Shared fixtures of the integration tests: the real test data (its folder, the data tracks
//! loaded once per run, the shipped g-g-g-v tables), constant-friction g-g-g-v look-ups
//! (`shared`, which the benchmarks include too), small worlds (`world`) and the parser fuzz
//! tests' input mutation (`fuzz`).
#![allow(dead_code)]

pub mod fuzz;
mod shared;
mod world;

use std::path::PathBuf;
use std::sync::OnceLock;

use griprace_env_core::gg::GgTables;
use griprace_env_core::track::Track;
use griprace_env_core::track::io::load;

pub use shared::*;
#[allow(unused_imports)] // the agents' tests include this module without the world fixtures
pub use world::*;

/// `$GRIPRACE_DATA`, else `<repo>/../shared/data`. `None` (with a message on stderr) when the
/// data is missing locally; a panic when it is missing and `CI` is set: CI must not skip.
pub fn data_dir() -> Option<PathBuf> {
    let dir = data_root();
    if dir.join("tum3d").is_dir() {
        return Some(dir);
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "test data not found at {} (set GRIPRACE_DATA); CI must not skip data tests",
            dir.display()
        );
    }
    eprintln!("SKIPPED: test data not found at {}", dir.display());
    None
}

/// The folder of the shipped AV21 g-g-g-v tables (see [`data_dir`]).
pub fn shipped_gg_dir() -> Option<PathBuf> {
    data_dir().map(|d| d.join(AV21_GG))
}

/// The shipped AV21 g-g-g-v tables (see [`data_dir`]).
pub fn shipped_tables() -> Option<GgTables> {
    shipped_gg_dir().map(|d| GgTables::load_dir(&d).expect("shipped gg tables"))
}

/// Loads `rel` under the data folder once per test run (see [`data_dir`]).
fn cached(cell: &'static OnceLock<Option<Track>>, rel: &str) -> Option<&'static Track> {
    cell.get_or_init(|| data_dir().map(|d| load(&d.join(rel), None).unwrap()))
        .as_ref()
}

/// The TUM Las Vegas centre line, `tum3d/lvms_3d_smoothed.csv`.
pub fn lvms() -> Option<&'static Track> {
    static T: OnceLock<Option<Track>> = OnceLock::new();
    cached(&T, "tum3d/lvms_3d_smoothed.csv")
}

/// The TUM Las Vegas racing line as reference line, `tum3d/lvms_3d_rl_as_ref_smoothed.csv`.
pub fn lvms_racing_line() -> Option<&'static Track> {
    static T: OnceLock<Option<Track>> = OnceLock::new();
    cached(&T, "tum3d/lvms_3d_rl_as_ref_smoothed.csv")
}

/// The TUM Las Vegas bounds, `tum3d/lvms_bounds_3d.csv`.
pub fn lvms_bounds() -> Option<&'static Track> {
    static T: OnceLock<Option<Track>> = OnceLock::new();
    cached(&T, "tum3d/lvms_bounds_3d.csv")
}

/// Yas Marina of the racetrack database, `racetrack_database/YasMarina.csv`.
pub fn yas() -> Option<&'static Track> {
    static T: OnceLock<Option<Track>> = OnceLock::new();
    cached(&T, "racetrack_database/YasMarina.csv")
}
