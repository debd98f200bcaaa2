"""GripRace for many learners: a PettingZoo ``ParallelEnv`` where the caller drives every car.

::

    import griprace

    env = griprace.parallel_env(n_cars=3, max_time=60.0)
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

The agents are ``"car_0"`` … ``"car_{n_cars-1}"``; no built-in planner opponents take part (the
race is the one of :class:`griprace.env.GripRaceEnv` with ``n_controlled = n_cars``). Every
agent has the observation, action, reward, termination rule and info of the single-agent env
(see :mod:`griprace.env`), computed for its own car. An agent whose episode ends (a spin, say)
is removed from ``env.agents`` after the step that reports it (its car gets zero actions from
then on); the others race on until every agent is done. ``state()`` is every car's observation,
concatenated in agent order (``state_space``), for centralised critics.

Keywords: the core options of :mod:`griprace.env` (``n_cars`` default 3), ``render_mode``
(``None``, ``"rgb_array"``, ``"human"``) and ``render_width`` × ``render_height``.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ._core import RaceEnvCore
from .env import (
    RENDER_HEIGHT,
    RENDER_MODES,
    RENDER_WIDTH,
    Frame,
    ObsArray,
    PygameWindow,
    as_actions,
    check_frame_size,
    check_render_mode,
    config_to_json,
    fps_of,
    in_use_error,
)

AgentID = str
ActArray = npt.NDArray[np.float32]

#: Cars of a race when ``n_cars`` is not given (the core's default; passed explicitly because
#: the core needs the number of controlled cars at construction).
DEFAULT_N_CARS = 3


class GripRaceParallelEnv(ParallelEnv[AgentID, ObsArray, ActArray]):
    """Every car of a GripRace race driven by the caller, PettingZoo parallel API.

    See the module docs; ``**config`` are the core options (see :class:`griprace.env.GripRaceEnv`).
    """

    metadata: dict[str, Any] = {
        "name": "griprace_v0",
        "render_modes": RENDER_MODES,
        "render_fps": 20,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        render_width: int = RENDER_WIDTH,
        render_height: int = RENDER_HEIGHT,
        **config: Any,
    ) -> None:
        check_render_mode(render_mode, RENDER_MODES)
        self._size = check_frame_size(render_width, render_height)
        config = dict(config)
        config.setdefault("n_cars", DEFAULT_N_CARS)
        n = config["n_cars"]
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
            raise ValueError(f"n_cars = {n!r} must be a positive integer")
        self.core = RaceEnvCore(config_to_json(config), int(n))
        self._config: dict[str, Any] = json.loads(self.core.config_json)
        self.render_mode = render_mode
        self.metadata = {
            **type(self).metadata,
            "render_fps": fps_of(float(self._config["control_dt"])),
        }
        self.possible_agents: list[AgentID] = [f"car_{i}" for i in range(self.core.n_controlled)]
        self.agents: list[AgentID] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        dim, low, high = (
            self.core.obs_dim,
            np.float32(self.core.obs_low),
            np.float32(self.core.obs_high),
        )
        # One space object per agent, returned as is by observation_space / action_space.
        self.observation_spaces = {
            a: spaces.Box(low=low, high=high, shape=(dim,), dtype=np.float32)
            for a in self.possible_agents
        }
        self.action_spaces = {
            a: spaces.Box(low=-1.0, high=1.0, shape=(self.core.action_dim,), dtype=np.float32)
            for a in self.possible_agents
        }
        self.state_space = spaces.Box(
            low=low, high=high, shape=(len(self.possible_agents) * dim,), dtype=np.float32
        )
        self._actions = np.zeros(
            (len(self.possible_agents), self.core.action_dim), dtype=np.float64
        )
        self._obs: ObsArray | None = None
        self._first_reset = True
        self._window: PygameWindow | None = None
        if render_mode == "human":
            self._window = PygameWindow("GripRace (PettingZoo)", self.metadata["render_fps"])

    @property
    def obs_names(self) -> list[str]:
        """Names of every agent's observation floats, in order."""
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

    def observation_space(self, agent: AgentID) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: AgentID) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[AgentID, ObsArray], dict[AgentID, dict[str, Any]]]:
        """Starts a new race with every agent; seeding as in :meth:`GripRaceEnv.reset`.
        ``options`` is accepted and ignored (none are defined yet)."""
        if seed is None and self._first_reset:
            seed = int(self._config["seed"])
        try:
            obs = self.core.reset(seed)
        except RuntimeError as e:
            raise in_use_error(e, "GripRaceParallelEnv") from None
        self._first_reset = False
        self._obs = obs
        self.agents = list(self.possible_agents)
        if self._window is not None:
            self._window.show(self.core.render(*self._size))
        return (
            {a: obs[i] for i, a in enumerate(self.agents)},
            {a: self.core.info(i) for i, a in enumerate(self.agents)},
        )

    def step(
        self, actions: dict[AgentID, Any]
    ) -> tuple[
        dict[AgentID, ObsArray],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        """Steps every live agent. ``actions`` must hold one action per agent of ``env.agents``;
        actions of agents already done are ignored, unknown agent ids raise ``ValueError``.
        The returned dicts hold exactly the agents that were live before the step."""
        if not self.agents:
            raise RuntimeError("every agent's episode has ended: call reset() before step()")
        for agent in actions:
            if agent not in self._index:
                raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for live agent(s) {missing}")
        buf = self._actions
        buf.fill(0.0)  # rows of finished cars: ignored by the core
        shape = self.action_spaces[self.agents[0]].shape
        for agent in self.agents:
            buf[self._index[agent]] = as_actions(actions[agent], shape, f"action of {agent}")
        try:
            obs, reward, terminated, truncated = self.core.step(buf)
        except RuntimeError as e:
            raise in_use_error(e, "GripRaceParallelEnv") from None
        self._obs = obs
        live = self.agents
        idx = [self._index[a] for a in live]
        out = (
            {a: obs[i] for a, i in zip(live, idx, strict=True)},
            {a: float(reward[i]) for a, i in zip(live, idx, strict=True)},
            {a: bool(terminated[i]) for a, i in zip(live, idx, strict=True)},
            {a: bool(truncated[i]) for a, i in zip(live, idx, strict=True)},
            {a: self.core.info(i) for a, i in zip(live, idx, strict=True)},
        )
        self.agents = [
            a for a, i in zip(live, idx, strict=True) if not (terminated[i] or truncated[i])
        ]
        if self._window is not None:
            self._window.show(self.core.render(*self._size))
        return out

    def state(self) -> npt.NDArray[np.float32]:
        """Every car's latest observation, concatenated in agent order (a copy)."""
        if self._obs is None:
            raise RuntimeError("call reset() before state()")
        return self._obs.flatten()

    def render(self) -> Frame | None:
        """As :meth:`GripRaceEnv.render`: the frame for ``"rgb_array"``, None otherwise."""
        if self.render_mode is None:
            return None
        frame = self.core.render(*self._size)
        if self.render_mode == "human":
            if self._window is None:
                self._window = PygameWindow("GripRace (PettingZoo)", self.metadata["render_fps"])
            self._window.show(frame)
            return None
        return frame

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None


def parallel_env(**config: Any) -> GripRaceParallelEnv:
    """The PettingZoo parallel GripRace env (``render_mode``, ``render_width``,
    ``render_height`` and the core options as keywords)."""
    return GripRaceParallelEnv(**config)


__all__ = ["GripRaceParallelEnv", "parallel_env"]
