//! `RaceEnvCore` and `RaceEnvBatchCore`: the Rust side of the Gymnasium, PettingZoo and vector
//! environments (`griprace_agents::env`). Translation only: the config arrives as JSON, the
//! arrays as numpy, errors leave as Python exceptions.

use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyRuntimeError;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use griprace_agents::env::{ActionMode, EnvConfig, RaceEnv, RaceEnvBatch, StepOutcome, tasks};

/// The config name of an action mode.
fn mode_name(m: ActionMode) -> String {
    match m {
        ActionMode::Actuator => "actuator",
        ActionMode::Accel => "accel",
        ActionMode::Target => "target",
    }
    .to_string()
}
use griprace_env_core::render::world::{FrameOptions, PathOverlay, WorldRenderer};
use griprace_env_core::world::{Event, EventKind};

use crate::errors::{PyResultExt, config_error, guard, value_error};
use crate::gripmap::PyGripMap;

/// The options from JSON, a `task` resolved to its options (`griprace_agents::env::tasks`);
/// errors name the key path (e.g. `reward.spin`).
fn parse_config(json: &str) -> PyResult<EnvConfig> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| config_error(format!("env config: {e}")))?;
    let value = tasks::resolve(value).py()?;
    serde_path_to_error::deserialize::<_, EnvConfig>(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path == "." || path.is_empty() {
            config_error(format!("env config: {inner}"))
        } else {
            config_error(format!("env config key {path}: {inner}"))
        }
    })
}

fn to_json(cfg: &EnvConfig) -> PyResult<String> {
    serde_json::to_string(cfg).map_err(|e| value_error(format!("env config: {e}")))
}

/// Actions as f64 (rows × 2), shape checked.
fn actions(a: &Bound<'_, PyAny>, rows: usize) -> PyResult<Vec<f64>> {
    let arr: PyReadonlyArray2<'_, f64> = match a.extract() {
        Ok(x) => x,
        Err(_) => {
            let np = a.py().import("numpy")?;
            let f = np.call_method1("asarray", (a, "float64"))?;
            let f = if f.getattr("ndim")?.extract::<usize>()? == 1 {
                f.call_method1("reshape", (1, -1))?
            } else {
                f
            };
            f.extract()
                .map_err(|_| value_error("actions must be a 2-D float array"))?
        }
    };
    let sh = arr.shape();
    if sh != [rows, 2] {
        return Err(value_error(format!(
            "actions have shape {sh:?}, expected ({rows}, 2)"
        )));
    }
    Ok(arr.as_array().iter().copied().collect())
}

/// One action of two floats: a float64 or float32 numpy vector is read directly, anything else
/// goes through `numpy.asarray`; the shape must be `(2,)`.
fn action1(a: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    let shape_err = |sh: &[usize]| {
        let dims: Vec<String> = sh.iter().map(|d| d.to_string()).collect();
        let tuple = if dims.len() == 1 {
            format!("({},)", dims[0])
        } else {
            format!("({})", dims.join(", "))
        };
        value_error(format!("action must have shape (2,), got {tuple}"))
    };
    if let Ok(x) = a.extract::<PyReadonlyArray1<'_, f64>>() {
        return match x.as_slice() {
            Ok(&[a0, a1]) => Ok([a0, a1]),
            _ if x.shape() != [2] => Err(shape_err(x.shape())),
            _ => Ok([x.as_array()[0], x.as_array()[1]]),
        };
    }
    if let Ok(x) = a.extract::<PyReadonlyArray1<'_, f32>>() {
        if x.shape() != [2] {
            return Err(shape_err(x.shape()));
        }
        let v = x.as_array();
        return Ok([f64::from(v[0]), f64::from(v[1])]);
    }
    let np = a.py().import("numpy")?;
    let f = np.call_method1("asarray", (a, "float64"))?;
    let sh: Vec<usize> = f.getattr("shape")?.extract()?;
    if sh != [2] {
        return Err(shape_err(&sh));
    }
    let x: PyReadonlyArray1<'_, f64> = f.extract()?;
    let v = x.as_array();
    Ok([v[0], v[1]])
}

