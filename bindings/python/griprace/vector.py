"""``GripRace-v0`` batched in Rust: a Gymnasium ``VectorEnv`` of ``num_envs`` independent races.

::

    import gymnasium as gym
    import griprace

    envs = gym.make_vec("GripRace-v0", num_envs=64, max_time=60.0)   # -> GripRaceVecEnv
    obs, infos = envs.reset(seed=0)          # env k is seeded 0 + k
    for _ in range(1000):
        obs, rewards, terminations, truncations, infos = envs.step(envs.action_space.sample())

``gym.make_vec`` picks this class through the registered ``vector_entry_point`` (no Python
loop over sub-envs, no per-env wrappers; the envs step in parallel on the Rust side). Each
sub-env is exactly :class:`griprace.env.GripRaceEnv` with the same options: env k reset with
seed ``s + k`` and fed the same actions follows the trajectory of a single env reset with
``seed=s + k``.

Autoreset is ``AutoresetMode.NEXT_STEP`` (``metadata["autoreset_mode"]``): the step after a
sub-env terminated or truncated resets it (an unseeded reset, as ``env.reset()`` of a single
env) and returns its first observation with reward 0, ``terminated = truncated = False``; the
action given to that env on that step is ignored. ``reset(options={"reset_mask": ...})``
(the DISABLED mode) is not supported.

``infos`` follows Gymnasium's vector convention: for every key of the core's per-env arrays
(``time``, ``theta_true``, ``utilisation_true``, ``laps``, ``progress``) an array of shape
``(num_envs,)`` and a boolean mask ``"_" + key`` (all true: every env reports every key).

``render()`` (``render_mode="rgb_array"``) returns one frame per sub-env, as Gymnasium's vector
wrappers (``HumanRendering``, ``RecordVideo``) expect; ``render_env(k)`` draws only env k. With
many envs prefer ``render_env(0)``: frames are drawn only when asked.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._core import RaceEnvBatchCore
from .env import (
    RENDER_HEIGHT,
    RENDER_WIDTH,
    Frame,
    as_actions,
    check_frame_size,
    check_render_mode,
    config_to_json,
    fps_of,
    in_use_error,
)
from .exceptions import ConfigError

BatchObs = npt.NDArray[np.float32]
BatchAct = npt.NDArray[np.float32]


class GripRaceVecEnv(VectorEnv[BatchObs, BatchAct, np.ndarray]):
    """``num_envs`` GripRace single-agent envs stepped together in Rust (see the module docs).

    ``**config`` are the core options of :class:`griprace.env.GripRaceEnv`; ``render_mode`` is
    ``None`` or ``"rgb_array"``; ``render_width`` × ``render_height`` the frame size.
    """

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        *,
        render_width: int = RENDER_WIDTH,
        render_height: int = RENDER_HEIGHT,
        **config: Any,
    ) -> None:
        check_render_mode(render_mode, self.metadata["render_modes"])
        if "max_episode_steps" in config:
            raise ValueError(
                "max_episode_steps: the batched env has no TimeLimit wrapper; limit episodes with "
                "max_time (simulated seconds) or max_laps instead"
            )
        self._size = check_frame_size(render_width, render_height)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise ConfigError(f"num_envs must be a whole number, got {num_envs!r}")
        self.core = RaceEnvBatchCore(config_to_json(config), int(num_envs))
        self._config: dict[str, Any] = json.loads(self.core.config_json)
        self.num_envs = self.core.num_envs
        self.render_mode = render_mode
        self.metadata = {
            **type(self).metadata,
            "render_fps": fps_of(float(self._config["control_dt"])),
        }
        self.single_observation_space = spaces.Box(
            low=np.float32(self.core.obs_low),
            high=np.float32(self.core.obs_high),
            shape=(self.core.obs_dim,),
            dtype=np.float32,
        )
        self.single_action_space = spaces.Box(
            low=-1.0, high=1.0, shape=(self.core.action_dim,), dtype=np.float32
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._act_shape = (self.num_envs, self.core.action_dim)
        self._first_reset = True

    @property
    def obs_names(self) -> list[str]:
        """Names of one env's observation floats, in order."""
        return list(self.core.obs_names)

    @property
    def obs_scales(self) -> list[float]:
        """The scale each observation float is divided by, in :attr:`obs_names`' order (all 1
        in raw units; see ``obs.normalize`` in docs/env.md)."""
        return list(self.core.obs_scales)

    @property
    def config(self) -> dict[str, Any]:
        """The full resolved configuration."""
        cfg: dict[str, Any] = json.loads(self.core.config_json)
        return cfg

    def _infos(self) -> dict[str, Any]:
        infos: dict[str, Any] = {}
        for key, value in self.core.info_arrays().items():
            infos[key] = value
            infos["_" + key] = np.ones(self.num_envs, dtype=np.bool_)
        return infos

    def reset(
        self,
        *,
        seed: int | Sequence[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[BatchObs, dict[str, Any]]:
        """Resets every env: env k with ``seed + k``. A list of seeds must be consecutive
        (``[s, s+1, …]``). Without a seed, the first reset uses the config's ``seed``, later ones
        continue each env's random stream. ``options`` takes no keys."""
        if options:
            raise ValueError(
                f"unknown reset option(s) {sorted(options)}: GripRaceVecEnv.reset takes none"
            )
        if seed is not None and not isinstance(seed, (int, np.integer)):
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs or seeds != list(
                range(seeds[0], seeds[0] + self.num_envs)
            ):
                raise ValueError(
                    f"seed: a list of seeds must be [s, s+1, ..., s+{self.num_envs - 1}] "
                    f"(env k is seeded seed + k); "
                    f"got {seeds[:4]}{'...' if len(seeds) > 4 else ''} for {self.num_envs} envs"
                )
            seed = seeds[0]
        if seed is None and self._first_reset:
            seed = int(self._config["seed"])
        super().reset(seed=None if seed is None else int(seed))
        try:
            obs = self.core.reset(None if seed is None else int(seed))
        except RuntimeError as e:
            raise in_use_error(e, "GripRaceVecEnv") from None
        self._first_reset = False
        return obs, self._infos()

    def step(
        self, actions: BatchAct
    ) -> tuple[BatchObs, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        a = as_actions(actions, self._act_shape, "actions")
        try:
            obs, reward, terminated, truncated = self.core.step(a)
        except RuntimeError as e:
            raise in_use_error(e, "GripRaceVecEnv") from None
        return obs, reward, terminated, truncated, self._infos()

    # Gymnasium 1.2's VectorEnv.render returns a type variable (RenderFrame); 1.4's does not.
    def render(self) -> tuple[Frame, ...] | None:  # type: ignore[override, unused-ignore]
        """One frame per env for ``render_mode="rgb_array"`` (None without a render mode)."""
        if self.render_mode is None:
            return None
        return tuple(self.core.render(k, *self._size) for k in range(self.num_envs))

    def render_env(self, env: int = 0) -> Frame:
        """The frame of env ``env`` only, whatever the render mode."""
        if not 0 <= env < self.num_envs:
            raise ValueError(f"env = {env} must lie in [0, {self.num_envs})")
        return self.core.render(env, *self._size)


__all__ = ["GripRaceVecEnv"]
