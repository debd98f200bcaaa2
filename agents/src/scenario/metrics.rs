//! What a run measures: the typed metrics of the measured car ([`RunMetrics`], filled by the
//! [`MetricsObserver`]), the per-car logs ([`CarLog`], the [`LogObserver`]), and the run's
//! result ([`RunResult`]).

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use griprace_env_core::error::Result;
use griprace_env_core::gripmap::GripMap;
use griprace_env_core::race_loop::{Driver, Flow, Observer, StepView};
use griprace_env_core::world::{EventKind, World};

use crate::driver::PlannerAgent;
use crate::env::ExternalDriver;
use crate::planner::GripSource;
use crate::planner::bench::PlannerBench;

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
    pub(crate) fn push(&mut self, world: &World, i: usize, planned_true: f64) {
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

/// Whether going from `s0` to `s1` (forward, at most half a lap) passes `a`, seam-aware.
pub(crate) fn crossed(s0: f64, s1: f64, a: f64, len: f64) -> bool {
    let d = (s1 - s0).rem_euclid(len);
    if d > 0.5 * len {
        return false;
    }
    let da = (a - s0).rem_euclid(len);
    da > 0.0 && da <= d
}

/// Whether `s` lies in `[a, b]` (wrapping over the seam when `b < a`).
pub(crate) fn in_window(s: f64, a: f64, b: f64) -> bool {
    if a <= b {
        s >= a && s <= b
    } else {
        s >= a || s <= b
    }
}

/// The latest chosen plan's peak utilisation on the ground truth, per car: recomputed after
/// each planning cycle of a car driven by a [`PlannerAgent`] (directly or behind an
/// [`ExternalDriver`] in `target` mode); 0 for other drivers and before the first plan.
///
/// Clones share one state: the [`MetricsObserver`] and the [`LogObserver`] of a run both call
/// [`PlanWatch::update`] and the second call of a step finds nothing new, so each chosen plan is
/// evaluated on the truth once.
#[derive(Debug, Clone)]
pub struct PlanWatch(Rc<RefCell<WatchState>>);

#[derive(Debug)]
struct WatchState {
    truth: Arc<GripMap>,
    margins: Vec<f64>,
    cycles: Vec<u64>,
    plan_u: Vec<f64>,
}

/// The planner agent behind a driver, if any.
pub fn planner_of<D: Driver + ?Sized>(d: &D) -> Option<&PlannerAgent> {
    let any = d.as_any()?;
    if let Some(p) = any.downcast_ref::<PlannerAgent>() {
        return Some(p);
    }
    any.downcast_ref::<ExternalDriver>()
        .and_then(|e| e.planner())
}

impl PlanWatch {
    /// A watch of `drivers` against `truth`; `margins[i]`: the relative g-g-g-v margin of car
    /// `i`'s planner (taken out: the utilisation is against the full limits).
    pub fn new<D: Driver>(truth: Arc<GripMap>, margins: Vec<f64>, drivers: &[D]) -> PlanWatch {
        let cycles = drivers
            .iter()
            .map(|d| planner_of(d).map_or(0, |a| a.cycles()))
            .collect();
        PlanWatch(Rc::new(RefCell::new(WatchState {
            truth,
            plan_u: vec![0.0; margins.len()],
            margins,
            cycles,
        })))
    }

    /// Catches up with the planning cycles of `drivers` (nothing to do when a clone already
    /// did this step).
    pub fn update<D: Driver>(&self, drivers: &[D]) {
        let mut w = self.0.borrow_mut();
        let w = &mut *w;
        for (i, d) in drivers.iter().enumerate() {
            if let Some(a) = planner_of(d)
                && a.cycles() != w.cycles[i]
            {
                w.cycles[i] = a.cycles();
                let p = a.planner();
                let u = p.candidate_utilisation(p.stats().chosen, GripSource::Map(&w.truth));
                // Against the full limits: the planner's relative margin scales them.
                w.plan_u[i] = u.unwrap_or(0.0) * (1.0 - w.margins[i]);
            }
        }
    }

    /// Car `i`'s latest planned true utilisation.
    pub fn get(&self, i: usize) -> f64 {
        self.0.borrow().plan_u[i]
    }
}

/// The measured car's metrics while a run goes on (one typed struct; the run's end adds the
/// positions and distances, [`MetricsObserver::result`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunMetrics {
    /// Highest true utilisation.
    pub peak_true: f64,
    /// Highest believed utilisation.
    pub peak_belief: f64,
    /// Highest planned true utilisation ([`PlanWatch`]).
    pub peak_planned: f64,
    /// Slides started.
    pub slides: u32,
    /// Collisions it took part in.
    pub contacts: u32,
    /// Time off the track [s].
    pub off_track_s: f64,
    /// Time of the spin [s].
    pub spin_time: Option<f64>,
    /// First full lap's time [s].
    pub flying_lap: Option<f64>,
    /// Speed at the corner entry [m/s].
    pub entry_speed: Option<f64>,
    /// Lateral offsets in the corner: min, max, sum, count.
    pub turn_n: (f64, f64, f64, usize),
}

