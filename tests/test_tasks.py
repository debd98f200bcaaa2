"""The versioned tasks (docs/tasks.md) and the Stable-Baselines3 adapter on the native batch."""

from __future__ import annotations

import json
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import griprace
from conftest import need
from griprace import _register

TASKS = _register.TASK_IDS


def lane_keeper(env: Any, v_ref: float = 50.0) -> Any:
    """A simple law on the (normalised) observation: lateral acceleration from the curvature,
    the offset and the heading, a speed hold; ``accel`` actions of the tasks."""
    names = list(env.unwrapped.obs_names)
    scales = np.asarray(env.unwrapped.obs_scales)
    iv, ik, i_n, ih = (names.index(f"ego.{k}") for k in ("speed", "curvature", "n", "heading"))

    def act(obs: np.ndarray) -> np.ndarray:
        x = obs * scales
        v = x[iv]
        ay = v * v * x[ik] - x[i_n] - 1.2 * v * np.sin(x[ih])
        return np.clip([0.5 * (v_ref - v) / 12.0, ay / 25.0], -1, 1).astype(np.float32)

    return act


def test_the_python_task_list_is_the_cores():
    core = griprace._core.tasks()
    assert tuple(t[0] for t in core) == TASKS
    for tid, summary, options in core:
        opts = json.loads(options)
        assert opts["task"] == tid and opts["obs"]["normalize"] is True and summary
        assert gym.spec(tid).kwargs == {"task": tid}


@pytest.mark.parametrize("tid", TASKS)
def test_task_makes_passes_check_env_and_is_bounded(tid):
    env: Any = gym.make(tid)
    assert env.unwrapped.config["task"] == tid
    space = env.observation_space
    assert float(space.high.max()) == 10.0 and float(space.low.min()) == -10.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env's warnings are failures here
        check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    act = lane_keeper(env, 35.0)
    for _ in range(100):
        obs, r, term, trunc, info = env.step(act(obs))
        assert obs in space and np.isfinite(float(r))
        assert not (term or trunc), info
    assert info["progress"] > 150.0 and not info["spun"]


def test_keywords_override_the_task():
    env: Any = gym.make("GripRace-TimeTrial-Oval-v0", max_time=5.0, reward={"spin": 3.0})
    cfg = env.unwrapped.config
    assert cfg["max_time"] == 5.0 and cfg["reward"]["spin"] == 3.0
    assert cfg["reward"]["progress"] == 0.01 and cfg["obs"]["normalize"] is True
    with pytest.raises(griprace.ConfigError, match="GripRace-TimeTrial-Oval-v0"):
        griprace.GripRaceEnv(task="GripRace-Nope-v0")


@pytest.mark.parametrize("tid", ["GripRace-GripAware-v0", "GripRace-GripAware-v1"])
def test_grip_aware_task_draws_a_road_per_seed(tid):
    env: Any = gym.make(tid)
    _, i1 = env.reset(seed=1)
    _, i2 = env.reset(seed=2)
    o3, i3 = env.reset(seed=1)
    assert i1["truth_seed"] != i2["truth_seed"] and i1["truth_seed"] == i3["truth_seed"]
    o4, _ = gym.make(tid).reset(seed=1)
    assert np.array_equal(o3, o4)
    # The look-ahead's belief θ (the true map here) varies along a lap.
    names = env.unwrapped.obs_names
    act, o, thetas = lane_keeper(env, 35.0), o3, []
    for _ in range(100):
        o, _, term, trunc, _ = env.step(act(o))
        assert not (term or trunc)
        thetas.extend(o[[k for k, n in enumerate(names) if "theta@" in n]])
    assert max(thetas) - min(thetas) > 0.1


def test_belief_scale_scales_the_believed_theta():
    env: Any = gym.make("GripRace-GripAware-v1", belief_scale=0.8)
    _, info = env.reset(seed=3)
    assert info["theta_belief"] == pytest.approx(0.8 * info["theta_true"], rel=1e-6)
    with pytest.raises(griprace.ConfigError, match="belief_scale"):
        gym.make("GripRace-GripAware-v1", belief_scale=3.0)


def test_accel_mode_drives_the_single_track_car_in_python():
    env = griprace.GripRaceEnv(action_mode="accel", n_cars=1)
    env.reset(seed=0)
    for _ in range(40):
        *_, info = env.step(np.array([0.3, 0.0], dtype=np.float32))
    assert info["speed"] > 40.0 and not info["spun"]


def test_sb3_vec_env_is_the_batch_with_same_step_autoreset():
    need("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor

    from griprace.sb3 import SB3VecEnv

    venv = SB3VecEnv("GripRace-TimeTrial-Oval-v0", num_envs=3, seed=7, max_time=0.5)
    obs: Any = venv.reset()
    single = [gym.make("GripRace-TimeTrial-Oval-v0", max_time=0.5) for _ in range(3)]
    so = [e.reset(seed=7 + k)[0] for k, e in enumerate(single)]
    assert np.array_equal(obs, np.stack(so))
    a = np.tile(np.array([[0.2, 0.0]], dtype=np.float32), (3, 1))
    ended = 0
    for _ in range(15):
        obs, rew, dones, infos = venv.step(a)
        for k, e in enumerate(single):
            o, r, term, trunc, _ = e.step(a[k])
            assert rew[k] == np.float32(r)
            assert dones[k] == (term or trunc)
            if dones[k]:
                ended += 1
                assert np.array_equal(infos[k]["terminal_observation"], o)
                assert infos[k]["TimeLimit.truncated"] == (trunc and not term)
                o, _ = e.reset()
            assert np.array_equal(obs[k], o)
    assert ended >= 3
    mon = VecMonitor(SB3VecEnv("GripRace-TimeTrial-Oval-v0", num_envs=2, max_time=0.2))
    mon.reset()
    for _ in range(4):  # 0.2 s of 0.05 s steps
        _, _, dones, infos = mon.step(np.zeros((2, 2), dtype=np.float32))
    assert dones.all() and all(i["episode"]["l"] == 4 for i in infos)


def test_lidar_observation_option():
    env: Any = gym.make(
        "GripRace-TimeTrial-Oval-v0", obs={"lidar": {"beams": 1080, "fov": 4.712, "range": 100.0}}
    )
    names = env.unwrapped.obs_names
    assert names[-1] == "lidar.1079" and sum(n.startswith("lidar.") for n in names) == 1080
    assert env.observation_space.shape == (103 + 1080,)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    scan = obs[-1080:]
    assert np.all((scan >= 0.0) & (scan <= 1.0)) and scan.min() < 0.3  # normalised by the range
    with pytest.raises(griprace.ConfigError, match=r"obs\.lidar\.fov"):
        gym.make("GripRace-TimeTrial-Oval-v0", obs={"lidar": {"fov": 7.0}})


def test_sb3_module_without_stable_baselines3_says_what_to_install(monkeypatch):
    # A plain `pip install griprace` has no Stable-Baselines3: griprace imports, griprace.sb3
    # names the package to install.
    import importlib
    import sys

    cached = [m for m in sys.modules if m == "griprace.sb3" or m.startswith("stable_baselines3")]
    for name in cached:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    with pytest.raises(ImportError, match="pip install stable-baselines3"):
        importlib.import_module("griprace.sb3")
