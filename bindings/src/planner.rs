//! Bridge to `griprace_agents::planner`: the planner benchmark.

use std::path::PathBuf;

use griprace_agents::planner::{PlannerConfig, bench};
use griprace_agents::raceline::{self, Raceline, RacelineOptions};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::vehicle::VehicleParams;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{PyResultExt, interruptible};
use crate::track::PyTrack;

/// Times one cycle of the sampling planner (1200 candidates × 30 points, one opponent) on
/// `track` with the belief GripMap look-ups and without them, interleaved: `rounds`
/// alternations of `per_round` cycles, medians (the overhead: the median ratio of paired
/// rounds), on the calling thread. The racing line is the
/// reference CSV `raceline` (on this track's grid) or, without it, the fixed-path speed profile
/// along the centre line under the tables in `gg` (margin 0.1). Returns
/// `cycle_ms_with_gripmap`, `cycle_ms_without_gripmap`, `overhead_ratio` (with/without),
/// `candidates`, `points`, `cycles`.
#[pyfunction]
#[pyo3(signature = (track, gg, *, raceline = None, rounds = 21, per_round = 10))]
pub fn bench_planner<'py>(
    py: Python<'py>,
    track: &PyTrack,
    gg: PathBuf,
    raceline: Option<PathBuf>,
    rounds: usize,
    per_round: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let tr = track.inner.clone();
    let res = interruptible(
        py,
        "bench_planner",
        || -> griprace_env_core::Result<bench::PlannerBench> {
            let tables = GgTables::load_dir(&gg)?;
            let line = match &raceline {
                Some(p) => Raceline::load_csv(p)?,
                None => {
                    let opts = RacelineOptions::default();
                    let n0 = vec![0.0; raceline::profile::grid(&tr, opts.ds).len()];
                    let lk = GgLookup::new(&tables, opts.gg_margin, Edge::Clamp)?;
                    raceline::speed_profile(&tr, &lk, None, &VehicleParams::av21(), &n0, &opts)?
                }
            };
            let lk = GgLookup::new(&tables, 0.0, Edge::Clamp)?;
            bench::run(&tr, &line, lk, PlannerConfig::default(), rounds, per_round)
        },
    )?
    .py()?;
    let d = PyDict::new(py);
    d.set_item("cycle_ms_with_gripmap", res.cycle_ms_with_gripmap)?;
    d.set_item("cycle_ms_without_gripmap", res.cycle_ms_without_gripmap)?;
    d.set_item("overhead_ratio", res.overhead_ratio)?;
    d.set_item("candidates", res.candidates)?;
    d.set_item("points", res.points)?;
    d.set_item("cycles", res.cycles)?;
    Ok(d)
}
