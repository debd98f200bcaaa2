//! Steps per second of the racing environment (`griprace_agents::env`) in Rust, without Python:
//! the default race (Pacejka ego + two planner opponents), the ego alone (Pacejka, point
//! mass), and the rayon batch of 64 and 1024 lone-ego envs (env-steps/s and car-steps/s,
//! a car-step being one car advanced by one env step). Beside f1tenth_gym on this machine
//! (`../shared/docs/peers.md`: ≈ 3.6 k env-steps/s with one car).
//! Run: `cargo bench -p griprace-agents --bench env`.

use std::time::Instant;

use griprace_agents::env::{EnvConfig, RaceEnv, RaceEnvBatch, StepOutcome};

const F1TENTH_ENV_STEPS: f64 = 3600.0;

fn single(name: &str, cfg: EnvConfig, steps: usize) {
    let mut env = RaceEnv::new(cfg, 1).unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    let mut out = [StepOutcome::default()];
    env.reset(Some(1), &mut obs).unwrap();
    let t0 = Instant::now();
    let mut n = 0;
    for k in 0..steps {
        if env.done(0) {
            env.reset(None, &mut obs).unwrap();
        }
        let a = [0.02 * ((k % 7) as f64 - 3.0), 0.3];
        env.step(&a, &mut obs, &mut out).unwrap();
        n += 1;
    }
    let rate = n as f64 / t0.elapsed().as_secs_f64();
    println!(
        "{name}: {rate:.0} env-steps/s ({:.0} car-steps/s), {:.1}× f1tenth_gym's ≈ 3.6 k",
        rate * env.world().n_cars() as f64,
        rate / F1TENTH_ENV_STEPS
    );
}

fn batch(num: usize, steps: usize) {
    let cfg = EnvConfig {
        n_cars: 1,
        ..EnvConfig::default()
    };
    let mut b = RaceEnvBatch::new(cfg, num).unwrap();
    let d = b.env(0).obs_dim();
    let mut obs = vec![0.0; num * d];
    let mut out = vec![StepOutcome::default(); num];
    b.reset(Some(1), &mut obs).unwrap();
    let a: Vec<f64> = (0..num)
        .flat_map(|k| [0.01 * (k % 5) as f64, 0.3])
        .collect();
    let t0 = Instant::now();
    for _ in 0..steps {
        b.step(&a, &mut obs, &mut out).unwrap();
    }
    let rate = (num * steps) as f64 / t0.elapsed().as_secs_f64();
    println!(
        "batch of {num} lone Pacejka egos ({} threads): {rate:.0} env-steps/s = car-steps/s",
        rayon::current_num_threads()
    );
}

fn main() {
    single(
        "default race (3 cars, 2 planner opponents)",
        EnvConfig::default(),
        2000,
    );
    let alone = EnvConfig {
        n_cars: 1,
        ..EnvConfig::default()
    };
    single("lone Pacejka ego", alone.clone(), 20_000);
    single(
        "lone point-mass ego (accel)",
        EnvConfig {
            car_model: "point_mass".into(),
            action_mode: "accel".into(),
            ..alone
        },
        20_000,
    );
    batch(64, 300);
    batch(1024, 30);
}
