//! Records every shipped scenario run's metrics and a hash of its full result (logs included),
//! the wall-clock figures left out: `cargo run -p griprace-agents --example golden [NAME/RUN …]
//! > tests/golden/scenarios.json` (`GRIPRACE_DATA`: the data directory). The test
//! `shipped_scenarios_reproduce_the_recorded_figures_bit_for_bit` compares against it.
use griprace_agents::scenario::{self, Paths, Prepared};
use std::time::Instant;

/// The runs the test checks in CI (fast, on the built-in tracks): `"ci": true` (the others false).
const CI: &[&str] = &[
    "grip-learning/none",
    "lvms-outside-pass/gripmap",
    "lvms-outside-pass/uniform",
    "oval-pack/cautious",
    "road-course-overtake/gripmap",
    "road-course-overtake/uniform",
];

const TIMED: &[&str] = &[
    "offline_solve_time_s",
    "cycle_ms_with_gripmap",
    "cycle_ms_without_gripmap",
    "overhead_ratio",
];

fn fnv(s: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

fn main() {
    let strip = std::env::var_os("GOLDEN_KEEP_TIMES").is_none();
    let only: Vec<String> = std::env::args().skip(1).collect();
    let mut out = serde_json::Map::new();
    for name in scenario::builtin_names() {
        let sc = scenario::builtin(name).unwrap();
        let p = Prepared::new(sc, &Paths::default(), None).unwrap();
        for run in p
            .scenario()
            .runs
            .iter()
            .map(|r| r.name.clone())
            .collect::<Vec<_>>()
        {
            let key = format!("{name}/{run}");
            if !only.is_empty() && !only.contains(&key) {
                continue;
            }
            let t = Instant::now();
            let v = if p.scenario().learning.is_some() {
                let r = p.learn_run(&run, false, &mut |_| {}).unwrap();
                serde_json::to_value(&r).unwrap()
            } else {
                let r = p.run(&run, &mut |_| {}).unwrap();
                serde_json::to_value(&r).unwrap()
            };
            let mut v = v;
            // Wall-clock figures are not reproducible: out of the comparison.
            if let (Some(o), true) = (v.as_object_mut(), strip) {
                for k in TIMED {
                    o.remove(*k);
                }
            }
            let full = serde_json::to_string(&v).unwrap();
            let mut m = v.clone();
            if let Some(o) = m.as_object_mut() {
                o.remove("cars");
                o.remove("laps");
            }
            let mut e = serde_json::Map::new();
            e.insert("ci".into(), CI.contains(&key.as_str()).into());
            e.insert("hash".into(), fnv(&full).into());
            e.insert("metrics".into(), m);
            e.insert("secs".into(), t.elapsed().as_secs_f64().into());
            eprintln!("{name}/{run}: {:.1} s", t.elapsed().as_secs_f64());
            out.insert(key, e.into());
        }
    }
    println!("{}", serde_json::to_string_pretty(&out).unwrap());
}
