"""Drivers for the benchmark tests (loaded by path, also on Ray workers)."""

from __future__ import annotations

import math
from typing import Any

from griprace import GripMap, Track
from griprace.drivers import LaneKeeper


class SetupLaneKeeper(LaneKeeper):
    """A lane keeper that checks what ``setup(ctx)`` shows and drives at the ego's line."""

    def __init__(self) -> None:
        super().__init__(v_ref=55.0)
        self.ctx: dict[str, Any] = {}

    def setup(self, ctx: dict[str, Any]) -> None:
        assert isinstance(ctx["track"], Track)
        assert isinstance(ctx["belief"], GripMap)
        assert "truth" not in ctx
        for key in ("situation", "index", "seed", "params", "car", "racing_line", "vehicle"):
            assert key in ctx, key
        assert len(ctx["racing_line"]["s"]) > 10
        self.ctx = ctx
        self.n_ref = float(ctx["racing_line"]["n"][0])
        self._n_ref_given = self.n_ref


class Raises(SetupLaneKeeper):
    """Raises in the wet-patch situation, drives elsewhere."""

    def act(self, obs: Any, info: dict[str, Any]) -> tuple[float, float]:
        if self.ctx["situation"] == "oval-wet-patch" and info["t"] > 0.5:
            raise RuntimeError("boom in the wet")
        return super().act(obs, info)


class ReturnsNaN(SetupLaneKeeper):
    """Returns NaN after a second."""

    def act(self, obs: Any, info: dict[str, Any]) -> tuple[float, float]:
        return (math.nan, 0.0) if info["t"] > 1.0 else super().act(obs, info)


class WrongShape(SetupLaneKeeper):
    """Returns three values."""

    def act(self, obs: Any, info: dict[str, Any]) -> Any:
        return (0.0, 0.0, 0.0)


class SetupRaises(SetupLaneKeeper):
    """Fails in setup."""

    def setup(self, ctx: dict[str, Any]) -> None:
        raise ValueError("no setup today")


class Peeks(SetupLaneKeeper):
    """Asks for the ground truth."""

    privileged = True
