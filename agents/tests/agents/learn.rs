//! Online grip learning: the baseline estimator on synthetic streams (it moves toward the
//! truth, never raises a cell without evidence, lowers where the car slides), the feature log,
//! map errors, and closed-loop sessions on the oval (deterministic per seed; the learned map
//! beats its prior; the true map is faster than the learned one, which is faster than its
//! start, and no map spins).

use griprace_agents::learn::{
    BaselineEstimator, COLUMNS, EstimatorConfig, FeatureLog, FixedBelief, GripLearner, Sample,
    map_error,
};
use griprace_agents::scenario::{self, Paths, Prepared, Scenario, SessionConfig};
use griprace_env_core::gripmap::{Grid, GripMap};
use proptest::prelude::*;

fn grid() -> Grid {
    Grid::new(1000.0, 100, 2, 8.0).unwrap()
}

fn prior(theta: f64) -> GripMap {
    GripMap::uniform(grid(), theta).unwrap()
}

/// A sample at (s, n) with base utilisation `u`.
fn at(s: f64, n: f64, u: f64, sliding: bool) -> Sample {
    Sample {
        s,
        n,
        util_base: u,
        sliding,
        ..Sample::default()
    }
}

/// Drives the estimator like a car that uses `frac` of the published θ of each cell it
/// passes on a lap at lateral offset `n` (slides where that exceeds the truth), for `laps`
/// laps; returns the published map.
fn drive(
    est: &mut BaselineEstimator,
    truth: &dyn Fn(f64) -> f64,
    frac: f64,
    n: f64,
    laps: usize,
) -> GripMap {
    let mut map = est.publish().unwrap();
    for _ in 0..laps {
        for k in 0..1000 {
            let s = k as f64 + 0.5;
            let want = frac * map.lookup(s, n);
            let t = truth(s);
            let slid = want > t;
            est.observe(&at(s, n, want.min(t), slid)).unwrap();
        }
        map = est.publish().unwrap();
    }
    map
}

#[test]
fn estimator_moves_toward_the_truth_and_lowers_where_the_car_slides() {
    let truth = |s: f64| {
        if (400.0..600.0).contains(&s) {
            0.7
        } else {
            0.95
        }
    };
    let mut est = BaselineEstimator::new(&prior(0.8), EstimatorConfig::default()).unwrap();
    let first = est.publish().unwrap();
    // Conservative start: the prior minus κσ₀.
    assert!((first.lookup(100.0, 1.0) - 0.7).abs() < 1e-12);
    let err = |m: &GripMap| {
        (0..1000)
            .map(|k| {
                let s = k as f64 + 0.5;
                (m.lookup(s, 1.0) - truth(s)).powi(2)
            })
            .sum::<f64>()
            / 1000.0
    };
    let e0 = err(&first).sqrt();
    let m = drive(&mut est, &truth, 0.9, 1.0, 12);
    let e1 = err(&m).sqrt();
    assert!(e1 < 0.5 * e0, "RMSE {e0:.4} -> {e1:.4}");
    // In the high-grip part the map grew well above the start; in the low-grip part the
    // slides hold it near the road (the forgetting factor lets it creep up again slowly).
    assert!(m.lookup(100.0, 1.0) > 0.85, "{}", m.lookup(100.0, 1.0));
    assert!(
        m.lookup(500.0, 1.0) <= 0.7 + 0.04,
        "{}",
        m.lookup(500.0, 1.0)
    );
    let (raised, lowered) = est.updates();
    assert!(raised > 0 && lowered > 0, "{raised} {lowered}");
    // The other lane was never driven: it still holds the prior's conservative start.
    assert_eq!(m.lookup(100.0, -5.0), first.lookup(100.0, -5.0));
}

#[test]
fn estimator_lowers_a_cell_the_car_slid_in_and_its_neighbours() {
    let mut est = BaselineEstimator::new(&prior(0.9), EstimatorConfig::default()).unwrap();
    let before = est.publish().unwrap();
    est.observe(&at(505.0, 1.0, 0.6, true)).unwrap();
    let after = est.publish().unwrap();
    for s in [495.0, 505.0, 515.0] {
        assert!(after.lookup(s, 1.0) <= 0.6 + 1e-12, "{s}");
        assert!(after.lookup(s, 1.0) < before.lookup(s, 1.0));
    }
    assert_eq!(after.lookup(535.0, 1.0), before.lookup(535.0, 1.0));
}

