//! All integration tests of griprace-agents but the allocation count in one binary, compiled
//! and linked once instead of once per file. Each module is one former `tests/<name>.rs`; run
//! one of them with `cargo test -p griprace-agents --test suite -- scenario::`.
//! `tests/planner_alloc.rs` stays a binary of its own: it installs a counting global allocator,
//! which would count the other tests' allocations too.
//!
//! This root is not called `main.rs` on purpose: proptest's default failure persistence looks
//! for a `lib.rs` or `main.rs` above a test's source file and, finding one here, would read and
//! write `tests/proptest-regressions/<module>.txt`; without one it keeps the saved cases in
//! `<module>.proptest-regressions` beside the module's file.

#[path = "../../../env-core/tests/core/common/mod.rs"]
mod common;

mod agent;
mod benchmark;
mod control;
mod env;
mod fuzz_scenario;
mod learn;
mod planner;
mod planner_poly;
mod raceline_ocp;
mod raceline_profile;
mod scenario;
