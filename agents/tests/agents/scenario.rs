//! Scenarios: the shipped files load and run; the Las Vegas pass shows the paper's result;
//! malformed files are rejected with errors that name the file, line and field.

use griprace_agents::scenario::{self, Paths, Prepared, Scenario};

use crate::common;

/// Shipped scenarios read `data:` tracks from the test data (a CI run without it fails).
fn paths() -> Paths {
    Paths {
        base: None,
        data: common::data_dir(),
    }
}

fn prepared(name: &str) -> Prepared {
    Prepared::new(scenario::builtin(name).unwrap(), &paths(), None).unwrap()
}

/// Runs `uniform` and `gripmap` of a Las Vegas scenario and checks the paper's result with the
/// paper's thresholds: without the map the ego spins and its plans demand more than 1.4 of the
/// true grip; with it its plans stay within 1.0 of the true grip, it does not spin, enters the
/// corner at least 3 m/s slower, keeps at least 1 m lower on the banking (farther inside) and
/// stays behind the defender. The scenario's own `[[expect]]` tables agree.
fn papers_result(p: Prepared) -> (scenario::RunResult, scenario::RunResult) {
    let u = p.run("uniform", &mut |_| {}).unwrap();
    let g = p.run("gripmap", &mut |_| {}).unwrap();
    let summary = |r: &scenario::RunResult| {
        format!(
            "spun {} planned-true {:.3} delivered {:.3} entry {:?} n_mean {:?} passed {}",
            r.spun,
            r.peak_planned_true_utilisation,
            r.peak_true_utilisation,
            r.entry_speed_mps,
            r.turn_n_mean,
            r.passed
        )
    };
    let why = format!("uniform: {}; gripmap: {}", summary(&u), summary(&g));
    assert!(u.spun && u.peak_planned_true_utilisation > 1.4, "{why}");
    assert!(
        !g.spun && g.peak_planned_true_utilisation <= 1.0 && g.peak_true_utilisation <= 1.0,
        "{why}"
    );
    let slower = u.entry_speed_mps.unwrap() - g.entry_speed_mps.unwrap();
    assert!(slower >= 3.0, "{why}");
    assert!(
        g.turn_n_mean.unwrap() >= u.turn_n_mean.unwrap() + 1.0,
        "{why}"
    );
    assert!(!g.passed, "{why}");
    let verdict = p.scenario().check(&[u.clone(), g.clone()]).unwrap();
    assert!(verdict.iter().all(|o| o.holds), "{verdict:?}");
    (u, g)
}

/// The paper's Las Vegas incident on the built-in oval (see [`papers_result`]).
#[test]
fn lvms_outside_pass_shows_the_papers_result() {
    let (u, g) = papers_result(prepared("lvms-outside-pass"));
    assert!(g.entry_speed_mps.is_some() && u.entry_speed_mps.is_some());
    // Logs: every car, one row per log_every steps, consistent lengths.
    for r in [&u, &g] {
        assert_eq!(r.cars.len(), 2);
        for c in &r.cars {
            assert!(
                c.t.len() > 10 && c.t.len() == c.s.len() && c.s.len() == c.utilisation_true.len()
            );
        }
    }
}

/// The same incident on the real TUM Las Vegas track (variant `tum`, needs the data).
#[test]
fn lvms_outside_pass_on_the_real_tum_track_shows_the_papers_result() {
    let Some(sc) = tum_variant() else { return };
    papers_result(Prepared::new(sc, &paths(), None).unwrap());
}

/// The `tum` variant of the Las Vegas pass; none (a skip, said on stderr) without the data.
fn tum_variant() -> Option<Scenario> {
    common::data_dir()?;
    Some(
        scenario::builtin("lvms-outside-pass")
            .unwrap()
            .variant("tum")
            .unwrap(),
    )
}

/// A racing line is a constant offset: one beyond the narrowest point is rejected, naming
/// the car and the usable band.
#[test]
fn a_racing_line_beyond_the_narrowest_point_is_rejected() {
    let Some(sc) = tum_variant() else { return };
    let mut wide = sc.clone();
    wide.cars[0].line_offset = 5.0; // the track is 6.37 m wide on the left at s ≈ 1484 m
    let e = Prepared::new(wide, &paths(), None).unwrap_err().to_string();
    assert!(
        e.contains("car[0] (\"ego\").line_offset = 5") && e.contains("4.8"),
        "{e}"
    );
}

