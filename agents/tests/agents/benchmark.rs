//! Benchmark suites (`griprace_agents::suite`): the shipped suite's episodes, their seeded
//! variations, episode runs and their measures, the aggregates and the paired comparison.

use griprace_agents::scenario::{self, BeliefDef, EstimateSpec, Paths, Prepared};
use griprace_agents::suite::{
    self, EpisodeResult, PlannerSpec, Suite, aggregate, builtin_suite, compare, score_of,
};

use crate::common;

fn overtake() -> Suite {
    builtin_suite("overtake-v0").unwrap()
}

#[test]
fn the_shipped_suite_builds_every_situation_and_its_episodes_are_fixed() {
    let s = overtake();
    assert_eq!(s.id(), "overtake-v0");
    s.check().unwrap();
    let eps = s.episodes(None, None).unwrap();
    assert_eq!(eps.len(), 8 * s.situations.len());
    assert!(s.situations.len() >= 7);
    let mut ids: Vec<String> = eps.iter().map(|e| e.id()).collect();
    ids.dedup();
    assert_eq!(ids.len(), eps.len());
    let mut seeds: Vec<u64> = eps.iter().map(|e| e.seed).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(
        seeds.len(),
        eps.len(),
        "every episode has a seed of its own"
    );
    assert_eq!(eps, s.episodes(None, None).unwrap());
    // Fewer seeds: the first episodes, the same seeds.
    let two = s
        .episodes(Some(2), Some(&["oval-wet-patch".to_string()]))
        .unwrap();
    assert_eq!(two.len(), 2);
    assert_eq!(two[1], s.episode("oval-wet-patch", 1).unwrap());
    assert!(s.episodes(None, Some(&["nope".to_string()])).is_err());
}

#[test]
fn the_shipped_suite_matches_its_fingerprint() {
    let s = overtake();
    let now = s.compute_fingerprint().unwrap();
    assert_eq!(
        s.fingerprint.as_deref(),
        Some(now.as_str()),
        "a situation of {} (or a scenario or default it uses) changed: bump the suite's version \
         in tracks/suites/overtake-v0.toml (a new id) and set fingerprint = \"{now}\"",
        s.id()
    );
    // Any change shows: another variation range.
    let mut t = s.clone();
    t.situations[0].vary[0].uniform = Some((60.0, 61.0));
    assert_ne!(t.compute_fingerprint().unwrap(), now);
}

#[test]
fn an_episode_draws_its_variations_from_its_seed_within_their_ranges() {
    let s = overtake();
    let sit = s.situation("oval-dusty-outside").unwrap().clone();
    let mut caps = Vec::new();
    for k in 0..8 {
        let ep = s.episode(&sit.name, k).unwrap();
        let (a, da) = s
            .episode_scenario(&ep, &sit.belief, &toml::Table::new())
            .unwrap();
        let (b, db) = s
            .episode_scenario(&ep, &sit.belief, &toml::Table::new())
            .unwrap();
        assert_eq!(a, b);
        assert_eq!(da, db);
        let d = a.cars.iter().find(|c| c.name == "defender").unwrap();
        assert!(
            (67.0..=71.0).contains(&d.planner.v_max),
            "{}",
            d.planner.v_max
        );
        assert!((1360.0..=1372.0).contains(&d.start.s));
        assert_eq!(da[0].0, "defender_cap_mps");
        assert_eq!(da[0].1.as_float(), Some(d.planner.v_max));
        // One run, the ego on the situation's belief; the scenario's expectations dropped.
        assert_eq!(a.runs.len(), 1);
        assert_eq!(a.runs[0].name, suite::EPISODE_RUN);
        assert_eq!(a.runs[0].beliefs.get("ego"), Some(&sit.belief));
        assert!(a.expect.is_empty());
        caps.push(d.planner.v_max);
    }
    caps.sort_by(f64::total_cmp);
    caps.dedup();
    assert_eq!(caps.len(), 8, "the draws differ between episodes");
    // A planner overlay reaches the ego's options.
    let hard = PlannerSpec::baseline("hard").unwrap();
    let ep = s.episode(&sit.name, 0).unwrap();
    let (sc, _) = s.episode_scenario(&ep, &sit.belief, &hard.planner).unwrap();
    assert!(sc.cars[0].planner.friction_filter);
    assert!(!sc.cars[1].planner.friction_filter);
    // A wet patch on either side: the choices are whole truth tables.
    let w = s.situation("oval-wet-patch").unwrap().clone();
    let kinds: Vec<String> = (0..8)
        .map(|k| {
            let (sc, d) = s
                .episode_scenario(
                    &s.episode(&w.name, k).unwrap(),
                    &w.belief,
                    &toml::Table::new(),
                )
                .unwrap();
            format!("{:?} {}", sc.truth, d[0].1)
        })
        .collect();
    assert!(kinds.iter().all(|k| k.contains("Uniform")));
    let mut distinct = kinds.clone();
    distinct.sort();
    distinct.dedup();
    assert!(
        distinct.len() > 1,
        "8 episodes draw more than one wet patch"
    );
}

