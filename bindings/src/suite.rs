//! `SuiteCore`: a benchmark suite (`griprace_agents::suite`) from Python: its episodes, one
//! episode run with a built-in planner or a Python driver, and the aggregates. Translation
//! only: results leave as JSON text.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use griprace_agents::scenario::CarDriver;
use griprace_agents::suite::{
    self, BASELINES, Episode, EpisodeResult, PlannerSpec, PreparedEpisode, SoloRef, Suite,
};
use griprace_env_core::error::{ErrorKind, Result as CoreResult};
use griprace_env_core::vehicle::VehicleParams;

use crate::driver::{Failure, policy};
use crate::errors::{
    PyResultExt, config_error, interruptible, interruptible_detached, value_error,
};
use crate::gripmap::PyGripMap;
use crate::track::PyTrack;

/// A benchmark suite, loaded: its situations and episodes, ready to run.
#[pyclass(name = "SuiteCore", module = "griprace._core", frozen)]
pub struct PySuite {
    inner: Arc<Suite>,
    data: Option<PathBuf>,
    /// Solo references computed in this process, by episode.
    solo: Mutex<HashMap<(String, usize), Arc<SoloRef>>>,
}

/// The JSON of `r`.
fn to_json(r: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(r).map_err(|e| value_error(e.to_string()))
}

impl PySuite {
    fn episode(&self, situation: &str, index: usize) -> PyResult<Episode> {
        self.inner.episode(situation, index).py()
    }

    /// The solo reference of `ep` (computed once per process).
    fn solo_ref(&self, py: Python<'_>, ep: &Episode) -> PyResult<CoreResult<Arc<SoloRef>>> {
        let key = (ep.situation.clone(), ep.index);
        if let Some(s) = self.solo.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return Ok(Ok(s));
        }
        let (suite, data, e) = (self.inner.clone(), self.data.clone(), ep.clone());
        let r = interruptible_detached(py, "SuiteCore.run_episode", move || {
            suite.solo_reference(&e, data).map(Arc::new)
        })?;
        if let (Ok(s), Ok(mut m)) = (&r, self.solo.lock()) {
            m.insert(key, s.clone());
        }
        Ok(r)
    }
}

/// A core error of an episode as its failed record; an interruption is raised.
fn failed_or_raise(
    suite: &str,
    ep: &Episode,
    driver: &str,
    e: griprace_env_core::Error,
) -> PyResult<String> {
    if e.kind() == ErrorKind::Interrupted {
        return Err(crate::errors::to_py(e));
    }
    to_json(&EpisodeResult::failed(suite, ep, driver, e.to_string()))
}

#[pymethods]
impl PySuite {
    /// A shipped suite by id (`"overtake-v0"`), or a suite file (a path ending in `.toml`);
    /// `data_dir`: where `data:` track paths point (default `$GRIPRACE_DATA`). Every
    /// situation's first episode is built (no track loaded): a bad scenario name, variant,
    /// path or value raises `ValueError` naming the situation.
    #[staticmethod]
    #[pyo3(signature = (name_or_path, data_dir = None))]
    fn load(name_or_path: &str, data_dir: Option<PathBuf>) -> PyResult<Self> {
        let path = PathBuf::from(name_or_path);
        let s = if name_or_path.ends_with(".toml") || path.is_file() {
            Suite::load(&path).py()?
        } else {
            suite::builtin_suite(name_or_path).py()?
        };
        s.check().py()?;
        Ok(PySuite {
            inner: Arc::new(s),
            data: data_dir,
            solo: Mutex::new(HashMap::new()),
        })
    }

    /// The suite's id (`NAME-vVERSION`).
    #[getter]
    fn id(&self) -> String {
        self.inner.id()
    }

    /// Its version.
    #[getter]
    fn version(&self) -> u32 {
        self.inner.version
    }

    /// What it measures.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Episodes per situation by default.
    #[getter]
    fn seeds(&self) -> usize {
        self.inner.seeds
    }

    /// The suite (every default filled in) as JSON.
    #[getter]
    fn config_json(&self) -> PyResult<String> {
        to_json(&*self.inner)
    }

