//! The scenario file format: [`Scenario`] and its parts, parsed from TOML (unknown keys
//! rejected, messages naming the file, line and key) and checked by [`Scenario::validate`].

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gripmap::spec::MapSpec;
use griprace_env_core::race_loop::ModelKind;

use super::FORMAT_VERSION;
use super::metrics::METRICS;
use super::prepare::LINE_MARGIN;
use crate::learn::EstimatorConfig;
use crate::planner::PlannerConfig;

pub use super::expect::ExpectDef;

/// What kind of scenario a file is ([`Scenario::kind`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScenarioKind<'a> {
    /// A race: every run simulates `duration` seconds.
    Race,
    /// An offline raceline and (optionally) a flying lap on it.
    Raceline(&'a RacelineDef),
    /// A timing of the ego's planner with and without the GripMap look-ups.
    PlannerBench(&'a PlannerBenchDef),
    /// Online grip learning sessions.
    Learning(&'a LearningDef),
}

fn default_model() -> ModelKind {
    ModelKind::SingleTrack
}
fn default_dt() -> f64 {
    0.01
}
fn default_period() -> f64 {
    0.1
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
    /// The ground-truth GripMap (the env's map spec; its reference line is the centre line
    /// unless `truth_around` names a run).
    pub truth: MapSpec,
    /// A raceline scenario's ground truth built around the ego's offline raceline under this
    /// run's belief (a map of its own, e.g. a uniform θ) instead of the centre line: e.g. a
    /// `plateau` of full grip on the uniform-model racing line and less off it, the GripMap
    /// paper's rubbered-in line with debris beside it. That run reuses the line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth_around: Option<String>,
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
    pub learning: Option<LearningDef>,
    /// What the results must show (`[[expect]]`): checked by [`Scenario::check`].
    #[serde(default, rename = "expect", skip_serializing_if = "Vec::is_empty")]
    pub expect: Vec<ExpectDef>,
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
    /// Start the other runs' OCP from the raceline of the `truth_around` run (false: from the
    /// band centre, as every OCP without a start). On a patchy map the solver converges many
    /// times faster from a line near the optimum, and may end in another local optimum.
    #[serde(default)]
    pub start_from_truth_line: bool,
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
    pub model: ModelKind,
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
    /// `{ estimate = { ... } }`: the ground truth as an estimator would know it (an error
    /// field added, [`EstimateSpec`]).
    Estimate(EstimateDef),
    /// A map of its own.
    Map(Box<MapSpec>),
}

/// The table `{ estimate = { ... } }` of a [`BeliefDef::Estimate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateDef {
    /// The estimate's error.
    pub estimate: EstimateSpec,
}

fn estimate_std() -> f64 {
    0.03
}
fn estimate_corr() -> f64 {
    40.0
}

/// An estimate of the ground truth: θ_true + `bias` + a smooth Gaussian error field (standard
/// deviation `std`, correlation length `corr_length`, from `seed`), clipped to [0, 3] — the
/// belief a grip estimator leaves after some laps, neither the truth nor unrelated to it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateSpec {
    /// Standard deviation of the error (0.03), in [0, 0.5].
    #[serde(default = "estimate_std")]
    pub std: f64,
    /// Correlation length of the error [m] (40), in [1, 1000].
    #[serde(default = "estimate_corr")]
    pub corr_length: f64,
    /// A constant offset (0; negative: a conservative estimate), in [-0.5, 0.5].
    #[serde(default)]
    pub bias: f64,
    /// Seed of the error field (0).
    #[serde(default)]
    pub seed: u64,
}

impl EstimateSpec {
    /// Checks the ranges; `what` names the field.
    pub fn validate(&self, what: &str) -> Result<()> {
        let bad = |k: &str, v: f64, r: &str| {
            Err(Error::invalid(format!(
                "{what}.estimate.{k} = {v} must lie in {r}"
            )))
        };
        if !(self.std.is_finite() && (0.0..=0.5).contains(&self.std)) {
            return bad("std", self.std, "[0, 0.5]");
        }
        if !(self.corr_length.is_finite() && (1.0..=1000.0).contains(&self.corr_length)) {
            return bad("corr_length", self.corr_length, "[1, 1000] m");
        }
        if !(self.bias.is_finite() && (-0.5..=0.5).contains(&self.bias)) {
            return bad("bias", self.bias, "[-0.5, 0.5]");
        }
        Ok(())
    }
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
    #[serde(default, deserialize_with = "exact_pair")]
    pub turn: Option<(f64, f64)>,
    /// The metrics to report, in order (names from [`METRICS`]); none: every metric a run
    /// has a value for. Results always carry every metric; this selects what tables show.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<Vec<String>>,
}