#[test]
fn a_run_is_deterministic() {
    let p = prepared("lvms-outside-pass");
    let a = p.run("gripmap", &mut |_| {}).unwrap();
    let b = p.run("gripmap", &mut |_| {}).unwrap();
    assert_eq!(a, b);
}

#[test]
fn every_shipped_scenario_loads_and_runs_briefly() {
    let data = paths();
    for name in scenario::builtin_names() {
        let mut sc = scenario::builtin(name).unwrap();
        if sc.track.starts_with("data:") && data.data.is_none() {
            continue; // no data here (and not CI: data_dir panics under CI)
        }
        sc.duration = 0.5;
        if let Some(r) = sc.raceline.as_mut() {
            r.ds = 20.0; // a coarse line: this test only checks that it runs
        }
        if let Some(b) = sc.planner_bench.as_mut() {
            (b.rounds, b.per_round) = (2, 2);
        }
        let p = Prepared::new(sc, &data, None).unwrap();
        for run in p.scenario().runs.clone() {
            let r = p.run(&run.name, &mut |_| {}).unwrap();
            match (&p.scenario().raceline, &p.scenario().planner_bench) {
                (Some(rd), _) if !rd.flying_lap => {
                    assert!(r.offline_lap_time_s.is_some() && r.sim_time == 0.0)
                }
                (_, Some(_)) => {
                    let (w, wo) = (r.cycle_ms_with_gripmap, r.cycle_ms_without_gripmap);
                    assert!(w.unwrap() > 0.0 && wo.unwrap() > 0.0 && r.sim_time == 0.0);
                    assert_eq!(r.candidates_points, Some((1200, 30)));
                }
                _ => assert!(r.sim_time > 0.4, "{name}/{}: {}", run.name, r.sim_time),
            }
        }
    }
}

const GOOD: &str = r#"
name = "t"
version = 1
track = "lvms_oval"
duration = 1.0
[truth]
kind = "uniform"
theta = 1.0
[[car]]
name = "a"
start = { s = 100.0, n = 0.0, speed = 40.0 }
[[run]]
name = "r"
"#;