    /// The situations: dicts of `name`, `description`, `scenario`, `variant`, `track` (as the
    /// scenario writes it), `seeds`, `vary` (the variations' names).
    #[getter]
    fn situations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for s in &self.inner.situations {
            let d = PyDict::new(py);
            d.set_item("name", &s.name)?;
            d.set_item("description", &s.description)?;
            d.set_item("scenario", &s.scenario)?;
            d.set_item("variant", &s.variant)?;
            let track = self.inner.base_scenario(s).py()?.track;
            d.set_item("track", track)?;
            d.set_item("seeds", s.seeds.unwrap_or(self.inner.seeds))?;
            let vary: Vec<String> = s.vary.iter().map(|v| v.label()).collect();
            d.set_item("vary", vary)?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// The episodes as `(situation, index, seed)`: `seeds` per situation (none: the suite's
    /// counts) of the situations named in `situations` (none: all), in suite order.
    #[pyo3(signature = (seeds = None, situations = None))]
    fn episodes(
        &self,
        seeds: Option<usize>,
        situations: Option<Vec<String>>,
    ) -> PyResult<Vec<(String, usize, u64)>> {
        Ok(self
            .inner
            .episodes(seeds, situations.as_deref())
            .py()?
            .into_iter()
            .map(|e| (e.situation, e.index, e.seed))
            .collect())
    }

    /// The scenario of episode `index` of `situation`, as JSON (its variations drawn, the one
    /// run `"episode"` with the ego on the situation's belief).
    fn episode_scenario_json(&self, situation: &str, index: usize) -> PyResult<String> {
        let ep = self.episode(situation, index)?;
        let s = self.inner.situation(situation).py()?;
        let (sc, _) = self
            .inner
            .episode_scenario(&ep, &s.belief, &toml::Table::new())
            .py()?;
        to_json(&sc)
    }

    /// Runs episode `index` of `situation` and returns its record as JSON
    /// (`griprace_agents::suite::EpisodeResult`). The ego is driven by `driver` (a Python
    /// object with `act(obs, info)`, optionally `setup(ctx)`, `action_mode`, `period`; or a
    /// callable), named `name`; or, without one, by the built-in planner `builtin` (a baseline
    /// name, see `builtin_drivers`, or a JSON `{"name", "belief", "planner"}`). A driver's
    /// exception, a NaN or a wrong shape, a scenario that fails: a record with `ok = false`
    /// and the error. Ctrl-C raises `KeyboardInterrupt`. `traces`: keep every car's trace.
    /// `options_json`: planner options (a JSON object) over a baseline's.
    #[pyo3(signature = (situation, index, driver = None, builtin = None, name = None, traces = false, options_json = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_episode_json(
        &self,
        py: Python<'_>,
        situation: &str,
        index: usize,
        driver: Option<Py<PyAny>>,
        builtin: Option<&str>,
        name: Option<String>,
        traces: bool,
        options_json: Option<&str>,
    ) -> PyResult<String> {
        let ep = self.episode(situation, index)?;
        let id = self.inner.id();
        let spec = match (&driver, builtin) {
            (Some(_), Some(_)) => {
                return Err(config_error(
                    "give a driver or a built-in planner, not both",
                ));
            }
            (None, None) => {
                return Err(config_error(
                    "give a driver or a built-in planner (builtin=...)",
                ));
            }
            (None, Some(b)) if b.trim_start().starts_with('{') => Some(
                serde_json::from_str::<PlannerSpec>(b)
                    .map_err(|e| config_error(format!("builtin planner spec: {e}")))?,
            ),
            (None, Some(b)) => {
                Some(PlannerSpec::baseline(b.strip_prefix("builtin:").unwrap_or(b)).py()?)
            }
            (Some(_), None) => None,
        };
        let spec = match (spec, options_json) {
            (Some(mut sp), Some(o)) => {
                let extra: toml::Table = serde_json::from_str(o)
                    .map_err(|e| config_error(format!("planner options: {e}")))?;
                sp.planner.extend(extra);
                Some(sp)
            }
            (None, Some(_)) => {
                return Err(config_error(
                    "planner options apply to a built-in planner only",
                ));
            }
            (sp, None) => sp,
        };
        let dname = match (&spec, name) {
            (_, Some(n)) => n,
            (Some(s), None) => s.name.clone(),
            (None, None) => "driver".to_string(),
        };
        let solo = match self.solo_ref(py, &ep)? {
            Ok(s) => s,
            Err(e) => return failed_or_raise(&id, &ep, &dname, e),
        };
        let (suite, data, e2) = (self.inner.clone(), self.data.clone(), ep.clone());
        let sp = spec.clone();
        let prep = interruptible(py, "SuiteCore.run_episode", move || {
            suite.prepare_episode(&e2, data, sp.as_ref())
        })?;
        let prep = match prep {
            Ok(p) => Arc::new(p),
            Err(e) => return failed_or_raise(&id, &ep, &dname, e),
        };
        let failure = Failure::default();
        let car = match driver {
            None => None,
            Some(obj) => {
                let b = obj.bind(py);
                if b.getattr("privileged")
                    .ok()
                    .is_some_and(|v| v.is_truthy().unwrap_or(false))
                {
                    return to_json(&EpisodeResult::failed(
                        &id,
                        &ep,
                        &dname,
                        "a benchmarked driver never sees the ground truth (privileged = True is refused)".into(),
                    ));
                }
                if b.hasattr("setup")? {
                    let ctx = context(py, &prep)?;
                    if let Err(e) = b.call_method1("setup", (ctx,)) {
                        if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
                            return Err(e);
                        }
                        let msg = format!("setup raised {}", e);
                        return to_json(&EpisodeResult::failed(&id, &ep, &dname, msg));
                    }
                }
                let ego = prep.prepared.scenario().cars[prep.prepared.ego()]
                    .name
                    .clone();
                let mode: Option<String> =
                    b.getattr("action_mode").ok().and_then(|v| v.extract().ok());
                let period: Option<f64> = b.getattr("period").ok().and_then(|v| v.extract().ok());
                let (f, o) = match policy(
                    py,
                    &ego,
                    obj.clone_ref(py),
                    mode.as_deref(),
                    period,
                    false,
                    &failure,
                ) {
                    Ok(x) => x,
                    Err(e) => {
                        return to_json(&EpisodeResult::failed(&id, &ep, &dname, e.to_string()));
                    }
                };
                Some(CarDriver::Policy(f, o))
            }
        };
        let (p2, id2, n2) = (prep.clone(), id.clone(), dname.clone());
        let r = interruptible_detached(py, "SuiteCore.run_episode", move || {
            p2.run(&id2, &n2, car, Some(&solo), traces)
        })?;
        if let Some(e) = failure.take() {
            if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
                return Err(e);
            }
            let msg = format!("act raised {e}");
            return to_json(&EpisodeResult::failed(&id, &ep, &dname, msg));
        }
        match r {
            Ok(r) => to_json(&r),
            Err(e) => failed_or_raise(&id, &ep, &dname, e),
        }
    }
}