/// `[a, b]` exactly (serde's tuple reading would drop a third value silently).
fn exact_pair<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<(f64, f64)>, D::Error> {
    let v: Option<Vec<f64>> = Deserialize::deserialize(d)?;
    match v.as_deref() {
        None => Ok(None),
        Some(&[a, b]) => Ok(Some((a, b))),
        Some(v) => Err(serde::de::Error::invalid_length(
            v.len(),
            &"a pair [s_in, s_out]",
        )),
    }
}

fn six() -> usize {
    6
}
fn ten() -> usize {
    10
}

/// The `[learning]` section of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningDef {
    /// Lap attempts per session after the out-lap (6): completed laps and spins.
    #[serde(default = "six")]
    pub laps: usize,
    /// The session stops after this many spins (10).
    #[serde(default = "ten")]
    pub max_spins: usize,
    /// Runs whose measured car learns its belief online (the baseline estimator, the run's
    /// belief as its prior); the other runs keep their belief.
    #[serde(default)]
    pub learn: Vec<String>,
    /// Options of the baseline estimator.
    #[serde(default)]
    pub estimator: EstimatorConfig,
}

impl LearningDef {
    /// Checks every option; the message names it and its range.
    pub fn validate(&self) -> Result<()> {
        if !(1..=200).contains(&self.laps) {
            return Err(Error::invalid(format!(
                "learning.laps = {} must lie in [1, 200]",
                self.laps
            )));
        }
        if !(1..=200).contains(&self.max_spins) {
            return Err(Error::invalid(format!(
                "learning.max_spins = {} must lie in [1, 200]",
                self.max_spins
            )));
        }
        self.estimator
            .validate()
            .map_err(|e| Error::invalid(format!("learning.{e}")))
    }
}

impl Scenario {
    /// Parses TOML text; `origin` names the file in errors (line and field come from the
    /// parser), then [`Scenario::validate`] (every variant too).
    pub fn from_toml(text: &str, origin: &str) -> Result<Scenario> {
        let sc: Scenario =
            toml::from_str(text).map_err(|e| toml_error("scenario", text, origin, &e))?;
        sc.validate()
            .map_err(|e| e.context(format!("scenario {origin}")))?;
        for v in sc.variants.keys() {
            sc.variant(v)
                .map_err(|e| e.context(format!("scenario {origin}")))?;
        }
        Ok(sc)
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = griprace_env_core::error::read_to_string(path)?;
        Scenario::from_toml(&text, &path.display().to_string())
    }

    /// Checks what needs no track: names, models, ranges, and that runs and metrics name
    /// existing cars. Messages name the field ([`Error::Config`]).
    pub fn validate(&self) -> Result<()> {
        self.check_fields().map_err(Error::into_config)
    }

