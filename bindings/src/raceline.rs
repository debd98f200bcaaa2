//! Bridge to `griprace_agents::raceline`: the minimum-lap-time raceline and the fixed-path
//! speed profile. Results cross into Python as a dict of numpy arrays plus the solve summary.

use std::path::PathBuf;
use std::sync::Arc;

use griprace_agents::raceline::{self, Raceline, RacelineOptions};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::vehicle::VehicleParams;
use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;
use crate::errors::{PyResultExt, guard, interruptible_detached, value_error};
use crate::gripmap::PyGripMap;
use crate::track::PyTrack;

pub(crate) fn raceline_dict<'py>(py: Python<'py>, r: &Raceline) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = r.s.len();
    for (name, col) in [
        ("s", &r.s),
        ("v", &r.v),
        ("n", &r.n),
        ("chi", &r.chi),
        ("ax", &r.ax),
        ("ay", &r.ay),
        ("jx", &r.jx),
        ("jy", &r.jy),
        ("t", &r.t),
    ] {
        d.set_item(name, arrays::array(py, &[n], col.clone())?)?;
    }
    d.set_item("lap_time_s", r.lap_time)?;
    d.set_item("status", r.status.name())?;
    d.set_item("iterations", r.iterations)?;
    d.set_item("solve_time_s", r.solve_time_s)?;
    d.set_item("max_violation", r.max_violation)?;
    Ok(d)
}

/// Computes the raceline of `track` under the g-g-g-v tables in directory `gg` (the eight
/// `.npy` files; none: the embedded AV21's generated tables, as scenarios use) and the belief `gripmap` (θ ≡ 1 without). With `fixed_path` (a lateral offset,
/// scalar or one per node of the grid `s_k = k·L/N`, N = ⌈L/ds⌉) only the forward–backward speed
/// profile along that path is computed; otherwise the minimum-lap-time OCP is solved. Writes
/// the reference CSV to `out` when given. Returns the columns `s, v, n, chi, ax, ay, jx, jy, t`
/// and `lap_time_s`, `status`, `iterations`, `solve_time_s`, `max_violation`; a failed or
/// infeasible solve raises `ValueError` with the solver's status. `verbose` (0…12) prints the
/// solver's iteration log. `start` (a mapping with arrays `s` and `n`, e.g. an earlier result
/// on the same track, any node spacing) starts the OCP from that lateral path instead of the
/// band centre.
#[pyfunction]
#[pyo3(signature = (track, gg = None, gripmap = None, *, vehicle = None, ds = 2.0, gg_margin = 0.1, safety_margin = 0.5, v_max = None, fixed_path = None, start = None, max_iter = 3000, tol = 1e-6, out = None, verbose = 0))]
#[allow(clippy::too_many_arguments)]
pub fn optimize_raceline<'py>(
    py: Python<'py>,
    track: &PyTrack,
    gg: Option<PathBuf>,
    gripmap: Option<&PyGripMap>,
    vehicle: Option<PathBuf>,
    ds: f64,
    gg_margin: f64,
    safety_margin: f64,
    v_max: Option<f64>,
    fixed_path: Option<Bound<'py, PyAny>>,
    start: Option<Bound<'py, PyAny>>,
    max_iter: usize,
    tol: f64,
    out: Option<PathBuf>,
    verbose: i32,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = RacelineOptions {
        ds,
        gg_margin,
        safety_margin,
        v_max,
        max_iter,
        tol,
        print_level: verbose,
        ..RacelineOptions::default()
    };
    opts.validate().py()?;
    let params = match &vehicle {
        Some(p) => guard("optimize_raceline", || VehicleParams::load(p))?.py()?,
        None => VehicleParams::av21(),
    };
    let tables = match &gg {
        Some(dir) => Arc::new(guard("optimize_raceline", || GgTables::load_dir(dir))?.py()?),
        // The embedded tables are decoded, not generated: no worker thread needed.
        None => guard("optimize_raceline", griprace_agents::env::av21_tables)?.py()?,
    };
    let tr = track.inner.clone();
    let gm = gripmap.map(|g| g.inner.clone());
    if let Some(g) = &gm {
        g.check_track(&tr).py()?;
    }
    let path: Option<Vec<f64>> = match &fixed_path {
        None => None,
        Some(obj) => {
            let nodes = raceline::profile::grid(&tr, ds).len();
            let arr = arrays::as_f64_array(obj)?;
            let v: Vec<f64> = arr.readonly().as_array().iter().copied().collect();
            match v.len() {
                1 => Some(vec![v[0]; nodes]),
                k if k == nodes => Some(v),
                k => {
                    return Err(value_error(format!(
                        "fixed_path must be a scalar or have one value per node ({nodes} at ds = {ds}), got {k}"
                    )));
                }
            }
        }
    };
    let start: Option<(Vec<f64>, Vec<f64>)> = match start {
        None => None,
        Some(obj) => {
            if fixed_path.is_some() {
                return Err(value_error(
                    "start: give a start path for the OCP or a fixed_path, not both",
                ));
            }
            let col = |key: &str| -> PyResult<Vec<f64>> {
                let item = obj.get_item(key).map_err(|_| {
                    value_error(format!(
                        "start must be a mapping with arrays 's' and 'n' (e.g. an earlier result), it has no {key:?}"
                    ))
                })?;
                let arr = arrays::as_f64_array(&item)?;
                Ok(arr.readonly().as_array().iter().copied().collect())
            };
            Some((col("s")?, col("n")?))
        }
    };
    // The solver's set-up has no interrupt check: a detached call, so that a Ctrl-C returns
    // promptly; the CSV is written here, after it, and never by an interrupted call.
    let line = interruptible_detached(
        py,
        "optimize_raceline",
        move || -> griprace_env_core::Result<Raceline> {
            match &path {
                Some(n) => {
                    let lk = GgLookup::new(&tables, opts.gg_margin, Edge::Clamp)?;
                    raceline::speed_profile(&tr, &lk, gm.as_deref(), &params, n, &opts)
                }
                None => match &start {
                    Some((ss, sn)) => raceline::ocp::optimize_from(
                        &tr,
                        &tables,
                        gm.as_deref(),
                        &params,
                        &opts,
                        ss,
                        sn,
                    )
                    .map(|(r, _)| r),
                    None => raceline::optimize(&tr, &tables, gm.as_deref(), &params, &opts),
                },
            }
        },
    )?
    .py()?;
    if let Some(p) = &out {
        guard("optimize_raceline", || line.save_csv(p))?.py()?;
    }
    raceline_dict(py, &line)
}