/// What a driver's `setup(ctx)` is shown of an episode: never the ground truth.
fn context<'py>(py: Python<'py>, prep: &PreparedEpisode) -> PyResult<Bound<'py, PyDict>> {
    let p = &prep.prepared;
    let sc = p.scenario();
    let ego = p.ego();
    let c = &sc.cars[ego];
    let run = suite::EPISODE_RUN;
    let d = PyDict::new(py);
    d.set_item("situation", &prep.episode.situation)?;
    d.set_item("index", prep.episode.index)?;
    d.set_item("seed", prep.episode.seed)?;
    let json = py.import("json")?;
    let params = PyDict::new(py);
    for (k, v) in &prep.params {
        let text = serde_json::to_string(v).map_err(|e| value_error(e.to_string()))?;
        params.set_item(k, json.call_method1("loads", (text,))?)?;
    }
    d.set_item("params", params)?;
    d.set_item("car", &c.name)?;
    d.set_item("model", c.model.name())?;
    d.set_item(
        "opponents",
        sc.cars
            .iter()
            .filter(|o| o.name != c.name)
            .map(|o| o.name.clone())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("dt", sc.dt)?;
    d.set_item("duration", sc.duration)?;
    d.set_item("period", c.period)?;
    d.set_item(
        "track",
        PyTrack {
            inner: Arc::new(p.track().clone()),
        },
    )?;
    d.set_item(
        "belief",
        PyGripMap {
            inner: p.belief_of(run, None).py()?,
        },
    )?;
    let line = p.racing_line_of(run, None).py()?;
    d.set_item("racing_line", crate::raceline::raceline_dict(py, &line)?)?;
    let vp =
        serde_json::to_string(&VehicleParams::av21()).map_err(|e| value_error(e.to_string()))?;
    d.set_item("vehicle", json.call_method1("loads", (vp,))?)?;
    Ok(d)
}

/// The aggregate of one driver's episode records (a JSON list), as JSON
/// (`griprace_agents::suite::Aggregate`): per situation and the headline score, with
/// percentile-bootstrap intervals.
#[pyfunction]
#[pyo3(signature = (results_json, resamples = 2000, level = 0.95, seed = 0))]
pub fn suite_aggregate(
    results_json: &str,
    resamples: usize,
    level: f64,
    seed: u64,
) -> PyResult<String> {
    let r: Vec<EpisodeResult> = serde_json::from_str(results_json)
        .map_err(|e| value_error(format!("episode records: {e}")))?;
    to_json(&suite::aggregate(&r, resamples, level, seed).py()?)
}

/// Driver `b` against driver `a` on their common episodes (JSON lists of records), paired,
/// `b − a`, as JSON (`griprace_agents::suite::Comparison`).
#[pyfunction]
#[pyo3(signature = (a_json, b_json, resamples = 2000, level = 0.95, seed = 0))]
pub fn suite_compare(
    a_json: &str,
    b_json: &str,
    resamples: usize,
    level: f64,
    seed: u64,
) -> PyResult<String> {
    let parse = |t: &str, w: &str| -> PyResult<Vec<EpisodeResult>> {
        serde_json::from_str(t).map_err(|e| value_error(format!("episode records {w}: {e}")))
    };
    let (a, b) = (parse(a_json, "a")?, parse(b_json, "b")?);
    to_json(&suite::compare(&a, &b, resamples, level, seed).py()?)
}

/// The ids of the shipped suites.
#[pyfunction]
pub fn builtin_suites() -> Vec<&'static str> {
    suite::builtin_suite_names()
}

/// The names of the built-in baseline drivers (`builtin:NAME`).
#[pyfunction]
pub fn builtin_drivers() -> Vec<&'static str> {
    BASELINES.to_vec()
}