fn event_dict<'py>(py: Python<'py>, e: &Event) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "time"), e.t)?;
    d.set_item(intern!(py, "car"), e.car)?;
    d.set_item(intern!(py, "s"), e.s)?;
    d.set_item(intern!(py, "n"), e.n)?;
    let kind = match e.kind {
        EventKind::SlideStart => "slide_start",
        EventKind::SlideEnd => "slide_end",
        EventKind::Spin => "spin",
        EventKind::Collision {
            other,
            closing_speed,
        } => {
            d.set_item(intern!(py, "other"), other)?;
            d.set_item(intern!(py, "closing_speed"), closing_speed)?;
            "collision"
        }
        EventKind::OffTrack { left } => {
            d.set_item(intern!(py, "left"), left)?;
            "off_track"
        }
        EventKind::BackOnTrack => "back_on_track",
        EventKind::Lap { lap, time } => {
            d.set_item(intern!(py, "lap"), lap)?;
            d.set_item(intern!(py, "lap_time"), time)?;
            "lap"
        }
        EventKind::Sector { sector, time } => {
            d.set_item(intern!(py, "sector"), sector)?;
            d.set_item(intern!(py, "sector_time"), time)?;
            "sector"
        }
        EventKind::Finished => "finished",
    };
    d.set_item(intern!(py, "kind"), kind)?;
    Ok(d)
}

fn info_dict<'py>(py: Python<'py>, env: &RaceEnv, car: usize) -> PyResult<Bound<'py, PyDict>> {
    let w = env.world();
    if car >= w.n_cars() {
        return Err(value_error(format!(
            "car {car} does not exist (the env has {} cars)",
            w.n_cars()
        )));
    }
    let sig = w.car(car).signals();
    let race = w.race();
    let d = PyDict::new(py);
    d.set_item(intern!(py, "time"), w.time())?;
    d.set_item(intern!(py, "theta_true"), sig.theta_true)?;
    d.set_item(intern!(py, "theta_belief"), sig.theta_belief)?;
    d.set_item(intern!(py, "utilisation_true"), sig.utilisation_true)?;
    d.set_item(intern!(py, "utilisation_belief"), sig.utilisation_belief)?;
    d.set_item(intern!(py, "sliding"), sig.sliding)?;
    d.set_item(intern!(py, "spun"), w.car(car).spun())?;
    d.set_item(intern!(py, "off_track"), w.off_track(car))?;
    d.set_item(intern!(py, "speed"), sig.speed)?;
    d.set_item(intern!(py, "laps"), race.laps(car))?;
    d.set_item(intern!(py, "lap_times"), race.lap_times(car).to_vec())?;
    d.set_item(intern!(py, "progress"), race.distance(car))?;
    let pos = race.order().iter().position(|&i| i == car).unwrap_or(0) + 1;
    d.set_item(intern!(py, "position"), pos)?;
    let ev = PyList::empty(py);
    for e in env.events().iter().filter(|e| e.car == car) {
        ev.append(event_dict(py, e)?)?;
    }
    d.set_item(intern!(py, "events"), ev)?;
    let t = env.reward_terms(car);
    let r = PyDict::new(py);
    r.set_item(intern!(py, "progress"), t.progress)?;
    r.set_item(intern!(py, "grip_overuse"), t.grip_overuse)?;
    r.set_item(intern!(py, "off_track"), t.off_track)?;
    r.set_item(intern!(py, "contact"), t.contact)?;
    r.set_item(intern!(py, "spin"), t.spin)?;
    d.set_item(intern!(py, "reward_terms"), r)?;
    Ok(d)
}

/// What `step1` returns to Python: the Gymnasium tuple (obs, reward, terminated, truncated,
/// info).
type GymStep<'py> = (
    Bound<'py, PyArray1<f32>>,
    f64,
    bool,
    bool,
    Bound<'py, PyDict>,
);

/// What `step` returns to Python: (obs rows × d, reward, terminated, truncated).
type StepArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

/// The step buffers as numpy arrays.
fn step_arrays<'py>(
    py: Python<'py>,
    obs: &[f32],
    d: usize,
    out: &[StepOutcome],
) -> PyResult<StepArrays<'py>> {
    let o = PyArray1::from_slice(py, obs).reshape([obs.len() / d, d])?;
    let r: Vec<f64> = out.iter().map(|x| x.reward).collect();
    let te: Vec<bool> = out.iter().map(|x| x.terminated).collect();
    let tr: Vec<bool> = out.iter().map(|x| x.truncated).collect();
    Ok((
        o,
        PyArray1::from_vec(py, r),
        PyArray1::from_vec(py, te),
        PyArray1::from_vec(py, tr),
    ))
}

