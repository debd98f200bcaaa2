//! Scenarios: declarative, versioned race set-ups read from TOML, run by planner agents, and
//! the metrics they report.
//!
//! A scenario names a track, the ground-truth GripMap, the cars (model, start, the lateral
//! offset of their racing line, their planner options) and one or more *runs*. A run gives
//! some cars a belief map (`"truth"`, `"none"` for the reference's no-GripMap planner, or a
//! map spec); everything else stays the same, so two runs differ only in what the planners
//! believe. Every car is driven by a [`PlannerAgent`] (sampling planner + tracker) on the
//! world's ground truth; the Pacejka car slides and spins when its plan asks for more grip
//! than the road has.
//!
//! ```toml
//! name = "lvms-outside-pass"
//! version = 1
//! track = "lvms_oval"          # a built-in name, a file (relative to the scenario file), or
//!                              # "data:<path>" under $GRIPRACE_DATA
//! duration = 12.0              # simulated seconds
//! [truth]                      # an env MapSpec: uniform | plateau | random_field | file, zones
//! kind = "uniform"
//! theta = 1.0
//! [[car]]
//! name = "ego"
//! model = "single_track"       # or "point_mass"
//! start = { s = 1300.0, n = 2.0, speed = 76.0 }
//! line_offset = 2.0            # its racing line: this far left of the centre line [m]
//! planner = { v_max = 78.0 }   # any PlannerConfig key
//! gg_margin = 0.1              # its planner keeps 10 % off the g-g-g-v limits (default 0)
//! [[run]]
//! name = "uniform"
//! beliefs = { ego = "none" }
//! [metrics]
//! ego = "ego"
//! turn = [1480.0, 2100.0]      # entry speed at the first, lateral position between both
//! [variant.tum]                # the same race elsewhere: an overlay of this file
//! track = "data:tum3d/lvms_3d_smoothed.csv"
//! car = [{ name = "ego", start = { s = 900.0, n = -2.0, speed = 76.0 } }]
//! metrics = { turn = [950.0, 1500.0] }
//! ```
//!
//! A run is deterministic: the same scenario and run give the same numbers, bit for bit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::gripmap::{GripMap, RefLine};
use griprace_env_core::track::Track;
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::world::start::{Placement, StartConfig};
use griprace_env_core::world::{CarSpec, Command, EventKind, World, WorldConfig};

use crate::agent::{AgentConfig, PlannerAgent, step_agents};
use crate::env::{MapSpec, av21_tables, load_track};
use crate::planner::bench::{PlannerBench, time_cycles};
use crate::planner::{EgoState, GripSource, Opponent, PlannerConfig, Prediction, RacingLine};
use crate::raceline::{RacelineOptions, speed_profile};

/// The scenario format version this build reads.
pub const FORMAT_VERSION: u32 = 1;

/// The shipped scenarios (`tracks/scenarios/*.toml`), embedded: (name, TOML text).
pub const BUILTIN: [(&str, &str); 6] = [
    (
        "grip-learning",
        include_str!("../../tracks/scenarios/grip-learning.toml"),
    ),
    (
        "lvms-outside-pass",
        include_str!("../../tracks/scenarios/lvms-outside-pass.toml"),
    ),
    (
        "oval-pack",
        include_str!("../../tracks/scenarios/oval-pack.toml"),
    ),
    (
        "planner-overhead",
        include_str!("../../tracks/scenarios/planner-overhead.toml"),
    ),
    (
        "road-course-overtake",
        include_str!("../../tracks/scenarios/road-course-overtake.toml"),
    ),
    (
        "yas-lap",
        include_str!("../../tracks/scenarios/yas-lap.toml"),
    ),
];

/// The names of the shipped scenarios.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// The shipped scenario `name`, parsed.
pub fn builtin(name: &str) -> Result<Scenario> {
    let (_, text) = BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        Error::invalid(format!(
            "no shipped scenario {name:?} (shipped: {:?}; or give a scenario file)",
            builtin_names()
        ))
    })?;
    Scenario::from_toml(text, &format!("{name} (shipped)"))
}

fn default_dt() -> f64 {
    0.01
}
fn default_period() -> f64 {
    0.1
}
fn default_model() -> String {
    "single_track".into()
}
fn default_line_margin() -> f64 {
    LINE_MARGIN
}
fn default_log_every() -> usize {
    5
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Its name (the file's stem for shipped scenarios).
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// A built-in track name, a track file (relative paths: to the scenario file), or
    /// `data:<path>` under the data directory (`$GRIPRACE_DATA`).
    pub track: String,
    /// Smooth the track's reference line over this many metres first ([`Track::smoothed`]):
    /// for noisy surveyed centre lines whose tight corners would make the Frenet frame
    /// degenerate (none or 0: the track as read; a variant sets 0 to undo its file's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track_smoothing: Option<f64>,
    /// World step [s] (0.01).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Simulated time [s].
    pub duration: f64,
    /// Seed of the world (0).
    #[serde(default)]
    pub seed: u64,
    /// The ground-truth GripMap (the env's map spec; its reference line is the centre line).
    pub truth: MapSpec,
    /// The cars, in order (the first is the ego unless `metrics.ego` says otherwise).
    #[serde(rename = "car")]
    pub cars: Vec<CarDef>,
    /// The runs: what the planners believe in each.
    #[serde(rename = "run")]
    pub runs: Vec<RunDef>,
    /// What to measure.
    #[serde(default)]
    pub metrics: MetricsDef,
    /// World steps between two rows of the logs (5).
    #[serde(default = "default_log_every")]
    pub log_every: usize,
    /// A raceline scenario: each run first optimises the ego's minimum-lap-time raceline
    /// under its belief (the offline OCP), then the ego drives it for a flying lap on the
    /// ground truth (its planner follows that line); the run ends after the first full lap.
    #[serde(default)]
    pub raceline: Option<RacelineDef>,
    /// A planner benchmark: each run times the ego's planning cycle from the start state (the
    /// other cars as constant-speed opponents) with its belief map's look-ups against θ ≡ 1,
    /// interleaved; nothing is simulated.
    #[serde(default)]
    pub planner_bench: Option<PlannerBenchDef>,
    /// A grip-learning scenario: each run is a session of laps of the ego
    /// ([`Prepared::learn`]); the runs named in `learning.learn` learn the ego's belief online
    /// with the baseline estimator, starting from the run's belief as the prior; the others
    /// keep their belief (the no-map and true-map baselines).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learning: Option<crate::learn::session::LearningDef>,
    /// Variants by name (`[variant.NAME]`): overlays of this file, e.g. the same race on
    /// another track ([`Scenario::variant`]). Tables merge key by key; arrays of tables
    /// whose entries all have a `name` (`car`, `run`) merge entry by entry (new names are
    /// appended); any other value (zones, start tables' numbers…) is replaced.
    #[serde(
        default,
        rename = "variant",
        skip_serializing_if = "BTreeMap::is_empty"
    )]
    pub variants: BTreeMap<String, toml::Table>,
    /// The variant this scenario was made from (none: the file as written).
    #[serde(skip)]
    pub selected_variant: Option<String>,
}