/// The race-loop observer of a scenario run: the measured car's [`RunMetrics`]; stops the run
/// when it spins, or after its first full lap in a raceline scenario.
#[derive(Debug, Clone)]
pub struct MetricsObserver {
    ego: usize,
    dt: f64,
    turn: Option<(f64, f64)>,
    stop_after_lap: bool,
    track_length: f64,
    prev_s: f64,
    position_start: usize,
    distance_start: f64,
    watch: PlanWatch,
    /// The metrics so far.
    pub metrics: RunMetrics,
}

fn position(world: &World, ego: usize) -> usize {
    world
        .race()
        .order()
        .iter()
        .position(|&i| i == ego)
        .unwrap_or(0)
        + 1
}

impl MetricsObserver {
    /// Watches car `ego` of `world` (its start state) from now on; `turn`: the corner of the
    /// scenario's metrics; `stop_after_lap`: a raceline's flying lap.
    pub fn new(
        world: &World,
        ego: usize,
        turn: Option<(f64, f64)>,
        stop_after_lap: bool,
        watch: PlanWatch,
    ) -> MetricsObserver {
        MetricsObserver {
            ego,
            dt: world.dt(),
            turn,
            stop_after_lap,
            track_length: world.track().length(),
            prev_s: world.car(ego).signals().s,
            position_start: position(world, ego),
            distance_start: world.race().distance(ego),
            watch,
            metrics: RunMetrics {
                turn_n: (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0),
                ..RunMetrics::default()
            },
        }
    }

    /// The run's result from the world at its end (`plan_cycles`: the measured car's planning
    /// cycles; the offline raceline and the planner bench as measured before the run).
    #[allow(clippy::too_many_arguments)]
    pub fn result(
        &self,
        world: &World,
        run: &str,
        ego_name: &str,
        plan_cycles: u64,
        offline: Option<(f64, f64)>,
        bench: Option<&PlannerBench>,
        cars: Vec<CarLog>,
    ) -> RunResult {
        let (ego, m) = (self.ego, &self.metrics);
        let position_end = position(world, ego);
        let covered = world.race().distance(ego) - self.distance_start;
        let order = world.race().order();
        let gap_behind_m = match order.iter().position(|&i| i == ego) {
            Some(p) if p + 1 < order.len() => {
                world.race().distance(ego) - world.race().distance(order[p + 1])
            }
            _ => -1.0,
        };
        let spun = m.spin_time.is_some();
        let (n_min, n_max, n_sum, n_cnt) = m.turn_n;
        let turn = n_cnt > 0;
        RunResult {
            belief: run.to_string(),
            ego: ego_name.to_string(),
            spun,
            spin_time: m.spin_time,
            peak_true_utilisation: m.peak_true,
            peak_belief_utilisation: m.peak_belief,
            peak_planned_true_utilisation: m.peak_planned,
            entry_speed_mps: m.entry_speed,
            turn_n_min: turn.then_some(n_min),
            turn_n_max: turn.then_some(n_max),
            turn_n_mean: turn.then(|| n_sum / n_cnt as f64),
            passed: !spun && position_end < self.position_start,
            position_start: self.position_start,
            position_end,
            gap_behind_m,
            slides: m.slides,
            contacts: m.contacts,
            off_track_s: m.off_track_s,
            sim_time: world.time(),
            mean_speed_mps: if world.time() > 0.0 {
                covered / world.time()
            } else {
                0.0
            },
            plan_cycles,
            offline_lap_time_s: offline.map(|o| o.0),
            offline_solve_time_s: offline.map(|o| o.1),
            flying_lap_time_s: m.flying_lap,
            cycle_ms_with_gripmap: bench.map(|b| b.cycle_ms_with_gripmap),
            cycle_ms_without_gripmap: bench.map(|b| b.cycle_ms_without_gripmap),
            overhead_ratio: bench.map(|b| b.overhead_ratio),
            candidates_points: bench.map(|b| (b.candidates, b.points)),
            cars,
        }
    }
}

