//! Online grip learning from Python (`griprace_agents::learn`): the learning session of a
//! scenario run (`ScenarioCore.learn`), a [`GripLearner`] that hands the car's samples to a
//! Python estimator object, and the dataset schema (`feature_columns`).
//!
//! Translation only: the session, the baseline estimator, the map errors and the feature
//! logs are the agents crate's. The Python estimator never sees the ground truth: its batches
//! are built from the samples a learner gets ([`Sample`]), the target column is never filled.

use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use griprace_agents::learn::{COLUMNS, FeatureLog, GripLearner, Sample};
use griprace_agents::scenario::{Prepared, SessionConfig, SessionResult};
use griprace_env_core::error::{Error, Result as CoreResult};
use griprace_env_core::gripmap::{Grid, GripMap};

use crate::arrays;
use crate::errors::{Progress, PyResultExt, interruptible, value_error};

/// The dataset's target column (the ground truth θ under the car).
pub const TARGET: &str = "theta_true";

/// The dataset's columns: (name, unit, meaning), in the order of the feature logs; the last,
/// `theta_true`, is the target (the ground truth, never a learner's input).
#[pyfunction]
pub fn feature_columns() -> Vec<(&'static str, &'static str, &'static str)> {
    COLUMNS.to_vec()
}

/// `json.loads(text)`.
fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A scenario's `[learning]` section as a dict (`None`: it has none).
pub fn learning_dict<'py>(py: Python<'py>, p: &Prepared) -> PyResult<Option<Bound<'py, PyAny>>> {
    match &p.scenario().learning {
        None => Ok(None),
        Some(def) => {
            let text = serde_json::to_string(def).map_err(|e| value_error(e.to_string()))?;
            Ok(Some(json_loads(py, &text)?))
        }
    }
}

/// `grid` as a dict (s_max, s_dim, n_dim, w_max, ds, dn).
fn grid_dict<'py>(py: Python<'py>, g: &Grid) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("s_max", g.s_max)?;
    d.set_item("s_dim", g.s_dim)?;
    d.set_item("n_dim", g.n_dim)?;
    d.set_item("w_max", g.w_max)?;
    d.set_item("ds", g.ds())?;
    d.set_item("dn", g.dn())?;
    Ok(d)
}

/// Row-major θ of `grid`'s cells as an array (s_dim, 2·n_dim).
fn cells<'py>(py: Python<'py>, g: &Grid, v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    Ok(arrays::array(py, &[g.s_dim, g.n_lat()], v)?.into_any())
}

/// A learner backed by a Python object with `update(batch) -> θ` (and optionally
/// `reset(prior, grid)`): samples are buffered in Rust and handed over at each publish.
struct PyLearner {
    obj: Py<PyAny>,
    name: String,
    prior: GripMap,
    car: usize,
    /// Rows since the last publish; the target column stays NaN and is never handed over.
    log: FeatureLog,
    episode: u32,
    started: bool,
    /// The Python error that aborted the session (raised again when it returns).
    failed: Option<PyErr>,
}

impl PyLearner {
    fn new(py: Python<'_>, obj: Py<PyAny>, prior: GripMap, car: usize) -> PyLearner {
        let class = obj
            .bind(py)
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "estimator".to_string());
        PyLearner {
            obj,
            name: format!("python:{class}"),
            prior,
            car,
            log: FeatureLog::new(),
            episode: 0,
            started: false,
            failed: None,
        }
    }

    /// Stores `e` to be raised when the session returns; the session gets a core error.
    fn fail(&mut self, e: PyErr) -> Error {
        let msg = format!("estimator {:?}: {e}", self.name);
        self.failed = Some(e);
        Error::invalid(msg)
    }

    /// The rows since the last call as a dict name → float64 array (every column but the
    /// target), emptying the buffer.
    fn batch<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let log = std::mem::replace(&mut self.log, FeatureLog::new());
        let d = PyDict::new(py);
        for ((name, _, _), col) in COLUMNS.iter().zip(log.columns) {
            if *name != TARGET {
                d.set_item(*name, PyArray1::from_vec(py, col))?;
            }
        }
        Ok(d)
    }

    /// The first publish: `reset(prior, grid)` if the object has it; its θ if it returns one
    /// (checked like `update`'s), else the prior.
    fn reset(&mut self, py: Python<'_>) -> PyResult<GripMap> {
        let obj = self.obj.bind(py);
        if obj.hasattr("reset")? {
            let g = *self.prior.grid();
            let prior = cells(py, &g, self.prior.channel(0)[..g.n_cells()].to_vec())?;
            let out = obj.call_method1("reset", (prior, grid_dict(py, &g)?))?;
            if !out.is_none() {
                return self.checked(&out, "reset(prior, grid)");
            }
        }
        Ok(self.prior.clone())
    }

    /// `update(batch)` and its θ checked.
    fn update(&mut self, py: Python<'_>) -> PyResult<GripMap> {
        let batch = self.batch(py)?;
        let out = self.obj.bind(py).call_method1("update", (batch,))?;
        self.checked(&out, "update(batch)")
    }

    /// θ returned by the estimator's `method` as a map: shape (s_dim, 2·n_dim), finite, in
    /// (0, 3].
    fn checked(&self, out: &Bound<'_, PyAny>, method: &str) -> PyResult<GripMap> {
        let g = *self.prior.grid();
        let want = format!(
            "estimator.{method} must return θ as a float array of shape (s_dim, 2*n_dim) = ({}, {})",
            g.s_dim,
            g.n_lat()
        );
        let a = arrays::as_f64_array(out).map_err(|e| value_error(format!("{want}: {e}")))?;
        if a.shape() != [g.s_dim, g.n_lat()] {
            return Err(value_error(format!("{want}, got shape {:?}", a.shape())));
        }
        let ro = a.readonly();
        let view = ro.as_array();
        let theta: Vec<f64> = view.iter().copied().collect();
        if let Some(k) = theta
            .iter()
            .position(|v| !(v.is_finite() && *v > 0.0 && *v <= 3.0))
        {
            return Err(value_error(format!(
                "{want} with every θ finite and in (0, 3], got θ[{}, {}] = {}",
                k / g.n_lat(),
                k % g.n_lat(),
                theta[k]
            )));
        }
        let mut m = GripMap::from_array(g, vec!["theta".into()], theta).py()?;
        m.set_track_name(self.prior.track_name());
        Ok(m)
    }
}