/// The timing of a planner-benchmark scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerBenchDef {
    /// Alternations of the two variants.
    pub rounds: usize,
    /// Cycles per variant and round.
    pub per_round: usize,
}

fn default_raceline_ds() -> f64 {
    4.0
}
fn default_raceline_margin() -> f64 {
    0.1
}

/// The offline raceline of a raceline scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RacelineDef {
    /// Node spacing [m] (4).
    #[serde(default = "default_raceline_ds")]
    pub ds: f64,
    /// Relative margin on the g-g-g-v limits (0.1, the reference OCP's).
    #[serde(default = "default_raceline_margin")]
    pub gg_margin: f64,
    /// Drive the line for a flying lap after the optimisation (true); false: the run reports
    /// the offline lap time only and simulates nothing.
    #[serde(default = "yes")]
    pub flying_lap: bool,
}

fn yes() -> bool {
    true
}

/// Where a car starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartDef {
    /// Arc length [m].
    pub s: f64,
    /// Lateral offset [m] (positive left).
    pub n: f64,
    /// Speed [m/s].
    pub speed: f64,
}

/// One car of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarDef {
    /// Its name (unique).
    pub name: String,
    /// "single_track" (the Pacejka car, the default) or "point_mass".
    #[serde(default = "default_model")]
    pub model: String,
    /// Start state.
    pub start: StartDef,
    /// Lateral offset of its racing line from the centre line [m] (0): constant over the lap,
    /// so it must keep [`LINE_EDGE`] from both edges at the track's narrowest point.
    #[serde(default)]
    pub line_offset: f64,
    /// Planner options (the reference's by default); `v_max` also caps its racing line.
    #[serde(default)]
    pub planner: PlannerConfig,
    /// Planning period [s] (0.1).
    #[serde(default = "default_period")]
    pub period: f64,
    /// Relative safety margin of the g-g-g-v limits its planner uses (0: the full limits, the
    /// reference; 0.1: plan within 90 % of them).
    #[serde(default)]
    pub gg_margin: f64,
    /// Relative margin of the g-g-g-v limits of its racing line's speed profile (0.1) — a
    /// constant-offset line's, or the offline raceline's when a learning session re-profiles it.
    #[serde(default = "default_line_margin")]
    pub line_margin: f64,
    /// Its belief when a run does not name one (default `"truth"`).
    #[serde(default)]
    pub belief: Option<BeliefDef>,
}

/// What a car's planner believes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum BeliefDef {
    /// `"truth"` (the ground-truth map) or `"none"` (no GripMap: a uniform θ = 1 map on the
    /// truth's grid, i.e. the reference planner's single global grip model).
    Named(String),
    /// A map of its own.
    Map(Box<MapSpec>),
}

/// One run of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunDef {
    /// Its name (unique; the `belief` of the results).
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// Beliefs by car name (cars not named keep their own).
    #[serde(default)]
    pub beliefs: BTreeMap<String, BeliefDef>,
}

/// What a scenario measures.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsDef {
    /// The car measured (default: the first).
    #[serde(default)]
    pub ego: Option<String>,
    /// A corner `[s_in, s_out]` [m]: the entry speed is the ego's speed at `s_in`, the lateral
    /// position its offsets between both.
    #[serde(default)]
    pub turn: Option<(f64, f64)>,
    /// The metrics to report, in order (names from [`METRICS`]); none: every metric a run
    /// has a value for. Results always carry every metric; this selects what tables show.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<Vec<String>>,
}

/// The names of the metrics a run reports (the fields of [`RunResult`] other than its
/// `belief`, `ego` and `cars`), in the order tables show them.
pub const METRICS: [&str; 26] = [
    "spun",
    "spin_time",
    "peak_true_utilisation",
    "peak_belief_utilisation",
    "peak_planned_true_utilisation",
    "entry_speed_mps",
    "turn_n_min",
    "turn_n_max",
    "turn_n_mean",
    "passed",
    "position_start",
    "position_end",
    "gap_behind_m",
    "slides",
    "contacts",
    "off_track_s",
    "sim_time",
    "plan_cycles",
    "offline_lap_time_s",
    "offline_solve_time_s",
    "flying_lap_time_s",
    "cycle_ms_with_gripmap",
    "cycle_ms_without_gripmap",
    "overhead_ratio",
    "candidates_points",
    "mean_speed_mps",
];

/// The time series of one car (one row every `log_every` world steps, and the last step).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CarLog {
    /// The car's name.
    pub name: String,
    /// Time [s].
    pub t: Vec<f64>,
    /// Arc length [m].
    pub s: Vec<f64>,
    /// Lateral offset [m].
    pub n: Vec<f64>,
    /// Speed [m/s].
    pub speed: Vec<f64>,
    /// Tyre utilisation on the ground truth.
    pub utilisation_true: Vec<f64>,
    /// Tyre utilisation as the car's belief map sees it.
    pub utilisation_belief: Vec<f64>,
    /// True θ under the car.
    pub theta_true: Vec<f64>,
    /// Believed θ under the car.
    pub theta_belief: Vec<f64>,
    /// Side-slip angle β [rad].
    pub beta: Vec<f64>,
    /// Sliding flag.
    pub sliding: Vec<bool>,
    /// Peak utilisation the car's current plan demands on the ground truth (its latest
    /// planning cycle's chosen trajectory, over the horizon; 0 before the first plan).
    pub planned_true_utilisation: Vec<f64>,
    /// Race distance [m] (laps × L + s from the start).
    pub distance: Vec<f64>,
}

