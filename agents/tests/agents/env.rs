//! Tests of the racing environment (`griprace_agents::env`) behind the Python front.

use griprace_agents::env::{
    ActionMode, EnvConfig, MapSpec, ModelKind, RaceEnv, RaceEnvBatch, StepOutcome,
};

fn run(env: &mut RaceEnv, steps: usize, policy: impl Fn(usize) -> [f64; 2]) -> (Vec<f32>, f64) {
    let nc = env.n_controlled();
    let mut obs = vec![0.0; nc * env.obs_dim()];
    let mut out = vec![StepOutcome::default(); nc];
    env.reset(Some(3), &mut obs).unwrap();
    let mut total = 0.0;
    for k in 0..steps {
        if (0..nc).all(|i| env.done(i)) {
            break;
        }
        let a: Vec<f64> = (0..nc).flat_map(|_| policy(k)).collect();
        env.step(&a, &mut obs, &mut out).unwrap();
        total += out[0].reward;
        assert!(obs.iter().all(|x| x.is_finite()));
    }
    (obs, total)
}

#[test]
fn default_env_drives_and_is_deterministic() {
    let cfg = EnvConfig::default();
    let mut env = RaceEnv::new(cfg.clone(), 1).unwrap();
    assert_eq!(env.world().n_cars(), 3);
    assert!(env.obs_names().iter().any(|n| n.contains("theta")));
    let d0 = env.world().race().distance(0);
    let (o1, r1) = run(&mut env, 100, |_| [0.0, 0.3]);
    let moved = env.world().race().distance(0) - d0;
    assert!(moved > 150.0, "the ego moved {moved} m in 5 s");
    assert!(
        r1.is_finite() && env.reward_terms(0).progress > 0.0,
        "reward {r1}"
    );
    // The opponents drive themselves.
    for i in 1..3 {
        assert!(env.world().race().distance(i) > 150.0);
    }
    let mut again = RaceEnv::new(cfg, 1).unwrap();
    let (o2, r2) = run(&mut again, 100, |_| [0.0, 0.3]);
    assert_eq!(o1, o2);
    assert_eq!(r1.to_bits(), r2.to_bits());
}

