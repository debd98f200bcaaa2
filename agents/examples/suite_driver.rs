//! A Rust driver benchmarked on a suite: a lane keeper (curvature feed-forward, a PD law on
//! the lateral offset and the heading, a speed P law) as a [`Driver`], run on every built-in
//! situation of `overtake-v0` against the solo reference, then aggregated:
//! `cargo run --release -p griprace-agents --example suite_driver -- [SEEDS]` (default 2).
//! One JSON line per episode, then the aggregate.

use griprace_agents::core::error::Result;
use griprace_agents::core::race_loop::{Driver, DriverView};
use griprace_agents::core::world::Command;
use griprace_agents::scenario::CarDriver;
use griprace_agents::suite::{self, EpisodeResult, builtin_suite};

/// Holds the offset it started at and a speed.
struct LaneKeeper {
    n_ref: Option<f64>,
    v_ref: f64,
}

impl Driver for LaneKeeper {
    fn act(&mut self, view: &DriverView<'_>) -> Result<Command> {
        let sig = view.signals();
        let pose = view.pose(view.car());
        let n_ref = *self.n_ref.get_or_insert(sig.n);
        let kappa = view.track().curvature(sig.s);
        let steer = 2.971 * kappa - 0.02 * (sig.n - n_ref) - 0.4 * pose.heading;
        let dv = self.v_ref - sig.speed;
        Ok(Command::Actuator {
            steer: steer.clamp(-0.43, 0.43),
            throttle: (0.2 * dv).clamp(0.0, 1.0),
            brake: (-0.2 * dv).clamp(0.0, 1.0),
        })
    }

    fn reset(&mut self) {
        self.n_ref = None;
    }

    fn name(&self) -> &str {
        "rust-lane-keeper"
    }
}

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let seeds: usize = std::env::args().nth(1).map_or(Ok(2), |a| a.parse())?;
    let s = builtin_suite("overtake-v0")?;
    let built_in: Vec<String> = s
        .situations
        .iter()
        .filter(|x| {
            !s.base_scenario(x)
                .is_ok_and(|b| b.track.starts_with("data:"))
        })
        .map(|x| x.name.clone())
        .collect();
    let mut records: Vec<EpisodeResult> = Vec::new();
    for ep in s.episodes(Some(seeds), Some(&built_in))? {
        let solo = s.solo_reference(&ep, None)?;
        let prep = s.prepare_episode(&ep, None, None)?;
        let driver = CarDriver::Custom(Box::new(LaneKeeper {
            n_ref: None,
            v_ref: 55.0,
        }));
        let r = prep
            .run(
                &s.id(),
                "rust-lane-keeper",
                Some(driver),
                Some(&solo),
                false,
            )
            .unwrap_or_else(|e| {
                EpisodeResult::failed(&s.id(), &ep, "rust-lane-keeper", e.to_string())
            });
        println!("{}", serde_json::to_string(&r)?);
        records.push(r);
    }
    let agg = suite::aggregate(&records, 2000, 0.95, 0)?;
    println!("{}", serde_json::to_string(&agg)?);
    Ok(())
}