fn suite_text(situation: &str) -> String {
    format!(
        "name = \"t\"\nversion = 3\nformat = 1\nseeds = 2\n[[situation]]\nname = \"a\"\n\
         scenario = \"lvms-outside-pass\"\nbelief = \"none\"\n{situation}"
    )
}

#[test]
fn bad_suites_are_refused_naming_what_is_wrong() {
    let ok = Suite::from_toml(&suite_text(""), "t.toml", None).unwrap();
    assert_eq!(ok.id(), "t-v3");
    ok.check().unwrap();
    let cases = [
        (
            "[[situation.vary]]\npath = \"car.nobody.start.s\"\nuniform = [1.0, 2.0]\n",
            "no car entry is named \"nobody\"",
        ),
        (
            "[[situation.vary]]\npath = \"truth.floor\"\nuniform = [1.0, 2.0]\nint = [1, 2]\n",
            "exactly one of uniform, int, choose or pick",
        ),
        (
            "[[situation.vary]]\npath = \"car.defender.start.s\"\nuniform = [3.0, 2.0]\n",
            "expected finite lo ≤ hi",
        ),
        (
            "[[situation.vary]]\npath = \"car.defender.start\"\nuniform = [1.0, 2.0]\n",
            "start",
        ),
        ("set = { run = [] }\n", "cannot set \"run\""),
        ("seeds = 0\n", "seeds = 0"),
    ];
    for (extra, want) in cases {
        let r = Suite::from_toml(&suite_text(extra), "t.toml", None).and_then(|s| s.check());
        let e = r.expect_err(extra).to_string();
        assert!(e.contains(want), "{extra}: {e}");
        assert!(e.contains("t.toml") || e.contains("situation"), "{e}");
    }
    let truth = suite_text("").replace("belief = \"none\"", "belief = \"truth\"");
    let e = Suite::from_toml(&truth, "t.toml", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("never given the ground truth"), "{e}");
    let e = Suite::from_toml(
        "name = \"t\"\nversion = 0\nformat = 1\nsituation = []\n",
        "x.toml",
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("at least one [[situation]]"), "{e}");
    let e = Suite::from_toml(
        "name = \"t\"\nversion = 0\nformat = 1\nsitu = 1\n",
        "x.toml",
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("suite x.toml:4") && e.contains("situ"), "{e}");
    // A situation whose scenario is not a race.
    let yas = suite_text("").replace("lvms-outside-pass", "yas-lap");
    let e = Suite::from_toml(&yas, "t.toml", None)
        .unwrap()
        .check()
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a race"), "{e}");
}

#[test]
fn the_estimate_belief_is_the_truth_with_a_smooth_error() {
    let mut sc = scenario::builtin("road-course-overtake").unwrap();
    let e = EstimateSpec {
        std: 0.03,
        corr_length: 40.0,
        bias: -0.02,
        seed: 4,
    };
    sc.runs[0].beliefs.insert(
        "ego".into(),
        BeliefDef::Estimate(scenario::EstimateDef { estimate: e }),
    );
    let p = Prepared::new(sc, &Paths::default(), None).unwrap();
    let b = p.belief_of("uniform", None).unwrap();
    let (t, m) = (p.truth().channel(0), b.channel(0));
    let d: Vec<f64> = t.iter().zip(m).map(|(a, b)| b - a).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    assert!((mean + 0.02).abs() < 0.01, "mean error {mean}");
    assert!((0.01..0.05).contains(&sd), "error sd {sd}");
    assert_eq!(*b, scenario::estimate(p.truth(), &e).unwrap());
    let bad = EstimateSpec { std: 0.9, ..e };
    assert!(
        bad.validate("b")
            .unwrap_err()
            .to_string()
            .contains("std = 0.9")
    );
}

