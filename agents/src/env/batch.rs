//! Many copies of one single-agent env stepped together (the native vector env).

use rayon::prelude::*;

use griprace_env_core::error::{Error, Result};

use super::RaceEnv;
use super::action::ActionDecoder;
use super::config::EnvConfig;
use super::reward::StepOutcome;

/// Many independent copies of one single-agent env stepped together (rayon), with the
/// Gymnasium `NEXT_STEP` autoreset: an env whose episode ended on the previous step is reset
/// instead of stepped, its action ignored, reward 0, neither terminated nor truncated. With
/// [`set_same_step`](Self::set_same_step) the autoreset is `SAME_STEP` instead (what
/// Stable-Baselines3's vector envs do): an env whose episode ends in a step is reset in that
/// step, the step returns the new episode's first observation, and the last observation of the
/// ended episode is kept in [`final_obs`](Self::final_obs).
#[derive(Debug, Clone)]
pub struct RaceEnvBatch {
    envs: Vec<RaceEnv>,
    pending_reset: Vec<bool>,
    next_seed: Vec<Option<u64>>,
    same_step: bool,
    final_obs: Vec<f32>,
    ended: Vec<bool>,
}

impl RaceEnvBatch {
    /// `num_envs` (1..=65536) copies of the env of `cfg` with one controlled car each.
    pub fn new(cfg: EnvConfig, num_envs: usize) -> Result<RaceEnvBatch> {
        if !(1..=65_536).contains(&num_envs) {
            return Err(Error::invalid(format!(
                "num_envs = {num_envs} must lie in [1, 65536]"
            )));
        }
        let first = RaceEnv::new(cfg, 1)?;
        let d = first.obs_dim();
        let envs = vec![first; num_envs];
        Ok(RaceEnvBatch {
            pending_reset: vec![false; num_envs],
            next_seed: vec![None; num_envs],
            same_step: false,
            final_obs: vec![0.0; num_envs * d],
            ended: vec![false; num_envs],
            envs,
        })
    }

    /// Chooses the `SAME_STEP` autoreset (true) or the `NEXT_STEP` one (false, the default);
    /// see the [type docs](Self).
    pub fn set_same_step(&mut self, on: bool) {
        self.same_step = on;
    }

    /// Whether the autoreset is `SAME_STEP`.
    pub fn same_step(&self) -> bool {
        self.same_step
    }

    /// Which envs' episodes ended in the last step (`num_envs`).
    pub fn ended(&self) -> &[bool] {
        &self.ended
    }

    /// With the `SAME_STEP` autoreset, the last observation of each env whose episode ended in
    /// the last step (`num_envs × obs_dim`; the other rows hold stale values).
    pub fn final_obs(&self) -> &[f32] {
        &self.final_obs
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the batch is empty (never: at least one env).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Env `k`.
    pub fn env(&self, k: usize) -> &RaceEnv {
        &self.envs[k]
    }

    /// Resets every env (env `k` with `seed + k`; none: each env's own next seed) and writes
    /// the observations (`num_envs × obs_dim`).
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()> {
        let d = self.envs[0].obs_dim();
        if obs.len() != d * self.envs.len() {
            return Err(Error::invalid(format!(
                "observation buffer holds {} floats, expected num_envs × obs_dim = {}",
                obs.len(),
                d * self.envs.len()
            )));
        }
        self.envs
            .par_iter_mut()
            .zip(obs.par_chunks_mut(d))
            .enumerate()
            .try_for_each(|(k, (e, o))| e.reset(seed.map(|s| s.wrapping_add(k as u64)), o))?;
        self.pending_reset.fill(false);
        self.next_seed.fill(None);
        Ok(())
    }

    /// One step of every env (`actions`: `num_envs × 2`) with the autoreset described above;
    /// writes observations, rewards, terminations and truncations.
    pub fn step(
        &mut self,
        actions: &[f64],
        obs: &mut [f32],
        out: &mut [StepOutcome],
    ) -> Result<()> {
        let (n, d) = (self.envs.len(), self.envs[0].obs_dim());
        if actions.len() != 2 * n || obs.len() != d * n || out.len() != n {
            return Err(Error::invalid(format!(
                "batch step: actions hold {} values (expected num_envs × 2 = {}), observations {} floats (expected {}), outcomes {} (expected {n})",
                actions.len(),
                2 * n,
                obs.len(),
                d * n,
                out.len()
            )));
        }
        ActionDecoder::check(actions, 0)?;
        let same_step = self.same_step;
        self.envs
            .par_iter_mut()
            .zip(self.pending_reset.par_iter_mut())
            .zip(obs.par_chunks_mut(d))
            .zip(out.par_iter_mut().zip(actions.par_chunks(2)))
            .zip(
                self.final_obs
                    .par_chunks_mut(d)
                    .zip(self.ended.par_iter_mut()),
            )
            .try_for_each(|((((e, pending), o), (r, a)), (fin, ended))| {
                *ended = false;
                if *pending {
                    e.reset(None, o)?;
                    *r = StepOutcome::default();
                    *pending = false;
                } else {
                    let mut one = [StepOutcome::default()];
                    e.step(a, o, &mut one)?;
                    *r = one[0];
                    *ended = r.terminated || r.truncated;
                    if *ended && same_step {
                        fin.copy_from_slice(o);
                        e.reset(None, o)?;
                    } else {
                        *pending = *ended;
                    }
                }
                Ok::<(), Error>(())
            })
    }
}
