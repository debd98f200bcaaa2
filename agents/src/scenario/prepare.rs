//! A scenario prepared to run: its track, ground truth, g-g-g-v look-ups, and per run the world,
//! the cars' racing lines and their planner agents.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gg::{Edge, GgLookup, GgTables, av21_tables};
use griprace_env_core::gripmap::spec::MapSpec;
use griprace_env_core::gripmap::{GripMap, RandomField, RefLine, THETA_MAX, THETA_MIN};
use griprace_env_core::track::{Track, load_track};
use griprace_env_core::vehicle::VehicleParams;
use griprace_env_core::world::start::{Placement, StartConfig};
use griprace_env_core::world::{World, WorldConfig};

use super::spec::{BeliefDef, CarDef, EstimateSpec, RacelineDef, RunDef, Scenario};
use crate::driver::{AgentConfig, PlannerAgent};
use crate::planner::RacingLine;
use crate::raceline::ocp::optimize_from;
use crate::raceline::{Raceline, RacelineOptions, speed_profile};

/// Where relative track paths and `data:` paths point.
#[derive(Debug, Clone, Default)]
pub struct Paths {
    /// Directory of the scenario file (relative track paths).
    pub base: Option<PathBuf>,
    /// The data directory (`data:` paths); none: `$GRIPRACE_DATA`.
    pub data: Option<PathBuf>,
}

