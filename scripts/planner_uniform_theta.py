#!/usr/bin/env python3
"""The built-in planner (``target`` mode, racing line at top speed) on the oval time trial with
a uniform ground truth θ that it believes: laps or spins, and the peak true g-g-g-v utilisation.

    python scripts/planner_uniform_theta.py                  # θ 1, 0.9, 0.75, 0.5
    python scripts/planner_uniform_theta.py --theta 0.8 --belief-scale 0.9

One 80 s episode per θ (reset seed 10001). Shows whether the single-track car holds the
θ-scaled limits the planner plans with (docs/training.md, the planner baseline).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import griprace  # noqa: F401  (registers the tasks)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--theta", type=float, nargs="+", default=[1.0, 0.9, 0.75, 0.5])
    p.add_argument("--belief-scale", type=float, default=1.0)
    a = p.parse_args()
    top = np.array([0.0, 1.0], dtype=np.float32)
    print("theta  steps  time_s  spun  off_track  laps  speed_m/s  peak_u_true")
    for theta in a.theta:
        env = gym.make(
            "GripRace-TimeTrial-Oval-v0",
            action_mode="target",
            truth={"kind": "uniform", "theta": theta},
            # Given explicitly: a planner-driven car without a belief map plans on θ 1.
            belief={"kind": "uniform", "theta": theta},
            belief_scale=a.belief_scale,
        )
        _, info = env.reset(seed=10_001)
        steps, peak = 0, 0.0
        while True:
            _, _, term, trunc, info = env.step(top)
            steps += 1
            peak = max(peak, float(info["utilisation_true"]))
            if term or trunc:
                break
        dt = env.unwrapped.config["control_dt"]
        print(
            f"{theta:5.2f}  {steps:5d}  {steps * dt:6.1f}  {info['spun']!s:5}  "
            f"{info['off_track']!s:9}  {info['laps']:4d}  {info['speed']:9.1f}  {peak:11.3f}"
        )


if __name__ == "__main__":
    main()
