//! Shared helpers for the integration tests: where the real test data lives.
#![allow(dead_code)]

use std::path::PathBuf;

/// `$GRIPRACE_DATA`, else `<repo>/../shared/data`. `None` (with a message on stderr) when the
/// data is missing locally; a panic when it is missing and `CI` is set: CI must not skip.
pub fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("GRIPRACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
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
