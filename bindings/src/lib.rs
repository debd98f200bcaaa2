//! The Python module `griprace._core`: thin PyO3 wrappers around `griprace_env_core`.
//!
//! Translation only: argument conversion, broadcasting of numpy inputs, error mapping and
//! releasing the GIL around batch work. All logic lives in the core crate.
use pyo3::prelude::*;

mod arrays;
mod driver;
mod env;
mod errors;
mod gg;
mod gripmap;
mod learn;
mod planner;
mod raceline;
mod render;
mod scenario;
mod suite;
mod track;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // NumPy's C API is looked up now, once: looked up later, right after a Ctrl-C, the
    // import would fail and numpy's crate would panic.
    let _ = numpy::PyArray1::<f64>::zeros(m.py(), 1, false);
    m.add_class::<track::PyTrack>()?;
    m.add_class::<gripmap::PyGripMap>()?;
    m.add_class::<env::PyRaceEnv>()?;
    m.add_class::<env::PyRaceEnvBatch>()?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<suite::PySuite>()?;
    m.add_function(wrap_pyfunction!(suite::suite_aggregate, m)?)?;
    m.add_function(wrap_pyfunction!(suite::suite_compare, m)?)?;
    m.add_function(wrap_pyfunction!(suite::builtin_suites, m)?)?;
    m.add_function(wrap_pyfunction!(suite::builtin_drivers, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(env::task_table, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::scenario_info, m)?)?;
    m.add_function(wrap_pyfunction!(track::builtin_tracks, m)?)?;
    m.add_function(wrap_pyfunction!(gripmap::render_png, m)?)?;
    m.add_function(wrap_pyfunction!(gg::load_gg, m)?)?;
    m.add_function(wrap_pyfunction!(gg::generate_gg, m)?)?;
    m.add_function(wrap_pyfunction!(raceline::optimize_raceline, m)?)?;
    m.add_function(wrap_pyfunction!(planner::bench_planner, m)?)?;
    m.add_function(wrap_pyfunction!(learn::feature_columns, m)?)?;
    m.add_function(wrap_pyfunction!(errors::interrupt, m)?)?;
    m.add(
        "FEATURE_SCHEMA_VERSION",
        griprace_agents::learn::SCHEMA_VERSION,
    )?;
    m.add("THETA_MIN", griprace_env_core::gripmap::THETA_MIN)?;
    m.add("THETA_MAX", griprace_env_core::gripmap::THETA_MAX)?;
    Ok(())
}