/// Draws `env` (cars, every agent's plan, a HUD for car 0) with `renderer`.
fn draw<'py>(
    py: Python<'py>,
    env: &RaceEnv,
    renderer: &mut Option<WorldRenderer>,
    width: u32,
    height: u32,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let w = env.world();
    if renderer.as_ref().map(|r| r.size()) != Some((width, height)) {
        let opts = FrameOptions {
            width,
            height,
            ..FrameOptions::default()
        };
        *renderer = Some(WorldRenderer::new(w.track(), Some(w.truth()), opts).py()?);
    }
    let r = renderer.as_mut().expect("renderer just built");
    let plans: Vec<(usize, Vec<(f64, f64)>)> = (0..w.n_cars())
        .filter_map(|i| {
            env.agent(i)
                .map(|a| (i, a.plan().points.iter().map(|p| (p.s, p.n)).collect()))
        })
        .collect();
    let paths: Vec<PathOverlay<'_>> = plans
        .iter()
        .map(|(i, p)| PathOverlay { car: *i, points: p })
        .collect();
    let sig = w.car(0).signals();
    let hud = vec![
        format!("t {:6.2} s  lap {}", w.time(), w.race().laps(0)),
        format!("v {:5.1} m/s", sig.speed),
        format!(
            "theta {:.2} (belief {:.2})",
            sig.theta_true, sig.theta_belief
        ),
        format!("util {:.2}", sig.utilisation_true),
    ];
    let mut buf = vec![0u8; 3 * width as usize * height as usize];
    r.frame_into(w, &paths, &hud, &mut buf).py()?;
    let a = PyArray1::from_vec(py, buf);
    a.reshape([height as usize, width as usize, 3])
}

/// One environment (see `griprace_agents::env`): `config_json` holds the options, the first
/// `n_controlled` cars are driven by the caller.
#[pyclass(name = "RaceEnvCore", module = "griprace._core")]
pub struct PyRaceEnv {
    env: RaceEnv,
    obs: Vec<f32>,
    out: Vec<StepOutcome>,
    renderer: Option<WorldRenderer>,
}

#[pymethods]
impl PyRaceEnv {
    #[new]
    fn new(py: Python<'_>, config_json: &str, n_controlled: usize) -> PyResult<Self> {
        let cfg = parse_config(config_json)?;
        let env = py.detach(|| guard("RaceEnvCore", || RaceEnv::new(cfg, n_controlled)))?;
        let env = env.py()?;
        let obs = vec![0.0; env.n_controlled() * env.obs_dim()];
        let out = vec![StepOutcome::default(); env.n_controlled()];
        Ok(PyRaceEnv {
            env,
            obs,
            out,
            renderer: None,
        })
    }

    /// Names of the observation's floats.
    #[getter]
    fn obs_names(&self) -> Vec<String> {
        self.env.obs_names().to_vec()
    }

    /// Floats per observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }

