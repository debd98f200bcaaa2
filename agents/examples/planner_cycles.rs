//! Runs the planner bench's ex2 cycle (TUM Las Vegas, 1200 × 30, one opponent, the GripMap
//! belief) `N` times, for a profiler (`valgrind --tool=callgrind`):
//! `cargo run --release -p griprace-agents --example planner_cycles -- [N]` (data under
//! `$GRIPRACE_DATA`).

use std::hint::black_box;
use std::path::PathBuf;

use griprace_agents::planner::{
    EgoState, GripSource, Opponent, Planner, PlannerConfig, Prediction, RacingLine,
};
use griprace_agents::raceline::Raceline;
use griprace_env_core::gg::{Edge, GgLookup, GgTables};
use griprace_env_core::gripmap::{Grid, GripMap, Plateau, RefLine};
use griprace_env_core::track::io;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map_or(Ok(20), |a| a.parse())?;
    let dir = PathBuf::from(std::env::var("GRIPRACE_DATA").unwrap_or("../shared/data".into()));
    let track = io::load(&dir.join("tum3d/lvms_3d_rl_as_ref_smoothed.csv"), None)?;
    let line = Raceline::load_csv(&dir.join("tum3d/lvms_3d_rl_as_ref_dallaraAV21_gg_0.1.csv"))?;
    let tables = GgTables::load_dir(&dir.join("gg/dallaraAV21"))?;
    let gg = GgLookup::new(&tables, 0.0, Edge::Clamp)?;
    let rl = RacingLine::new(&track, &line)?;
    let mut p = Planner::new(&track, rl, gg, 1.93, 4.88, PlannerConfig::default())?;
    let grid = Grid::for_track(&track, (track.length() / 2.0) as usize, 40, None)?;
    let plateau = Plateau {
        peak: 1.0,
        floor: 0.65,
        half_width: 3.0,
        falloff: 4.0,
    };
    let map = GripMap::plateau(grid, &RefLine::constant(0.0), &plateau)?;
    let ego =
        EgoState::from_velocity_frame(&track, 1109.317658, 0.102435, 90.0, 0.000306, 0.0, 2.183784);
    let opp = [Opponent {
        prediction: Prediction::ConstantSpeed {
            s: 1250.0,
            n: 0.0,
            v: 70.0,
        },
        length: 4.88,
        width: 1.93,
    }];
    let t0 = std::time::Instant::now();
    for _ in 0..n {
        black_box(p.plan(black_box(&ego), &opp, GripSource::Map(&map))?);
    }
    println!(
        "{n} cycles, {:.3} ms per cycle",
        t0.elapsed().as_secs_f64() * 1e3 / n as f64
    );
    Ok(())
}
