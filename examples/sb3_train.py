"""Stable-Baselines3 PPO or SAC on a GripRace task, on the native Rust batch.

    pip install griprace stable-baselines3
    python examples/sb3_train.py --env GripRace-TimeTrial-Oval-v0 --algo ppo --steps 300000 \
        --seed 0 --out runs/ppo-oval-s0

Writes into ``--out``: ``curve.csv`` (the learning curve: env steps, wall time, mean return,
length, laps and spins of the episodes finished since the last row), ``curve.png`` (with
matplotlib), ``model.zip`` (the final policy), ``best.zip`` (the one with the best evaluation
return during training), ``eval.json`` (the final and the best policy's laps, lap times and
spins on ``--eval-episodes`` seeded episodes, beside the built-in planner's on the same task and
seeds, and the training's wall time, env steps per second and the fraction of it spent in the
env). ``--blind`` replaces the belief θ in the observation by a constant (a uniform belief map of
the task's mean θ): the grip-aware task's control policy. ``--planner-belief-scales 1 0.9 0.8``
evaluates the planner also with its belief scaled (``belief_scale``: a margin to the grip it
believes); ``--eval-only`` evaluates the policies saved in ``--out`` again, without training.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor, VecNormalize

import griprace
from griprace.sb3 import SB3VecEnv


class Timed(VecEnvWrapper):
    """Counts the wall time spent in the env's ``step`` and ``reset``."""

    def __init__(self, venv: Any) -> None:
        super().__init__(venv)
        self.env_time = 0.0

    def reset(self) -> Any:
        t = time.perf_counter()
        out = self.venv.reset()
        self.env_time += time.perf_counter() - t
        return out

    def step_wait(self) -> Any:
        t = time.perf_counter()
        out = self.venv.step_wait()
        self.env_time += time.perf_counter() - t
        return out


class Curve(BaseCallback):
    """Appends a row to ``curve.csv`` every ``every`` env steps: the training episodes finished
    since the last row (VecMonitor's ``episode`` infos) and one evaluation episode of the
    deterministic policy on ``eval_env`` (seed 10 000): its return, laps and whether it spun.
    The policy with the best evaluation return so far is saved as ``best.zip``."""

    def __init__(self, path: Path, every: int, eval_env: gym.Env) -> None:
        super().__init__()
        self.path, self.every, self.eval_env = path, every, eval_env
        self.best = -float("inf")
        self.rows: list[dict[str, float]] = []
        self._eps: list[tuple[float, float, bool]] = []
        self._next = every
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
            ep = info.get("episode")
            if done and ep is not None:
                ended_early = not info.get("TimeLimit.truncated", False)  # spin or off track
                self._eps.append((float(ep["r"]), float(ep["l"]), ended_early))
        if self.num_timesteps >= self._next:
            self._next += self.every
            self._flush()
        return True

    def _flush(self) -> None:
        eps = self._eps
        self._eps = []
        row = {
            "env_steps": float(self.num_timesteps),
            "wall_s": time.perf_counter() - self._t0,
            "episodes": float(len(eps)),
            "return_mean": float(np.mean([e[0] for e in eps])) if eps else float("nan"),
            "length_mean": float(np.mean([e[1] for e in eps])) if eps else float("nan"),
            "ended_early": float(np.mean([e[2] for e in eps])) if eps else float("nan"),
        }
        ev = episode(self.eval_env, lambda o: self.model.predict(o, deterministic=True)[0], 10_000)
        row.update(
            eval_return=ev["return"], eval_laps=float(ev["laps"]), eval_spun=float(ev["spun"])
        )
        if ev["return"] > self.best:
            self.best = ev["return"]
            self.model.save(self.path.parent / "best.zip")
        self.rows.append(row)
        with self.path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            w.writeheader()
            w.writerows(self.rows)
        print(
            f"{row['env_steps']:>9.0f} steps {row['wall_s']:7.1f} s"
            f"  return {row['return_mean']:7.2f}"
            f"  length {row['length_mean']:6.0f}  ended early {row['ended_early']:.2f}"
            f"  | eval return {row['eval_return']:6.2f} laps {row['eval_laps']:.0f}"
            f" spun {row['eval_spun']:.0f}",
            flush=True,
        )


def blind_belief(env_id: str) -> dict[str, Any]:
    """A uniform belief map at the task's mean θ: θ in the observation says nothing."""
    opts = dict(json.loads(next(t[2] for t in griprace._core.tasks() if t[0] == env_id)))
    truth = opts.get("truth", {})
    return {"kind": "uniform", "theta": float(truth.get("mean", 1.0))}


def episode(env: gym.Env, act: Any, seed: int) -> dict[str, Any]:
    obs, info = env.reset(seed=seed)
    ret, steps = 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(act(obs))
        ret += float(r)
        steps += 1
        if term or trunc:
            break
    return {
        "seed": seed,
        "return": ret,
        "steps": steps,
        "laps": int(info["laps"]),
        "lap_times": [float(t) for t in info["lap_times"]],
        "spun": bool(info["spun"]),
        "progress_m": float(info["progress"]),
    }


