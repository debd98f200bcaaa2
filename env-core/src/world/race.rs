//! Race bookkeeping: laps, lap and sector times, positions, gaps, distance.
//!
//! # Progress
//!
//! Every car carries a *progress* `p` [m]: its unwrapped position along the track measured from
//! the start/finish line. At the start a car at arc length `s0` gets
//! `p0 = wrap(s0 − line_s) − L ∈ (−L, 0]`, i.e. every car starts *before* the line (a car placed
//! exactly on the line gets `p0 = 0`). Afterwards `p = k·L + wrap(s − line_s)`, where the turn
//! count k goes up (down) when a step's seam-aware arc-length difference, mapped into
//! `[−L/2, L/2)`, carries the car forwards (backwards) over the line; so driving backwards lowers
//! the progress and the progress carries no summed round-off.
//! [`Race::distance`] is `p − p0`, the signed distance covered since the start.
//!
//! # Timing marks and the racing convention
//!
//! The line sits at progress `k·L` (k = 0, 1, …) and the sector lines at `k·L + o_j`. A mark counts
//! the first time the car's *highest* progress so far reaches it (`≥`): timing starts at the first
//! crossing of the line (k = 0; a car placed exactly on the line starts its timing at t = 0), and
//! lap k is completed at the crossing of `k·L`; the lap time is the time between consecutive
//! crossings. Driving backwards over a line un-counts nothing and counts nothing: the mark is only
//! counted again once the car is past its highest progress, so reversing over the line and then
//! recrossing it forward does not complete a lap. Crossing times are interpolated linearly between
//! the step's previous and new progress, `t = t_prev + frac·(t_new − t_prev)`.
//!
//! # Positions and gaps
//!
//! Cars that have finished rank first, by finish time; the others follow by progress; ties go to
//! the lower car index. Gaps in metres are progress differences. Gaps in seconds are the time since
//! the car ahead passed this car's current progress: every car keeps a bounded history of the
//! times at which its highest progress passed the timing points `q·timing_spacing` (plus its start),
//! interpolated linearly; when the history does not cover the position (e.g. the car ahead started
//! ahead of it and it has not yet reached that car's start, or it lies beyond `gap_history` samples)
//! the gap in seconds is `None`.

use std::collections::VecDeque;

use super::{Event, EventKind, Pose};
use crate::error::{Error, Result};
use crate::track::Track;

/// Options of the race bookkeeping.
#[derive(Debug, Clone, PartialEq)]
pub struct RaceConfig {
    /// Arc length of the start/finish line [m], in `[0, L)` (default 0).
    pub line_s: f64,
    /// Arc lengths of the intermediate sector lines [m], each in `[0, L)` and not on the start/finish
    /// line; any order. Empty (the default): `n_sectors` equal sectors.
    pub sectors: Vec<f64>,
    /// Number of equal sectors when `sectors` is empty (default 3; 1: the lap is one sector).
    pub n_sectors: usize,
    /// Race length in laps: a [`EventKind::Finished`] event once a car completes it (default none).
    pub laps: Option<u32>,
    /// Spacing of the timing points used for the gaps in seconds [m] (default 10).
    pub timing_spacing: f64,
    /// Number of timing samples kept per car for the gaps in seconds (default 10 000, ≥ 2).
    pub gap_history: usize,
}

impl Default for RaceConfig {
    fn default() -> Self {
        RaceConfig {
            line_s: 0.0,
            sectors: Vec::new(),
            n_sectors: 3,
            laps: None,
            timing_spacing: 10.0,
            gap_history: 10_000,
        }
    }
}

impl RaceConfig {
    /// Checks the options that do not depend on the track (the rest is checked by [`Race::new`]).
    pub fn validate(&self) -> Result<()> {
        if !(self.line_s.is_finite() && self.line_s >= 0.0) {
            return Err(Error::invalid(format!(
                "race.line_s must be finite and ≥ 0, got {}",
                self.line_s
            )));
        }
        if let Some(k) = self.sectors.iter().position(|x| !x.is_finite() || *x < 0.0) {
            return Err(Error::invalid(format!(
                "race.sectors[{k}] must be finite and ≥ 0, got {}",
                self.sectors[k]
            )));
        }
        if self.sectors.is_empty() && self.n_sectors == 0 {
            return Err(Error::invalid("race.n_sectors must be ≥ 1, got 0"));
        }
        if self.laps == Some(0) {
            return Err(Error::invalid("race.laps must be ≥ 1 (or none), got 0"));
        }
        if !(self.timing_spacing.is_finite() && self.timing_spacing > 0.0) {
            return Err(Error::invalid(format!(
                "race.timing_spacing must be finite and > 0 m, got {}",
                self.timing_spacing
            )));
        }
        if self.gap_history < 2 {
            return Err(Error::invalid(format!(
                "race.gap_history must be ≥ 2, got {}",
                self.gap_history
            )));
        }
        Ok(())
    }
}

