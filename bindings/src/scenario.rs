//! `ScenarioCore`: a scenario (`griprace_agents::scenario`) loaded, prepared and run from
//! Python. Translation only: results leave as JSON text.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use std::collections::BTreeMap;

use griprace_agents::scenario::{
    self, CarDriver, Paths, Prepared, RunResult, Scenario, ScenarioKind,
};

use crate::driver::{Failure, policy};
use crate::errors::{
    Progress, PyResultExt, config_error, interruptible, interruptible_detached, value_error,
};
use crate::gripmap::PyGripMap;
use crate::learn;
use crate::track::PyTrack;

/// A prepared scenario: its track, ground truth and cars built, ready to run.
#[pyclass(name = "ScenarioCore", module = "griprace._core", frozen)]
pub struct PyScenario {
    inner: Arc<Prepared>,
    paths: Paths,
}

fn select(sc: Scenario, variant: Option<&str>) -> PyResult<Scenario> {
    match variant {
        Some(v) => sc.variant(v).py(),
        None => Ok(sc),
    }
}

fn prepare(py: Python<'_>, sc: Scenario, paths: Paths) -> PyResult<PyScenario> {
    // Interruptible: the first scenario of a process generates the AV21's g-g-g-v tables.
    let p = interruptible(py, "ScenarioCore", || Prepared::new(sc, &paths, None))?.py()?;
    Ok(PyScenario {
        inner: Arc::new(p),
        paths,
    })
}

#[pymethods]
impl PyScenario {
    /// A shipped scenario by name, or a scenario file (a path ending in `.toml`); `data_dir`:
    /// where `data:` track paths point (default `$GRIPRACE_DATA`); `variant`: one of its
    /// `[variant.NAME]` overlays (default: the file as written).
    #[staticmethod]
    #[pyo3(signature = (name_or_path, data_dir = None, variant = None))]
    fn load(
        py: Python<'_>,
        name_or_path: &str,
        data_dir: Option<PathBuf>,
        variant: Option<&str>,
    ) -> PyResult<Self> {
        let path = PathBuf::from(name_or_path);
        let (sc, base) = if name_or_path.ends_with(".toml") || path.is_file() {
            let sc = Scenario::load(&path).py()?;
            (sc, path.parent().map(|p| p.to_path_buf()))
        } else {
            (scenario::builtin(name_or_path).py()?, None)
        };
        prepare(
            py,
            select(sc, variant)?,
            Paths {
                base,
                data: data_dir,
            },
        )
    }

    /// A scenario from TOML text; `origin` names it in errors; relative track paths are read
    /// from `base_dir`.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<text>", base_dir = None, data_dir = None, variant = None))]
    fn from_toml(
        py: Python<'_>,
        text: &str,
        origin: &str,
        base_dir: Option<PathBuf>,
        data_dir: Option<PathBuf>,
        variant: Option<&str>,
    ) -> PyResult<Self> {
        let sc = Scenario::from_toml(text, origin).py()?;
        prepare(
            py,
            select(sc, variant)?,
            Paths {
                base: base_dir,
                data: data_dir,
            },
        )
    }

    /// The same scenario (its paths and selected variant) with its configuration replaced by
    /// `config_json` (the scenario as JSON, in the shape of `config_json`: e.g. with another
    /// seed or fewer laps), validated and prepared again.
    fn with_config(&self, py: Python<'_>, config_json: &str) -> PyResult<Self> {
        let mut sc: Scenario = serde_json::from_str(config_json)
            .map_err(|e| config_error(format!("scenario configuration: {e}")))?;
        sc.selected_variant = self.inner.scenario().selected_variant.clone();
        prepare(py, sc, self.paths.clone())
    }

