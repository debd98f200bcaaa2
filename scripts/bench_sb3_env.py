"""The env side of Stable-Baselines3 training: env steps per second of ``griprace.sb3.SB3VecEnv``
(the native Rust batch, one call per step for every env) against SB3's ``DummyVecEnv`` over
``gym.make`` sub-environments (a Python loop over envs, what SB3 users build by default), the
same task, the same number of envs, the same random actions, measured in one run, alternated.

    python scripts/bench_sb3_env.py --env GripRace-TimeTrial-Oval-v0 --num-envs 8 --steps 2000

Prints steps/s of each and their ratio (needs ``pip install stable-baselines3``).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

import griprace  # noqa: F401  (registers the ids)
from griprace.sb3 import SB3VecEnv


def rate(venv: Any, actions: np.ndarray) -> float:
    venv.reset()
    t = time.perf_counter()
    for a in actions:
        venv.step(a)
    return len(actions) * venv.num_envs / (time.perf_counter() - t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="GripRace-TimeTrial-Oval-v0")
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=2000, help="vector steps per measurement")
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (a.steps, a.num_envs, 2)).astype(np.float32)
    native = SB3VecEnv(a.env, num_envs=a.num_envs, seed=0)
    dummy = DummyVecEnv([lambda: gym.make(a.env) for _ in range(a.num_envs)])
    dummy.seed(0)
    ratios = []
    for r in range(a.rounds):
        n = rate(native, actions)
        d = rate(dummy, actions)
        ratios.append(n / d)
        print(
            f"round {r}: SB3VecEnv {n:8.0f} steps/s  DummyVecEnv {d:8.0f} steps/s"
            f"  ratio {n / d:.2f}"
        )
    print(f"median ratio native / DummyVecEnv: {float(np.median(ratios)):.2f} ({a.num_envs} envs)")


if __name__ == "__main__":
    main()
