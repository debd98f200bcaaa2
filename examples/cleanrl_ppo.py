"""A CleanRL-style single-file PPO (continuous actions) on ``gym.make_vec``: the native Rust batch.

    pip install griprace torch
    python examples/cleanrl_ppo.py --env-id GripRace-TimeTrial-Oval-v0 --total-timesteps 300000 \
        --seed 0 --out runs/cleanrl-oval-s0

In the style of CleanRL's ``ppo_continuous_action.py`` (Huang et al., "CleanRL: High-quality
Single-file Implementations of Deep Reinforcement Learning Algorithms", JMLR 2022): a separate
actor and critic MLP, a state-independent log-std, GAE, clipped surrogate and value losses,
advantage normalisation, gradient clipping, a linearly annealed learning rate. Written here from
the algorithm, not copied.

GripRace's vector env uses Gymnasium's ``NEXT_STEP`` autoreset: the step after an episode ended
resets that env, ignores its action and returns reward 0. That step is not a transition of any
episode, so it is masked out of the loss, and the ended step is the last of its episode for GAE
(bootstrapped from the value of the final observation when the episode was truncated, not when
it terminated).

Writes ``curve.csv`` (env steps, wall time, mean return and length of the episodes finished
since the last row) and ``summary.json`` (wall time, env steps per second, the fraction of the
wall time spent in the env) into ``--out``; ``--save`` also writes the policy (``agent.pt``).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from torch.distributions.normal import Normal

import griprace  # noqa: F401  (registers the ids)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env-id", default="GripRace-TimeTrial-Oval-v0")
    p.add_argument("--total-timesteps", type=int, default=300_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--num-steps", type=int, default=256, help="steps per env per rollout")
    p.add_argument("--learning-rate", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.995)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--num-minibatches", type=int, default=8)
    p.add_argument("--update-epochs", type=int, default=5)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--log-std-init", type=float, default=-1.0)
    p.add_argument("--max-time", type=float, default=None, help="override the task's max_time [s]")
    p.add_argument("--out", type=Path, default=Path("runs/cleanrl"))
    p.add_argument("--save", action="store_true")
    return p.parse_args(argv)


def layer(n_in: int, n_out: int, std: float = float(np.sqrt(2))) -> nn.Linear:
    lin = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class Agent(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, log_std_init: float) -> None:
        super().__init__()
        self.critic = nn.Sequential(
            layer(obs_dim, 128), nn.Tanh(), layer(128, 128), nn.Tanh(), layer(128, 1, 1.0)
        )
        self.actor_mean = nn.Sequential(
            layer(obs_dim, 128), nn.Tanh(), layer(128, 128), nn.Tanh(), layer(128, act_dim, 0.01)
        )
        self.actor_logstd = nn.Parameter(torch.full((1, act_dim), log_std_init))

    def value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def act(
        self, x: torch.Tensor, action: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        mean = self.actor_mean(x)
        dist = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(-1), dist.entropy().sum(-1), self.value(x)


def main(argv: list[str] | None = None) -> dict[str, float]:
    a = parse(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(a.seed)
    torch.set_num_threads(1)
    extra = {} if a.max_time is None else {"max_time": a.max_time}
    envs = gym.make_vec(a.env_id, num_envs=a.num_envs, **extra)
    n, steps = a.num_envs, a.num_steps
    obs_dim = int(np.prod(envs.single_observation_space.shape or (1,)))
    act_dim = int(np.prod(envs.single_action_space.shape or (1,)))
    agent = Agent(obs_dim, act_dim, a.log_std_init)
    opt = torch.optim.Adam(agent.parameters(), lr=a.learning_rate, eps=1e-5)

    obs_b = torch.zeros((steps, n, obs_dim))
    act_b = torch.zeros((steps, n, act_dim))
    logp_b = torch.zeros((steps, n))
    rew_b = torch.zeros((steps, n))
    val_b = torch.zeros((steps, n))
    end_b = torch.zeros((steps, n))  # the episode ended at this step
    boot_b = torch.zeros((steps, n))  # value of the final observation (truncated episodes)
    valid_b = torch.zeros((steps, n))  # a real transition (not an autoreset step)

    t0 = time.perf_counter()
    env_time = 0.0
    te = time.perf_counter()
    obs_np, _ = envs.reset(seed=a.seed)
    env_time += time.perf_counter() - te
    next_obs = torch.as_tensor(obs_np)
    autoreset = np.zeros(n, dtype=bool)
    ep_ret, ep_len = np.zeros(n), np.zeros(n, dtype=int)
    finished: list[tuple[float, int]] = []
    rows: list[dict[str, float]] = []
    global_step = 0
    iterations = max(a.total_timesteps // (n * steps), 1)
    batch = n * steps
    minibatch = batch // a.num_minibatches
    for it in range(iterations):
        for g in opt.param_groups:
            g["lr"] = (1.0 - it / iterations) * a.learning_rate
        for t in range(steps):
            global_step += n
            obs_b[t] = next_obs
            valid_b[t] = torch.as_tensor(~autoreset, dtype=torch.float32)
            with torch.no_grad():
                action, logp, _, value = agent.act(next_obs)
            act_b[t], logp_b[t], val_b[t] = action, logp, value
            te = time.perf_counter()
            obs_np, r, term, trunc, _ = envs.step(np.clip(action.numpy(), -1.0, 1.0))
            env_time += time.perf_counter() - te
            done = (term | trunc) & ~autoreset
            rew_b[t] = torch.as_tensor(r, dtype=torch.float32)
            end_b[t] = torch.as_tensor(done, dtype=torch.float32)
            next_obs = torch.as_tensor(obs_np)
            if trunc.any():
                with torch.no_grad():
                    v_final = agent.value(next_obs)  # the final observation of those envs
                boot_b[t] = torch.where(torch.as_tensor(trunc & ~term), v_final, 0.0)
            else:
                boot_b[t] = 0.0
            live = ~autoreset
            ep_ret[live] += r[live]
            ep_len[live] += 1
            for k in np.flatnonzero(done):
                finished.append((float(ep_ret[k]), int(ep_len[k])))
                ep_ret[k], ep_len[k] = 0.0, 0
            autoreset = term | trunc
        # GAE over the rollout: an ended step bootstraps from its final observation's value
        # (truncation) or from nothing (termination); an autoreset step is cut off both ways.
        with torch.no_grad():
            next_value = agent.value(next_obs)
            adv = torch.zeros((steps, n))
            last = torch.zeros(n)
            for t in reversed(range(steps)):
                nv = next_value if t == steps - 1 else val_b[t + 1]
                nv = torch.where(end_b[t] > 0, boot_b[t], nv)
                # (An autoreset step t + 1 always follows an ended step t, so `end_b` alone cuts.)
                cut = torch.where(end_b[t] > 0, 0.0, 1.0)
                delta = rew_b[t] + a.gamma * nv - val_b[t]
                last = delta + a.gamma * a.gae_lambda * cut * last
                adv[t] = last
            ret = adv + val_b
        mask = valid_b.reshape(-1) > 0
        b_obs = obs_b.reshape(-1, obs_dim)[mask]
        b_act = act_b.reshape(-1, act_dim)[mask]
        b_logp, b_adv = logp_b.reshape(-1)[mask], adv.reshape(-1)[mask]
        b_ret, b_val = ret.reshape(-1)[mask], val_b.reshape(-1)[mask]
        m = int(mask.sum())
        for _ in range(a.update_epochs):
            perm = torch.randperm(m)
            for start in range(0, m, minibatch):
                idx = perm[start : start + minibatch]
                _, logp, ent, v = agent.act(b_obs[idx], b_act[idx])
                ratio = (logp - b_logp[idx]).exp()
                mb_adv = b_adv[idx]
                mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg = torch.max(
                    -mb_adv * ratio, -mb_adv * ratio.clamp(1 - a.clip_coef, 1 + a.clip_coef)
                ).mean()
                v_clip = b_val[idx] + (v - b_val[idx]).clamp(-a.clip_coef, a.clip_coef)
                vl = 0.5 * torch.max((v - b_ret[idx]) ** 2, (v_clip - b_ret[idx]) ** 2).mean()
                loss = pg - a.ent_coef * ent.mean() + a.vf_coef * vl
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), a.max_grad_norm)
                opt.step()
        row = {
            "env_steps": float(global_step),
            "wall_s": time.perf_counter() - t0,
            "episodes": float(len(finished)),
            "return_mean": float(np.mean([e[0] for e in finished])) if finished else float("nan"),
            "length_mean": float(np.mean([e[1] for e in finished])) if finished else float("nan"),
        }
        finished = []
        rows.append(row)
        print(
            f"{global_step:>9d} steps {row['wall_s']:7.1f} s  return {row['return_mean']:7.2f}"
            f"  length {row['length_mean']:6.0f}",
            flush=True,
        )
    wall = time.perf_counter() - t0
    with (a.out / "curve.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = {
        "env_id": a.env_id,
        "seed": a.seed,
        "env_steps": float(global_step),
        "wall_s": wall,
        "env_steps_per_s": global_step / wall,
        "env_time_fraction": env_time / wall,
        "first_return": rows[0]["return_mean"],
        "last_return": rows[-1]["return_mean"],
    }
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1))
    if a.save:
        torch.save(agent.state_dict(), a.out / "agent.pt")
    print(json.dumps(summary))
    envs.close()
    return summary


if __name__ == "__main__":
    main()
