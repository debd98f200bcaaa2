"""Scenarios: declarative race set-ups (TOML) run by the built-in planner agents.

A scenario names a track, the ground-truth GripMap, the cars (model, start, racing-line offset,
planner options) and its *runs*, which differ only in what the planners believe (``"none"``:
no GripMap, ``"truth"``: the true map, or a map spec). The format is documented in the Rust
crate (``griprace_agents::scenario``) and by the shipped files in ``tracks/scenarios/``::

    import griprace.scenario as gs
    sc = gs.Scenario.load("lvms-outside-pass")       # shipped name, or a path to a .toml
    result = sc.run()                                # every run; or sc.run(["gripmap"])
    for r in result["runs"]:
        print(r["belief"], r["spun"], r["peak_true_utilisation"], r["passed"])

A scenario may carry *variants* (``[variant.NAME]`` overlays: the same race on another track,
for instance the real data), loaded with ``Scenario.load(name, variant="tum")``.

Any car can be driven by your own driver instead of the built-in planner (an object with
``act(obs, info) -> action`` or a callable; see :meth:`Scenario.run`)::

    result = sc.run(drivers={"ego": my_planner})

Results are plain dicts (JSON-ready): ``{"scenario", "variant", "description", "track", "kind",
"report", "drivers", "runs": [...]}`` (``report``: the file's ``metrics.report`` list or
``None``; ``drivers``: car → driver name);
each run holds its metrics and the per-car logs (``cars``). Same scenario, same numbers.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ._core import GripMap, ScenarioCore, Track, builtin_scenarios
from .exceptions import ConfigError, DataNotFoundError

__all__ = [
    "METRIC_KEYS",
    "Scenario",
    "builtin_scenarios",
    "default_data_dir",
    "load_driver",
]

#: The metrics of a run the CLI's table shows by default, in order (a scenario's
#: ``metrics.report`` list overrides it; every result carries every metric).
METRIC_KEYS = (
    "spun",
    "peak_true_utilisation",
    "peak_belief_utilisation",
    "peak_planned_true_utilisation",
    "entry_speed_mps",
    "turn_n_min",
    "turn_n_mean",
    "passed",
    "position_start",
    "position_end",
    "slides",
    "contacts",
    "sim_time",
    "mean_speed_mps",
    "offline_lap_time_s",
    "flying_lap_time_s",
    "cycle_ms_with_gripmap",
    "cycle_ms_without_gripmap",
    "overhead_ratio",
)


def default_data_dir() -> Path | None:
    """``$GRIPRACE_DATA``, else ``../shared/data`` from the working directory if it exists."""
    env = os.environ.get("GRIPRACE_DATA")
    if env:
        return Path(env)
    p = Path("..") / "shared" / "data"
    return p if p.is_dir() else None


class Scenario:
    """A loaded scenario (track and ground truth built)."""

    def __init__(self, core: ScenarioCore) -> None:
        self.core = core

    @staticmethod
    def load(
        name_or_path: str | os.PathLike[str],
        data_dir: str | os.PathLike[str] | None = None,
        variant: str | None = None,
    ) -> Scenario:
        """A shipped scenario by name, or a ``.toml`` file; ``data_dir`` is where ``data:`` track
        paths point (default :func:`default_data_dir`); ``variant`` one of its
        ``[variant.NAME]`` overlays (e.g. the same race on a real track; see :attr:`variants`).
        Bad files raise ``ValueError`` naming the file, line and field; missing ones
        ``FileNotFoundError``."""
        d = data_dir if data_dir is not None else default_data_dir()
        return Scenario(
            ScenarioCore.load(os.fspath(name_or_path), None if d is None else Path(d), variant)
        )

    @staticmethod
    def from_toml(
        text: str,
        origin: str = "<text>",
        base_dir: str | os.PathLike[str] | None = None,
        data_dir: str | os.PathLike[str] | None = None,
        variant: str | None = None,
    ) -> Scenario:
        """A scenario from TOML text (see :meth:`load`)."""
        d = data_dir if data_dir is not None else default_data_dir()
        return Scenario(
            ScenarioCore.from_toml(
                text,
                origin,
                None if base_dir is None else Path(base_dir),
                None if d is None else Path(d),
                variant,
            )
        )

    @property
    def variants(self) -> list[str]:
        """The names of its variants (``[variant.NAME]`` overlays of the file)."""
        return list(self.core.variants)

    @property
    def variant(self) -> str | None:
        """The variant loaded (``None``: the file as written)."""
        return self.core.variant

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.core.name

    @property
    def description(self) -> str:
        """What it shows."""
        return self.core.description

    @property
    def runs(self) -> list[str]:
        """The names of its runs (the ``belief`` of each result)."""
        return list(self.core.runs)

    @property
    def cars(self) -> list[str]:
        """The names of its cars."""
        return list(self.core.cars)

    @property
    def track(self) -> Track:
        """The track."""
        return self.core.track

    @property
    def truth(self) -> GripMap:
        """The ground-truth GripMap."""
        return self.core.truth

    def belief(self, run: str, car: str | None = None) -> GripMap:
        """The belief map of ``car`` (default: the measured car) in run ``run``."""
        return self.core.belief(run, car)

    @property
    def truth_line(self) -> dict[str, Any] | None:
        """The ego's offline raceline in the run ``truth_around`` names (the columns and
        figures of ``optimize_raceline``, plus ``run``): the line the ground truth is built
        around, and with ``raceline.start_from_truth_line`` where the other runs' OCP starts;
        ``None`` without ``truth_around``."""
        return self.core.truth_line

    @property
    def config(self) -> dict[str, Any]:
        """The scenario with every default filled in."""
        return dict(json.loads(self.core.config_json))

    def run(
        self,
        runs: Sequence[str] | None = None,
        progress: Callable[[str, int, int], None] | None = None,
        sim_progress: Callable[[str, float], object] | None = None,
        drivers: Mapping[str, Any] | None = None,
    ) -> dict[str, Any]:
        """Runs ``runs`` (default: all, in file order); ``progress(name, k, total)`` is called
        before each, ``sim_progress(name, t)`` about once per simulated second of a run.

        ``drivers`` maps car names to your drivers; the other cars keep the built-in planner. A
        driver is any object with ``act(obs, info) -> action`` or a callable
        ``f(obs, info) -> action`` — a trained Gymnasium policy included, e.g.
        ``lambda obs, info: model.predict(obs, deterministic=True)[0]``. ``obs`` is the car's
        observation as in ``GripRace-v0`` (float32, the env's default layout), ``info`` a dict
        (``car``, ``index``, ``t``, ``s``, ``n``, ``speed``, ``laps``, ``distance``,
        ``belief_version``, ``spun``); ``action`` two floats in [-1, 1] in the driver's
        ``action_mode`` (attribute; default ``"actuator"`` for the single-track car, ``"accel"``
        for the point mass; ``"target"`` hands them to the car's own planner). Optional
        attributes: ``period`` (seconds between calls; default the car's planning period),
        ``privileged`` (the observation gets the ground-truth block); an optional
        ``reset(spec)`` is called once before the first action with ``car``, ``obs_names``,
        ``period``, ``privileged``. A driver never sees the ground truth unless privileged. The
        results carry the same metrics whoever drives. A driver's exception stops the run and
        is raised unchanged; nothing is returned. Ctrl-C stops the current run between two steps
        (``KeyboardInterrupt`` naming the runs that had finished).

        Unknown run or car names raise :class:`griprace.ConfigError` (a ``ValueError``) before
        anything runs."""
        names = list(self.runs if runs is None else runs)
        for n in names:
            if n not in self.runs:
                raise ConfigError(f"scenario {self.name!r} has no run {n!r} (runs: {self.runs})")
        specs = []
        for car, d in (drivers or {}).items():
            if car not in self.cars:
                raise ConfigError(
                    f"drivers: scenario {self.name!r} has no car {car!r} (cars: {self.cars})"
                )
            period = getattr(d, "period", None)
            specs.append(
                (
                    car,
                    d,
                    getattr(d, "action_mode", None),
                    None if period is None else float(period),
                    bool(getattr(d, "privileged", False)),
                )
            )
        out = []
        for k, n in enumerate(names):
            if progress is not None:
                progress(n, k, len(names))
            cb = None if sim_progress is None else (lambda t, n=n: sim_progress(n, t))
            try:
                out.append(json.loads(self.core.run_json(n, cb, specs or None)))
            except KeyboardInterrupt as e:
                # Stopped between two steps: say which runs had finished (nothing is returned).
                done = [r["belief"] for r in out]
                raise KeyboardInterrupt(
                    f"{e} (scenario {self.name!r}: run {n!r} interrupted, "
                    f"{len(done)} of {len(names)} runs finished: {done})"
                ) from None
        return {
            "scenario": self.name,
            "variant": self.variant,
            "description": self.description,
            "track": self.track.name,
            "kind": self.kind,
            "report": (self.config.get("metrics") or {}).get("report"),
            "drivers": {car: _driver_name(d) for car, d in (drivers or {}).items()},
            "runs": out,
        }

    @property
    def kind(self) -> str:
        """``"race"``, ``"raceline"``, ``"planner_bench"`` or ``"learning"``."""
        return self.core.kind

    @property
    def expectations(self) -> list[dict[str, Any]]:
        """The scenario's ``[[expect]]`` tables (what its results must show)."""
        return list(self.config.get("expect") or [])

    def check(self, result: Mapping[str, Any]) -> list[dict[str, Any]]:
        """Evaluates the ``[[expect]]`` tables on ``result`` (what :meth:`run` returned): one
        dict per table, ``{"run", "why", "holds", "detail"}`` (a missing run fails)."""
        return list(json.loads(self.core.check_json(json.dumps(list(result["runs"])))))


def _driver_name(d: Any) -> str:
    """A driver's name for the results: its class (or function) name."""
    if callable(d) and not hasattr(d, "act"):
        return getattr(d, "__qualname__", type(d).__name__)
    return type(d).__qualname__


def load_driver(spec: str) -> Any:
    """The driver ``module:Name`` (or ``path/to/file.py:Name``): ``Name`` instantiated without
    arguments if it is a class, else used as it is (a callable or an object with ``act``)."""
    import importlib
    import importlib.util

    mod_name, sep, attr = spec.rpartition(":")
    if not sep or not mod_name or not attr:
        raise ConfigError(f"driver {spec!r}: expected module:Name or path/to/file.py:Name")
    if mod_name.endswith(".py"):
        path = Path(mod_name)
        if not path.is_file():
            raise DataNotFoundError(f"driver {spec!r}: no such file {mod_name}")
        loader_spec = importlib.util.spec_from_file_location(path.stem, path)
        if loader_spec is None or loader_spec.loader is None:
            raise ConfigError(f"driver {spec!r}: cannot import {mod_name}")
        module = importlib.util.module_from_spec(loader_spec)
        loader_spec.loader.exec_module(module)
    else:
        try:
            module = importlib.import_module(mod_name)
        except ModuleNotFoundError as e:
            raise ConfigError(f"driver {spec!r}: {e}") from e
    try:
        obj = getattr(module, attr)
    except AttributeError:
        raise ConfigError(f"driver {spec!r}: {mod_name} has no {attr!r}") from None
    return obj() if isinstance(obj, type) else obj
