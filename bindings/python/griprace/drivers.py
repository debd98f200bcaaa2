"""Ready-made drivers for scenario cars (``Scenario.run(drivers=...)``,
``griprace scenario run NAME --driver ego=griprace.drivers:LaneKeeper``).

A driver is any object with ``act(obs, info) -> action`` (or a plain callable); these are small,
readable examples to start from, not competitive planners.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["LaneKeeper", "PolicyDriver"]

#: Steering limit δ_max of the default car (Dallara AV21) [rad]: ``actuator`` actions scale it.
DELTA_MAX = 0.43
#: Its wheelbase [m] (the curvature feed-forward).
WHEELBASE = 2.971


class LaneKeeper:
    """Keeps a lateral offset and a speed: steering from the track's curvature (feed-forward)
    plus a PD law on the lateral offset and the heading, throttle/brake proportional to the
    speed error. Acts in ``actuator`` mode (the single-track car).

    ``n_ref``: the offset to hold [m] (``None``: the offset at the first call); ``v_ref``: the
    speed [m/s]; ``k_n`` [rad/m], ``k_heading`` [rad/rad], ``k_v`` [1/(m/s)]: the gains.
    """

    action_mode = "actuator"

    def __init__(
        self,
        n_ref: float | None = None,
        v_ref: float = 60.0,
        k_n: float = 0.02,
        k_heading: float = 0.4,
        k_v: float = 0.2,
    ) -> None:
        self.n_ref = n_ref
        self._n_ref_given = n_ref
        self.v_ref = v_ref
        self.k_n, self.k_heading, self.k_v = k_n, k_heading, k_v
        self._idx: dict[str, int] = {}

    def reset(self, spec: dict[str, Any]) -> None:
        """Called once before the first action of a run: learns where the fields are (and
        forgets the offset of an earlier run)."""
        self._idx = {name: i for i, name in enumerate(spec["obs_names"])}
        self.n_ref = self._n_ref_given

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> tuple[float, float]:
        """``[steer, drive/brake]`` in [-1, 1]."""
        if not self._idx:
            raise RuntimeError("LaneKeeper.act before reset(spec): run it through a scenario")
        n = float(obs[self._idx["ego.n"]])
        if self.n_ref is None:
            self.n_ref = n
        heading = float(obs[self._idx["ego.heading"]])
        speed = float(obs[self._idx["ego.speed"]])
        kappa = float(obs[self._idx["ego.curvature"]])
        delta = WHEELBASE * kappa - self.k_n * (n - self.n_ref) - self.k_heading * heading
        steer = float(np.clip(delta / DELTA_MAX, -1.0, 1.0))
        drive = float(np.clip(self.k_v * (self.v_ref - speed), -1.0, 1.0))
        return steer, drive


class PolicyDriver:
    """A trained policy as a driver (a scenario car, or the ego of a benchmark suite):
    ``policy`` is an object with ``predict(obs, deterministic=...)`` (a Stable-Baselines3
    model: its ``(action, state)`` is unpacked) or a callable ``f(obs) -> action``, trained on
    ``GripRace-v0``'s observation (the default layout) in ``action_mode``."""

    def __init__(
        self,
        policy: Any,
        action_mode: str = "actuator",
        period: float | None = None,
        deterministic: bool = True,
    ) -> None:
        if not (hasattr(policy, "predict") or callable(policy)):
            raise TypeError("PolicyDriver: expected an object with predict(obs) or a callable")
        self.policy = policy
        self.action_mode = action_mode
        if period is not None:
            self.period = period
        self.deterministic = deterministic

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> Any:
        """The policy's action for ``obs``."""
        if hasattr(self.policy, "predict"):
            out = self.policy.predict(obs, deterministic=self.deterministic)
            return out[0] if isinstance(out, tuple) else out
        return self.policy(obs)