impl GripLearner for PyLearner {
    fn name(&self) -> &str {
        &self.name
    }

    fn observe(&mut self, x: &Sample) -> CoreResult<()> {
        self.log.push(x, self.episode, self.car, f64::NAN);
        Ok(())
    }

    fn end_visit(&mut self) -> CoreResult<()> {
        // The session calls it after a spin, before the reset that starts the next episode.
        self.episode += 1;
        Ok(())
    }

    fn publish(&mut self) -> CoreResult<GripMap> {
        if self.failed.is_some() {
            return Err(Error::invalid(format!(
                "estimator {:?} failed before",
                self.name
            )));
        }
        if !self.started {
            self.started = true;
            return match Python::attach(|py| self.reset(py)) {
                Ok(m) => Ok(m),
                Err(e) => Err(self.fail(e)),
            };
        }
        match Python::attach(|py| self.update(py)) {
            Ok(m) => Ok(m),
            Err(e) => Err(self.fail(e)),
        }
    }
}

/// The session result as the dict `ScenarioCore.learn` returns.
fn result_dict<'py>(
    py: Python<'py>,
    p: &Prepared,
    r: SessionResult,
) -> PyResult<Bound<'py, PyDict>> {
    let text = serde_json::to_string(&r).map_err(|e| value_error(e.to_string()))?;
    let g = r
        .grid
        .ok_or_else(|| value_error("learning session returned no grid"))?;
    let n = g.n_cells();
    let d = PyDict::new(py);
    d.set_item("result", json_loads(py, &text)?)?;
    let k = r.maps.len();
    let mut flat = Vec::with_capacity(k * n);
    for m in &r.maps {
        if m.len() != n {
            return Err(value_error(format!(
                "learning session returned a map of {} cells for a grid of {n}",
                m.len()
            )));
        }
        flat.extend_from_slice(m);
    }
    d.set_item("maps", arrays::array(py, &[k, g.s_dim, g.n_lat()], flat)?)?;
    let laps: Vec<i64> = r.map_laps.iter().map(|&l| l as i64).collect();
    d.set_item("map_laps", PyArray1::from_vec(py, laps))?;
    if r.visited.len() != n {
        return Err(value_error(format!(
            "learning session returned {} visited flags for a grid of {n}",
            r.visited.len()
        )));
    }
    d.set_item(
        "visited",
        PyArray1::from_vec(py, r.visited).reshape([g.s_dim, g.n_lat()])?,
    )?;
    let truth = p.truth();
    let mut tv = Vec::with_capacity(n);
    for i in 0..g.s_dim {
        for j in 0..g.n_lat() {
            let (s, nn) = g.cell_center(i, j);
            tv.push(truth.lookup(s, nn));
        }
    }
    d.set_item("truth", cells(py, &g, tv)?)?;
    d.set_item("grid", grid_dict(py, &g)?)?;
    match r.features {
        None => d.set_item("features", py.None())?,
        Some(f) => {
            let fd = PyDict::new(py);
            for ((name, _, _), col) in COLUMNS.iter().zip(f.columns) {
                fd.set_item(*name, PyArray1::from_vec(py, col))?;
            }
            d.set_item("features", fd)?;
        }
    }
    Ok(d)
}

/// The learning session of `run` (see `ScenarioCore.learn`).
pub fn learn<'py>(
    py: Python<'py>,
    p: &Arc<Prepared>,
    run: &str,
    estimator: Option<Py<PyAny>>,
    record_features: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = p.scenario();
    let def = sc.learning.clone().ok_or_else(|| {
        value_error(format!(
            "scenario {:?} has no [learning] section: learning sessions need one",
            sc.name
        ))
    })?;
    let mut learner = match estimator {
        None => None,
        Some(obj) => {
            let b = obj.bind(py);
            if !b.hasattr("update")? {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "estimator must have a method update(batch) -> theta, got a {}",
                    b.get_type().name()?
                )));
            }
            let prior = (*p.belief_of(run, None).py()?).clone();
            Some(PyLearner::new(py, obj, prior, p.ego()))
        }
    };
    let cfg = SessionConfig::from_def(&def, record_features);
    let mut prog = Progress::new(progress);
    let pp = p.clone();
    let r = interruptible(py, "ScenarioCore.learn", || {
        let mut call = |t: f64| prog.call(t);
        match learner.as_mut() {
            None => pp.learn_run(run, record_features, &mut call),
            Some(l) => pp.learn(run, l, &cfg, &mut call),
        }
    })?;
    if let Some(e) = learner.as_mut().and_then(|l| l.failed.take()) {
        return Err(e);
    }
    // A raising progress callback ended the session: its exception, not the interruption.
    prog.finish()?;
    let r = r.py()?;
    result_dict(py, p, r)
}