#[test]
fn action_modes_and_privileged_obs() {
    let accel = EnvConfig {
        car_model: ModelKind::PointMass,
        action_mode: ActionMode::Accel,
        n_cars: 1,
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(accel, 1).unwrap();
    run(&mut env, 60, |_| [0.2, 0.0]);
    assert!(env.world().race().distance(0) > 100.0);
    let target = EnvConfig {
        action_mode: ActionMode::Target,
        n_cars: 2,
        privileged: true,
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(target, 1).unwrap();
    assert!(env.obs_names().iter().any(|n| n == "truth.theta_true"));
    run(&mut env, 100, |_| [0.0, 0.5]);
    let d = env.world().race().distance(0);
    assert!(d > 200.0, "target mode moved {d} m");
    assert!(!env.world().car(0).spun());
}

#[test]
fn full_throttle_ends_the_episode_with_events() {
    let cfg = EnvConfig {
        n_cars: 1,
        max_time: 30.0,
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(cfg, 1).unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    let mut out = [StepOutcome::default()];
    env.reset(None, &mut obs).unwrap();
    let (mut events, mut steps) = (0, 0);
    while !env.done(0) {
        env.step(&[0.0, 1.0], &mut obs, &mut out).unwrap();
        events += env.events().len();
        steps += 1;
    }
    assert!(out[0].terminated || out[0].truncated);
    assert!(
        events > 0 && steps <= 600,
        "{events} events in {steps} steps"
    );
    assert!(env.step(&[0.0, 0.0], &mut obs, &mut out).is_err());
}

#[test]
fn bad_input_is_rejected_and_changes_nothing() {
    // A mode that does not exist is a parse error naming the variants.
    let e = serde_json::from_str::<EnvConfig>(r#"{"action_mode": "fly"}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("fly") && e.contains("actuator"), "{e}");
    for (cfg, what) in [
        (
            EnvConfig {
                n_cars: 0,
                ..EnvConfig::default()
            },
            "n_cars",
        ),
        (
            EnvConfig {
                car_model: ModelKind::PointMass,
                ..EnvConfig::default()
            },
            "actuator",
        ),
        (
            EnvConfig {
                control_dt: 0.015,
                ..EnvConfig::default()
            },
            "control_dt",
        ),
        (
            EnvConfig {
                track: "no_such_track".into(),
                ..EnvConfig::default()
            },
            "no_such_track",
        ),
    ] {
        let e = RaceEnv::new(cfg, 1).unwrap_err().to_string();
        assert!(e.contains(what), "{e}");
    }
    let mut env = RaceEnv::new(
        EnvConfig {
            n_cars: 1,
            ..EnvConfig::default()
        },
        1,
    )
    .unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    let mut out = [StepOutcome::default()];
    env.reset(Some(1), &mut obs).unwrap();
    let before = obs.clone();
    for a in [[f64::NAN, 0.0], [0.0, 1.5]] {
        let e = env.step(&a, &mut obs, &mut out).unwrap_err().to_string();
        assert!(e.contains("action[0]"), "{e}");
    }
    assert!(env.step(&[0.0], &mut obs, &mut out).is_err());
    assert_eq!(obs, before);
    assert_eq!(env.world().steps(), 0);
}

#[test]
fn batch_equals_single_envs_with_autoreset() {
    let cfg = EnvConfig {
        n_cars: 2,
        max_time: 1.0,
        ..EnvConfig::default()
    };
    let n = 3;
    let mut batch = RaceEnvBatch::new(cfg.clone(), n).unwrap();
    let d = batch.env(0).obs_dim();
    let mut obs = vec![0.0; n * d];
    let mut out = vec![StepOutcome::default(); n];
    batch.reset(Some(10), &mut obs).unwrap();
    let mut singles: Vec<RaceEnv> = (0..n)
        .map(|_| RaceEnv::new(cfg.clone(), 1).unwrap())
        .collect();
    let mut so = vec![vec![0.0f32; d]; n];
    for (k, e) in singles.iter_mut().enumerate() {
        e.reset(Some(10 + k as u64), &mut so[k]).unwrap();
        assert_eq!(&obs[k * d..(k + 1) * d], &so[k][..]);
    }
    let mut resets = 0;
    for step in 0..30 {
        let a: Vec<f64> = (0..n)
            .flat_map(|k| [0.0, 0.1 * k as f64 + 0.01 * step as f64])
            .collect();
        batch.step(&a, &mut obs, &mut out).unwrap();
        for k in 0..n {
            let mut o1 = [StepOutcome::default()];
            if singles[k].done(0) {
                singles[k].reset(None, &mut so[k]).unwrap();
                resets += 1;
                assert_eq!(out[k], StepOutcome::default());
            } else {
                singles[k]
                    .step(&a[2 * k..2 * k + 2], &mut so[k], &mut o1)
                    .unwrap();
                assert_eq!(out[k], o1[0], "env {k} step {step}");
            }
            assert_eq!(&obs[k * d..(k + 1) * d], &so[k][..], "env {k} step {step}");
        }
    }
    assert!(resets >= n, "{resets} autoresets");
}

#[test]
fn normalised_observation_is_the_raw_one_over_its_scales() {
    let raw_cfg = EnvConfig {
        privileged: true,
        ..EnvConfig::default()
    };
    let mut norm_cfg = raw_cfg.clone();
    norm_cfg.obs.normalize = true;
    let mut raw = RaceEnv::new(raw_cfg, 1).unwrap();
    let mut norm = RaceEnv::new(norm_cfg, 1).unwrap();
    assert_eq!((raw.obs_bound(), norm.obs_bound()), (1e6, 10.0));
    assert!(raw.obs_scales().iter().all(|&k| k == 1.0));
    let scales = norm.obs_scales();
    assert_eq!(scales.len(), norm.obs_dim());
    assert!(scales.iter().all(|&k| k.is_finite() && k > 0.0));
    let at = |name: &str| scales[norm.obs_names().iter().position(|n| n == name).unwrap()];
    let track = norm.world().track();
    assert_eq!(at("ego.s"), f64::from(track.length() as f32));
    assert_eq!(at("ego.n"), f64::from(track.max_half_width() as f32));
    assert_eq!(at("ego.speed"), 100.0);
    assert_eq!(at("look10.ds"), 100.0);
    assert_eq!(at("opp1.ds"), 100.0);
    assert_eq!(at("truth.theta_true"), 1.0);
    // The same race (the same seed, the same actions): each float is the raw one divided by
    // its scale, bit for bit, and a racing car's lie within ±1 except where a scale says rare.
    let (o_raw, _) = run(&mut raw, 60, |_| [0.02, 0.4]);
    let (o_norm, _) = run(&mut norm, 60, |_| [0.02, 0.4]);
    for (k, ((&r, &n), &sc)) in o_raw.iter().zip(&o_norm).zip(&scales).enumerate() {
        assert_eq!(
            n.to_bits(),
            (r / sc as f32).clamp(-10.0, 10.0).to_bits(),
            "{}",
            norm.obs_names()[k]
        );
        assert!(n.abs() <= 1.0, "{} = {n}", norm.obs_names()[k]);
    }
}

/// The same-step autoreset: an ended episode's last observation is in `final_obs` and the step
/// returns the next episode's first one, as a single env stepped and then reset gives them.
#[test]
fn batch_same_step_autoreset_keeps_the_final_observation() {
    let cfg = EnvConfig {
        n_cars: 1,
        max_time: 0.5,
        ..EnvConfig::default()
    };
    let n = 2;
    let mut batch = RaceEnvBatch::new(cfg.clone(), n).unwrap();
    batch.set_same_step(true);
    let d = batch.env(0).obs_dim();
    let mut obs = vec![0.0; n * d];
    let mut out = vec![StepOutcome::default(); n];
    batch.reset(Some(4), &mut obs).unwrap();
    let mut singles: Vec<RaceEnv> = (0..n)
        .map(|_| RaceEnv::new(cfg.clone(), 1).unwrap())
        .collect();
    let mut so = vec![vec![0.0f32; d]; n];
    for (k, e) in singles.iter_mut().enumerate() {
        e.reset(Some(4 + k as u64), &mut so[k]).unwrap();
    }
    let mut ended = 0;
    for step in 0..25 {
        let a: Vec<f64> = (0..n).flat_map(|k| [0.0, 0.2 * k as f64]).collect();
        batch.step(&a, &mut obs, &mut out).unwrap();
        for k in 0..n {
            let mut o1 = [StepOutcome::default()];
            singles[k]
                .step(&a[2 * k..2 * k + 2], &mut so[k], &mut o1)
                .unwrap();
            assert_eq!(out[k], o1[0], "env {k} step {step}");
            assert_eq!(batch.ended()[k], o1[0].truncated || o1[0].terminated);
            if batch.ended()[k] {
                ended += 1;
                assert_eq!(&batch.final_obs()[k * d..(k + 1) * d], &so[k][..]);
                singles[k].reset(None, &mut so[k]).unwrap();
            }
            assert_eq!(&obs[k * d..(k + 1) * d], &so[k][..], "env {k} step {step}");
        }
    }
    assert!(ended >= 2 * n, "{ended} episodes ended");
}

/// `accel` actions drive the single-track car: a simple law on the observation (lateral
/// acceleration from the curvature, the offset and the heading; a speed hold) laps the oval
/// without a spin, while demanding more than the true grip slides and spins it.
#[test]
fn accel_actions_drive_the_single_track_car_and_overuse_spins_it() {
    let cfg = EnvConfig {
        n_cars: 1,
        action_mode: ActionMode::Accel,
        accel_scale: (12.0, 25.0),
        max_time: 45.0,
        max_laps: 1,
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(cfg.clone(), 1).unwrap();
    let names = env.obs_names().to_vec();
    let ix = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (iv, ik, i_n, ih) = (
        ix("ego.speed"),
        ix("ego.curvature"),
        ix("ego.n"),
        ix("ego.heading"),
    );
    let mut obs = vec![0.0f32; env.obs_dim()];
    let mut out = [StepOutcome::default()];
    env.reset(Some(1), &mut obs).unwrap();
    while !env.done(0) {
        let (v, k, n, h) = (
            obs[iv] as f64,
            obs[ik] as f64,
            obs[i_n] as f64,
            obs[ih] as f64,
        );
        let ay = v * v * k - n - 1.2 * v * h.sin();
        let ax = 0.5 * (60.0 - v);
        let a = [(ax / 12.0).clamp(-1.0, 1.0), (ay / 25.0).clamp(-1.0, 1.0)];
        env.step(&a, &mut obs, &mut out).unwrap();
    }
    assert!(!env.world().car(0).spun(), "the lap law spun");
    assert_eq!(env.world().race().laps(0), 1, "no lap in 45 s");
    // 25 m/s² across at 60 m/s on the dusty outside (θ 0.65) is beyond any tyre: it spins.
    let mut env = RaceEnv::new(cfg, 1).unwrap();
    env.reset(Some(1), &mut obs).unwrap();
    let mut steps = 0;
    while !env.done(0) && steps < 200 {
        env.step(&[0.5, 1.0], &mut obs, &mut out).unwrap();
        steps += 1;
    }
    assert!(
        env.world().car(0).spun() && out[0].terminated,
        "no spin in {steps} steps"
    );
}

/// A random-field truth (θ 0.6–1, 80 m patches).
fn random_road() -> MapSpec {
    serde_json::from_str(r#"{"kind": "random_field", "std": 0.15, "clip": [0.6, 1.0], "corr_length": 80.0, "cell_s": 4.0, "cell_n": 1.0}"#).unwrap()
}

/// `truth_per_episode`: each reset seed gives its own ground truth (the belief follows it when
/// the car believes the truth), the same seed the same one, bit for bit.
#[test]
fn truth_per_episode_draws_a_new_road_per_seed() {
    let cfg = EnvConfig {
        n_cars: 1,
        truth: random_road(),
        truth_per_episode: true,
        privileged: true,
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(cfg.clone(), 1).unwrap();
    let d = env.obs_dim();
    let mut obs = vec![0.0f32; d];
    let map_of = |env: &mut RaceEnv, seed: Option<u64>, obs: &mut [f32]| {
        env.reset(seed, obs).unwrap();
        let track = env.world().track().clone();
        let m = env.world().truth();
        let cells: Vec<f64> = (0..200)
            .map(|k| m.lookup(k as f64 * track.length() / 200.0, 2.0))
            .collect();
        (env.truth_seed().unwrap(), cells)
    };
    let (s1, m1) = map_of(&mut env, Some(5), &mut obs);
    let (s2, m2) = map_of(&mut env, None, &mut obs);
    let (s3, m3) = map_of(&mut env, Some(5), &mut obs);
    assert_ne!(s1, s2);
    assert_ne!(m1, m2);
    assert_eq!((s1, &m1), (s3, &m3));
    let spread =
        m1.iter().cloned().fold(f64::NAN, f64::max) - m1.iter().cloned().fold(f64::NAN, f64::min);
    assert!(spread > 0.1, "θ varies by {spread} only");
    // The car believes the truth of this episode.
    let names = env.obs_names().to_vec();
    let ix = |n: &str| names.iter().position(|x| x == n).unwrap();
    let mut out = [StepOutcome::default()];
    env.step(&[0.0, 0.2], &mut obs, &mut out).unwrap();
    let (b, tr) = (
        obs[ix("truth.theta_belief_center")],
        obs[ix("truth.theta_true_center")],
    );
    assert!(b == tr && b < 1.0, "belief {b}, truth {tr}");
    // Another env with the same config and seeds races on the same roads.
    let mut again = RaceEnv::new(cfg, 1).unwrap();
    assert_eq!(map_of(&mut again, Some(5), &mut obs), (s1, m1));
}

/// `belief_scale` scales what the cars believe: the truth's values (each episode's with
/// `truth_per_episode`) or the belief map's; out-of-range factors and products are errors.
#[test]
fn belief_scale_scales_the_believed_theta() {
    let cfg = EnvConfig {
        n_cars: 1,
        truth: random_road(),
        truth_per_episode: true,
        belief_scale: 0.8,
        privileged: true,
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(cfg.clone(), 1).unwrap();
    let names = env.obs_names().to_vec();
    let ix = |n: &str| names.iter().position(|x| x == n).unwrap();
    let mut obs = vec![0.0f32; env.obs_dim()];
    for seed in [3, 4] {
        env.reset(Some(seed), &mut obs).unwrap();
        let (b, tr) = (
            obs[ix("truth.theta_belief_center")],
            obs[ix("truth.theta_true_center")],
        );
        assert!(
            (b - 0.8 * tr).abs() < 1e-6 && tr < 1.0,
            "belief {b}, truth {tr}"
        );
        let m = env.world().belief(0).expect("a belief map");
        let t = env.world().truth();
        assert_eq!(m.theta().len(), t.theta().len());
        assert!(m.theta().iter().zip(t.theta()).all(|(b, t)| *b == 0.8 * t));
    }
    // A given belief map is scaled too.
    let uniform = EnvConfig {
        belief: Some(serde_json::from_str(r#"{"kind": "uniform", "theta": 0.9}"#).unwrap()),
        truth_per_episode: false,
        belief_scale: 0.5,
        ..cfg.clone()
    };
    let env = RaceEnv::new(uniform, 1).unwrap();
    assert!(
        env.world()
            .belief(0)
            .unwrap()
            .theta()
            .iter()
            .all(|&v| v == 0.45)
    );
    for bad in [0.0, 2.5, f64::NAN] {
        let e = RaceEnv::new(
            EnvConfig {
                belief_scale: bad,
                ..cfg.clone()
            },
            1,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("belief_scale"), "{e}");
    }
}

/// `start_slot` puts the controlled car at the back of the rolling column, the others ahead of
/// it in their order.
#[test]
fn start_slot_moves_the_controlled_car_back() {
    let cfg = EnvConfig {
        n_cars: 3,
        start_slot: 2,
        start_jitter: [0.0; 3],
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(cfg.clone(), 1).unwrap();
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(0), &mut obs).unwrap();
    let track = env.world().track().clone();
    let ahead = |a: usize, b: usize| {
        let (sa, sb) = (env.world().car(a).pose().s, env.world().car(b).pose().s);
        let d = (sa - sb).rem_euclid(track.length());
        d > 0.0 && d < 0.5 * track.length()
    };
    assert!(
        ahead(1, 0) && ahead(2, 0) && ahead(1, 2),
        "car 0 is not last"
    );
    let bad = EnvConfig {
        start_slot: 3,
        ..cfg
    };
    let e = RaceEnv::new(bad, 1).unwrap_err().to_string();
    assert!(e.contains("start_slot"), "{e}");
}

/// `obs.lidar` appends a scan: the beams' names, their scale (the range) when normalised, a car
/// ahead seen at its distance, and a bad config named.
#[test]
fn lidar_observation_sees_the_edges_and_the_car_ahead() {
    use griprace_agents::env::{LidarConfig, ObsOptions};
    let lidar = LidarConfig {
        beams: 181,
        fov: std::f64::consts::PI,
        range: 80.0,
    };
    let cfg = EnvConfig {
        n_cars: 2,
        start_slot: 1,
        start_jitter: [0.0; 3],
        obs: ObsOptions {
            lidar: Some(lidar),
            normalize: true,
            ..ObsOptions::default()
        },
        ..EnvConfig::default()
    };
    let mut env = RaceEnv::new(cfg.clone(), 1).unwrap();
    let names = env.obs_names().to_vec();
    let first = names.iter().position(|n| n == "lidar.0").unwrap();
    assert_eq!(names.len() - first, 181);
    assert_eq!(names.last().unwrap(), "lidar.180");
    assert!(env.obs_scales()[first..].iter().all(|&k| k == 80.0));
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(0), &mut obs).unwrap();
    let scan: Vec<f32> = obs[first..].iter().map(|x| x * 80.0).collect();
    // The beam towards the car ahead's centre ends on its body: at most its half diagonal
    // (about 2.7 m) short of the centre; every beam reads within the range.
    let w = env.world();
    let track = w.track();
    let at = |j: usize| {
        let p = w.car(j).pose();
        let q = track.to_world(p.s, p.n);
        (q[0], q[1], track.sample(p.s).theta + p.heading)
    };
    let ((x0, y0, yaw0), (x1, y1, _)) = (at(0), at(1));
    let d = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
    let bearing = ((y1 - y0).atan2(x1 - x0) - yaw0 + std::f64::consts::PI)
        .rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    let k =
        ((bearing + std::f64::consts::FRAC_PI_2) / (std::f64::consts::PI / 180.0)).round() as usize;
    let hit = scan[k] as f64;
    assert!(
        hit <= d && hit >= d - 2.8,
        "beam {k} towards the car {d:.2} m away reads {hit:.2} m"
    );
    assert!(scan.iter().all(|d| (0.0..=80.0).contains(d)));
    // Sideways (beams 0 and 180) the track edges are near (the oval is 15-20 m wide).
    assert!(
        scan[0] < 25.0 && scan[180] < 25.0,
        "{} {}",
        scan[0],
        scan[180]
    );
    let bad = EnvConfig {
        obs: ObsOptions {
            lidar: Some(LidarConfig { beams: 0, ..lidar }),
            ..ObsOptions::default()
        },
        ..cfg
    };
    let e = RaceEnv::new(bad, 1).unwrap_err().to_string();
    assert!(e.contains("obs.lidar.beams"), "{e}");
}