impl CarLog {
    fn push(&mut self, world: &World, i: usize, planned_true: f64) {
        let sig = world.car(i).signals();
        self.planned_true_utilisation.push(planned_true);
        self.t.push(world.time());
        self.s.push(sig.s);
        self.n.push(sig.n);
        self.speed.push(sig.speed);
        self.utilisation_true.push(sig.utilisation_true);
        self.utilisation_belief.push(sig.utilisation_belief);
        self.theta_true.push(sig.theta_true);
        self.theta_belief.push(sig.theta_belief);
        self.beta.push(sig.beta);
        self.sliding.push(sig.sliding);
        self.distance.push(world.race().distance(i));
    }
}

/// What one run measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The run's name.
    pub belief: String,
    /// The measured car.
    pub ego: String,
    /// Whether it spun.
    pub spun: bool,
    /// Time of the spin [s].
    pub spin_time: Option<f64>,
    /// Highest tyre utilisation on the ground truth over the run.
    pub peak_true_utilisation: f64,
    /// Highest utilisation as its planner's belief sees it.
    pub peak_belief_utilisation: f64,
    /// Highest utilisation its chosen plans demanded on the ground truth: each cycle's chosen
    /// trajectory (over its horizon) against the true map and the full g-g-g-v limits (its
    /// planner's margin taken out) — the paper's "true tyre utilisation" of the planned
    /// motion, which the car cannot deliver beyond 1 (it slides).
    pub peak_planned_true_utilisation: f64,
    /// Speed at the corner entry `turn.0` [m/s] (none: no corner, or not reached).
    pub entry_speed_mps: Option<f64>,
    /// Smallest lateral offset in the corner [m].
    pub turn_n_min: Option<f64>,
    /// Largest lateral offset in the corner [m].
    pub turn_n_max: Option<f64>,
    /// Mean lateral offset in the corner [m].
    pub turn_n_mean: Option<f64>,
    /// Whether it finished ahead of a car it started behind (and did not spin).
    pub passed: bool,
    /// Its race position at the start and at the end (1 = leading).
    pub position_start: usize,
    /// Its race position at the end.
    pub position_end: usize,
    /// Race-distance gap to the car just behind it at the end (negative: none behind) [m].
    pub gap_behind_m: f64,
    /// Slides started.
    pub slides: u32,
    /// Collisions it took part in.
    pub contacts: u32,
    /// Time it spent off the track [s].
    pub off_track_s: f64,
    /// Simulated time [s] (shorter than the duration if it spun).
    pub sim_time: f64,
    /// Its mean speed over the run: race distance covered / simulated time [m/s] (0 when
    /// nothing was simulated).
    pub mean_speed_mps: f64,
    /// Planning cycles of its agent.
    pub plan_cycles: u64,
    /// Raceline scenarios: the offline raceline's lap time under the belief [s].
    pub offline_lap_time_s: Option<f64>,
    /// Raceline scenarios: the OCP's wall time [s].
    pub offline_solve_time_s: Option<f64>,
    /// The ego's first full lap on the ground truth [s] (none: no full lap in the run).
    pub flying_lap_time_s: Option<f64>,
    /// Planner benchmarks: the median cycle with the belief map's look-ups [ms].
    pub cycle_ms_with_gripmap: Option<f64>,
    /// Planner benchmarks: the median cycle with θ ≡ 1 [ms].
    pub cycle_ms_without_gripmap: Option<f64>,
    /// Planner benchmarks: the median of the paired rounds' ratios (with / without).
    pub overhead_ratio: Option<f64>,
    /// Planner benchmarks: candidates × points per cycle.
    pub candidates_points: Option<(usize, usize)>,
    /// The logs of every car.
    pub cars: Vec<CarLog>,
}

impl Scenario {
    /// Parses TOML text; `origin` names the file in errors (line and field come from the
    /// parser), then [`Scenario::validate`] (every variant too).
    pub fn from_toml(text: &str, origin: &str) -> Result<Scenario> {
        let sc: Scenario =
            toml::from_str(text).map_err(|e| Error::invalid(format!("scenario {origin}: {e}")))?;
        sc.validate()
            .map_err(|e| Error::invalid(format!("scenario {origin}: {e}")))?;
        for v in sc.variants.keys() {
            sc.variant(v)
                .map_err(|e| Error::invalid(format!("scenario {origin}: {e}")))?;
        }
        Ok(sc)
    }