    fn check_fields(&self) -> Result<()> {
        if self.version != FORMAT_VERSION {
            return Err(Error::invalid(format!(
                "version = {}: this build reads version {FORMAT_VERSION}",
                self.version
            )));
        }
        // As the env: at least 0.1 ms, so that a run is at most 3.6·10⁷ steps.
        if !(self.dt.is_finite() && self.dt >= 1e-4 && self.dt <= 0.1) {
            return Err(Error::invalid(format!(
                "dt = {} must lie in [0.0001, 0.1] s",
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
                self.run_def(r).map_err(|e| e.context("learning.learn"))?;
            }
            if self.planner_bench.is_some() {
                return Err(Error::invalid(
                    "a learning scenario ([learning]) cannot be a planner benchmark ([planner_bench]) too",
                ));
            }
        }
        if let Some(run) = &self.truth_around {
            let rd = self.run_def(run).map_err(|e| e.context("truth_around"))?;
            let ego = self.ego_def();
            let own = matches!(
                ego.and_then(|c| rd.beliefs.get(&c.name).or(c.belief.as_ref())),
                Some(BeliefDef::Map(_))
            );
            if self.raceline.is_none() || !own {
                return Err(Error::invalid(format!(
                    "truth_around = {run:?}: needs a raceline scenario ([raceline]) whose run {run:?} gives the ego a map of its own (not \"truth\" or \"none\")"
                )));
            }
        }
        if self.raceline.is_some_and(|r| r.start_from_truth_line) && self.truth_around.is_none() {
            return Err(Error::invalid(
                "raceline.start_from_truth_line = true needs truth_around (the run whose raceline the OCP starts from)",
            ));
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
                .map_err(|e| e.context(format!("{what}.planner")))?;
            if let Some(b) = &c.belief {
                check_belief(b, &format!("{what}.belief"))?;
            }
        }
        // Two cars on one spot would start in contact (an AV21 is 4.9 m × 1.9 m).
        for (j, b) in self.cars.iter().enumerate() {
            for (i, a) in self.cars[..j].iter().enumerate() {
                let (ds, dn) = (b.start.s - a.start.s, b.start.n - a.start.n);
                if ds.abs() < 5.0 && dn.abs() < 2.0 {
                    return Err(Error::invalid(format!(
                        "car[{j}] ({:?}).start overlaps car[{i}] ({:?}): {:.2} m apart along \
                         and {:.2} m across the track (at least 5 m or 2 m needed)",
                        b.name,
                        a.name,
                        ds.abs(),
                        dn.abs()
                    )));
                }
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
        for (k, e) in self.expect.iter().enumerate() {
            e.validate(self, k)?;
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

    /// What kind of scenario it is (a race, a raceline, a planner benchmark or a learning
    /// session), from its `[raceline]`, `[planner_bench]` and `[learning]` sections (at most
    /// one of which [`Scenario::validate`] lets through, a learning raceline aside).
    pub fn kind(&self) -> ScenarioKind<'_> {
        match (&self.learning, &self.planner_bench, &self.raceline) {
            (Some(l), _, _) => ScenarioKind::Learning(l),
            (None, Some(b), _) => ScenarioKind::PlannerBench(b),
            (None, None, Some(r)) => ScenarioKind::Raceline(r),
            (None, None, None) => ScenarioKind::Race,
        }
    }

    pub(crate) fn car_names(&self) -> Vec<&str> {
        self.cars.iter().map(|c| c.name.as_str()).collect()
    }

    /// The measured car's definition (`metrics.ego`, default the first car).
    pub fn ego_def(&self) -> Option<&CarDef> {
        match &self.metrics.ego {
            Some(name) => self.cars.iter().find(|c| &c.name == name),
            None => self.cars.first(),
        }
    }

    /// The run named `name`.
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

/// A TOML error as a parse error at its line of `text` (`origin` names the file, `what` its
/// kind: "scenario", "suite").
pub(crate) fn toml_error(what: &str, text: &str, origin: &str, e: &toml::de::Error) -> Error {
    let start = e.span().map(|r| r.start.min(text.len()));
    let line = start.map_or(0, |s| text[..s].matches('\n').count() + 1);
    // The offending line itself names the key (serde's message does not always).
    let src = start
        .and_then(|_| text.lines().nth(line.saturating_sub(1)))
        .map(|l| format!(" (at `{}`)", l.trim()))
        .unwrap_or_default();
    Error::parse(
        format!("{what} {origin}"),
        line,
        format!("{}{src}", e.message()),
    )
}

fn check_belief(b: &BeliefDef, what: &str) -> Result<()> {
    match b {
        BeliefDef::Named(n) if n == "truth" || n == "none" => Ok(()),
        BeliefDef::Named(n) => Err(Error::invalid(format!(
            "{what} = {n:?}: expected \"truth\", \"none\" or a map table"
        ))),
        BeliefDef::Estimate(e) => e.estimate.validate(what),
        BeliefDef::Map(_) => Ok(()),
    }
}