    /// Floats per action.
    #[getter]
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }

    /// The action mode.
    #[getter]
    fn action_mode(&self) -> String {
        mode_name(self.env.config().action_mode)
    }

    /// Number of cars.
    #[getter]
    fn n_cars(&self) -> usize {
        self.env.world().n_cars()
    }

    /// Cars driven by the caller.
    #[getter]
    fn n_controlled(&self) -> usize {
        self.env.n_controlled()
    }

    /// The resolved options as JSON.
    #[getter]
    fn config_json(&self) -> PyResult<String> {
        to_json(self.env.config())
    }

    /// Lower bound of every observation float (−10 with `obs.normalize`, else −1e6).
    #[getter]
    fn obs_low(&self) -> f32 {
        -self.env.obs_bound()
    }

    /// Upper bound of every observation float (10 with `obs.normalize`, else 1e6).
    #[getter]
    fn obs_high(&self) -> f32 {
        self.env.obs_bound()
    }

    /// The scale each observation float is divided by (all 1 without `obs.normalize`).
    #[getter]
    fn obs_scales(&self) -> Vec<f64> {
        self.env.obs_scales()
    }

    /// The seed of the current episode's ground truth (`truth_per_episode`; else `None`).
    #[getter]
    fn truth_seed(&self) -> Option<u64> {
        self.env.truth_seed()
    }

    /// Resets; returns the observations (n_controlled × obs_dim, float32).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (env, obs) = (&mut self.env, &mut self.obs);
        py.detach(|| guard("RaceEnvCore.reset", || env.reset(seed, obs)))?
            .py()?;
        let d = self.env.obs_dim();
        PyArray1::from_slice(py, &self.obs).reshape([self.obs.len() / d, d])
    }

    /// One step; returns (obs, reward, terminated, truncated).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepArrays<'py>> {
        let nc = self.env.n_controlled();
        let a = self::actions(actions, nc)?;
        if (0..nc).all(|i| self.env.done(i)) {
            return Err(PyRuntimeError::new_err(
                "every controlled car's episode has ended (or reset was never called): call reset before step",
            ));
        }
        let (env, obs, out) = (&mut self.env, &mut self.obs, &mut self.out);
        py.detach(|| guard("RaceEnvCore.step", || env.step(&a, obs, out)))?
            .py()?;
        step_arrays(py, &self.obs, self.env.obs_dim(), &self.out)
    }

    /// One step of a one-car env (`n_controlled == 1`): the whole Gymnasium tuple
    /// `(obs (obs_dim,), reward, terminated, truncated, info)` in one call. `action` is any
    /// float array or sequence of shape `(2,)`.
    fn step1<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<GymStep<'py>> {
        if self.env.n_controlled() != 1 {
            return Err(value_error(format!(
                "step1 is for one controlled car; this env has n_controlled = {} (use step)",
                self.env.n_controlled()
            )));
        }
        let a = action1(action)?;
        if self.env.done(0) {
            return Err(PyRuntimeError::new_err(
                "the episode has ended (or reset was never called): call reset before step",
            ));
        }
        let (env, obs, out) = (&mut self.env, &mut self.obs, &mut self.out);
        py.detach(|| guard("RaceEnvCore.step1", || env.step(&a, obs, out)))?
            .py()?;
        let o = self.out[0];
        Ok((
            PyArray1::from_slice(py, &self.obs),
            o.reward,
            o.terminated,
            o.truncated,
            info_dict(py, &self.env, 0)?,
        ))
    }

    /// The info of car `car` after the last step.
    fn info<'py>(&self, py: Python<'py>, car: usize) -> PyResult<Bound<'py, PyDict>> {
        info_dict(py, &self.env, car)
    }

    /// Replaces car `car`'s belief map (`None`: it believes the truth); returns its version.
    #[pyo3(signature = (car, belief))]
    fn set_belief(&mut self, car: usize, belief: Option<PyRef<'_, PyGripMap>>) -> PyResult<u64> {
        let b = belief.map(|m| m.inner.clone());
        guard("RaceEnvCore.set_belief", || self.env.set_belief(car, b))?.py()
    }

    /// Car `car`'s belief map (`None`: it believes the truth).
    fn belief(&self, car: usize) -> PyResult<Option<PyGripMap>> {
        let w = self.env.world();
        if car >= w.n_cars() {
            return Err(value_error(format!(
                "car {car} does not exist (the env has {} cars)",
                w.n_cars()
            )));
        }
        Ok(w.belief(car).map(|m| PyGripMap {
            inner: std::sync::Arc::new(m.clone()),
        }))
    }

    /// The version of car `car`'s belief map (bumped by every `set_belief`).
    fn belief_version(&self, car: usize) -> PyResult<u64> {
        let w = self.env.world();
        if car >= w.n_cars() {
            return Err(value_error(format!(
                "car {car} does not exist (the env has {} cars)",
                w.n_cars()
            )));
        }
        Ok(w.belief_version(car))
    }

    /// A top-down frame (height × width × 3, uint8).
    #[pyo3(signature = (width = 600, height = 450))]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        width: u32,
        height: u32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        draw(py, &self.env, &mut self.renderer, width, height)
    }
}

/// A batch of single-agent environments stepped in Rust (NEXT_STEP autoreset).
#[pyclass(name = "RaceEnvBatchCore", module = "griprace._core")]
pub struct PyRaceEnvBatch {
    batch: RaceEnvBatch,
    obs: Vec<f32>,
    out: Vec<StepOutcome>,
    renderer: Option<WorldRenderer>,
}

#[pymethods]
impl PyRaceEnvBatch {
    #[new]
    #[pyo3(signature = (config_json, num_envs, same_step = false))]
    fn new(py: Python<'_>, config_json: &str, num_envs: usize, same_step: bool) -> PyResult<Self> {
        let cfg = parse_config(config_json)?;
        let mut batch = py
            .detach(|| guard("RaceEnvBatchCore", || RaceEnvBatch::new(cfg, num_envs)))?
            .py()?;
        batch.set_same_step(same_step);
        let d = batch.env(0).obs_dim();
        Ok(PyRaceEnvBatch {
            obs: vec![0.0; d * num_envs],
            out: vec![StepOutcome::default(); num_envs],
            batch,
            renderer: None,
        })
    }

    /// Names of the observation's floats.
    #[getter]
    fn obs_names(&self) -> Vec<String> {
        self.batch.env(0).obs_names().to_vec()
    }