/// The race state of one car.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CarRace {
    /// Progress at the start [m] (see the module docs), in `(−L, 0]`.
    pub start_progress: f64,
    /// Current progress [m].
    pub progress: f64,
    /// Highest progress so far [m].
    pub max_progress: f64,
    /// Time at which the highest progress was reached [s].
    pub max_progress_time: f64,
    /// Completed turns of the wrapped arc length past the line (progress = turns·L + d).
    turns: i64,
    /// Index of the next timing mark (line or sector line) to be counted.
    next_mark: u64,
    /// Laps completed.
    pub laps: u32,
    /// Time of the last line crossing (start of the current lap) [s]; `None` before the first.
    pub lap_start: Option<f64>,
    /// Time at which the current sector started [s].
    sector_start: f64,
    /// Lap times [s], in order.
    pub lap_times: Vec<f64>,
    /// Sector times of the current lap so far [s].
    pub sector_times: Vec<f64>,
    /// Sector times of the last completed lap [s].
    pub last_sector_times: Vec<f64>,
    /// Finish time [s] once the car completed `laps` laps.
    pub finish_time: Option<f64>,
    /// (progress, time) samples at the timing points, increasing in progress.
    history: VecDeque<(f64, f64)>,
    /// Index of the next timing point.
    next_point: i64,
}

/// The race state of all cars.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Race {
    length: f64,
    line_s: f64,
    /// Offsets of the sector lines past the start/finish line [m]: `[0, o_1, …]`.
    marks: Vec<f64>,
    laps_limit: Option<u32>,
    spacing: f64,
    history_cap: usize,
    time: f64,
    cars: Vec<CarRace>,
}

impl Race {
    /// Bookkeeping for `n` cars on `track`; checks the sector lines against the track length.
    pub fn new(track: &Track, cfg: &RaceConfig, n: usize) -> Result<Self> {
        cfg.validate()?;
        let length = track.length();
        if cfg.line_s >= length {
            return Err(Error::invalid(format!(
                "race.line_s must lie in [0, L = {length}) m, got {}",
                cfg.line_s
            )));
        }
        let mut marks = vec![0.0];
        if cfg.sectors.is_empty() {
            marks.extend((1..cfg.n_sectors).map(|j| length * j as f64 / cfg.n_sectors as f64));
        } else {
            for (k, &x) in cfg.sectors.iter().enumerate() {
                if x >= length {
                    return Err(Error::invalid(format!(
                        "race.sectors[{k}] must lie in [0, L = {length}) m, got {x}"
                    )));
                }
                let o = track.wrap_s(x - cfg.line_s);
                if o <= 1e-9 || o >= length - 1e-9 {
                    return Err(Error::invalid(format!(
                        "race.sectors[{k}] = {x} lies on the start/finish line (race.line_s = {})",
                        cfg.line_s
                    )));
                }
                marks.push(o);
            }
            marks.sort_by(f64::total_cmp);
            if let Some(w) = marks.windows(2).find(|w| w[1] - w[0] <= 1e-9) {
                return Err(Error::invalid(format!(
                    "race.sectors: two sector lines coincide at {} m past the line",
                    w[1]
                )));
            }
        }
        Ok(Race {
            length,
            line_s: cfg.line_s,
            marks,
            laps_limit: cfg.laps,
            spacing: cfg.timing_spacing,
            history_cap: cfg.gap_history,
            time: 0.0,
            cars: vec![CarRace::default(); n],
        })
    }

    /// Registers car `i` at its start pose (at t = 0).
    pub fn start(&mut self, i: usize, pose: &Pose) {
        let d = self.wrap(pose.s - self.line_s);
        let turns = if d <= 0.0 { 0 } else { -1 };
        let p0 = turns as f64 * self.length + d;
        let mut c = CarRace {
            turns,
            start_progress: p0,
            progress: p0,
            max_progress: p0,
            max_progress_time: 0.0,
            next_point: (p0 / self.spacing).floor() as i64 + 1,
            ..CarRace::default()
        };
        c.history.push_back((p0, 0.0));
        if p0 == 0.0 {
            // On the line: timing starts now.
            c.lap_start = Some(0.0);
            c.next_mark = 1;
        }
        self.cars[i] = c;
        self.time = 0.0;
    }