fn err(text: &str) -> String {
    match Scenario::from_toml(text, "bad.toml") {
        Ok(sc) => match Prepared::new(sc, &Paths::default(), None) {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        },
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_scenarios_are_rejected_with_clear_errors() {
    assert!(Scenario::from_toml(GOOD, "good.toml").is_ok());
    let cases: [(String, &[&str]); 9] = [
        (
            GOOD.replace("duration = 1.0", "duration = 1.0\ncolour = 3"),
            &["bad.toml:", "colour"],
        ),
        (
            GOOD.replace("version = 1", "version = 7"),
            &["bad.toml", "version"],
        ),
        (
            GOOD.replace("duration = 1.0", "duration = -1.0"),
            &["duration", "(0, 3600]"],
        ),
        (
            GOOD.replace("speed = 40.0", "speed = 400.0"),
            &["car[0]", "start.speed"],
        ),
        (
            GOOD.replace("n = 0.0", "n = 30.0"),
            &["start.n", "off the track"],
        ),
        (
            GOOD.replace("name = \"r\"", "name = \"r\"\nbeliefs = { b = \"truth\" }"),
            &["beliefs.b", "no car"],
        ),
        (
            GOOD.replace(
                "name = \"r\"",
                "name = \"r\"\nbeliefs = { a = \"psychic\" }",
            ),
            &["beliefs.a", "psychic"],
        ),
        (
            GOOD.replace("track = \"lvms_oval\"", "track = \"no_such_track.csv\""),
            &["no_such_track"],
        ),
        (
            GOOD.replace("start = {", "model = \"hovercraft\"\nstart = {"),
            &["model", "hovercraft"],
        ),
    ];
    for (text, needles) in cases {
        let e = err(&text);
        for n in needles {
            assert!(e.contains(n), "{e:?} lacks {n:?}");
        }
    }
}

/// The paper's Yas Marina result as a scenario (real data, reference line smoothed over
/// 30 m; the ground truth a plateau around the uniform model's racing line, the GripMap the
/// shipped tuned map): the GripMap raceline is at least the paper's 5.2 % faster offline than
/// the uniform-75 % one and its flying lap on the ground truth too; neither spins, and the
/// GripMap lap does not slide. The scenario's own expectations agree, and both runs give the
/// release build's recorded figures bit for bit.
#[test]
fn yas_lap_gripmap_beats_uniform_offline_and_on_a_flying_lap() {
    if common::data_dir().is_none() {
        return;
    }
    let p = prepared("yas-lap");
    let u = p.run("uniform", &mut |_| {}).unwrap();
    let g = p.run("gripmap", &mut |_| {}).unwrap();
    let (uo, go) = (u.offline_lap_time_s.unwrap(), g.offline_lap_time_s.unwrap());
    let (uf, gf) = (u.flying_lap_time_s.unwrap(), g.flying_lap_time_s.unwrap());
    let gain = (uo - go) / uo;
    println!(
        "yas-lap: offline {uo:.3} / {go:.3} s, gain {:.2} %; flying {uf:.3} / {gf:.3} s, gain {:.2} %",
        100.0 * gain,
        100.0 * (uf - gf) / uf
    );
    assert!(gain >= 0.052, "offline gain {gain}");
    assert!((uf - gf) / uf >= 0.052, "flying laps {uf} / {gf}");
    assert!(
        !u.spun && !g.spun && g.slides == 0,
        "slides {} / {}",
        u.slides,
        g.slides
    );
    let verdict = p.scenario().check(&[u.clone(), g.clone()]).unwrap();
    assert!(verdict.iter().all(|o| o.holds), "{verdict:?}");
    for (f, o) in [(uf, uo), (gf, go)] {
        assert!((1.0..1.05).contains(&(f / o)), "flying {f} vs offline {o}");
    }
    // The release build's figures (recorded by `examples/golden.rs`), bit for bit.
    let golden = golden();
    for (run, r) in [("uniform", &u), ("gripmap", &g)] {
        let key = format!("yas-lap/{run}");
        assert_golden(&key, &golden[&key], serde_json::to_value(r).unwrap());
    }
}

/// A variant overlays the file: tables merge key by key, cars and runs by name, other values
/// are replaced; the result is validated and remembers its variant.
#[test]
fn variants_overlay_the_file() {
    let text = r#"
name = "v"
version = 1
track = "ring"
duration = 1.0
[truth]
kind = "uniform"
theta = 1.0
[[truth.zones]]
s_start = 10.0
s_end = 20.0
n_min = -5.0
n_max = 5.0
value = 0.5
[[car]]
name = "a"
start = { s = 0.0, n = 0.0, speed = 20.0 }
line_offset = 1.0
[[car]]
name = "b"
model = "point_mass"
start = { s = 30.0, n = 0.0, speed = 20.0 }
[[run]]
name = "r"
[variant.other]
description = "elsewhere"
track = "road_course"
truth = { zones = [] }
car = [{ name = "b", start = { s = 50.0 } }, { name = "c", start = { s = 70.0, n = 0.0, speed = 5.0 } }]
"#;
    let sc = Scenario::from_toml(text, "v.toml").unwrap();
    assert_eq!(sc.variants.keys().collect::<Vec<_>>(), ["other"]);
    let v = sc.variant("other").unwrap();
    assert_eq!(v.selected_variant.as_deref(), Some("other"));
    assert_eq!(
        (v.track.as_str(), v.description.as_str()),
        ("road_course", "elsewhere")
    );
    assert_eq!(v.cars.len(), 3);
    assert_eq!(v.cars[0], sc.cars[0]);
    assert_eq!(v.cars[1].model, griprace_agents::env::ModelKind::PointMass);
    assert_eq!(
        (v.cars[1].start.s, v.cars[1].start.n, v.cars[1].start.speed),
        (50.0, 0.0, 20.0)
    );
    assert_eq!(v.cars[2].name, "c");
    assert!(v.truth.zones().is_empty() && sc.truth.zones().len() == 1);
    assert_eq!((v.runs.clone(), v.duration), (sc.runs.clone(), sc.duration));
    let e = sc.variant("nope").unwrap_err().to_string();
    assert!(
        e.contains("no variant \"nope\"") && e.contains("other"),
        "{e}"
    );
    // A bad overlay is rejected at load time, naming the variant and the field.
    let bad = text.replace("start = { s = 50.0 }", "start = { s = 50.0, speed = -3.0 }");
    let e = Scenario::from_toml(&bad, "v.toml").unwrap_err().to_string();
    assert!(
        e.contains("v.toml") && e.contains("variant \"other\"") && e.contains("start.speed"),
        "{e}"
    );
    let bad = text.replace(
        "track = \"road_course\"",
        "track = \"road_course\"\nwheels = 3",
    );
    let e = Scenario::from_toml(&bad, "v.toml").unwrap_err().to_string();
    assert!(
        e.contains("variant \"other\"") && e.contains("wheels"),
        "{e}"
    );
    let bad = text.replace(
        "track = \"road_course\"",
        "track = \"road_course\"\nname = \"w\"",
    );
    let e = Scenario::from_toml(&bad, "v.toml").unwrap_err().to_string();
    assert!(e.contains("cannot set \"name\""), "{e}");
}

/// `METRICS` names exactly the metrics of a result; `metrics.report` accepts only those.
#[test]
fn metrics_list_is_the_results_fields_and_report_is_checked() {
    let text = format!("{GOOD}[metrics]\nreport = [\"spun\", \"mean_speed_mps\"]\n");
    let sc = Scenario::from_toml(&text, "m.toml").unwrap();
    assert_eq!(
        sc.metrics.report.as_deref(),
        Some(&["spun".to_string(), "mean_speed_mps".to_string()][..])
    );
    let r = Prepared::new(sc, &paths(), None)
        .unwrap()
        .run("r", &mut |_| {})
        .unwrap();
    assert!(
        r.mean_speed_mps > 30.0 && r.mean_speed_mps < 50.0,
        "{}",
        r.mean_speed_mps
    );
    let json = serde_json::to_value(&r).unwrap();
    let mut keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .filter(|k| !["belief", "ego", "cars"].contains(k))
        .collect();
    keys.sort_unstable();
    let mut listed = scenario::METRICS.to_vec();
    listed.sort_unstable();
    assert_eq!(keys, listed);
    let bad = text.replace("\"mean_speed_mps\"", "\"happiness\"");
    let e = Scenario::from_toml(&bad, "m.toml").unwrap_err().to_string();
    assert!(
        e.contains("m.toml") && e.contains("metrics.report[1]") && e.contains("happiness"),
        "{e}"
    );
}

/// A lane keeper in the env's action space (`actuator`): curvature feed-forward plus PD on
/// the lateral offset and heading, a P speed controller.
fn lane_keeper(n_ref: f64, v_ref: f64) -> griprace_agents::env::ActionFn {
    let names =
        griprace_agents::env::obs_layout(&griprace_agents::env::ObsOptions::default(), false)
            .unwrap()
            .1;
    let at = move |k: &str| names.iter().position(|n| n == k).unwrap();
    let (i_n, i_h, i_v, i_k) = (
        at("ego.n"),
        at("ego.heading"),
        at("ego.speed"),
        at("ego.curvature"),
    );
    let delta_max = griprace_env_core::vehicle::VehicleParams::av21()
        .chassis
        .delta_max;
    Box::new(
        move |obs: &[f32], _info: &griprace_agents::env::DriverInfo| {
            let (n, h, v, k) = (
                obs[i_n] as f64,
                obs[i_h] as f64,
                obs[i_v] as f64,
                obs[i_k] as f64,
            );
            let delta = 3.0 * k - 0.02 * (n - n_ref) - 0.4 * h;
            Ok([
                (delta / delta_max).clamp(-1.0, 1.0),
                (0.2 * (v_ref - v)).clamp(-1.0, 1.0),
            ])
        },
    )
}

#[test]
fn a_policy_drives_a_scenario_car_with_the_full_metrics() {
    use griprace_agents::scenario::{CarDriver, PolicyOptions};
    use std::collections::BTreeMap;
    let p = prepared("lvms-outside-pass");
    let drive = |policy| {
        let mut d = BTreeMap::new();
        d.insert(
            "ego".to_string(),
            CarDriver::Policy(policy, PolicyOptions::default()),
        );
        p.run_with("gripmap", d, &mut [], &mut |_| {})
    };
    let r = drive(lane_keeper(6.5, 70.0)).unwrap();
    let built_in = p.run("gripmap", &mut |_| {}).unwrap();
    // The same metrics whoever drives; the lane keeper has no planner.
    let (a, b) = (
        serde_json::to_value(&r).unwrap(),
        serde_json::to_value(&built_in).unwrap(),
    );
    let keys = |v: &serde_json::Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(&a), keys(&b));
    assert_eq!(r.plan_cycles, 0);
    assert!(built_in.plan_cycles > 0);
    assert!(!r.spun, "{r:?}");
    assert!(
        (r.sim_time - p.scenario().duration).abs() < 1e-6,
        "{}",
        r.sim_time
    );
    assert!(
        r.turn_n_min.unwrap() > 4.5,
        "kept its lane: {:?}",
        r.turn_n_min
    );
    assert!(r.mean_speed_mps > 60.0, "{}", r.mean_speed_mps);
    // Deterministic.
    let again = drive(lane_keeper(6.5, 70.0)).unwrap();
    assert_eq!(
        serde_json::to_string(&r).unwrap(),
        serde_json::to_string(&again).unwrap()
    );
    // A policy's error stops the run with that error.
    let failing: griprace_agents::env::ActionFn = Box::new(|_, info| {
        if info.t > 1.0 {
            Err(griprace_env_core::Error::invalid("the policy gave up"))
        } else {
            Ok([0.0, 0.5])
        }
    });
    let e = drive(failing).unwrap_err().to_string();
    assert!(e.contains("the policy gave up") && e.contains("ego"), "{e}");
    // Actions out of range and unknown cars are refused with their names.
    let wild: griprace_agents::env::ActionFn = Box::new(|_, _| Ok([2.0, 0.0]));
    let e = drive(wild).unwrap_err().to_string();
    assert!(e.contains("[-1, 1]"), "{e}");
    let mut d = BTreeMap::new();
    d.insert(
        "nobody".to_string(),
        CarDriver::Policy(lane_keeper(0.0, 50.0), PolicyOptions::default()),
    );
    let e = p
        .run_with("gripmap", d, &mut [], &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("nobody"), "{e}");
}

/// FNV-1a of a string (the golden figures' hash of a whole result, logs included).
fn fnv(s: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// The recorded figures, `tests/golden/scenarios.json`.
fn golden() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/golden/scenarios.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Asserts that the result `got` of run `key` ("scenario/run") has the recorded metrics and
/// hash `want` (its wall-clock figures left out).
fn assert_golden(key: &str, want: &serde_json::Value, mut got: serde_json::Value) {
    // Wall-clock figures are not reproducible: out of the comparison.
    for k in [
        "offline_solve_time_s",
        "cycle_ms_with_gripmap",
        "cycle_ms_without_gripmap",
        "overhead_ratio",
    ] {
        got.as_object_mut().unwrap().remove(k);
    }
    let mut metrics = got.clone();
    if let Some(o) = metrics.as_object_mut() {
        o.remove("cars");
        o.remove("laps");
    }
    assert_eq!(metrics, want["metrics"], "{key}: metrics");
    assert_eq!(
        fnv(&serde_json::to_string(&got).unwrap()),
        want["hash"].as_str().unwrap(),
        "{key}: the full result (logs) differs"
    );
}

/// Same seed, same numbers, across refactors: the shipped scenarios' runs (those fast enough
/// for CI, on the built-in tracks) give bit-identical results — metrics and every log row —
/// to the figures recorded in `tests/golden/scenarios.json` (`cargo run -p griprace-agents
/// --example golden`; on the old per-mode loops of 28de8d6 and on the unified race loop the
/// full results of every untimed shipped run hashed the same).
#[test]
fn shipped_scenarios_reproduce_the_recorded_figures_bit_for_bit() {
    let mut checked = 0;
    for (key, want) in golden().as_object().unwrap() {
        if want["ci"].as_bool() != Some(true) {
            continue;
        }
        let (name, run) = key.split_once('/').unwrap();
        let p = Prepared::new(scenario::builtin(name).unwrap(), &paths(), None).unwrap();
        let got = if p.scenario().learning.is_some() {
            serde_json::to_value(p.learn_run(run, false, &mut |_| {}).unwrap()).unwrap()
        } else {
            serde_json::to_value(p.run(run, &mut |_| {}).unwrap()).unwrap()
        };
        assert_golden(key, want, got);
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} golden runs checked");
}
