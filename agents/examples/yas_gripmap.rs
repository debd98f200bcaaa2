//! Builds the `yas-lap` GripMap the way the GripMap paper built its Yas Marina map: start from a
//! conservative uniform map (θ = 0.75) and drive laps on the ground truth while the baseline
//! estimator raises the cells where the lap shows the tyres held more than the map allowed and
//! the car stayed stable, and lowers them where it slid; after each lap the car's raceline gets
//! a new speed profile on the new map. Writes the last map a lap was driven on cleanly (a
//! GripMap JSON file) and prints the lap table.
//!
//! `cargo run --release -p griprace-agents --example yas_gripmap -- [--laps N] [--out FILE]
//! [--prior FILE]`
//! (default 6 laps, `tracks/maps/yas-lap-gripmap.json`); `GRIPRACE_DATA`: the data directory.

use std::path::PathBuf;

use griprace_agents::scenario::{self, Paths, Prepared, Scenario};
use griprace_env_core::gripmap::GripMap;

/// The estimator of the tuning: its published map starts at the prior itself (`confidence`
/// 0: the conservative uniform map) and stays within the paper's 75-100 % (a slide cannot
/// push a cell below the uniform 0.75 the prior's own lap held without sliding).
const ESTIMATOR: &str = "{ confidence = 0.0, theta_min = 0.75, theta_max = 1.0 }";

/// The prior of the tuning and its grid (5 m × 1 m cells).
const PRIOR: &str = r#"{ kind = "uniform", theta = 0.75, cell_s = 5.0, cell_n = 1.0 }"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |key: &str| {
        args.iter()
            .position(|a| a == key)
            .and_then(|k| args.get(k + 1).cloned())
    };
    let laps: usize = value("--laps").map(|v| v.parse()).transpose()?.unwrap_or(6);
    let out = value("--out").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tracks/maps/yas-lap-gripmap.json")
    });
    let data = std::env::var_os("GRIPRACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    // The shipped scenario with a tuning run: the prior as the ego's belief, learning on.
    // `--prior FILE`: another round from a map of an earlier one (its raceline re-optimised).
    let prior = match value("--prior") {
        Some(f) => format!("{{ kind = \"file\", path = {f:?} }}"),
        None => PRIOR.to_string(),
    };
    let base = scenario::builtin("yas-lap")?;
    let mut text = toml::to_string(&base)?;
    text.push_str(&format!(
        "\n[[run]]\nname = \"tuning\"\ndescription = \"the map tuning from the prior\"\nbeliefs = {{ ego = {prior} }}\n\n[learning]\nlaps = {laps}\nmax_spins = 10\nlearn = [\"tuning\"]\nestimator = {ESTIMATOR}\n"
    ));
    let sc = Scenario::from_toml(&text, "yas-lap + tuning")?;
    let paths = Paths {
        base: None,
        data: Some(data),
    };
    let p = Prepared::new(sc, &paths, None)?;
    let r = p.learn_run("tuning", false, &mut |_| {})?;
    println!("lap  time [s]  spun  slides  peak true utilisation");
    for l in &r.laps {
        println!(
            "{:3}  {:>8}  {:>4}  {:6}  {:.3}",
            l.lap,
            l.time_s.map_or("-".into(), |t| format!("{t:.3}")),
            l.spun,
            l.slides,
            l.peak_true_utilisation
        );
    }
    // The accepted map: the last one a lap was driven on cleanly (no slide, no spin), as a
    // tuning keeps a map only once a lap on it has shown it safe.
    let mut accepted = None;
    for l in &r.laps {
        let driven_on = r.map_laps.iter().rposition(|&after| after < l.lap);
        if let (Some(k), false, 0) = (driven_on, l.spun, l.slides) {
            accepted = Some((k, l.lap));
        }
    }
    let (Some(grid), Some((k, lap))) = (r.grid, accepted) else {
        return Err("no lap was clean: no map to accept".into());
    };
    let theta = &r.maps[k];
    println!(
        "accepted: the map published after lap attempt {} (lap {lap} was driven on it cleanly)",
        r.map_laps[k]
    );
    let mut map = GripMap::from_array(grid, vec!["theta".into()], theta.clone())?;
    map.set_track_name(p.track().name());
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    map.save(&out)?;
    let (lo, hi) = map.theta_bounds();
    println!(
        "spins {}, map error over the visited cells: first {:?}, last {:?}; θ in [{lo:.3}, {hi:.3}]; wrote {}",
        r.spins,
        r.initial_error,
        r.final_error,
        out.display()
    );
    Ok(())
}