    /// Updates car `i` after a step from `prev` (time `t_prev`) to `new` (time `t_new`), pushing
    /// the `Sector`, `Lap` and `Finished` events with their interpolated crossing times.
    pub fn update(
        &mut self,
        i: usize,
        prev: &Pose,
        new: &Pose,
        t_prev: f64,
        t_new: f64,
        events: &mut Vec<Event>,
    ) {
        self.time = self.time.max(t_new);
        let half = 0.5 * self.length;
        // Position past the line, and seam crossings of it, so that the progress is exact
        // (no summed round-off) and a car landing exactly on the line is exactly at k·L.
        let d_prev = self.wrap(prev.s - self.line_s);
        let d_new = self.wrap(new.s - self.line_s);
        let turn = if d_new - d_prev < -half {
            1
        } else if d_new - d_prev >= half {
            -1
        } else {
            0
        };
        let (length, line_s, spacing, cap) =
            (self.length, self.line_s, self.spacing, self.history_cap);
        let nm = self.marks.len() as u64;
        let marks = &self.marks;
        let limit = self.laps_limit;
        let c = &mut self.cars[i];
        let p_prev = c.progress;
        c.turns += turn;
        let p_new = c.turns as f64 * length + d_new;
        c.progress = p_new;
        if p_new <= c.max_progress {
            return;
        }
        let at = |x: f64| {
            let f = ((x - p_prev) / (p_new - p_prev)).clamp(0.0, 1.0);
            (t_prev + f * (t_new - t_prev), prev.n + f * (new.n - prev.n))
        };
        // Timing points for the gaps.
        loop {
            let x = c.next_point as f64 * spacing;
            if x > p_new {
                break;
            }
            c.history.push_back((x, at(x).0));
            if c.history.len() > cap {
                c.history.pop_front();
            }
            c.next_point += 1;
        }
        // Line and sector marks.
        loop {
            let k = c.next_mark / nm;
            let j = (c.next_mark % nm) as usize;
            let x = k as f64 * length + marks[j];
            if x > p_new {
                break;
            }
            let (t, n) = at(x);
            let ev = |kind| Event {
                t,
                car: i,
                s: (line_s + marks[j]).rem_euclid(length),
                n,
                kind,
            };
            if j == 0 {
                if let Some(t0) = c.lap_start {
                    let sector_time = t - c.sector_start;
                    c.sector_times.push(sector_time);
                    events.push(ev(EventKind::Sector {
                        sector: (nm - 1) as u32,
                        time: sector_time,
                    }));
                    c.laps += 1;
                    let lap_time = t - t0;
                    c.lap_times.push(lap_time);
                    c.last_sector_times = std::mem::take(&mut c.sector_times);
                    events.push(ev(EventKind::Lap {
                        lap: c.laps,
                        time: lap_time,
                    }));
                    if limit == Some(c.laps) && c.finish_time.is_none() {
                        c.finish_time = Some(t);
                        events.push(ev(EventKind::Finished));
                    }
                }
                c.lap_start = Some(t);
                c.sector_start = t;
            } else if c.lap_start.is_some() {
                let sector_time = t - c.sector_start;
                c.sector_times.push(sector_time);
                events.push(ev(EventKind::Sector {
                    sector: (j - 1) as u32,
                    time: sector_time,
                }));
                c.sector_start = t;
            }
            c.next_mark += 1;
        }
        c.max_progress = p_new;
        c.max_progress_time = t_new;
    }

    fn wrap(&self, s: f64) -> f64 {
        let w = s.rem_euclid(self.length);
        if w >= self.length { 0.0 } else { w }
    }

    /// Number of cars.
    pub fn n_cars(&self) -> usize {
        self.cars.len()
    }

    /// The full race state of car `i`.
    pub fn car(&self, i: usize) -> &CarRace {
        &self.cars[i]
    }

    /// The latest time seen by [`Race::update`] [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Number of sectors per lap.
    pub fn n_sectors(&self) -> usize {
        self.marks.len()
    }

    /// Arc lengths of the start/finish line followed by the sector lines [m].
    pub fn sector_lines(&self) -> Vec<f64> {
        self.marks
            .iter()
            .map(|o| self.wrap(self.line_s + o))
            .collect()
    }

    /// Laps completed by car `i`.
    pub fn laps(&self, i: usize) -> u32 {
        self.cars[i].laps
    }

    /// Lap times of car `i` [s], in order.
    pub fn lap_times(&self, i: usize) -> &[f64] {
        &self.cars[i].lap_times
    }

    /// The last lap time of car `i` [s].
    pub fn last_lap(&self, i: usize) -> Option<f64> {
        self.cars[i].lap_times.last().copied()
    }

    /// The best lap time of car `i` [s].
    pub fn best_lap(&self, i: usize) -> Option<f64> {
        self.cars[i].lap_times.iter().copied().reduce(f64::min)
    }

