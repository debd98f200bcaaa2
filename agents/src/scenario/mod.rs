//! Scenarios: declarative, versioned race set-ups read from TOML, run by planner agents, and
//! the metrics they report.
//!
//! A scenario names a track, the ground-truth GripMap, the cars (model, start, the lateral
//! offset of their racing line, their planner options) and one or more *runs*. A run gives
//! some cars a belief map (`"truth"`, `"none"` for the reference's no-GripMap planner, or a
//! map spec); everything else stays the same, so two runs differ only in what the planners
//! believe. Every car is driven by a [`PlannerAgent`](crate::driver::PlannerAgent) (sampling
//! planner + tracker) on the world's ground truth unless the run is given another driver
//! ([`Prepared::run_with`]: any [`Driver`](griprace_env_core::race_loop::Driver), e.g. an
//! [`ExternalDriver`](crate::env::ExternalDriver) calling a Python object); the Pacejka car
//! slides and spins when its plan asks for more grip than the road has. A scenario declares
//! what its results must show (`[[expect]]`, [`expect`]).
//!
//! The module's parts: [`spec`] (the file format and its checks), [`variant`] (overlays),
//! [`prepare`] (track, maps, racing lines, drivers), [`run`] (a run on the race loop),
//! [`metrics`] (the observers and the results), [`session`] (learning sessions), [`expect`].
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
//! [[expect]]                   # checked by `griprace scenario run --check`
//! run = "uniform"
//! any = [{ metric = "spun", is = true }, { metric = "peak_true_utilisation", min = 1.3 }]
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

pub mod expect;
pub mod metrics;
pub mod prepare;
pub mod run;
pub mod session;
pub mod spec;
pub mod variant;

pub use expect::{Expectation, Outcome};
pub use metrics::{CarLog, METRICS, RunResult};
pub use prepare::{LINE_EDGE, LINE_MARGIN, Paths, Prepared, estimate, line_band};
pub use run::{CarDriver, PolicyOptions, RunDriver};
pub use session::{LapRecord, SessionConfig, SessionResult};
pub use spec::{
    BeliefDef, CarDef, EstimateDef, EstimateSpec, ExpectDef, LearningDef, MetricsDef,
    PlannerBenchDef, RacelineDef, RunDef, Scenario, ScenarioKind, StartDef,
};

use griprace_env_core::error::{Error, Result};
use griprace_env_core::gripmap::GripMap;

/// The scenario format version this build reads.
pub const FORMAT_VERSION: u32 = 1;

/// The shipped scenarios (`tracks/scenarios/*.toml`), embedded: (name, TOML text).
pub const BUILTIN: [(&str, &str); 6] = [
    (
        "grip-learning",
        include_str!("../../../tracks/scenarios/grip-learning.toml"),
    ),
    (
        "lvms-outside-pass",
        include_str!("../../../tracks/scenarios/lvms-outside-pass.toml"),
    ),
    (
        "oval-pack",
        include_str!("../../../tracks/scenarios/oval-pack.toml"),
    ),
    (
        "planner-overhead",
        include_str!("../../../tracks/scenarios/planner-overhead.toml"),
    ),
    (
        "road-course-overtake",
        include_str!("../../../tracks/scenarios/road-course-overtake.toml"),
    ),
    (
        "yas-lap",
        include_str!("../../../tracks/scenarios/yas-lap.toml"),
    ),
];

/// The shipped GripMaps (`tracks/maps/NAME.json`), for `kind = "file"` beliefs with the path
/// `"builtin:NAME"`.
const BUILTIN_MAPS: &[(&str, &str)] = &[(
    "yas-lap-gripmap",
    include_str!("../../../tracks/maps/yas-lap-gripmap.json"),
)];

/// The shipped GripMap `name` (see [`BUILTIN_MAPS`]'s files; written by the example
/// `yas_gripmap`).
pub fn builtin_map(name: &str) -> Result<GripMap> {
    let (_, text) = BUILTIN_MAPS
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| {
            Error::invalid(format!(
                "no shipped map {name:?} (shipped: {:?})",
                BUILTIN_MAPS.iter().map(|(n, _)| *n).collect::<Vec<_>>()
            ))
        })?;
    GripMap::from_json(text, &format!("builtin:{name}"))
}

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
