"""Stable-Baselines3 on the native Rust batch: :class:`SB3VecEnv`, a ``VecEnv`` whose
``num_envs`` races are stepped together in Rust (rayon), not as Python sub-environments.

.. code-block:: python

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from griprace.sb3 import SB3VecEnv

    venv = VecMonitor(SB3VecEnv("GripRace-TimeTrial-Oval-v0", num_envs=8, seed=0))
    model = PPO("MlpPolicy", venv, seed=0).learn(200_000)

SB3's vector envs reset an ended episode in the step that ends it (Gymnasium's ``SAME_STEP``
autoreset): the step returns the new episode's first observation, and ``infos[k]`` holds the
ended episode's last one as ``"terminal_observation"`` and ``"TimeLimit.truncated"`` (true when
it was cut by ``max_time`` or ``max_laps``, not ended by a spin), which SB3's algorithms use to
bootstrap the value of a truncated episode. The Rust batch does exactly that
(``RaceEnvBatchCore(..., same_step=True)``), so one step is one call into Rust for every env.

Stable-Baselines3 is not a dependency of griprace: ``pip install stable-baselines3`` (it brings
PyTorch). Importing this module without it raises ``ImportError`` saying so.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import (
        VecEnv,
        VecEnvIndices,
        VecEnvObs,
        VecEnvStepReturn,
    )
except ImportError as e:  # pragma: no cover - exercised in a venv without SB3
    raise ImportError("griprace.sb3 needs Stable-Baselines3: pip install stable-baselines3") from e

from ._core import RaceEnvBatchCore
from .env import config_to_json

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """``num_envs`` copies of the env of ``env_id`` (``"GripRace-v0"`` or a task id, or
    ``None`` for the plain options) with ``config`` overriding its options, as a
    Stable-Baselines3 ``VecEnv`` on the native Rust batch (see the module docs).

    Env k is seeded ``seed + k`` at the first reset (SB3's convention, and the Gymnasium
    vector env's); :meth:`seed` sets the seed of the next reset. Observations are float32
    ``(num_envs, obs_dim)``, actions ``(num_envs, 2)`` in [-1, 1]; SB3's Gaussian policies
    sample outside that box, and their actions are clipped into it by SB3 before ``step``.
    """

    def __init__(
        self,
        env_id: str | None = "GripRace-v0",
        num_envs: int = 8,
        seed: int = 0,
        **config: Any,
    ) -> None:
        cfg: dict[str, Any] = {}
        if env_id is not None:
            import griprace  # noqa: F401  (registers the ids)

            cfg.update(gym.spec(env_id).kwargs)
        cfg.update(config)
        cfg.setdefault("seed", seed)
        self.core = RaceEnvBatchCore(config_to_json(cfg), int(num_envs), True)
        self.env_id = env_id
        self._config: dict[str, Any] = json.loads(self.core.config_json)
        d = int(self.core.obs_dim)
        lo, hi = float(self.core.obs_low), float(self.core.obs_high)
        obs_space = gym.spaces.Box(lo, hi, (d,), np.float32)
        act_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        super().__init__(int(num_envs), obs_space, act_space)
        self._next_seed: int | None = int(self._config["seed"])
        self._actions = np.zeros((self.num_envs, 2), dtype=np.float64)

    # -- the VecEnv protocol ------------------------------------------------------------------

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """Env k gets ``seed + k`` at the next reset (``None``: each env's stream goes on)."""
        self._next_seed = None if seed is None else int(seed)
        if seed is None:
            return [None] * self.num_envs
        return [int(seed) + k for k in range(self.num_envs)]

    def reset(self) -> VecEnvObs:
        obs = self.core.reset(self._next_seed)
        self._next_seed = None
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 2)
        np.clip(a, -1.0, 1.0, out=self._actions)

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated = self.core.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            _, final = self.core.final_obs()
            for k in np.flatnonzero(dones):
                infos[k]["terminal_observation"] = final[k].copy()
                infos[k]["TimeLimit.truncated"] = bool(truncated[k] and not terminated[k])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of the batch (``obs_names``, ``config``, ``render_mode``, …), once per
        selected env: every env shares the options."""
        value = self._attr(attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"SB3VecEnv: {attr_name!r} cannot be set (the options are fixed at construction)"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        raise AttributeError(
            f"SB3VecEnv: the sub-environments live in Rust and have no method {method_name!r}"
        )

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [self.core.render(k, 600, 450) for k in range(self.num_envs)]

    # -- helpers --------------------------------------------------------------------------------

    @property
    def obs_names(self) -> list[str]:
        """Names of the observation's floats."""
        return list(self.core.obs_names)

    @property
    def config(self) -> dict[str, Any]:
        """The full resolved configuration."""
        return dict(self._config)

    def _attr(self, name: str) -> Any:
        if name == "render_mode":
            return "rgb_array"
        if name in ("obs_names", "config", "observation_space", "action_space"):
            return getattr(self, name)
        raise AttributeError(f"SB3VecEnv has no attribute {name!r}")

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