#[test]
fn a_planner_episode_measures_its_pass_and_is_deterministic() {
    let s = overtake();
    let ep = s.episode("oval-dusty-outside", 0).unwrap();
    let solo = s.solo_reference(&ep, common::data_dir()).unwrap();
    assert!(
        solo.distance.last().unwrap() > &600.0,
        "the solo ego covers its 10 s"
    );
    for name in ["gripmap", "global"] {
        let spec = PlannerSpec::baseline(name).unwrap();
        let a = s.run_planner_episode(&ep, None, &spec, Some(&solo), false);
        let b = s.run_planner_episode(&ep, None, &spec, None, false);
        assert_eq!(a, b, "{name}: the same episode, the same record");
        assert!(a.ok, "{name}: {:?}", a.error);
        eprintln!("{name}: {a:?}");
        assert_eq!(a.cars_ahead, 1);
        assert_eq!(a.driver, format!("builtin:{name}"));
        assert_eq!(a.score, score_of(&a));
        let c = a.closest_approach_m.unwrap();
        assert!(c > 1.0 && c < 25.0, "closest approach {c}");
        if name == "global" {
            // The paper's incident: one global grip model overuses the dusty outside.
            assert!(a.spun && a.score == 0.0 && a.time_lost_s.is_none());
            assert!(a.peak_planned_true_utilisation > 1.0);
        } else {
            // On its estimate (2 % conservative, 3 % noise) it stays on its feet.
            assert!(!a.spun);
            let p = a.progress.unwrap();
            assert!(p > 0.8 && p < 1.05, "progress {p}");
            assert!(a.score > 50.0, "score {}", a.score);
        }
    }
}

fn record(situation: &str, index: usize, driver: &str, score: f64) -> EpisodeResult {
    let ep = suite::Episode {
        situation: situation.into(),
        index,
        seed: index as u64,
    };
    let mut r = EpisodeResult::failed("s-v0", &ep, driver, String::new());
    r.ok = true;
    r.error = None;
    r.score = score;
    r.pass_completed = score > 50.0;
    r
}

#[test]
fn aggregates_weigh_situations_equally_and_comparisons_pair_episodes() {
    let mut a = Vec::new();
    for k in 0..10 {
        a.push(record("x", k, "A", 10.0 * k as f64));
    }
    for k in 0..4 {
        a.push(record("y", k, "A", 100.0));
    }
    let agg = aggregate(&a, 2000, 0.95, 0).unwrap();
    assert_eq!(agg.episodes, 14);
    assert_eq!(agg.situations.len(), 2);
    assert_eq!(agg.situations[0].score.mean, 45.0);
    assert_eq!(agg.score.mean, (45.0 + 100.0) / 2.0);
    assert!(agg.score.lo < agg.score.mean && agg.score.mean < agg.score.hi);
    assert_eq!(agg.situations[1].score.lo, 100.0);
    assert_eq!(agg.situations[0].pass_rate, 0.4);
    assert_eq!(
        agg,
        aggregate(&a, 2000, 0.95, 0).unwrap(),
        "seeded: the same intervals"
    );
    // Against itself: no difference. Against a driver 10 points better everywhere: better.
    let same = compare(&a, &a, 1000, 0.95, 0).unwrap();
    assert_eq!(same.diff.mean, 0.0);
    assert_eq!(same.verdict, "no clear difference");
    let b: Vec<EpisodeResult> = a
        .iter()
        .map(|r| {
            let mut q = r.clone();
            q.driver = "B".into();
            q.score = (r.score + 10.0).min(100.0);
            q
        })
        .collect();
    let c = compare(&a, &b, 1000, 0.95, 0).unwrap();
    assert_eq!((c.a.as_str(), c.b.as_str()), ("A", "B"));
    assert!(c.diff.mean > 0.0 && c.diff.lo >= 0.0, "{c:?}");
    assert!(c.verdict == "b better" || c.diff.lo == 0.0);
    assert_eq!(c.unpaired, 0);
    // A failed episode scores 0; mixed drivers and bad options are refused.
    let f = EpisodeResult::failed(
        "s-v0",
        &suite::Episode {
            situation: "x".into(),
            index: 0,
            seed: 0,
        },
        "A",
        "boom".into(),
    );
    assert_eq!(score_of(&f), 0.0);
    let mut mixed = a.clone();
    mixed.push(record("x", 99, "B", 1.0));
    assert!(
        aggregate(&mixed, 2000, 0.95, 0)
            .unwrap_err()
            .to_string()
            .contains("mix")
    );
    assert!(aggregate(&a, 10, 0.95, 0).is_err());
    assert!(aggregate(&[], 2000, 0.95, 0).is_err());
}