    /// Sector times of car `i` in the current lap so far [s].
    pub fn sector_times(&self, i: usize) -> &[f64] {
        &self.cars[i].sector_times
    }

    /// Sector times of car `i` in its last completed lap [s].
    pub fn last_sector_times(&self, i: usize) -> &[f64] {
        &self.cars[i].last_sector_times
    }

    /// Signed distance covered by car `i` since the start [m] (backwards counts negative).
    pub fn distance(&self, i: usize) -> f64 {
        let c = &self.cars[i];
        c.progress - c.start_progress
    }

    /// Progress of car `i` from the start/finish line [m] (see the module docs).
    pub fn progress(&self, i: usize) -> f64 {
        self.cars[i].progress
    }

    /// Whether car `i` has completed the race distance.
    pub fn finished(&self, i: usize) -> bool {
        self.cars[i].finish_time.is_some()
    }

    /// The finish time of car `i` [s].
    pub fn finish_time(&self, i: usize) -> Option<f64> {
        self.cars[i].finish_time
    }

    /// The cars in race order, leader first (see the module docs).
    pub fn order(&self) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..self.cars.len()).collect();
        idx.sort_by(|&a, &b| {
            let (ca, cb) = (&self.cars[a], &self.cars[b]);
            let key = |c: &CarRace| match c.finish_time {
                Some(t) => (0, t),
                None => (1, -c.progress),
            };
            let (ka, kb) = (key(ca), key(cb));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1)).then(a.cmp(&b))
        });
        idx
    }

    /// The 1-based race position of every car (`positions()[i]` is car `i`'s position).
    pub fn positions(&self) -> Vec<usize> {
        let mut pos = vec![0; self.cars.len()];
        for (r, i) in self.order().into_iter().enumerate() {
            pos[i] = r + 1;
        }
        pos
    }

    /// The 1-based race position of car `i`.
    pub fn position(&self, i: usize) -> usize {
        self.order()
            .iter()
            .position(|&k| k == i)
            .expect("car index")
            + 1
    }

    /// The time at which car `j`'s highest progress reached `x` [s], from its history.
    fn passed_at(&self, j: usize, x: f64) -> Option<f64> {
        let c = &self.cars[j];
        if x > c.max_progress {
            return None;
        }
        let h = &c.history;
        let (p_first, _) = *h.front()?;
        if x < p_first {
            return None;
        }
        let k = h.partition_point(|&(p, _)| p <= x);
        let (p0, t0) = h[k - 1];
        let (p1, t1) = if k < h.len() {
            h[k]
        } else {
            (c.max_progress, c.max_progress_time)
        };
        if p1 <= p0 {
            return Some(t0);
        }
        Some(t0 + (x - p0) / (p1 - p0) * (t1 - t0))
    }

    fn gap_s(&self, i: usize, ahead: usize) -> Option<f64> {
        if i == ahead {
            return Some(0.0);
        }
        let x = self.cars[i].progress;
        self.passed_at(ahead, x).map(|t| self.time - t)
    }

    /// The leader (race position 1).
    pub fn leader(&self) -> usize {
        self.order()[0]
    }

    /// The car directly ahead of car `i` (`None` for the leader).
    pub fn car_ahead(&self, i: usize) -> Option<usize> {
        let o = self.order();
        let r = o.iter().position(|&k| k == i).expect("car index");
        (r > 0).then(|| o[r - 1])
    }

    /// Gap of car `i` to the leader [s]: the time since the leader passed car `i`'s current
    /// progress (0 for the leader; `None` when the leader's history does not cover it).
    pub fn gap_to_leader(&self, i: usize) -> Option<f64> {
        self.gap_s(i, self.leader())
    }

    /// Gap of car `i` to the car directly ahead [s] (0 for the leader; `None` when not covered).
    pub fn gap_ahead(&self, i: usize) -> Option<f64> {
        match self.car_ahead(i) {
            Some(a) => self.gap_s(i, a),
            None => Some(0.0),
        }
    }

    /// Gap of car `i` to the leader in progress [m] (≥ 0 unless the leader has finished and
    /// stopped while car `i` continues).
    pub fn gap_to_leader_m(&self, i: usize) -> f64 {
        self.cars[self.leader()].progress - self.cars[i].progress
    }

    /// Gap of car `i` to the car directly ahead in progress [m] (0 for the leader).
    pub fn gap_ahead_m(&self, i: usize) -> f64 {
        match self.car_ahead(i) {
            Some(a) => self.cars[a].progress - self.cars[i].progress,
            None => 0.0,
        }
    }
}
