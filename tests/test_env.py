"""The Python fronts of the race: ``GripRace-v0`` (Gymnasium), the PettingZoo parallel env and
the Rust-batched vector env, their registration (including the import-free start-up hook),
seeding, action modes, episodes with events, bad input and rendering.

Everything runs on the built-in tracks; no ../shared/data needed.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.vector import AutoresetMode

import griprace
from griprace import _register
from griprace.env import GripRaceEnv
from griprace.multi import GripRaceParallelEnv, parallel_env
from griprace.vector import GripRaceVecEnv

with warnings.catch_warnings():  # pettingzoo.test imports its deprecated creation API
    warnings.simplefilter("ignore", DeprecationWarning)
    from pettingzoo.test import parallel_api_test, parallel_seed_test

REPO = Path(__file__).resolve().parent.parent
ENV_ID = "GripRace-v0"
REWARD_TERMS = {"progress", "grip_overuse", "off_track", "contact", "spin"}
INFO_KEYS = {
    "time",
    "theta_true",
    "theta_belief",
    "utilisation_true",
    "utilisation_belief",
    "sliding",
    "spun",
    "off_track",
    "laps",
    "lap_times",
    "progress",
    "position",
    "events",
    "reward_terms",
}
CONFIG_KEYS = [
    "track",
    "truth",
    "belief",
    "n_cars",
    "car_model",
    "opponent_model",
    "action_mode",
    "dt",
    "control_dt",
    "max_time",
    "max_laps",
    "start",
    "start_speed",
    "opponent_period",
    "opponent_planner",
    "reward",
    "terminate_on_spin",
    "terminate_on_contact",
    "terminate_off_track",
    "privileged",
    "obs",
    "accel_scale",
    "target_speed",
    "gg",
    "seed",
]

# Full throttle, no steering (actuator mode: [steer, drive]).
FULL_THROTTLE = np.array([0.0, 1.0], dtype=np.float32)


def _register_ids() -> None:
    # `import griprace` registers the ids; calling the (idempotent) registration directly keeps
    # these tests independent of what __init__ does.
    _register.register_envs()


_register_ids()


def _subprocess(code: str, *, pythonpath: list[str] | None = None, cwd: Path | None = None) -> str:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = os.pathsep.join(pythonpath + [p for p in [env.get("PYTHONPATH")] if p])
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
    )
    assert proc.returncode == 0, f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    return proc.stdout


def _mild_policy(seed: int):
    """Random but drivable actuator actions: small steering, mostly throttle."""
    rng = np.random.default_rng(seed)

    def act() -> np.ndarray:
        u = rng.uniform(-1.0, 1.0, 2)
        return np.array([0.05 * u[0], 0.5 + 0.5 * u[1]], dtype=np.float32)

    return act


def _rollout(env: gymnasium.Env, seed: int, steps: int, policy_seed: int = 7):
    act = _mild_policy(policy_seed)
    obs, info = env.reset(seed=seed)
    observations, rewards, infos, flags = [obs.copy()], [], [info], []
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(act())
        observations.append(obs.copy())
        rewards.append(reward)
        infos.append(info)
        flags.append((terminated, truncated))
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards), infos, flags


# --- registration -------------------------------------------------------------------------


def test_registered_spec():
    spec = gymnasium.spec(ENV_ID)
    assert spec.entry_point == "griprace.env:GripRaceEnv"
    assert spec.vector_entry_point == "griprace.vector:GripRaceVecEnv"
    _register.register_envs()  # a second call is a no-op, not an override warning


def test_make_and_check_env():
    env = gymnasium.make(ENV_ID)
    assert isinstance(env.unwrapped, GripRaceEnv)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
        # the wrapped env too: make's PassiveEnvChecker sees the first reset and step
        env.reset(seed=0)
        env.step(env.action_space.sample())
    env.close()
    env.close()


def test_normalised_observation_is_bounded_and_passes_check_env():
    env = gymnasium.make(ENV_ID, n_cars=2, obs={"normalize": True})
    raw = gymnasium.make(ENV_ID, n_cars=2)
    inner, raw_inner = env.unwrapped, raw.unwrapped
    assert isinstance(inner, GripRaceEnv) and isinstance(raw_inner, GripRaceEnv)
    space, raw_space = env.observation_space, raw.observation_space
    assert isinstance(space, gymnasium.spaces.Box)
    assert isinstance(raw_space, gymnasium.spaces.Box)
    assert (space.low == -10).all() and (space.high == 10).all()
    assert (raw_space.high == 1e6).all()
    scales = np.asarray(inner.obs_scales, dtype=np.float32)
    assert scales.shape == space.shape and (scales > 0).all()
    assert raw_inner.obs_scales == [1.0] * raw_space.shape[0]
    assert scales[inner.obs_names.index("ego.speed")] == 100.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(inner, skip_render_check=True)
    # The same race: every float is the raw one over its scale.
    o, _ = env.reset(seed=4)
    r, _ = raw.reset(seed=4)
    for _ in range(20):
        o, *_ = env.step(np.array([0.0, 0.4], dtype=np.float32))
        r, *_ = raw.step(np.array([0.0, 0.4], dtype=np.float32))
    np.testing.assert_array_equal(o, np.clip(r / scales, -10, 10))
    assert np.abs(o).max() <= 1.0
    env.close()
    raw.close()


def test_check_env_with_render_modes(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", render_width=320, render_height=240)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_check_env_passes_without_pygame(tmp_path):
    # A plain `pip install .` has no pygame: `human` is not listed, so check_env (which makes
    # the env in every listed render mode) passes.
    out = _subprocess(
        """
        import sys, warnings
        sys.modules["pygame"] = None  # as if the human extra were not installed
        import gymnasium, griprace
        from gymnasium.utils.env_checker import check_env
        env = gymnasium.make("GripRace-v0", n_cars=1)
        assert env.unwrapped.metadata["render_modes"] == ["rgb_array"]
        check_env(env.unwrapped)
        print("ok")
        """,
        cwd=tmp_path,
    )
    assert out.strip().endswith("ok")


def test_make_with_module_prefix_without_import(tmp_path):
    out = _subprocess(
        """
        import sys, gymnasium
        assert "griprace" not in sys.modules
        env = gymnasium.make("griprace:GripRace-v0")
        obs, info = env.reset(seed=0)
        assert obs.shape == env.observation_space.shape, obs.shape
        print(type(env.unwrapped).__name__)
        """,
        cwd=tmp_path,
    )
    assert out.strip() == "GripRaceEnv"


def test_startup_hook_registers_without_import(tmp_path):
    out = _subprocess(
        """
        import sys
        import _griprace_autoreg, gymnasium
        assert "griprace" not in sys.modules, "the hook must not import griprace"
        assert "griprace._core" not in sys.modules
        env = gymnasium.make("GripRace-v0")
        env.reset(seed=0)
        envs = gymnasium.make_vec("GripRace-v0", num_envs=2)
        print(type(env.unwrapped).__name__, type(envs).__name__)
        """,
        pythonpath=[str(REPO)],
        cwd=tmp_path,
    )
    assert out.split() == ["GripRaceEnv", "GripRaceVecEnv"]


def test_startup_hook_after_gymnasium_and_cheap(tmp_path):
    # Imported after gymnasium, the hook registers at once; it never loads numpy itself.
    out = _subprocess(
        """
        import sys
        import _griprace_autoreg
        assert "numpy" not in sys.modules and "gymnasium" not in sys.modules
        assert "importlib.abc" not in sys.modules and "typing" not in sys.modules
        import gymnasium
        print(gymnasium.spec("GripRace-v0").vector_entry_point)
        print(gymnasium.spec("GripRace-GripAware-v0").kwargs["task"])
        """,
        pythonpath=[str(REPO)],
        cwd=tmp_path,
    )
    assert out.split() == ["griprace.vector:GripRaceVecEnv", "GripRace-GripAware-v0"]
    out = _subprocess(
        """
        import gymnasium
        import _griprace_autoreg
        print(gymnasium.spec("GripRace-v0").entry_point)
        """,
        pythonpath=[str(REPO)],
        cwd=tmp_path,
    )
    assert out.strip() == "griprace.env:GripRaceEnv"


def test_startup_hook_files_match_register():
    pth = REPO / "griprace-autoreg.pth"
    assert pth.read_text().strip() == "import _griprace_autoreg"
    spec = importlib.util.spec_from_file_location(
        "_griprace_autoreg_copy", REPO / "_griprace_autoreg.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # gymnasium is loaded and the id exists: a no-op
    assert mod.SPECS == _register.SPECS


# --- config, spaces, documentation --------------------------------------------------------


@pytest.fixture(scope="module")
def env() -> GripRaceEnv:
    return GripRaceEnv()


def test_spaces_and_resolved_config(env):
    core = env.core
    assert env.observation_space.shape == (core.obs_dim,)
    assert env.observation_space.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(
        np.isfinite(env.observation_space.high)
    )
    assert env.action_space.shape == (2,) and env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)
    cfg = env.config
    assert set(CONFIG_KEYS) <= set(cfg)
    assert cfg["track"] == "lvms_oval" and cfg["n_cars"] == 3 and cfg["action_mode"] == "actuator"
    assert cfg["car_model"] == "single_track" and cfg["opponent_model"] == "point_mass"
    assert cfg["dt"] == pytest.approx(0.01) and cfg["control_dt"] == pytest.approx(0.05)
    assert cfg["max_time"] == pytest.approx(120.0) and cfg["max_laps"] == 2
    assert cfg["reward"]["progress"] == pytest.approx(0.01) and cfg["reward"][
        "spin"
    ] == pytest.approx(100.0)
    assert cfg["truth"]["kind"] == "plateau" and cfg["belief"] is None
    assert core.n_cars == 3 and core.n_controlled == 1 and core.action_mode == "actuator"
    assert env.metadata["render_fps"] == 20


def test_render_fps_follows_control_dt():
    e = GripRaceEnv(control_dt=0.1)
    assert e.metadata["render_fps"] == 10
    assert GripRaceEnv.metadata["render_fps"] == 20  # the class dict is never mutated


def test_every_config_key_is_documented():
    import griprace.env as env_module

    assert GripRaceEnv.__doc__ and env_module.__doc__
    for key in CONFIG_KEYS:
        assert f"``{key}``" in GripRaceEnv.__doc__, key
        assert f"``{key}``" in env_module.__doc__, key


def test_obs_names_and_privileged(env):
    names = env.obs_names
    assert len(names) == env.observation_space.shape[0] == len(set(names))
    assert any(n.startswith("ego.theta") for n in names) or any("theta@" in n for n in names)
    assert any("theta@" in n for n in names)
    priv = GripRaceEnv(privileged=True)
    pnames = priv.obs_names
    assert pnames[: len(names)] == names and len(pnames) > len(names)
    extra = pnames[len(names) :]
    assert any("theta" in n and "true" in n for n in extra), extra
    assert any("utilisation" in n and "true" in n for n in extra), extra
    obs, _ = priv.reset(seed=0)
    assert obs.shape == (len(pnames),) and obs in priv.observation_space


# --- seeding and determinism --------------------------------------------------------------


def test_reset_same_seed_twice_is_identical(env):
    obs_a, info_a = env.reset(seed=123)
    obs_b, info_b = env.reset(seed=123)
    assert np.array_equal(obs_a, obs_b)
    assert data_equivalence(info_a, info_b, exact=True)


def test_first_unseeded_reset_uses_config_seed():
    obs_a, info_a = GripRaceEnv(seed=5).reset()
    obs_b, info_b = GripRaceEnv().reset(seed=5)
    assert np.array_equal(obs_a, obs_b)
    assert data_equivalence(info_a, info_b, exact=True)


def test_trajectories_are_deterministic():
    a, b = GripRaceEnv(), GripRaceEnv()
    obs_a, rew_a, infos_a, flags_a = _rollout(a, seed=42, steps=200)
    obs_b, rew_b, infos_b, flags_b = _rollout(b, seed=42, steps=200)
    assert obs_a.dtype == np.float32 and len(obs_a) > 1
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b) and flags_a == flags_b
    assert data_equivalence(infos_a, infos_b, exact=True)
    # the same env again, after another episode in between
    _rollout(a, seed=3, steps=20)
    obs_c, rew_c, _, flags_c = _rollout(a, seed=42, steps=200)
    assert np.array_equal(obs_a, obs_c) and np.array_equal(rew_a, rew_c) and flags_a == flags_c


# --- action modes and episodes --------------------------------------------------------------


@pytest.mark.parametrize(
    ("mode", "extra", "action"),
    [
        ("actuator", {}, [0.0, 0.3]),
        ("accel", {"car_model": "point_mass"}, [0.0, 0.0]),
        ("accel", {}, [0.0, 0.0]),
        ("target", {}, [0.0, 0.0]),
        ("target", {"car_model": "point_mass"}, [0.0, 0.0]),
    ],
)
def test_action_modes_make_progress(mode, extra, action):
    e = GripRaceEnv(action_mode=mode, **extra)
    assert e.core.action_mode == mode
    obs, info = e.reset(seed=1)
    start = info["progress"]
    a = np.asarray(action, dtype=np.float32)
    steps = 0
    for _ in range(100):
        obs, reward, terminated, truncated, info = e.step(a)
        steps += 1
        assert obs.dtype == np.float32 and np.all(np.isfinite(obs)) and obs in e.observation_space
        assert isinstance(reward, float) and np.isfinite(reward)
        if terminated or truncated:
            break
    assert steps >= 20, f"{mode}: episode ended after {steps} steps"
    assert info["progress"] - start > 20.0, (mode, start, info["progress"])


def test_info_keys(env):
    _, info = env.reset(seed=0)
    assert INFO_KEYS <= set(info)
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert INFO_KEYS <= set(info)
    assert set(info["reward_terms"]) == REWARD_TERMS
    assert isinstance(info["lap_times"], list) and isinstance(info["events"], list)
    assert info["position"] >= 1 and info["time"] == pytest.approx(0.05)


def test_full_throttle_episode_reports_events_and_ends():
    e = GripRaceEnv(max_time=20.0)
    obs, info = e.reset(seed=0)
    events: list[dict[str, Any]] = []
    flags = {"off_track": False, "spun": False}
    ended = None
    rewards = []
    for step in range(int(20.0 / 0.05) + 5):
        obs, reward, terminated, truncated, info = e.step(FULL_THROTTLE)
        rewards.append(reward)
        assert set(info["reward_terms"]) == REWARD_TERMS
        events.extend(info["events"])
        flags["off_track"] |= bool(info["off_track"])
        flags["spun"] |= bool(info["spun"])
        if terminated or truncated:
            ended = (step, terminated, truncated)
            break
    assert ended is not None, "the episode did not end by max_time"
    _, terminated, truncated = ended
    if truncated:
        assert info["time"] >= 20.0 - 1e-6 or info["laps"] >= 2
    assert events, "no events reported"
    for ev in events:
        assert {"kind", "time", "s", "n"} <= set(ev), ev
        assert isinstance(ev["kind"], str)
    kinds = {ev["kind"] for ev in events}
    assert any("off" in k or "spin" in k or "slide" in k for k in kinds), kinds
    assert flags["off_track"] or flags["spun"]
    assert np.isfinite(np.asarray(rewards, dtype=np.float64)).all()
    with pytest.raises((RuntimeError, ValueError), match="reset"):
        e.step(FULL_THROTTLE)
    e.reset(seed=0)  # and a reset brings it back
    e.step(FULL_THROTTLE)


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("action", "match"),
    [
        ([np.nan, 0.0], "action"),
        ([0.0, np.inf], "action"),
        ([1.5, 0.0], "action"),
        ([0.0, -1.01], "action"),
        ([0.0, 0.0, 0.0], "shape"),
        ([[0.0, 0.0]], "shape"),
    ],
)
def test_bad_actions(env, action, match):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(np.asarray(action, dtype=np.float32))
    obs, *_ = env.step(np.zeros(2, dtype=np.float32))  # nothing changed: the env still steps
    assert np.all(np.isfinite(obs))


def test_step_accepts_any_float_array_alike_with_the_same_result():
    """float32, float64 (read without a copy) and a plain list give bit-identical steps; the
    shape error names the received shape."""
    outs = []
    for action in (
        np.array([0.1, 0.4], np.float32),
        np.array([0.1, 0.4], np.float32).astype(np.float64),
        [float(np.float32(0.1)), float(np.float32(0.4))],
    ):
        e = gymnasium.make("GripRace-v0", n_cars=1)
        e.reset(seed=3)
        outs.append([e.step(action) for _ in range(3)])
        e.close()
    for other in outs[1:]:
        for (o0, r0, te0, tr0, i0), (o1, r1, te1, tr1, i1) in zip(outs[0], other, strict=True):
            assert np.array_equal(o0, o1) and r0 == r1 and (te0, tr0) == (te1, tr1) and i0 == i1
    e = gymnasium.make("GripRace-v0", n_cars=1)
    e.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\), got \(3,\)"):
        e.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"got \(1, 2\)"):
        e.step([[0.0, 0.0]])
    e.close()


def test_step1_is_for_one_controlled_car():
    core = griprace._core.RaceEnvCore(griprace.env.config_to_json({"n_cars": 2}), 2)
    core.reset(0)
    with pytest.raises(ValueError, match="n_controlled = 2"):
        core.step1(np.zeros(2))


@pytest.mark.parametrize(
    ("config", "exc", "match"),
    [
        ({"no_such_option": 1}, ValueError, "no_such_option"),
        ({"n_cars": 0}, ValueError, "n_cars"),
        ({"track": "no_such_track_xyz"}, (ValueError, FileNotFoundError), "no_such_track_xyz"),
        ({"action_mode": "warp"}, ValueError, "action_mode"),
        ({"dt": -1.0}, ValueError, "dt"),
        ({"car_model": "hovercraft"}, ValueError, "car_model"),
        ({"reward": {"speed_bonus": 1.0}}, ValueError, "speed_bonus"),
        ({"truth": {"kind": "uniform", "theta": 0.9, "peak": 1.0}}, ValueError, "peak"),
        ({"car_model": "point_mass", "action_mode": "actuator"}, ValueError, "actuator"),
        ({"obs": {"lookahead": 10, "colour": 1}}, ValueError, "colour"),
        # a value of the wrong type must name its key too (not only serde's line and column)
        ({"dt": "fast"}, ValueError, "dt"),
        ({"reward": {"spin": "lots"}}, ValueError, "spin"),
    ],
)
def test_bad_config(config, exc, match):
    with pytest.raises(exc, match=match):
        GripRaceEnv(**config)


def test_bad_wrapper_arguments(env):
    with pytest.raises(ValueError, match="render_mode"):
        GripRaceEnv(render_mode="bogus")
    with pytest.raises(ValueError, match="render_width"):
        GripRaceEnv(render_width=0)
    with pytest.raises(ValueError, match="option"):
        env.reset(options={"start_s": 100.0})
    with pytest.raises(TypeError, match="track.*not JSON"):
        GripRaceEnv(track=object())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="max_time"):
        GripRaceEnv(max_time=float("nan"))


def test_config_accepts_numpy_values_and_paths(tmp_path):
    e = GripRaceEnv(
        max_time=np.float64(30.0),
        n_cars=np.int64(2),
        accel_scale=np.array([10.0, 12.0]),  # type: ignore[arg-type]
        car_model="point_mass",
        action_mode="accel",
    )
    cfg = e.config
    assert (
        cfg["max_time"] == 30.0 and cfg["n_cars"] == 2 and list(cfg["accel_scale"]) == [10.0, 12.0]
    )
    with pytest.raises(FileNotFoundError, match="missing_track"):
        GripRaceEnv(track=tmp_path / "missing_track.csv")


def test_human_mode_without_pygame(monkeypatch):
    monkeypatch.setitem(sys.modules, "pygame", None)  # `import pygame` now raises ImportError
    with pytest.raises(ImportError, match=r"griprace\[human\]"):
        GripRaceEnv(render_mode="human")


# --- PettingZoo -----------------------------------------------------------------------------


def test_parallel_api():
    env = parallel_env(max_time=5.0)
    assert isinstance(env, GripRaceParallelEnv)
    assert env.possible_agents == ["car_0", "car_1", "car_2"]
    assert env.metadata["name"] == "griprace_v0"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(env, num_cycles=200)


def test_parallel_seed_determinism():
    parallel_seed_test(lambda: parallel_env(max_time=2.0), num_cycles=50)


def test_parallel_semantics():
    env = parallel_env(n_cars=2, max_time=1.0)
    assert env.possible_agents == ["car_0", "car_1"] and env.core.n_controlled == 2
    assert env.observation_space("car_0") is env.observation_space("car_0")
    assert env.action_space("car_1") is env.action_space("car_1")
    assert env.action_space("car_0") is not env.action_space("car_1")
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(infos) == {"car_0", "car_1"}
    assert env.state().shape == env.state_space.shape == (2 * env.core.obs_dim,)
    with pytest.raises(ValueError, match="car_1"):
        env.step({"car_0": np.zeros(2, dtype=np.float32)})
    with pytest.raises(ValueError, match="car_9"):
        env.step({a: np.zeros(2, dtype=np.float32) for a in [*env.agents, "car_9"]})
    with pytest.raises(ValueError, match="action"):
        env.step(
            {
                "car_0": np.zeros(2, dtype=np.float32),
                "car_1": np.array([2.0, 0.0], dtype=np.float32),
            }
        )
    steps = 0
    while env.agents:
        live = list(env.agents)
        obs, rew, term, trunc, infos = env.step(
            {a: np.array([0.0, 0.3], dtype=np.float32) for a in live}
        )
        steps += 1
        for d in (obs, rew, term, trunc, infos):
            assert set(d) == set(live)
        for a in live:
            assert (
                isinstance(rew[a], float)
                and isinstance(term[a], bool)
                and isinstance(trunc[a], bool)
            )
            assert set(infos[a]["reward_terms"]) == REWARD_TERMS
        assert env.agents == [a for a in live if not (term[a] or trunc[a])]
        assert steps <= 25
    assert steps == 20  # max_time 1 s / control_dt 0.05 s: every car truncated together
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=1)
    assert env.agents == env.possible_agents


def test_parallel_matches_single_agent_view():
    # With one car, the PettingZoo env and the Gymnasium env are the same race.
    par = parallel_env(n_cars=1, max_time=2.0)
    single = GripRaceEnv(n_cars=1, max_time=2.0)
    obs_p, _ = par.reset(seed=4)
    obs_s, _ = single.reset(seed=4)
    assert np.array_equal(obs_p["car_0"], obs_s)
    for _ in range(10):
        a = np.array([0.02, 0.6], dtype=np.float32)
        obs_p, rew_p, *_ = par.step({"car_0": a})
        obs_s, rew_s, *_ = single.step(a)
        assert np.array_equal(obs_p["car_0"], obs_s) and rew_p["car_0"] == rew_s


# --- vector env ------------------------------------------------------------------------------


def test_make_vec_uses_the_batched_env():
    envs = gymnasium.make_vec(ENV_ID, num_envs=4)
    assert isinstance(envs, GripRaceVecEnv) and envs.num_envs == 4
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.single_observation_space.shape is not None
    dim = envs.single_observation_space.shape[0]
    obs, infos = envs.reset(seed=0)
    assert obs.shape == (4, dim) and obs.dtype == np.float32 and obs in envs.observation_space
    assert envs.action_space.shape == (4, 2)
    obs, rew, term, trunc, infos = envs.step(envs.action_space.sample())
    assert obs.shape == (4, dim) and rew.shape == term.shape == trunc.shape == (4,)
    assert rew.dtype == np.float64 and term.dtype == np.bool_ and trunc.dtype == np.bool_
    for key in ("time", "theta_true", "utilisation_true", "laps", "progress"):
        assert infos[key].shape == (4,)
        assert infos["_" + key].dtype == np.bool_ and infos["_" + key].all()
    envs.close()


def test_vec_equals_single_envs_with_autoreset():
    n, seed = 4, 10
    cfg: dict[str, Any] = {"max_time": 1.0}
    srew: SupportsFloat
    vec = gymnasium.make_vec(ENV_ID, num_envs=n, **cfg)
    singles = [GripRaceEnv(**cfg) for _ in range(n)]
    vobs, vinfo = vec.reset(seed=seed)
    for k, e in enumerate(singles):
        sobs, sinfo = e.reset(seed=seed + k)
        assert np.array_equal(vobs[k], sobs), k
        assert vinfo["time"][k] == sinfo["time"]
    rng = np.random.default_rng(0)
    pending = [False] * n
    resets = 0
    for t in range(50):
        noise = rng.uniform(-0.05, 0.05, (n, 2)).astype(np.float32)
        actions = np.array([0.05, 0.5], dtype=np.float32) + noise
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(actions)
        for k, e in enumerate(singles):
            if pending[k]:
                sobs, sinfo = e.reset()
                srew, sterm, strunc = 0.0, False, False
                pending[k] = False
                resets += 1
            else:
                sobs, srew, sterm, strunc, sinfo = e.step(actions[k])
                pending[k] = sterm or strunc
            assert np.array_equal(vobs[k], sobs), (t, k)
            assert vrew[k] == srew and bool(vterm[k]) == sterm and bool(vtrunc[k]) == strunc, (t, k)
            for key in ("time", "theta_true", "utilisation_true", "laps", "progress"):
                assert float(vinfo[key][k]) == float(sinfo[key]), (t, k, key)
    assert resets >= n, "no autoreset happened in 50 steps"


def test_vec_bad_input_and_seeds():
    vec = GripRaceVecEnv(num_envs=3, max_time=2.0)
    a, _ = vec.reset(seed=[7, 8, 9])
    b, _ = vec.reset(seed=7)
    assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="seed"):
        vec.reset(seed=[1, 5, 2])
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="action"):
        vec.step(np.full((3, 2), np.nan, dtype=np.float32))
    with pytest.raises(ValueError, match="max_time"):
        gymnasium.make_vec(ENV_ID, num_envs=2, max_episode_steps=10)
    with pytest.raises(ValueError, match="no_such_option"):
        GripRaceVecEnv(num_envs=2, no_such_option=1)


# --- rendering -------------------------------------------------------------------------------


def _distinct_colours(frame: np.ndarray) -> int:
    return len(np.unique(frame.reshape(-1, 3), axis=0))


def test_rgb_array_render():
    e = GripRaceEnv(render_mode="rgb_array", render_width=320, render_height=240)
    e.reset(seed=0)
    f0 = e.render()
    assert isinstance(f0, np.ndarray) and f0.shape == (240, 320, 3) and f0.dtype == np.uint8
    assert _distinct_colours(f0) >= 50
    for _ in range(20):
        e.step(np.array([0.0, 0.5], dtype=np.float32))
    f1 = e.render()
    assert isinstance(f1, np.ndarray) and f1.shape == f0.shape and not np.array_equal(f0, f1)
    e.close()


class _RenderSpy:
    def __init__(self, core: Any) -> None:
        self._core = core
        self.renders = 0

    def render(self, *args: Any) -> Any:
        self.renders += 1
        return self._core.render(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._core, name)


def test_rendering_off_costs_nothing():
    e = GripRaceEnv()
    spy = _RenderSpy(e.core)
    e.core = spy  # type: ignore[assignment]  # a duck-typed stand-in
    e.reset(seed=0)
    for _ in range(10):
        e.step(np.zeros(2, dtype=np.float32))
    assert spy.renders == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert e.render() is None
    assert spy.renders == 0


def test_vec_and_parallel_render():
    vec = gymnasium.make_vec(
        ENV_ID, num_envs=2, render_mode="rgb_array", render_width=320, render_height=240
    )
    vec.reset(seed=0)
    frames: Any = vec.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    assert all(
        isinstance(f, np.ndarray) and f.shape == (240, 320, 3) and f.dtype == np.uint8
        for f in frames
    )
    assert isinstance(vec, GripRaceVecEnv) and vec.render_env(1).shape == (240, 320, 3)
    par = parallel_env(render_mode="rgb_array", render_width=320, render_height=240)
    par.reset(seed=0)
    frame = par.render()
    assert (
        isinstance(frame, np.ndarray)
        and frame.shape == (240, 320, 3)
        and _distinct_colours(frame) >= 20
    )


def test_human_render(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    e = GripRaceEnv(
        render_mode="human", render_width=320, render_height=240, control_dt=0.01, dt=0.01
    )
    e.reset(seed=0)
    e.step(np.zeros(2, dtype=np.float32))
    assert e.render() is None
    e.close()
    e.close()


def test_package_exports():
    for name in ("GripRaceEnv", "GripRaceParallelEnv", "GripRaceVecEnv", "parallel_env"):
        assert hasattr(griprace, name), name
