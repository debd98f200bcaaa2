"""RLlib multi-agent PPO on GripRace's PettingZoo env, on Ray (a local instance here; the same
script on a cluster with ``--address``).

    pip install 'griprace[rl]'      # ray[rllib], torch
    python examples/rllib_ppo.py --iterations 40 --cars 2 --out runs/rllib-oval

Every car of the race is an agent (``car_0`` … ``car_{n-1}``); they share one policy
(parameter sharing, the usual start for a symmetric race). The env is
``griprace.parallel_env(task="GripRace-TimeTrial-Oval-v0", n_cars=…)`` — the task's options with
more cars and an opponent slot per other car in the observation — behind RLlib's
``ParallelPettingZooEnv`` wrapper, so RLlib sees a ``MultiAgentEnv``.

Writes ``curve.csv`` (per training iteration: env steps, wall time, mean episode return over
all agents, mean episode length) and ``summary.json`` into ``--out``; ``--save`` also writes
the algorithm's checkpoint.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path
from typing import Any

import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.tune.registry import register_env

import griprace

ENV_NAME = "griprace_parallel"


def make_env(cfg: dict[str, Any]) -> ParallelPettingZooEnv:
    cars = int(cfg.get("cars", 2))
    task = str(cfg.get("task", "GripRace-TimeTrial-Oval-v0"))
    seed = int(cfg.get("seed", 0)) + 1000 * int(getattr(cfg, "worker_index", 0))
    env = griprace.parallel_env(
        task=task,
        n_cars=cars,
        obs={"opponents": cars - 1},
        max_time=float(cfg.get("max_time", 60.0)),
        seed=seed,
    )
    return ParallelPettingZooEnv(env)


def _get(result: dict[str, Any], *path: str) -> float:
    cur: Any = result
    for key in path:
        if not isinstance(cur, dict) or key not in cur:
            return float("nan")
        cur = cur[key]
    return float(cur)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--iterations", type=int, default=40)
    p.add_argument("--cars", type=int, default=2)
    p.add_argument("--task", default="GripRace-TimeTrial-Oval-v0")
    p.add_argument("--batch", type=int, default=4000, help="env steps per iteration")
    p.add_argument("--runners", type=int, default=1, help="RLlib env runners (processes)")
    p.add_argument("--max-time", type=float, default=60.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--address", default=None, help="a Ray cluster (default: a local instance)")
    p.add_argument("--out", type=Path, default=Path("runs/rllib"))
    p.add_argument("--save", action="store_true")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    if a.address:
        ray.init(address=a.address)
    else:
        ray.init(num_cpus=max(2, a.runners + 1), include_dashboard=False, log_to_driver=False)
    register_env(ENV_NAME, make_env)
    env_cfg = {"cars": a.cars, "task": a.task, "max_time": a.max_time, "seed": a.seed}
    config = (
        PPOConfig()
        .environment(ENV_NAME, env_config=env_cfg)
        .env_runners(num_env_runners=a.runners, num_cpus_per_env_runner=1)
        .multi_agent(
            policies={"shared"},
            policy_mapping_fn=lambda agent_id, episode, **kw: "shared",
        )
        .training(
            train_batch_size_per_learner=a.batch,
            minibatch_size=min(512, a.batch),
            num_epochs=5,
            lr=3e-4,
            gamma=0.99,
        )
        .debugging(seed=a.seed)
    )
    algo = config.build_algo()
    rows: list[dict[str, float]] = []
    t0 = time.perf_counter()
    for it in range(a.iterations):
        r = algo.train()
        row = {
            "iteration": float(it + 1),
            "env_steps": _get(r, "env_runners", "num_env_steps_sampled_lifetime"),
            "wall_s": time.perf_counter() - t0,
            "return_mean": _get(r, "env_runners", "episode_return_mean"),
            "length_mean": _get(r, "env_runners", "episode_len_mean"),
        }
        rows.append(row)
        print(
            f"iter {it + 1:3d}  {row['env_steps']:>8.0f} steps  {row['wall_s']:7.1f} s  "
            f"return {row['return_mean']:8.2f}  length {row['length_mean']:6.0f}",
            flush=True,
        )
    wall = time.perf_counter() - t0
    with (a.out / "curve.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = {
        "task": a.task,
        "cars": a.cars,
        "iterations": a.iterations,
        "env_steps": rows[-1]["env_steps"],
        "wall_s": wall,
        "env_steps_per_s": rows[-1]["env_steps"] / wall,
        "first_return": rows[0]["return_mean"],
        "last_return": rows[-1]["return_mean"],
    }
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1))
    if a.save:
        algo.save(str((a.out / "checkpoint").resolve()))
    print(json.dumps(summary))
    algo.stop()
    ray.shutdown()
    return summary


if __name__ == "__main__":
    main()