def summary(eps: list[dict[str, Any]]) -> dict[str, Any]:
    laps = [t for e in eps for t in e["lap_times"]]
    return {
        "episodes": len(eps),
        "spins": sum(e["spun"] for e in eps),
        "laps": sum(e["laps"] for e in eps),
        "lap_time_mean_s": float(np.mean(laps)) if laps else None,
        "lap_time_best_s": float(np.min(laps)) if laps else None,
        "return_mean": float(np.mean([e["return"] for e in eps])),
        "distance_mean_m": float(np.mean([e["progress_m"] for e in eps])),
        "per_episode": eps,
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="GripRace-TimeTrial-Oval-v0")
    p.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    p.add_argument("--steps", type=int, default=300_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--blind", action="store_true", help="a uniform belief map (see above)")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--max-time", type=float, default=None, help="override the task's max_time [s]")
    p.add_argument("--out", type=Path, default=Path("runs/sb3"))
    p.add_argument(
        "--planner-belief-scales",
        type=float,
        nargs="+",
        default=[1.0],
        help="the planner baseline's belief_scale values (the first one is `planner`)",
    )
    p.add_argument("--eval-only", action="store_true", help="evaluate the saved policies again")
    p.add_argument(
        "--init-from",
        type=Path,
        default=None,
        help="start from this saved model (a second training phase; --lr anneals anew)",
    )
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    extra: dict[str, Any] = {"belief": blind_belief(a.env)} if a.blind else {}
    if a.max_time is not None:
        extra["max_time"] = a.max_time

    n_envs = a.num_envs if a.algo == "ppo" else 1
    torch.set_num_threads(1)
    raw = Timed(SB3VecEnv(a.env, num_envs=n_envs, seed=a.seed, **extra))
    # Rewards scaled by a running estimate of the return's spread (the observation is already
    # normalised by the env).
    venv = VecNormalize(VecMonitor(raw), norm_obs=False, norm_reward=True, gamma=0.99)
    if a.algo == "ppo":
        model: Any = PPO(
            "MlpPolicy",
            venv,
            n_steps=1024,
            batch_size=512,
            n_epochs=10,
            gamma=0.99,
            gae_lambda=0.95,
            learning_rate=lambda f: f * a.lr,
            ent_coef=0.0,
            target_kl=0.03,
            policy_kwargs={"log_std_init": -1.0, "net_arch": [128, 128]},
            seed=a.seed,
            device="cpu",
            verbose=0,
        )
    else:
        model = SAC(
            "MlpPolicy",
            venv,
            learning_starts=min(2_000, a.steps // 3),
            buffer_size=300_000,
            batch_size=256,
            train_freq=4,
            gradient_steps=1,
            gamma=0.99,
            learning_rate=a.lr,
            policy_kwargs={"net_arch": [256, 256]},
            seed=a.seed,
            device="cpu",
            verbose=0,
        )
    if a.init_from is not None:
        model.set_parameters(str(a.init_from), exact_match=True, device="cpu")
    env = gym.make(a.env, **extra)
    if a.eval_only:
        model = type(model).load(a.out / "model.zip", device="cpu")
        trained = json.loads((a.out / "eval.json").read_text())
        wall, env_time = trained["wall_s"], trained["env_time_fraction"] * trained["wall_s"]
    else:
        curve = Curve(a.out / "curve.csv", every=max(a.steps // 40, 2048), eval_env=env)
        t0 = time.perf_counter()
        model.learn(total_timesteps=a.steps, callback=curve)
        wall = time.perf_counter() - t0
        env_time = raw.env_time
        curve._flush()
        model.save(a.out / "model.zip")
        plot(a, curve.rows)

    def evaluate(m: Any) -> dict[str, Any]:
        return summary(
            [
                episode(env, lambda o: m.predict(o, deterministic=True)[0], 10_001 + k)
                for k in range(a.eval_episodes)
            ]
        )

    policy = evaluate(model)
    best = evaluate(type(model).load(a.out / "best.zip", device="cpu"))
    top = np.array([0.0, 1.0], dtype=np.float32)  # the centre (racing) line, top speed
    planners = {}
    for k_b in a.planner_belief_scales:
        planner_env = gym.make(a.env, action_mode="target", belief_scale=k_b, **extra)
        planners[str(k_b)] = summary(
            [episode(planner_env, lambda o: top, 10_001 + k) for k in range(a.eval_episodes)]
        )
    result = {
        "env": a.env,
        "algo": a.algo,
        "seed": a.seed,
        "blind": a.blind,
        "env_steps": int(model.num_timesteps),
        "num_envs": n_envs,
        "wall_s": wall,
        "env_steps_per_s": model.num_timesteps / wall,
        "env_time_fraction": env_time / wall,
        "policy": policy,
        "best": best,
        "planner": planners[str(a.planner_belief_scales[0])],
        "planner_by_belief_scale": planners,
    }
    (a.out / "eval.json").write_text(json.dumps(result, indent=1))
    skip = ("policy", "best", "planner", "planner_by_belief_scale")
    print(json.dumps({k: v for k, v in result.items() if k not in skip}))
    rows = [("policy", policy), ("best", best)]
    rows += [(f"planner (belief_scale {k_b})", planners[k_b]) for k_b in planners]
    for who, s in rows:
        print(
            f"{who:8s} laps {s['laps']:3d}  spins {s['spins']}/{s['episodes']}  "
            f"lap time mean {s['lap_time_mean_s']}  best {s['lap_time_best_s']}  "
            f"distance {s['distance_mean_m']:.0f} m"
        )


def plot(a: argparse.Namespace, rows: list[dict[str, Any]]) -> None:
    """``curve.png`` from the curve's rows (skipped without matplotlib)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        x = [r["env_steps"] for r in rows]
        y = [r["return_mean"] for r in rows]
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.plot(x, y, marker=".")
        ax.set_xlabel("env steps")
        ax.set_ylabel("mean episode return")
        ax.set_title(f"{a.algo.upper()} on {a.env} (seed {a.seed}{', blind' if a.blind else ''})")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(a.out / "curve.png", dpi=100)
    except ImportError:
        pass


if __name__ == "__main__":
    main()