    /// The scenario's `[learning]` section as a dict (every default filled in), or `None`.
    #[getter]
    fn learning<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        learn::learning_dict(py, &self.inner)
    }

    /// The learning session of run `run` (the scenario's `[learning]` options). `estimator`
    /// none: the scenario's own learner for the run (the baseline estimator for the runs in
    /// `learning.learn`, the run's belief fixed otherwise); else a Python object with
    /// `update(batch) -> theta` (and optionally `reset(prior, grid) -> theta | None`: the first
    /// map, default the prior). Returns a dict:
    /// `result`, `maps`, `map_laps`, `visited`, `truth`, `grid`, `features` (see the stubs).
    /// The GIL is released while it runs; `progress(t)` gets the simulated time.
    #[pyo3(signature = (run, estimator = None, record_features = false, progress = None))]
    fn learn<'py>(
        &self,
        py: Python<'py>,
        run: &str,
        estimator: Option<Py<PyAny>>,
        record_features: bool,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        learn::learn(py, &self.inner, run, estimator, record_features, progress)
    }

    /// The names of its variants.
    #[getter]
    fn variants(&self) -> Vec<String> {
        self.inner.scenario().variants.keys().cloned().collect()
    }

    /// The variant it was made from (none: the file as written).
    #[getter]
    fn variant(&self) -> Option<String> {
        self.inner.scenario().selected_variant.clone()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.scenario().name.clone()
    }

    /// What it shows.
    #[getter]
    fn description(&self) -> String {
        self.inner.scenario().description.clone()
    }

    /// The track it names (as written in the file).
    #[getter]
    fn track_spec(&self) -> String {
        self.inner.scenario().track.clone()
    }

    /// The names of its runs.
    #[getter]
    fn runs(&self) -> Vec<String> {
        self.inner
            .scenario()
            .runs
            .iter()
            .map(|r| r.name.clone())
            .collect()
    }

    /// The names of its cars.
    #[getter]
    fn cars(&self) -> Vec<String> {
        self.inner
            .scenario()
            .cars
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }

    /// The scenario (every default filled in) as JSON.
    #[getter]
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.scenario()).map_err(|e| value_error(e.to_string()))
    }

    /// The track.
    #[getter]
    fn track(&self) -> PyTrack {
        PyTrack {
            inner: Arc::new(self.inner.track().clone()),
        }
    }

    /// The belief map of `car` (default: the measured car) in run `run`.
    #[pyo3(signature = (run, car = None))]
    fn belief(&self, run: &str, car: Option<&str>) -> PyResult<PyGripMap> {
        Ok(PyGripMap {
            inner: self.inner.belief_of(run, car).py()?,
        })
    }

    /// The ground-truth GripMap.
    #[getter]
    fn truth(&self) -> PyGripMap {
        PyGripMap {
            inner: Arc::new(self.inner.truth().clone()),
        }
    }

    /// The ego's offline raceline in the run `truth_around` names (the columns and figures of
    /// `optimize_raceline`, plus `run`), the truth's reference line; `None` without it.
    #[getter]
    fn truth_line<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .truth_line()
            .map(|(run, line)| {
                let d = crate::raceline::raceline_dict(py, line)?;
                d.set_item("run", run)?;
                Ok(d)
            })
            .transpose()
    }

    /// Runs `run` (one of `runs`) and returns its result as JSON (metrics and logs). The GIL
    /// is released while it runs; `progress(t)` is called with the simulated time about once
    /// per simulated second (its exceptions are raised when the run ends). `drivers`: car name
    /// → `(driver, action_mode, period, privileged)`, the driver an object with
    /// `act(obs, info) -> action` or a callable `f(obs, info) -> action` (see
    /// `griprace.scenario`); its first exception stops the run and is raised unchanged.
    #[pyo3(signature = (run, progress = None, drivers = None))]
    fn run_json(
        &self,
        py: Python<'_>,
        run: &str,
        progress: Option<Py<PyAny>>,
        drivers: Option<Vec<DriverArg>>,
    ) -> PyResult<String> {
        let p = self.inner.clone();
        let run = run.to_string();
        let mut prog = Progress::new(progress);
        let failure = Failure::default();
        let mut cars = BTreeMap::new();
        for (name, obj, mode, period, privileged) in drivers.unwrap_or_default() {
            let (f, o) = policy(
                py,
                &name,
                obj,
                mode.as_deref(),
                period,
                privileged,
                &failure,
            )?;
            if cars.insert(name.clone(), CarDriver::Policy(f, o)).is_some() {
                return Err(config_error(format!(
                    "drivers: car {name:?} is given twice"
                )));
            }
        }
        // Detached: a run's raceline solve has a set-up without interrupt checks (see
        // `interruptible_detached`); an abandoned run stops at its next step.
        let (r, prog) = interruptible_detached(py, "ScenarioCore.run", move || {
            let r = p.run_with(&run, cars, &mut [], &mut |t| prog.call(t));
            (r, prog)
        })?;
        if let Some(e) = failure.take() {
            return Err(e);
        }
        // A raising progress callback ended the run: its exception, not the interruption.
        prog.finish()?;
        let r = r.py()?;
        serde_json::to_string(&r).map_err(|e| value_error(e.to_string()))
    }

    /// Evaluates the scenario's `[[expect]]` tables on `results_json` (a JSON list of run
    /// results, as `run_json` returns them): a list of `{run, why, holds, detail}` dicts as
    /// JSON.
    fn check_json(&self, results_json: &str) -> PyResult<String> {
        let results: Vec<RunResult> =
            serde_json::from_str(results_json).map_err(|e| value_error(format!("results: {e}")))?;
        let out = self.inner.scenario().check(&results).py()?;
        serde_json::to_string(&out).map_err(|e| value_error(e.to_string()))
    }

    /// The number of `[[expect]]` tables.
    #[getter]
    fn n_expect(&self) -> usize {
        self.inner.scenario().expect.len()
    }

    /// The scenario's kind: `"race"`, `"raceline"`, `"planner_bench"` or `"learning"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner.scenario().kind() {
            ScenarioKind::Race => "race",
            ScenarioKind::Raceline(_) => "raceline",
            ScenarioKind::PlannerBench(_) => "planner_bench",
            ScenarioKind::Learning(_) => "learning",
        }
    }
}

/// A driver as `run_json` takes it: car name, object, action mode, period, privileged.
type DriverArg = (String, Py<PyAny>, Option<String>, Option<f64>, bool);

/// What `griprace scenario list` shows of shipped scenario `name` (with `variant` applied):
/// `name`, `description`, `track` (as written), `runs`, `variants`; read from the file
/// alone, without loading its track or solving a raceline.
#[pyfunction]
#[pyo3(signature = (name, variant = None))]
pub fn scenario_info<'py>(
    py: Python<'py>,
    name: &str,
    variant: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = select(scenario::builtin(name).py()?, variant)?;
    let d = PyDict::new(py);
    d.set_item("name", &sc.name)?;
    d.set_item("description", &sc.description)?;
    d.set_item("track", &sc.track)?;
    let runs: Vec<&str> = sc.runs.iter().map(|r| r.name.as_str()).collect();
    d.set_item("runs", runs)?;
    let variants: Vec<&String> = sc.variants.keys().collect();
    d.set_item("variants", variants)?;
    Ok(d)
}

/// The names of the shipped scenarios.
#[pyfunction]
pub fn builtin_scenarios() -> Vec<&'static str> {
    scenario::builtin_names()
}
