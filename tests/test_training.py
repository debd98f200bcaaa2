"""Training smoke runs, one per library (a few thousand env steps each): the shipped training
scripts in ``examples/`` run end to end on the tasks, write their learning curves and results,
and the policy's reward moves. Stable-Baselines3, PyTorch and RLlib are the ``rl`` extra: on a
developer machine without them these tests are skipped with a reason, under CI (which installs
the extra) they fail."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from conftest import REPO, need

EXAMPLES = REPO / "examples"


def _run(script: str, *args: str, timeout: float = 600.0) -> str:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


def _curve(path: Path) -> list[dict[str, float]]:
    with path.open() as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def test_sb3_ppo_smoke_on_the_native_batch(tmp_path):
    need("stable_baselines3")
    out = tmp_path / "sb3"
    _run(
        "sb3_train.py",
        *("--env", "GripRace-TimeTrial-Oval-v0", "--steps", "4096", "--num-envs", "4"),
        *("--eval-episodes", "1", "--max-time", "8", "--out", str(out)),
    )
    rows = _curve(out / "curve.csv")
    assert len(rows) >= 2 and rows[-1]["env_steps"] >= 4096
    returns = [r["return_mean"] for r in rows if np.isfinite(r["return_mean"])]
    assert len(returns) >= 2 and len(set(returns)) > 1, returns
    res = json.loads((out / "eval.json").read_text())
    assert res["env_steps"] >= 4096 and 0.0 < res["env_time_fraction"] < 1.0
    assert res["policy"]["episodes"] == 1 and res["planner"]["episodes"] == 1
    assert (out / "model.zip").stat().st_size > 10_000 and (out / "best.zip").exists()


def test_sb3_sac_smoke(tmp_path):
    need("stable_baselines3")
    out = tmp_path / "sac"
    _run(
        "sb3_train.py",
        *("--env", "GripRace-TimeTrial-Oval-v0", "--algo", "sac", "--steps", "1500"),
        *("--eval-episodes", "1", "--max-time", "5", "--out", str(out)),
    )
    res = json.loads((out / "eval.json").read_text())
    assert res["algo"] == "sac" and res["env_steps"] >= 1500


def test_cleanrl_style_ppo_smoke_on_make_vec(tmp_path):
    need("torch")
    out = tmp_path / "cleanrl"
    _run(
        "cleanrl_ppo.py",
        *("--total-timesteps", "6144", "--num-envs", "4", "--num-steps", "512"),
        *("--max-time", "8", "--out", str(out), "--save"),
    )
    rows = _curve(out / "curve.csv")
    assert len(rows) == 3
    returns = [r["return_mean"] for r in rows]
    assert all(np.isfinite(returns)) and len(set(returns)) > 1, returns
    s = json.loads((out / "summary.json").read_text())
    assert s["env_steps"] == 6144 and 0.0 < s["env_time_fraction"] < 1.0
    assert (out / "agent.pt").exists()


def test_rllib_multi_agent_ppo_smoke_on_local_ray(tmp_path):
    need("ray.rllib")
    need("torch")
    out = tmp_path / "rllib"
    _run(
        "rllib_ppo.py",
        *("--iterations", "2", "--batch", "400", "--runners", "0", "--cars", "2"),
        *("--max-time", "4", "--out", str(out)),
    )
    rows = _curve(out / "curve.csv")
    assert [r["iteration"] for r in rows] == [1.0, 2.0]
    assert rows[-1]["env_steps"] >= 800
    assert np.isfinite(rows[0]["return_mean"]) and np.isfinite(rows[-1]["return_mean"])
    assert rows[0]["return_mean"] != rows[-1]["return_mean"]
