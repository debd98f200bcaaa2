//! Runs a scenario from Rust and prints each run's metrics (no logs) as one JSON line:
//! `cargo run --release -p griprace-agents --example scenario -- NAME_OR_FILE [--variant V]
//! [--truth-seed N] [--logs] [RUN ...]` (`--truth-seed`: the random-field ground truth's seed,
//! another road with the same statistics; `--logs`: with the cars' logs). A learning scenario (`[learning]`) prints each run's session
//! instead.
//! `data:` tracks are read from `$GRIPRACE_DATA` (default `../shared/data`).

use std::path::{Path, PathBuf};

use griprace_agents::scenario::{self, Paths, Prepared, Scenario};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    // `--logs`: keep the cars' logs in the output.
    let logs = args.iter().any(|a| a == "--logs");
    args.retain(|a| a != "--logs");
    let variant = match args.iter().position(|a| a == "--variant") {
        Some(k) if k + 1 < args.len() => Some(args.drain(k..k + 2).nth(1).unwrap_or_default()),
        Some(_) => return Err("--variant needs a name".into()),
        None => None,
    };
    // Another road with the same statistics: the random-field ground truth's seed.
    let truth_seed = match args.iter().position(|a| a == "--truth-seed") {
        Some(k) if k + 1 < args.len() => Some(
            args.drain(k..k + 2)
                .nth(1)
                .unwrap_or_default()
                .parse::<u64>()?,
        ),
        Some(_) => return Err("--truth-seed needs a number".into()),
        None => None,
    };
    let Some(spec) = args.first() else {
        return Err("usage: scenario NAME_OR_FILE [--variant V] [--truth-seed N] [RUN ...]".into());
    };
    let data = std::env::var_os("GRIPRACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let path = Path::new(spec);
    let (sc, base) = if path.exists() {
        (Scenario::load(path)?, path.parent().map(Path::to_path_buf))
    } else {
        (scenario::builtin(spec)?, None)
    };
    let mut sc = match &variant {
        Some(v) => sc.variant(v)?,
        None => sc,
    };
    if let Some(seed) = truth_seed {
        match &mut sc.truth {
            griprace_agents::env::MapSpec::RandomField(r) => r.seed = seed,
            _ => return Err("--truth-seed needs a random_field ground truth".into()),
        }
    }
    let runs: Vec<String> = if args.len() > 1 {
        args[1..].to_vec()
    } else {
        sc.runs.iter().map(|r| r.name.clone()).collect()
    };
    let paths = Paths {
        base,
        data: Some(data),
    };
    let prepared = Prepared::new(sc, &paths, None)?;
    for run in &runs {
        if prepared.scenario().learning.is_some() {
            let r = prepared.learn_run(run, false, &mut |_| {})?;
            println!("{}", serde_json::to_string(&r)?);
            continue;
        }
        let mut r = prepared.run(run, &mut |_| {})?;
        if !logs {
            r.cars.clear();
        }
        println!("{}", serde_json::to_string(&r)?);
    }
    Ok(())
}