    /// Floats per observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.batch.env(0).obs_dim()
    }

    /// Floats per action.
    #[getter]
    fn action_dim(&self) -> usize {
        2
    }

    /// The action mode.
    #[getter]
    fn action_mode(&self) -> String {
        mode_name(self.batch.env(0).config().action_mode)
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.len()
    }

    /// Cars per env.
    #[getter]
    fn n_cars(&self) -> usize {
        self.batch.env(0).world().n_cars()
    }

    /// The resolved options as JSON.
    #[getter]
    fn config_json(&self) -> PyResult<String> {
        to_json(self.batch.env(0).config())
    }

    /// Lower bound of every observation float (−10 with `obs.normalize`, else −1e6).
    #[getter]
    fn obs_low(&self) -> f32 {
        -self.batch.env(0).obs_bound()
    }

    /// Upper bound of every observation float (10 with `obs.normalize`, else 1e6).
    #[getter]
    fn obs_high(&self) -> f32 {
        self.batch.env(0).obs_bound()
    }

    /// The scale each observation float is divided by (all 1 without `obs.normalize`).
    #[getter]
    fn obs_scales(&self) -> Vec<f64> {
        self.batch.env(0).obs_scales()
    }

    /// Resets every env (env k with seed + k); returns (num_envs × obs_dim) float32.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (b, obs) = (&mut self.batch, &mut self.obs);
        py.detach(|| guard("RaceEnvBatchCore.reset", || b.reset(seed, obs)))?
            .py()?;
        let (n, d) = (self.batch.len(), self.batch.env(0).obs_dim());
        PyArray1::from_slice(py, &self.obs).reshape([n, d])
    }

    /// One step of every env; returns (obs, reward, terminated, truncated).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepArrays<'py>> {
        let (n, d) = (self.batch.len(), self.batch.env(0).obs_dim());
        let a = self::actions(actions, n)?;
        let (b, obs, out) = (&mut self.batch, &mut self.obs, &mut self.out);
        py.detach(|| guard("RaceEnvBatchCore.step", || b.step(&a, obs, out)))?
            .py()?;
        step_arrays(py, &self.obs, d, &self.out)
    }

    /// Whether the autoreset is `SAME_STEP` (else `NEXT_STEP`).
    #[getter]
    fn same_step(&self) -> bool {
        self.batch.same_step()
    }

    /// Which envs' episodes ended in the last step (bool, num_envs) and, for the `SAME_STEP`
    /// autoreset, their last observations (num_envs × obs_dim float32; other rows stale).
    #[allow(clippy::type_complexity)]
    fn final_obs<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyArray1<bool>>, Bound<'py, PyArray2<f32>>)> {
        let (n, d) = (self.batch.len(), self.batch.env(0).obs_dim());
        let ended = PyArray1::from_slice(py, self.batch.ended());
        let obs = PyArray1::from_slice(py, self.batch.final_obs()).reshape([n, d])?;
        Ok((ended, obs))
    }

    /// Per-env arrays: time, theta_true, utilisation_true, laps, progress.
    fn info_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.batch.len();
        let col = |f: &dyn Fn(&RaceEnv) -> f64| -> Vec<f64> {
            (0..n).map(|k| f(self.batch.env(k))).collect()
        };
        let d = PyDict::new(py);
        d.set_item("time", PyArray1::from_vec(py, col(&|e| e.world().time())))?;
        d.set_item(
            "theta_true",
            PyArray1::from_vec(py, col(&|e| e.world().car(0).signals().theta_true)),
        )?;
        d.set_item(
            "utilisation_true",
            PyArray1::from_vec(py, col(&|e| e.world().car(0).signals().utilisation_true)),
        )?;
        d.set_item(
            "laps",
            PyArray1::from_vec(py, col(&|e| e.world().race().laps(0) as f64)),
        )?;
        d.set_item(
            "progress",
            PyArray1::from_vec(py, col(&|e| e.world().race().distance(0))),
        )?;
        Ok(d)
    }

    /// A frame of env `env`.
    #[pyo3(signature = (env = 0, width = 600, height = 450))]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        env: usize,
        width: u32,
        height: u32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if env >= self.batch.len() {
            return Err(value_error(format!(
                "env {env} does not exist (the batch has {})",
                self.batch.len()
            )));
        }
        draw(py, self.batch.env(env), &mut self.renderer, width, height)
    }
}

/// The versioned tasks: `(id, summary, options)` each, the options as the JSON object the task
/// sets (`griprace_agents::env::tasks`).
#[pyfunction]
#[pyo3(name = "tasks")]
pub fn task_table() -> PyResult<Vec<(&'static str, &'static str, String)>> {
    tasks::TASKS
        .iter()
        .map(|t| {
            let opts = tasks::task_options(t.id).py()?;
            let json = serde_json::to_string(&opts)
                .map_err(|e| value_error(format!("task {}: {e}", t.id)))?;
            Ok((t.id, t.summary, json))
        })
        .collect()
}