impl Paths {
    pub(crate) fn track(&self, spec: &str) -> Result<Track> {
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

/// The prefix of a shipped map's path in a `kind = "file"` belief (`"builtin:NAME"`, see
/// [`super::builtin_map`]).
pub const BUILTIN_MAP: &str = "builtin:";

/// Node spacing of the speed profiles of constant-offset racing lines [m].
pub(crate) const LINE_DS: f64 = 2.0;

/// The default relative g-g-g-v margin of the racing lines' speed profiles.
pub const LINE_MARGIN: f64 = 0.1;

/// The world and the agents of one run, built by [`Prepared::setup`].
pub(crate) struct Setup {
    pub(crate) world: World,
    pub(crate) agents: Vec<PlannerAgent>,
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
    pub(crate) scenario: Scenario,
    pub(crate) track: Arc<Track>,
    pub(crate) truth: Arc<GripMap>,
    pub(crate) tables: Arc<GgTables>,
    pub(crate) gg: GgLookup,
    pub(crate) gg_line: GgLookup,
    /// The run of `truth_around` and the ego's offline raceline in it (the truth's reference
    /// line; that run reuses it).
    pub(crate) truth_line: Option<(String, Arc<Raceline>)>,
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
                .map_err(|e| e.context(format!("track_smoothing = {l}")))?;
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
        let tables = match tables {
            Some(t) => t,
            None => av21_tables()?,
        };
        let (n_ref, truth_line) = match &scenario.truth_around {
            Some(run) => {
                let line = truth_line(&scenario, run, &track, &tables)
                    .map_err(|e| e.context(format!("truth_around = {run:?}")))?;
                let rl = RefLine::new(line.s.clone(), line.n.clone(), len)?;
                (rl, Some((run.clone(), Arc::new(line))))
            }
            None => (RefLine::constant(0.0), None),
        };
        let truth = Arc::new(scenario.truth.build(&track, &n_ref, "truth")?);
        let gg = GgLookup::new(&tables, 0.0, Edge::Clamp)?;
        let gg_line = GgLookup::new(&tables, LINE_MARGIN, Edge::Clamp)?;
        let prepared = Prepared {
            scenario,
            track,
            truth,
            tables,
            gg,
            gg_line,
            truth_line,
        };
        // Every run's beliefs are built once now: a bad one fails the file at load, naming the
        // run and the car, not when its run starts after the others have finished.
        for rd in &prepared.scenario.runs {
            for c in &prepared.scenario.cars {
                prepared
                    .belief_in(rd, c)
                    .map_err(|e| e.context(format!("run {:?} belief of {:?}", rd.name, c.name)))?;
            }
        }
        Ok(prepared)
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

    /// The run named by `truth_around` and the ego's offline raceline in it, the truth's
    /// reference line (none without `truth_around`).
    pub fn truth_line(&self) -> Option<(&str, &Raceline)> {
        self.truth_line
            .as_ref()
            .map(|(run, line)| (run.as_str(), line.as_ref()))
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
                // θ = 1 on the truth's grid.
                Some(Arc::new(GripMap::uniform(*self.truth.grid(), 1.0)?))
            }
            BeliefDef::Estimate(e) => Some(Arc::new(
                estimate(&self.truth, &e.estimate).map_err(|e| e.context(what))?,
            )),
            BeliefDef::Map(m) => Some(Arc::new(match m.as_ref() {
                MapSpec::File(f) if f.path.starts_with(BUILTIN_MAP) => {
                    let map = super::builtin_map(&f.path[BUILTIN_MAP.len()..])
                        .map_err(|e| e.context(what))?;
                    map.check_track(&self.track)
                        .map_err(|e| e.context(format!("{what} ({})", f.path)))?;
                    map
                }
                spec => spec.build(&self.track, &RefLine::constant(0.0), what)?,
            })),
        })
    }

    /// The planner agent of car `i` (`c`) following `line`.
    pub(crate) fn agent(
        &self,
        world: &World,
        i: usize,
        c: &CarDef,
        line: RacingLine,
    ) -> Result<PlannerAgent> {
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
            .map_err(|e| e.context(format!("car {:?}", c.name)))
    }

    /// The world and the agents of run `rd`; `ego_belief` replaces the measured car's belief
    /// (a learner's first map).
    pub(crate) fn setup(&self, rd: &RunDef, ego_belief: Option<Arc<GripMap>>) -> Result<Setup> {
        let sc = &self.scenario;
        let rd_name = rd.name.clone();
        let params = VehicleParams::av21();
        let ego = self.ego();
        let mut specs = Vec::with_capacity(sc.cars.len());
        let mut beliefs = Vec::with_capacity(sc.cars.len());
        for (i, c) in sc.cars.iter().enumerate() {
            let belief = match (&ego_belief, i == ego) {
                (Some(b), true) => Some(b.clone()),
                _ => self.belief_in(rd, c)?,
            };
            let mut spec = c.model.spec();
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
                let opts = raceline_options(rd, c);
                let line = match &self.truth_line {
                    Some((run, line)) if *run == rd_name => line.as_ref().clone(),
                    tl => {
                        let start = tl.as_ref().filter(|_| rd.start_from_truth_line);
                        let b = beliefs[i].as_deref();
                        match start {
                            Some((_, l)) => optimize_from(
                                &self.track,
                                &self.tables,
                                b,
                                &params,
                                &opts,
                                &l.s,
                                &l.n,
                            )
                            .map(|(r, _)| r),
                            None => crate::raceline::optimize(
                                &self.track,
                                &self.tables,
                                b,
                                &params,
                                &opts,
                            ),
                        }
                        .map_err(|e| e.context(format!("car {:?} offline raceline", c.name)))?
                    }
                };
                offline = Some((line.lap_time, line.solve_time_s));
                ego_line = (line.n.clone(), rd.ds);
                let rl = RacingLine::new(&self.track, &line)?;
                agents.push(self.agent(&world, i, c, rl)?);
                continue;
            }
            // A constant offset (checked against the narrowest point in `Prepared::new`): a
            // line clamped node by node would kink where the track narrows, and the kink's
            // curvature spikes would brake the speed profile.
            let nodes = crate::raceline::profile::grid(&self.track, LINE_DS).len();
            let n_line = vec![c.line_offset; nodes];
            let rl = self
                .profile_line(c, beliefs[i].as_deref(), &n_line, LINE_DS)
                .map_err(|e| e.context(format!("car {:?} racing line", c.name)))?;
            if i == ego {
                ego_line = (n_line, LINE_DS);
            }
            agents.push(self.agent(&world, i, c, rl)?);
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
        let line = self.line_profile(c, belief, n_line, ds)?;
        RacingLine::new(&self.track, &line)
    }

    /// The offline racing line of car `car` (default: the measured car) in run `run` of a race
    /// scenario: its constant-offset path with the speed profile under its belief (what its
    /// planner follows; a raceline scenario's OCP line is not built here).
    pub fn racing_line_of(&self, run: &str, car: Option<&str>) -> Result<Raceline> {
        let sc = &self.scenario;
        let belief = self.belief_of(run, car)?;
        let c = match car {
            Some(name) => sc.cars.iter().find(|c| c.name == name),
            None => sc.cars.get(self.ego()),
        }
        .ok_or_else(|| Error::invalid(format!("scenario {:?} has no car {car:?}", sc.name)))?;
        let nodes = crate::raceline::profile::grid(&self.track, LINE_DS).len();
        self.line_profile(c, Some(&belief), &vec![c.line_offset; nodes], LINE_DS)
            .map_err(|e| e.context(format!("car {:?} racing line", c.name)))
    }

    /// The speed profile of car `c` along `n_line` under `belief` (see [`Self::profile_line`]).
    fn line_profile(
        &self,
        c: &CarDef,
        belief: Option<&GripMap>,
        n_line: &[f64],
        ds: f64,
    ) -> Result<Raceline> {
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
        speed_profile(
            &self.track,
            gg,
            belief,
            &VehicleParams::av21(),
            n_line,
            &opts,
        )
    }
}