impl<D: Driver> Observer<D> for MetricsObserver {
    fn on_step(&mut self, step: &StepView<'_, D>) -> Result<Flow> {
        let (world, ego) = (step.world, self.ego);
        let m = &mut self.metrics;
        let sig = *world.car(ego).signals();
        self.watch.update(step.drivers);
        m.peak_planned = m.peak_planned.max(self.watch.get(ego));
        m.peak_true = m.peak_true.max(sig.utilisation_true);
        m.peak_belief = m.peak_belief.max(sig.utilisation_belief);
        if world.off_track(ego) {
            m.off_track_s += self.dt;
        }
        for e in world.events() {
            match e.kind {
                EventKind::Lap { time, .. } if e.car == ego && m.flying_lap.is_none() => {
                    m.flying_lap = Some(time)
                }
                EventKind::SlideStart if e.car == ego => m.slides += 1,
                EventKind::Collision { other, .. } if e.car == ego || other == ego => {
                    m.contacts += 1
                }
                _ => {}
            }
        }
        if let Some((a, b)) = self.turn {
            if m.entry_speed.is_none() && crossed(self.prev_s, sig.s, a, self.track_length) {
                m.entry_speed = Some(sig.speed);
            }
            if in_window(sig.s, a, b) {
                let t = &mut m.turn_n;
                t.0 = t.0.min(sig.n);
                t.1 = t.1.max(sig.n);
                t.2 += sig.n;
                t.3 += 1;
            }
        }
        self.prev_s = sig.s;
        if sig.spun {
            m.spin_time = Some(world.time());
            return Ok(Flow::Stop);
        }
        let lap_done = self.stop_after_lap && m.flying_lap.is_some();
        Ok(if lap_done { Flow::Stop } else { Flow::Continue })
    }
}

/// The race-loop observer of the per-car logs: a row every `every` steps (and the start and,
/// with [`LogObserver::finish`], the end).
#[derive(Debug, Clone)]
pub struct LogObserver {
    every: u64,
    last: u64,
    step: u64,
    watch: PlanWatch,
    /// The logs, one per car.
    pub logs: Vec<CarLog>,
}

impl LogObserver {
    /// Logs of the cars `names` of `world`, starting with its current state.
    pub fn new(world: &World, names: &[String], every: usize, watch: PlanWatch) -> LogObserver {
        let mut logs: Vec<CarLog> = names
            .iter()
            .map(|n| CarLog {
                name: n.clone(),
                ..CarLog::default()
            })
            .collect();
        for (i, l) in logs.iter_mut().enumerate() {
            l.push(world, i, 0.0);
        }
        LogObserver {
            every: every as u64,
            last: 0,
            step: 0,
            watch,
            logs,
        }
    }

    fn push(&mut self, world: &World) {
        for (i, l) in self.logs.iter_mut().enumerate() {
            l.push(world, i, self.watch.get(i));
        }
        self.last = self.step;
    }

    /// Adds the final row unless the last step was logged; returns the logs.
    pub fn finish(mut self, world: &World) -> Vec<CarLog> {
        if self.step != self.last {
            self.push(world);
        }
        self.logs
    }
}

impl<D: Driver> Observer<D> for LogObserver {
    fn on_step(&mut self, step: &StepView<'_, D>) -> Result<Flow> {
        self.watch.update(step.drivers);
        self.step += 1;
        if self.step.is_multiple_of(self.every) {
            self.push(step.world);
        }
        Ok(Flow::Continue)
    }
}

/// The race-loop observer of progress: calls `f(offset + t)` about every simulated second.
pub struct ProgressObserver<'a> {
    f: &'a mut dyn FnMut(f64),
    last: f64,
    /// Added to the world's time (a session's earlier episodes).
    pub offset: f64,
}

impl<'a> ProgressObserver<'a> {
    /// Progress reports to `f`.
    pub fn new(f: &'a mut dyn FnMut(f64)) -> ProgressObserver<'a> {
        ProgressObserver {
            f,
            last: 0.0,
            offset: 0.0,
        }
    }

    /// After a world reset: the world's clock starts again at 0.
    pub fn restart(&mut self, offset: f64) {
        self.offset = offset;
        self.last = 0.0;
    }
}

impl<D> Observer<D> for ProgressObserver<'_> {
    fn on_step(&mut self, step: &StepView<'_, D>) -> Result<Flow> {
        let t = step.world.time();
        if t - self.last >= 1.0 {
            self.last = t;
            (self.f)(self.offset + t);
        }
        Ok(Flow::Continue)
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
