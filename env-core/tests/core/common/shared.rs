//! The fixtures the benchmarks share with the tests (`benches/core/common.rs` includes this file
//! with `#[path]`, so it may use only the library and the standard library): where the real
//! data lives, and constant-friction g-g-g-v look-ups.

use std::path::PathBuf;
use std::sync::Arc;

use griprace_env_core::gg::{Edge, GgLookup, GgTables, Limits};

/// The shipped Dallara AV21 g-g-g-v tables, under the data folder.
pub const AV21_GG: &str = "gg/dallaraAV21";

/// The diamond of the flat test tables: a_x ∈ [−15, 8] m/s², a_y,max = 15 m/s², p = 2.
pub const FLAT_LIMITS: Limits = Limits {
    ax_min: -15.0,
    ax_max: 8.0,
    ay_max: 15.0,
    p: 2.0,
};

/// `$GRIPRACE_DATA`, else `<repo>/../shared/data` (which may be missing).
pub fn data_root() -> PathBuf {
    std::env::var_os("GRIPRACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"))
}

/// The look-up of `tables` with margin 0 and clamped edges, as the tests and benchmarks use it.
pub fn lookup(tables: &GgTables) -> Arc<GgLookup> {
    Arc::new(GgLookup::new(tables, 0.0, Edge::Clamp).unwrap())
}

/// Constant-friction tables of polar radius `rho` [m/s²] and diamond `lim`, looked up.
pub fn uniform_gg(rho: f64, lim: Limits) -> Arc<GgLookup> {
    lookup(&GgTables::uniform(rho, lim).unwrap())
}
