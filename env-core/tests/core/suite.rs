//! All integration tests of griprace-env-core in one binary, compiled and linked once instead
//! of once per file. Each module is one former `tests/<name>.rs`; run one of them with
//! `cargo test -p griprace-env-core --test suite -- world_obs::`.
//!
//! This root is not called `main.rs` on purpose: proptest's default failure persistence looks
//! for a `lib.rs` or `main.rs` above a test's source file and, finding one here, would read and
//! write `tests/proptest-regressions/<module>.txt`; without one it keeps the saved cases in
//! `<module>.proptest-regressions` beside the module's file.

mod common;

mod fuzz_parsers;
mod gg_generate;
mod gg_tables;
mod gripmap_data;
mod gripmap_props;
mod lidar;
mod point_mass;
mod procedural;
mod render_world;
mod single_track;
mod track_data;
mod track_errors;
mod track_props;
mod track_smooth;
mod world_batch;
mod world_contact;
mod world_core;
mod world_obs;
mod world_race;