    /// The variant `name` of this scenario: its `[variant.NAME]` overlay merged into the file
    /// (see [`Scenario::variants`]), then validated. A variant's `description`, if any,
    /// replaces the scenario's; it cannot change `name`, `version` or define variants.
    pub fn variant(&self, name: &str) -> Result<Scenario> {
        let overlay = self.variants.get(name).ok_or_else(|| {
            Error::invalid(format!(
                "scenario {:?} has no variant {name:?} (variants: {:?})",
                self.name,
                self.variants.keys().collect::<Vec<_>>()
            ))
        })?;
        let what = format!("scenario {:?}, variant {name:?}", self.name);
        for key in ["name", "version", "variant"] {
            if overlay.contains_key(key) {
                return Err(Error::invalid(format!(
                    "{what}: a variant cannot set {key:?}"
                )));
            }
        }
        let mut base = Scenario {
            variants: BTreeMap::new(),
            selected_variant: None,
            ..self.clone()
        };
        // The merged file: the scenario as parsed (defaults filled in), the overlay on top.
        let mut doc =
            toml::Table::try_from(&base).map_err(|e| Error::invalid(format!("{what}: {e}")))?;
        merge(&mut doc, overlay);
        base = toml::Value::Table(doc)
            .try_into()
            .map_err(|e| Error::invalid(format!("{what}: {e}")))?;
        base.validate()
            .map_err(|e| Error::invalid(format!("{what}: {e}")))?;
        base.variants = self.variants.clone();
        base.selected_variant = Some(name.to_string());
        Ok(base)
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Error::NotFound {
                    path: path.display().to_string(),
                }
            } else {
                Error::invalid(format!("scenario {}: {e}", path.display()))
            }
        })?;
        Scenario::from_toml(&text, &path.display().to_string())
    }

    /// Checks what needs no track: names, models, ranges, and that runs and metrics name
    /// existing cars. Messages name the field.
    pub fn validate(&self) -> Result<()> {
        if self.version != FORMAT_VERSION {
            return Err(Error::invalid(format!(
                "version = {}: this build reads version {FORMAT_VERSION}",
                self.version
            )));
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1) {
            return Err(Error::invalid(format!(
                "dt = {} must lie in (0, 0.1] s",
                self.dt
            )));
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(Error::invalid(format!(
                "duration = {} must lie in (0, 3600] s",
                self.duration
            )));
        }
        if let Some(l) = self.track_smoothing
            && !(l.is_finite() && (0.0..=500.0).contains(&l))
        {
            return Err(Error::invalid(format!(
                "track_smoothing = {l} must lie in [0, 500] m (0: none)"
            )));
        }
        if !(1..=100_000).contains(&self.log_every) {
            return Err(Error::invalid(format!(
                "log_every = {} must lie in [1, 100000]",
                self.log_every
            )));
        }
        if let Some(r) = &self.raceline
            && !(r.ds.is_finite() && (0.5..=20.0).contains(&r.ds))
        {
            return Err(Error::invalid(format!(
                "raceline.ds = {} must lie in [0.5, 20] m",
                r.ds
            )));
        }
        if let Some(r) = &self.raceline
            && !(r.gg_margin.is_finite() && (0.0..=0.5).contains(&r.gg_margin))
        {
            return Err(Error::invalid(format!(
                "raceline.gg_margin = {} must lie in [0, 0.5]",
                r.gg_margin
            )));
        }
        if let Some(b) = &self.planner_bench
            && !((1..=10_000).contains(&b.rounds) && (1..=10_000).contains(&b.per_round))
        {
            return Err(Error::invalid(format!(
                "planner_bench: rounds = {} and per_round = {} must lie in [1, 10000]",
                b.rounds, b.per_round
            )));
        }
        if let Some(l) = &self.learning {
            l.validate()?;
            for r in &l.learn {
                self.run_def(r)
                    .map_err(|e| Error::invalid(format!("learning.learn: {e}")))?;
            }
            if self.planner_bench.is_some() {
                return Err(Error::invalid(
                    "a learning scenario ([learning]) cannot be a planner benchmark ([planner_bench]) too",
                ));
            }
        }
        if self.raceline.is_some() && self.planner_bench.is_some() {
            return Err(Error::invalid(
                "a scenario is a race, a raceline ([raceline]) or a planner benchmark ([planner_bench]), not both",
            ));
        }
        if self.cars.is_empty() || self.cars.len() > 64 {
            return Err(Error::invalid(format!(
                "{} cars: a scenario has 1 to 64 [[car]] tables",
                self.cars.len()
            )));
        }
        for (k, c) in self.cars.iter().enumerate() {
            let what = format!("car[{k}] ({:?})", c.name);
            if c.name.is_empty() {
                return Err(Error::invalid(format!("car[{k}].name must not be empty")));
            }
            if self.cars[..k].iter().any(|o| o.name == c.name) {
                return Err(Error::invalid(format!("{what}: the name is used twice")));
            }
            if c.model != "single_track" && c.model != "point_mass" {
                return Err(Error::invalid(format!(
                    "{what}.model = {:?}: expected \"single_track\" or \"point_mass\"",
                    c.model
                )));
            }
            let st = c.start;
            if !(st.s.is_finite() && st.n.is_finite()) {
                return Err(Error::invalid(format!(
                    "{what}.start: s and n must be finite"
                )));
            }
            if !(st.speed.is_finite() && (0.0..=120.0).contains(&st.speed)) {
                return Err(Error::invalid(format!(
                    "{what}.start.speed = {} must lie in [0, 120] m/s",
                    st.speed
                )));
            }
            if !(c.line_offset.is_finite() && c.line_offset.abs() <= 50.0) {
                return Err(Error::invalid(format!(
                    "{what}.line_offset = {} must lie in [-50, 50] m",
                    c.line_offset
                )));
            }
            if !(c.period.is_finite() && c.period >= self.dt && c.period <= 10.0) {
                return Err(Error::invalid(format!(
                    "{what}.period = {} must lie in [dt = {}, 10] s",
                    c.period, self.dt
                )));
            }
            if !(c.gg_margin.is_finite() && (0.0..=0.5).contains(&c.gg_margin)) {
                return Err(Error::invalid(format!(
                    "{what}.gg_margin = {} must lie in [0, 0.5]",
                    c.gg_margin
                )));
            }
            if !(c.line_margin.is_finite() && (0.0..=0.5).contains(&c.line_margin)) {
                return Err(Error::invalid(format!(
                    "{what}.line_margin = {} must lie in [0, 0.5]",
                    c.line_margin
                )));
            }
            c.planner
                .validate()
                .map_err(|e| Error::invalid(format!("{what}.planner: {e}")))?;
            if let Some(b) = &c.belief {
                check_belief(b, &format!("{what}.belief"))?;
            }
        }
        if self.runs.is_empty() {
            return Err(Error::invalid("a scenario needs at least one [[run]]"));
        }
        for (k, r) in self.runs.iter().enumerate() {
            if r.name.is_empty() {
                return Err(Error::invalid(format!("run[{k}].name must not be empty")));
            }
            if self.runs[..k].iter().any(|o| o.name == r.name) {
                return Err(Error::invalid(format!(
                    "run[{k}] ({:?}): the name is used twice",
                    r.name
                )));
            }
            for (car, b) in &r.beliefs {
                if !self.cars.iter().any(|c| &c.name == car) {
                    return Err(Error::invalid(format!(
                        "run[{k}] ({:?}).beliefs.{car}: no car is called {car:?} (cars: {:?})",
                        r.name,
                        self.car_names()
                    )));
                }
                check_belief(b, &format!("run[{k}] ({:?}).beliefs.{car}", r.name))?;
            }
        }
        if let Some(e) = &self.metrics.ego
            && !self.cars.iter().any(|c| &c.name == e)
        {
            return Err(Error::invalid(format!(
                "metrics.ego = {e:?}: no such car (cars: {:?})",
                self.car_names()
            )));
        }
        if let Some(report) = &self.metrics.report {
            for (k, m) in report.iter().enumerate() {
                if !METRICS.contains(&m.as_str()) {
                    return Err(Error::invalid(format!(
                        "metrics.report[{k}] = {m:?}: no such metric (metrics: {METRICS:?})"
                    )));
                }
            }
        }
        if let Some((a, b)) = self.metrics.turn
            && !(a.is_finite() && b.is_finite() && a >= 0.0 && b >= 0.0)
        {
            return Err(Error::invalid(format!(
                "metrics.turn = [{a}, {b}]: both ends must be finite and ≥ 0 m"
            )));
        }
        Ok(())
    }

    fn car_names(&self) -> Vec<&str> {
        self.cars.iter().map(|c| c.name.as_str()).collect()
    }

    /// The run called `name`.
    pub fn run_def(&self, name: &str) -> Result<&RunDef> {
        self.runs.iter().find(|r| r.name == name).ok_or_else(|| {
            Error::invalid(format!(
                "scenario {:?} has no run {name:?} (runs: {:?})",
                self.name,
                self.runs
                    .iter()
                    .map(|r| r.name.as_str())
                    .collect::<Vec<_>>()
            ))
        })
    }
}

