//! Shared helpers of the benchmarks: where the real data lives, and the g-g-g-v look-up.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::Arc;

use griprace_env_core::gg::{Edge, GgLookup, GgTables, Limits};

/// `$GRIPRACE_DATA`, else `<repo>/../shared/data`.
pub fn data_dir() -> PathBuf {
    std::env::var_os("GRIPRACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"))
}

/// The shipped AV21 look-up (margin 0), or — with a message — constant-friction tables of
/// radius `rho` and diamond `lim` when the data is missing.
pub fn gg_or_uniform(rho: f64, lim: Limits) -> Arc<GgLookup> {
    let dir = data_dir().join("gg/dallaraAV21");
    let t = GgTables::load_dir(&dir).unwrap_or_else(|e| {
        eprintln!("shipped tables unavailable ({e}); using constant-friction tables");
        GgTables::uniform(rho, lim).unwrap()
    });
    Arc::new(GgLookup::new(&t, 0.0, Edge::Clamp).unwrap())
}