#[test]
fn estimator_options_are_checked() {
    for (cfg, field) in [
        (
            EstimatorConfig {
                forgetting: 0.0,
                ..EstimatorConfig::default()
            },
            "forgetting",
        ),
        (
            EstimatorConfig {
                prior_sigma: f64::NAN,
                ..EstimatorConfig::default()
            },
            "prior_sigma",
        ),
        (
            EstimatorConfig {
                probe: -0.1,
                ..EstimatorConfig::default()
            },
            "probe",
        ),
    ] {
        let e = BaselineEstimator::new(&prior(0.8), cfg)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{e}");
    }
    let e = BaselineEstimator::new(&prior(2.0), EstimatorConfig::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("theta_max"), "{e}");
    let mut est = BaselineEstimator::new(&prior(0.8), EstimatorConfig::default()).unwrap();
    assert!(est.update_cell(10_000, 0.5, false).is_err());
    assert!(est.update_cell(0, f64::NAN, false).is_err());
    assert!(est.observe(&at(1.0, 1.0, f64::INFINITY, false)).is_ok());
    assert!(
        est.publish().is_err(),
        "a non-finite utilisation is refused when committed"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Never raises θ in a cell without evidence: whatever the stream, a cell the car never
    /// entered, or entered only far below the believed limit without sliding, keeps its value.
    #[test]
    fn estimator_never_raises_without_evidence(
        stream in prop::collection::vec((0.0..1000.0f64, -7.9..7.9f64, 0.0..1.4f64, any::<bool>()), 1..300),
        low in 0.0..0.79f64,
    ) {
        let mut est = BaselineEstimator::new(&prior(0.8), EstimatorConfig::default()).unwrap();
        let start = est.publish().unwrap();
        for &(s, n, u, slid) in &stream {
            est.observe(&at(s, n, u, slid)).unwrap();
        }
        // A visit to a fresh cell far below the limit (u < 0.8 × 0.7): no evidence.
        let quiet = 999.5;
        let g = grid();
        let (qi, _) = g.index(quiet, 7.5);
        let touched = stream.iter().any(|&(s, _, _, _)| {
            let (i, _) = g.index(s, 0.0);
            i.abs_diff(qi) <= 1 || i.abs_diff(qi) == g.s_dim - 1
        });
        est.observe(&at(quiet, 7.5, low * 0.7, false)).unwrap();
        let end = est.publish().unwrap();
        let ev = est.evidence();
        for (k, &e) in ev.iter().enumerate() {
            let (b, a) = (start.theta()[k], end.theta()[k]);
            if e == 0 {
                prop_assert_eq!(a, b, "cell {} changed without evidence", k);
            }
            prop_assert!(a <= EstimatorConfig::default().theta_max && a >= EstimatorConfig::default().theta_min);
        }
        if !touched {
            let k = qi * g.n_lat() + g.index(quiet, 7.5).1;
            prop_assert_eq!(end.theta()[k], start.theta()[k]);
        }
    }
}

#[test]
fn feature_log_round_trips_a_sample() {
    let mut log = FeatureLog::new();
    assert!(log.is_empty());
    // Every field distinct: a column out of order cannot round-trip.
    let x = Sample {
        t: 1.5,
        lap: 2,
        s: 10.0,
        n: -1.0,
        cell_i: 3,
        cell_j: 4,
        speed: 50.0,
        chi: 0.03,
        beta: -0.04,
        yaw_rate: 0.25,
        ax: 1.1,
        ay: 12.0,
        ax_tilde: 1.2,
        ay_tilde: 12.5,
        g_tilde: 9.7,
        steer: 0.01,
        throttle: 0.6,
        brake: 0.05,
        cmd_ax: 0.7,
        cmd_ay: 11.0,
        alpha_f: 0.015,
        alpha_r: 0.02,
        util_base: 0.7,
        theta_belief: 0.8,
        sliding: true,
        spun: false,
    };
    log.push(&x, 1, 0, 0.9);
    assert_eq!(log.len(), 1);
    assert_eq!(log.columns.len(), COLUMNS.len());
    assert_eq!(log.column("theta_true"), Some(&[0.9][..]));
    assert_eq!(log.column("episode"), Some(&[1.0][..]));
    assert_eq!(log.sample(0).unwrap(), x);
    assert!(log.sample(1).is_err());
    assert!(log.column("nope").is_none());
}

#[test]
fn map_error_over_visited_and_all_cells() {
    let truth = prior(0.9);
    let belief = prior(0.7);
    let mut visited = vec![false; grid().n_cells()];
    let e = map_error(&belief, &truth, &visited).unwrap();
    assert!((e.rmse_all - 0.2).abs() < 1e-12 && e.rmse_visited.is_nan());
    visited[0] = true;
    let e = map_error(&belief, &truth, &visited).unwrap();
    assert!((e.rmse_visited - 0.2).abs() < 1e-12 && (e.bias_visited + 0.2).abs() < 1e-12);
    assert_eq!(e.visited_cells, 1);
    assert!(map_error(&belief, &truth, &[true]).is_err());
}

/// The shipped grip-learning scenario with fewer laps (a test's budget).
fn learning(laps: usize) -> Prepared {
    let mut sc: Scenario = scenario::builtin("grip-learning").unwrap();
    sc.learning.as_mut().unwrap().laps = laps;
    Prepared::new(
        sc,
        &Paths {
            base: None,
            data: None,
        },
        None,
    )
    .unwrap()
}

#[test]
fn sessions_are_deterministic_and_the_learned_map_improves() {
    let p = learning(4);
    let a = p.learn_run("learned", true, &mut |_| {}).unwrap();
    let b = p.learn_run("learned", true, &mut |_| {}).unwrap();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    assert_eq!(a.maps, b.maps);
    assert_eq!(a.features, b.features);
    assert_eq!(a.laps.len(), 4);
    // The map moves toward the truth on the cells the car drove, and the belief the car
    // drives is versioned per publish.
    assert!(
        a.final_error.rmse_visited < a.initial_error.rmse_visited - 0.02,
        "{:?} -> {:?}",
        a.initial_error,
        a.final_error
    );
    assert!(
        a.laps
            .windows(2)
            .all(|w| w[1].belief_version > w[0].belief_version)
    );
    assert_eq!(a.maps.len(), a.map_laps.len());
    // The learner saw every step: one feature row per step, the target the truth under the car.
    let f = a.features.as_ref().unwrap();
    assert_eq!(f.len() as f64, (a.sim_time / 0.01).round());
    let tt = f.column("theta_true").unwrap();
    assert!(tt.iter().all(|t| (0.65 - 1e-9..=1.0 + 1e-9).contains(t)));
    // Faster once learned: the last lap beats the first (driven on the conservative start).
    let (first, last) = (a.laps[0].time_s, a.laps.last().unwrap().time_s);
    if let (Some(f0), Some(l)) = (first, last) {
        assert!(l < f0, "{f0} -> {l}");
    }
}

#[test]
fn no_map_spins_and_the_true_map_is_fastest() {
    let p = learning(2);
    let none = p.learn_run("none", false, &mut |_| {}).unwrap();
    let truth = p.learn_run("truth", false, &mut |_| {}).unwrap();
    let learned = p.learn_run("learned", false, &mut |_| {}).unwrap();
    assert!(none.spins >= 1, "{:?}", none.laps);
    assert_eq!(truth.spins, 0);
    assert_eq!(truth.final_error.rmse_all, 0.0);
    let t = truth.best_lap_s.unwrap();
    let l = learned.best_lap_s.unwrap();
    assert!(t < l, "truth {t} vs learned {l}");
}

#[test]
fn a_fixed_belief_of_another_track_is_refused() {
    let p = learning(1);
    let other = GripMap::uniform(Grid::new(500.0, 50, 2, 8.0).unwrap(), 0.8).unwrap();
    let mut l = FixedBelief::new("wrong", other);
    let e = p
        .learn(
            "learned",
            &mut l,
            &SessionConfig {
                laps: 1,
                max_spins: 1,
                record_features: false,
            },
            &mut |_| {},
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("wrong") && e.contains("s_max"), "{e}");
}