/// Merges `overlay` into `doc` (see [`Scenario::variants`]).
fn merge(doc: &mut toml::Table, overlay: &toml::Table) {
    for (k, v) in overlay {
        match (doc.get_mut(k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(o)) => merge(d, o),
            (Some(toml::Value::Array(d)), toml::Value::Array(o))
                if named_tables(d) && named_tables(o) =>
            {
                for entry in o {
                    let name = entry.get("name");
                    match d.iter_mut().find(|e| e.get("name") == name) {
                        Some(toml::Value::Table(t)) => {
                            if let toml::Value::Table(e) = entry {
                                merge(t, e)
                            }
                        }
                        _ => d.push(entry.clone()),
                    }
                }
            }
            _ => {
                doc.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Whether every entry of `a` is a table with a string `name` (and there is one).
fn named_tables(a: &[toml::Value]) -> bool {
    !a.is_empty()
        && a.iter()
            .all(|e| matches!(e.get("name"), Some(toml::Value::String(_))))
}

fn check_belief(b: &BeliefDef, what: &str) -> Result<()> {
    match b {
        BeliefDef::Named(n) if n == "truth" || n == "none" => Ok(()),
        BeliefDef::Named(n) => Err(Error::invalid(format!(
            "{what} = {n:?}: expected \"truth\", \"none\" or a map table"
        ))),
        BeliefDef::Map(_) => Ok(()),
    }
}

/// Where relative track paths and `data:` paths point.
#[derive(Debug, Clone, Default)]
pub struct Paths {
    /// Directory of the scenario file (relative track paths).
    pub base: Option<PathBuf>,
    /// The data directory (`data:` paths); none: `$GRIPRACE_DATA`.
    pub data: Option<PathBuf>,
}

impl Paths {
    fn track(&self, spec: &str) -> Result<Track> {
        if let Some(rest) = spec.strip_prefix("data:") {
            let dir = match &self.data {
                Some(d) => d.clone(),
                None => PathBuf::from(std::env::var("GRIPRACE_DATA").map_err(|_| {
                    Error::invalid(format!(
                        "track {spec:?}: a data: path needs the data directory (set GRIPRACE_DATA or pass it)"
                    ))
                })?),
            };
            return load_track(&dir.join(rest).display().to_string());
        }
        let p = Path::new(spec);
        match &self.base {
            Some(b) if p.is_relative() && b.join(p).exists() => {
                load_track(&b.join(p).display().to_string())
            }
            _ => load_track(spec),
        }
    }
}

/// Node spacing of the speed profiles of constant-offset racing lines [m].
pub(crate) const LINE_DS: f64 = 2.0;

/// The default relative g-g-g-v margin of the racing lines' speed profiles.
pub const LINE_MARGIN: f64 = 0.1;

/// The world and the agents of one run, built by [`Prepared::setup`].
pub(crate) struct Setup {
    pub(crate) world: World,
    pub(crate) agents: Vec<Option<PlannerAgent>>,
    /// The measured car.
    pub(crate) ego: usize,
    /// The ego's offline raceline: lap time and solve time [s].
    pub(crate) offline: Option<(f64, f64)>,
    /// The ego's lateral path, node by node (for new speed profiles), and its node spacing
    /// as given to the profile grid [m].
    pub(crate) ego_line: (Vec<f64>, f64),
}

/// A scenario with its track, maps and racing lines built, ready to run.
#[derive(Debug, Clone)]
pub struct Prepared {
    scenario: Scenario,
    track: Arc<Track>,
    truth: Arc<GripMap>,
    tables: Arc<GgTables>,
    gg: GgLookup,
    gg_line: GgLookup,
}

impl Prepared {
    /// Builds the track and the ground truth; `tables` none: the embedded AV21's g-g-g-v
    /// tables. Errors name the field (starts off the track, a racing line beyond the
    /// narrowest point, a corner beyond the track).
    pub fn new(scenario: Scenario, paths: &Paths, tables: Option<Arc<GgTables>>) -> Result<Self> {
        scenario.validate()?;
        let mut track = paths.track(&scenario.track)?;
        if let Some(l) = scenario.track_smoothing
            && l > 0.0
        {
            track = track
                .smoothed(l)
                .map_err(|e| Error::invalid(format!("track_smoothing = {l}: {e}")))?;
        }
        let track = Arc::new(track);
        let len = track.length();
        for (k, c) in scenario.cars.iter().enumerate() {
            let s = track.wrap_s(c.start.s);
            let (wl, wr) = (track.w_left(s), track.w_right(s));
            if c.start.n > wl || c.start.n < wr {
                return Err(Error::invalid(format!(
                    "car[{k}] ({:?}).start.n = {} lies off the track at s = {s:.1} m (edges [{wr:.2}, {wl:.2}] m)",
                    c.name, c.start.n
                )));
            }
        }
        let (lo, hi) = line_band(&track);
        for (k, c) in scenario.cars.iter().enumerate() {
            if !(lo..=hi).contains(&c.line_offset) {
                return Err(Error::invalid(format!(
                    "car[{k}] ({:?}).line_offset = {} leaves the track: a racing line keeps {LINE_EDGE} m \
                     from the edges over the whole lap, so on this track it must lie in [{lo:.2}, {hi:.2}] m",
                    c.name, c.line_offset
                )));
            }
        }
        if let Some((a, b)) = scenario.metrics.turn
            && (a > len || b > len)
        {
            return Err(Error::invalid(format!(
                "metrics.turn = [{a}, {b}] lies beyond the track's length {len:.1} m"
            )));
        }
        let truth = Arc::new(
            scenario
                .truth
                .build(&track, &RefLine::constant(0.0), "truth")?,
        );
        let tables = match tables {
            Some(t) => t,
            None => av21_tables()?,
        };
        let gg = GgLookup::new(&tables, 0.0, Edge::Clamp)?;
        let gg_line = GgLookup::new(&tables, LINE_MARGIN, Edge::Clamp)?;
        Ok(Prepared {
            scenario,
            track,
            truth,
            tables,
            gg,
            gg_line,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The track.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// The ground-truth map.
    pub fn truth(&self) -> &GripMap {
        &self.truth
    }

    /// The belief map of car `car` (default: the measured car, `metrics.ego`) in run `run`:
    /// what its planner (and a raceline scenario's offline OCP) plans on.
    pub fn belief_of(&self, run: &str, car: Option<&str>) -> Result<Arc<GripMap>> {
        let sc = &self.scenario;
        let rd = sc.run_def(run)?;
        let c = match car {
            Some(name) => sc.cars.iter().find(|c| c.name == name).ok_or_else(|| {
                Error::invalid(format!(
                    "scenario {:?} has no car {name:?} (cars: {:?})",
                    sc.name,
                    sc.car_names()
                ))
            })?,
            None => &sc.cars[self.ego()],
        };
        Ok(self.belief_in(rd, c)?.unwrap_or_else(|| self.truth.clone()))
    }

    /// The index of the measured car (`metrics.ego`, default the first).
    pub fn ego(&self) -> usize {
        let sc = &self.scenario;
        match &sc.metrics.ego {
            Some(name) => sc.cars.iter().position(|c| &c.name == name).unwrap_or(0),
            None => 0,
        }
    }

    /// Car `c`'s belief in run `rd`: the run's, else the car's own, else the truth.
    fn belief_in(&self, rd: &RunDef, c: &CarDef) -> Result<Option<Arc<GripMap>>> {
        let b = rd
            .beliefs
            .get(&c.name)
            .or(c.belief.as_ref())
            .cloned()
            .unwrap_or(BeliefDef::Named("truth".into()));
        self.belief(&b, &format!("run {:?} belief of {:?}", rd.name, c.name))
    }

    fn belief(&self, b: &BeliefDef, what: &str) -> Result<Option<Arc<GripMap>>> {
        Ok(match b {
            BeliefDef::Named(n) if n == "truth" => Some(self.truth.clone()),
            BeliefDef::Named(_) => {
                let t = &self.scenario.truth;
                let uniform = MapSpec::uniform(1.0, t.cell_s, t.cell_n);
                Some(Arc::new(uniform.build(
                    &self.track,
                    &RefLine::constant(0.0),
                    what,
                )?))
            }
            BeliefDef::Map(m) => Some(Arc::new(m.as_ref().build(
                &self.track,
                &RefLine::constant(0.0),
                what,
            )?)),
        })
    }

    /// The planner agent of car `i` (`c`) following `line`.
    fn agent(&self, world: &World, i: usize, c: &CarDef, line: RacingLine) -> Result<PlannerAgent> {
        let acfg = AgentConfig {
            period: c.period,
            ..AgentConfig::default()
        };
        let gg = if c.gg_margin > 0.0 {
            GgLookup::new(&self.tables, c.gg_margin, Edge::Clamp)?
        } else {
            self.gg.clone()
        };
        PlannerAgent::new(world, i, line, gg, c.planner.clone(), acfg)
            .map_err(|e| Error::invalid(format!("car {:?}: {e}", c.name)))
    }

    /// Times the ego's planner from the world's current state (see [`PlannerBenchDef`]).
    fn bench_planner(
        &self,
        world: &World,
        agents: &mut [Option<PlannerAgent>],
        ego: usize,
        b: &PlannerBenchDef,
    ) -> Result<PlannerBench> {
        let sig = *world.car(ego).signals();
        let state = EgoState::from_velocity_frame(
            &self.track,
            sig.s,
            sig.n,
            sig.speed,
            sig.chi,
            sig.ax,
            sig.ay,
        );
        let opps: Vec<Opponent> = (0..world.n_cars())
            .filter(|&j| j != ego)
            .map(|j| {
                let p = world.car(j).pose();
                let (length, width) = world.car(j).footprint();
                Opponent {
                    prediction: Prediction::ConstantSpeed {
                        s: p.s,
                        n: p.n,
                        v: p.v_t,
                    },
                    length,
                    width,
                }
            })
            .collect();
        let map = world.belief(ego).unwrap_or(world.truth());
        let agent = agents[ego]
            .as_mut()
            .ok_or_else(|| Error::invalid("planner_bench: the ego has no planner"))?;
        let cfg = agent.planner().config().clone();
        let (cands, points) = (cfg.candidates(), cfg.num_samples);
        time_cycles(
            agent.planner_mut(),
            map,
            &state,
            &opps,
            b.rounds,
            b.per_round,
            cands,
            points,
        )
    }

    /// The world and the agents of run `rd`; `ego_belief` replaces the measured car's belief
    /// (a learner's first map).
    pub(crate) fn setup(&self, rd: &RunDef, ego_belief: Option<Arc<GripMap>>) -> Result<Setup> {
        let sc = &self.scenario;
        let params = VehicleParams::av21();
        let ego = self.ego();
        let mut specs = Vec::with_capacity(sc.cars.len());
        let mut beliefs = Vec::with_capacity(sc.cars.len());
        for (i, c) in sc.cars.iter().enumerate() {
            let belief = match (&ego_belief, i == ego) {
                (Some(b), true) => Some(b.clone()),
                _ => self.belief_in(rd, c)?,
            };
            let mut spec = if c.model == "point_mass" {
                CarSpec::point_mass()
            } else {
                CarSpec::single_track()
            };
            spec.belief = belief.clone();
            specs.push(spec);
            beliefs.push(belief);
        }
        let placements = sc
            .cars
            .iter()
            .map(|c| Placement {
                s: c.start.s,
                n: c.start.n,
                speed: c.start.speed,
            })
            .collect();
        let wcfg = WorldConfig {
            dt: sc.dt,
            seed: sc.seed,
            start: StartConfig::Given(placements),
            ..WorldConfig::default()
        };
        let mut world = World::new(
            self.track.clone(),
            self.truth.clone(),
            Arc::new(self.gg.clone()),
            wcfg,
            specs,
        )?;
        world.reset(Some(sc.seed))?;
        let mut offline = None;
        let mut ego_line = (Vec::new(), LINE_DS);
        let mut agents = Vec::with_capacity(sc.cars.len());
        for (i, c) in sc.cars.iter().enumerate() {
            if let (Some(rd), true) = (&sc.raceline, i == ego) {
                let opts = RacelineOptions {
                    ds: rd.ds,
                    gg_margin: rd.gg_margin,
                    v_max: Some(c.planner.v_max),
                    ..RacelineOptions::default()
                };
                let line = crate::raceline::optimize(
                    &self.track,
                    &self.tables,
                    beliefs[i].as_deref(),
                    &params,
                    &opts,
                )
                .map_err(|e| Error::invalid(format!("car {:?} offline raceline: {e}", c.name)))?;
                offline = Some((line.lap_time, line.solve_time_s));
                ego_line = (line.n.clone(), rd.ds);
                let rl = RacingLine::new(&self.track, &line)?;
                agents.push(Some(self.agent(&world, i, c, rl)?));
                continue;
            }
            // A constant offset (checked against the narrowest point in `Prepared::new`): a
            // line clamped node by node would kink where the track narrows, and the kink's
            // curvature spikes would brake the speed profile.
            let nodes = crate::raceline::profile::grid(&self.track, LINE_DS).len();
            let n_line = vec![c.line_offset; nodes];
            let rl = self
                .profile_line(c, beliefs[i].as_deref(), &n_line, LINE_DS)
                .map_err(|e| Error::invalid(format!("car {:?} racing line: {e}", c.name)))?;
            if i == ego {
                ego_line = (n_line, LINE_DS);
            }
            agents.push(Some(self.agent(&world, i, c, rl)?));
        }
        Ok(Setup {
            world,
            agents,
            ego,
            offline,
            ego_line,
        })
    }

    /// The racing line of car `c` along the lateral path `n_line` (the nodes of the profile
    /// grid of spacing `ds`) with the speed profile under `belief`.
    pub(crate) fn profile_line(
        &self,
        c: &CarDef,
        belief: Option<&GripMap>,
        n_line: &[f64],
        ds: f64,
    ) -> Result<RacingLine> {
        let opts = RacelineOptions {
            ds,
            v_max: Some(c.planner.v_max),
            ..RacelineOptions::default()
        };
        let own;
        let gg = if c.line_margin == LINE_MARGIN {
            &self.gg_line
        } else {
            own = GgLookup::new(&self.tables, c.line_margin, Edge::Clamp)?;
            &own
        };
        let line = speed_profile(
            &self.track,
            gg,
            belief,
            &VehicleParams::av21(),
            n_line,
            &opts,
        )?;
        RacingLine::new(&self.track, &line)
    }

    /// Runs `run` (a run name of the scenario); `progress(t)` is called about every simulated
    /// second.
    pub fn run(&self, run: &str, progress: &mut dyn FnMut(f64)) -> Result<RunResult> {
        let sc = &self.scenario;
        let rd = sc.run_def(run)?;
        let Setup {
            mut world,
            mut agents,
            ego,
            offline,
            ..
        } = self.setup(rd, None)?;
        let mut logs: Vec<CarLog> = sc
            .cars
            .iter()
            .map(|c| CarLog {
                name: c.name.clone(),
                ..CarLog::default()
            })
            .collect();
        for (i, l) in logs.iter_mut().enumerate() {
            l.push(&world, i, 0.0);
        }
        let position = |w: &World| w.race().order().iter().position(|&i| i == ego).unwrap_or(0) + 1;
        let position_start = position(&world);
        let distance_start = world.race().distance(ego);
        let bench = match &sc.planner_bench {
            Some(b) => Some(self.bench_planner(&world, &mut agents, ego, b)?),
            None => None,
        };
        let steps = match (&sc.raceline, bench.is_some()) {
            (_, true) => 0,
            (Some(r), _) if !r.flying_lap => 0,
            _ => (sc.duration / sc.dt).round() as usize,
        };
        let mut commands: Vec<Command> = Vec::with_capacity(sc.cars.len());
        let (mut peak_t, mut peak_b, mut peak_plan) = (0.0_f64, 0.0_f64, 0.0_f64);
        // Per car: planning cycles seen, and the latest chosen plan's true utilisation.
        let mut cycles: Vec<u64> = agents
            .iter()
            .map(|a| a.as_ref().map_or(0, |a| a.cycles()))
            .collect();
        let mut plan_u = vec![0.0; sc.cars.len()];
        let (mut slides, mut contacts, mut off_s) = (0u32, 0u32, 0.0);
        let mut spin_time = None;
        let mut flying = None;
        let mut entry_speed = None;
        let (mut n_min, mut n_max, mut n_sum, mut n_cnt) =
            (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        let mut last_progress = 0.0;
        let mut prev_s = world.car(ego).signals().s;
        for k in 0..steps {
            step_agents(
                &mut world,
                &mut agents,
                &mut |_, _| Command::Idle,
                &mut commands,
            )?;
            let sig = *world.car(ego).signals();
            for (i, a) in agents.iter().enumerate() {
                if let Some(a) = a
                    && a.cycles() != cycles[i]
                {
                    cycles[i] = a.cycles();
                    let p = a.planner();
                    let u = p.candidate_utilisation(p.stats().chosen, GripSource::Map(&self.truth));
                    // Against the full limits: the planner's relative margin scales them.
                    plan_u[i] = u.unwrap_or(0.0) * (1.0 - sc.cars[i].gg_margin);
                }
            }
            peak_plan = peak_plan.max(plan_u[ego]);
            peak_t = peak_t.max(sig.utilisation_true);
            peak_b = peak_b.max(sig.utilisation_belief);
            if world.off_track(ego) {
                off_s += sc.dt;
            }
            for e in world.events() {
                match e.kind {
                    EventKind::Lap { time, .. } if e.car == ego && flying.is_none() => {
                        flying = Some(time)
                    }
                    EventKind::SlideStart if e.car == ego => slides += 1,
                    EventKind::Collision { other, .. } if e.car == ego || other == ego => {
                        contacts += 1
                    }
                    _ => {}
                }
            }
            if let Some((a, b)) = sc.metrics.turn {
                if entry_speed.is_none() && crossed(prev_s, sig.s, a, self.track.length()) {
                    entry_speed = Some(sig.speed);
                }
                if in_window(sig.s, a, b) {
                    n_min = n_min.min(sig.n);
                    n_max = n_max.max(sig.n);
                    n_sum += sig.n;
                    n_cnt += 1;
                }
            }
            prev_s = sig.s;
            let lap_done = sc.raceline.is_some() && flying.is_some();
            let last = k + 1 == steps || sig.spun || lap_done;
            if (k + 1) % sc.log_every == 0 || last {
                for (i, l) in logs.iter_mut().enumerate() {
                    l.push(&world, i, plan_u[i]);
                }
            }
            if world.time() - last_progress >= 1.0 {
                last_progress = world.time();
                progress(world.time());
            }
            if sig.spun {
                spin_time = Some(world.time());
                break;
            }
            if lap_done {
                break;
            }
        }
        let position_end = position(&world);
        let covered = world.race().distance(ego) - distance_start;
        let order = world.race().order();
        let gap_behind_m = match order.iter().position(|&i| i == ego) {
            Some(p) if p + 1 < order.len() => {
                world.race().distance(ego) - world.race().distance(order[p + 1])
            }
            _ => -1.0,
        };
        let spun = spin_time.is_some();
        let turn = n_cnt > 0;
        Ok(RunResult {
            belief: rd.name.clone(),
            ego: sc.cars[ego].name.clone(),
            spun,
            spin_time,
            peak_true_utilisation: peak_t,
            peak_belief_utilisation: peak_b,
            peak_planned_true_utilisation: peak_plan,
            entry_speed_mps: entry_speed,
            turn_n_min: turn.then_some(n_min),
            turn_n_max: turn.then_some(n_max),
            turn_n_mean: turn.then(|| n_sum / n_cnt as f64),
            passed: !spun && position_end < position_start,
            position_start,
            position_end,
            gap_behind_m,
            slides,
            contacts,
            off_track_s: off_s,
            sim_time: world.time(),
            mean_speed_mps: if world.time() > 0.0 {
                covered / world.time()
            } else {
                0.0
            },
            plan_cycles: agents[ego].as_ref().map_or(0, |a| a.cycles()),
            offline_lap_time_s: offline.map(|o| o.0),
            offline_solve_time_s: offline.map(|o| o.1),
            flying_lap_time_s: flying,
            cycle_ms_with_gripmap: bench.as_ref().map(|b| b.cycle_ms_with_gripmap),
            cycle_ms_without_gripmap: bench.as_ref().map(|b| b.cycle_ms_without_gripmap),
            overhead_ratio: bench.as_ref().map(|b| b.overhead_ratio),
            candidates_points: bench.as_ref().map(|b| (b.candidates, b.points)),
            cars: logs,
        })
    }
}

/// The distance a racing line keeps from the track edges [m].
pub const LINE_EDGE: f64 = 1.5;

/// The lateral offsets `[lo, hi]` a constant racing line may take on `track`: [`LINE_EDGE`]
/// inside both edges at every node.
pub fn line_band(track: &Track) -> (f64, f64) {
    let nodes = track.nodes();
    let lo = nodes
        .w_right
        .iter()
        .fold(f64::NEG_INFINITY, |a, &w| a.max(w))
        + LINE_EDGE;
    let hi = nodes.w_left.iter().fold(f64::INFINITY, |a, &w| a.min(w)) - LINE_EDGE;
    (lo, hi)
}

/// Whether going from `s0` to `s1` (forward, at most half a lap) passes `a`, seam-aware.
fn crossed(s0: f64, s1: f64, a: f64, len: f64) -> bool {
    let d = (s1 - s0).rem_euclid(len);
    if d > 0.5 * len {
        return false;
    }
    let da = (a - s0).rem_euclid(len);
    da > 0.0 && da <= d
}

/// Whether `s` lies in `[a, b]` (wrapping over the seam when `b < a`).
fn in_window(s: f64, a: f64, b: f64) -> bool {
    if a <= b {
        s >= a && s <= b
    } else {
        s >= a || s <= b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_and_windows_wrap_over_the_seam() {
        assert!(crossed(99.0, 1.0, 0.5, 100.0));
        assert!(crossed(10.0, 12.0, 11.0, 100.0));
        assert!(!crossed(10.0, 12.0, 13.0, 100.0));
        assert!(!crossed(12.0, 10.0, 11.0, 100.0)); // backwards
        assert!(in_window(95.0, 90.0, 5.0) && in_window(2.0, 90.0, 5.0));
        assert!(!in_window(50.0, 90.0, 5.0));
    }
}