/// The belief `e` makes of `truth` (see [`EstimateSpec`]): on the truth's grid (its first
/// channel), θ_true +
/// bias + a zero-mean Gaussian field, clipped to [`THETA_MIN`, `THETA_MAX`].
pub fn estimate(truth: &GripMap, e: &EstimateSpec) -> Result<GripMap> {
    let grid = *truth.grid();
    let field = GripMap::random_field(
        grid,
        &RandomField {
            seed: e.seed,
            corr_length: e.corr_length,
            mean: 1.0,
            std: e.std,
            min: THETA_MIN,
            max: THETA_MAX,
        },
    )?;
    let theta = truth
        .channel(0)
        .iter()
        .zip(field.theta())
        .map(|(t, f)| (t + e.bias + (f - 1.0)).clamp(THETA_MIN, THETA_MAX))
        .collect();
    GripMap::from_array(grid, vec![truth.channels()[0].clone()], theta)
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

/// The offline raceline options of car `c` in a raceline scenario `rd`.
fn raceline_options(rd: &RacelineDef, c: &CarDef) -> RacelineOptions {
    RacelineOptions {
        ds: rd.ds,
        gg_margin: rd.gg_margin,
        v_max: Some(c.planner.v_max),
        ..RacelineOptions::default()
    }
}

/// The ego's offline raceline in run `run` of `sc` (checked by `Scenario::validate`: a
/// raceline scenario, the ego's belief there a map of its own), for `truth_around`.
fn truth_line(sc: &Scenario, run: &str, track: &Track, tables: &GgTables) -> Result<Raceline> {
    let rd = sc.run_def(run)?;
    let (Some(def), Some(c)) = (&sc.raceline, sc.ego_def()) else {
        return Err(Error::invalid("needs a raceline scenario"));
    };
    let Some(BeliefDef::Map(m)) = rd.beliefs.get(&c.name).or(c.belief.as_ref()) else {
        return Err(Error::invalid(format!(
            "run {run:?} must give the ego a map of its own"
        )));
    };
    let belief = m.as_ref().build(
        track,
        &RefLine::constant(0.0),
        &format!("run {run:?} belief of {:?}", c.name),
    )?;
    crate::raceline::optimize(
        track,
        tables,
        Some(&belief),
        &VehicleParams::av21(),
        &raceline_options(def, c),
    )
}
