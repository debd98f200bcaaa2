//! Shared helpers of the benchmarks: where the real data lives, and the g-g-g-v look-up. The
//! data folder and the constant-friction tables are the tests' (`tests/core/common/shared.rs`).
#![allow(dead_code)]

#[path = "../../tests/core/common/shared.rs"]
pub mod shared;

use std::path::PathBuf;
use std::sync::Arc;

use griprace_env_core::gg::{GgLookup, GgTables, Limits};

use shared::{AV21_GG, lookup, uniform_gg};

/// `$GRIPRACE_DATA`, else `<repo>/../shared/data`.
pub fn data_dir() -> PathBuf {
    shared::data_root()
}

/// The shipped AV21 look-up (margin 0), or — with a message — constant-friction tables of
/// radius `rho` and diamond `lim` when the data is missing.
pub fn gg_or_uniform(rho: f64, lim: Limits) -> Arc<GgLookup> {
    match GgTables::load_dir(&data_dir().join(AV21_GG)) {
        Ok(t) => lookup(&t),
        Err(e) => {
            eprintln!("shipped tables unavailable ({e}); using constant-friction tables");
            uniform_gg(rho, lim)
        }
    }
}
