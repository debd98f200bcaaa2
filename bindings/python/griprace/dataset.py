"""Grip-learning datasets: per-step features of the measured car of a ``[learning]`` scenario,
with the ground-truth θ under the car as the target.

A dataset is a dict ``name -> 1-D float64 array``, one row per world step of the measured car,
rolled out by :func:`collect` (each run's learning session, see
:meth:`griprace.ScenarioCore.learn`) and stored by :func:`save` as a compressed ``.npz``::

    from griprace import dataset
    data = dataset.collect("grip-learning", seeds=(0, 1))   # every run, two roads
    dataset.save("grip.npz", data, meta={"note": "training"})
    data, meta = dataset.load("grip.npz")
    data["theta_true"]                                       # the target

**Schema** (version :data:`SCHEMA_VERSION`; the columns, units and meanings are
:data:`COLUMNS`, taken from the Rust crate ``griprace_agents::learn::COLUMNS``):

* ``t`` [s], ``episode``, ``car``, ``lap``: when, which rollout of the session (a spin starts a
  new one), which car, laps completed;
* ``s``, ``n`` [m], ``cell_i``, ``cell_j``: where (Frenet pose, the cell of the learner's grid);
* ``speed``, ``chi``, ``beta``, ``yaw_rate``, ``ax``, ``ay``: motion;
* ``ax_tilde``, ``ay_tilde``, ``g_tilde`` [m/s²]: apparent (tyre) accelerations;
* ``steer``, ``throttle``, ``brake``, ``cmd_ax``, ``cmd_ay``: the commands;
* ``alpha_f``, ``alpha_r`` [rad]: kinematic axle slip angles;
* ``util_base``: achieved apparent acceleration against the g-g-g-v limits at θ = 1;
* ``theta_belief``: θ under the car in the map it planned on; ``sliding``: 0/1;
* ``theta_true``: **the target**, the ground truth (a learner never sees it);
* added by :func:`collect`: ``seed`` (the dataset seed of the rollout, see below) and
  ``run_index`` (index into ``meta["runs"]``).

Every column has the same length. The file holds every column as an array plus
``__schema__``: a JSON string ``{"schema_version", "target", "columns": [{"name", "unit",
"meaning"}], "meta": {...}}``; ``meta`` carries what :func:`collect` did (``scenario``,
``variant``, ``runs``, ``seeds``, ``truth_seeds``, ``grids``: the learner's grid of
each run, ``learning``, ``rows``) and anything the caller adds.
:func:`load` checks the version, the column set and the lengths.

**Seeds.** The built-in scenarios start their cars at given positions, so the world seed alone
changes nothing in a learning session (it is deterministic). Dataset seed ``k`` therefore sets
the world seed to ``file seed + k`` *and*, when the ground truth is a random field, its seed to
``file truth seed + k`` (default 7): seed 0 is the scenario as written, every other seed is
another road with the same statistics. With a truth that is not random, seeds give identical
rollouts (``meta["truth_seeds"]`` is then ``None``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ._core import FEATURE_SCHEMA_VERSION, ScenarioCore, feature_columns, interrupt
from ._io import atomic_open
from .exceptions import ConfigError
from .executor import map_tasks

__all__ = [
    "COLUMNS",
    "EXTRA_COLUMNS",
    "FEATURE_NAMES",
    "SCHEMA_VERSION",
    "TARGET",
    "collect",
    "load",
    "reseeded",
    "save",
    "scenario_core",
]

#: The per-step columns of a learning session: (name, unit, meaning), in order.
COLUMNS: tuple[tuple[str, str, str], ...] = tuple(
    (name, unit, meaning) for name, unit, meaning in feature_columns()
)
#: Columns :func:`collect` adds: (name, unit, meaning).
EXTRA_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("seed", "-", "dataset seed of the rollout (world seed and random-field truth seed offset)"),
    ("run_index", "-", "index of the run in meta['runs']"),
)
#: The dataset schema version (the Rust schema's).
SCHEMA_VERSION: int = int(FEATURE_SCHEMA_VERSION)
#: The target column: the ground-truth θ under the car.
TARGET = "theta_true"
#: What a learner may see: every per-step column but the target (the keys of an estimator's
#: batch, see :meth:`griprace.ScenarioCore.learn`).
FEATURE_NAMES: tuple[str, ...] = tuple(c[0] for c in COLUMNS if c[0] != TARGET)
#: The default random-field truth seed of the Rust map spec.
_RANDOM_FIELD_SEED = 7
_SCHEMA_KEY = "__schema__"

assert TARGET in {c[0] for c in COLUMNS}


def scenario_core(
    scenario: str | os.PathLike[str] | ScenarioCore | Any,
    variant: str | None = None,
    data_dir: str | os.PathLike[str] | None = None,
) -> ScenarioCore:
    """A :class:`ScenarioCore` from a shipped name, a ``.toml`` path, a
    :class:`griprace.scenario.Scenario` or a core itself (``variant`` and ``data_dir`` apply to
    names and paths only)."""
    if isinstance(scenario, ScenarioCore):
        return scenario
    core = getattr(scenario, "core", None)
    if isinstance(core, ScenarioCore):
        return core
    from .scenario import default_data_dir

    d = data_dir if data_dir is not None else default_data_dir()
    return ScenarioCore.load(os.fspath(scenario), None if d is None else Path(d), variant)


def reseeded(core: ScenarioCore, seed: int, **learning: Any) -> tuple[ScenarioCore, int | None]:
    """``core`` with dataset seed ``seed`` (see the module docs) and the ``[learning]`` options
    ``learning`` replaced (e.g. ``laps=2``); returns it with the truth seed used (``None``: the
    truth is not a random field)."""
    if int(seed) < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    cfg = json.loads(core.config_json)
    cfg["seed"] = int(cfg.get("seed", 0)) + int(seed)
    truth_seed = None
    if cfg["truth"].get("kind") == "random_field":
        truth_seed = int(cfg["truth"].get("seed", _RANDOM_FIELD_SEED)) + int(seed)
        cfg["truth"]["seed"] = truth_seed
    if learning:
        if cfg.get("learning") is None:
            raise ValueError(f"scenario {core.name!r} has no [learning] section")
        for k, v in learning.items():
            if k not in cfg["learning"]:
                raise ValueError(
                    f"unknown learning option {k!r} (options: {sorted(cfg['learning'])})"
                )
            cfg["learning"][k] = v
    if int(seed) == 0 and not learning:
        return core, truth_seed
    return core.with_config(json.dumps(cfg)), truth_seed


def collect(
    scenario: str | os.PathLike[str] | ScenarioCore | Any,
    runs: Sequence[str] | None = None,
    variant: str | None = None,
    seeds: Sequence[int] = (0,),
    data_dir: str | os.PathLike[str] | None = None,
    *,
    workers: int = 1,
    executor: str = "thread",
    address: str | None = None,
    meta: dict[str, Any] | None = None,
    **learning: Any,
) -> dict[str, np.ndarray]:
    """Rolls out the learning session of each run (default: every run of the scenario) for each
    dataset seed and stacks the measured car's per-step features (seed-major, then runs in the
    given order). ``learning`` overrides ``[learning]`` options (e.g. ``laps=2``); ``workers``
    sessions run in parallel threads (the GIL is released while they run; the result does not
    depend on it). ``executor``: ``"thread"`` (those threads), ``"local"`` (``workers``
    processes) or ``"ray"`` (Ray tasks, ``address`` a cluster's; see :mod:`griprace.executor`)
    — the last two need the scenario as a name or a path. If ``meta`` is a dict it receives
    the dataset's metadata (``scenario``, ``variant``, ``runs``, ``seeds``, ``truth_seeds``,
    ``grids`` (per run), ``learning``, ``rows``), to pass to :func:`save`. Raises ValueError
    for a scenario without ``[learning]`` or an unknown run."""
    base = scenario_core(scenario, variant, data_dir)
    if base.learning is None:
        raise ValueError(f"scenario {base.name!r} has no [learning] section: nothing to collect")
    names = list(base.runs if runs is None else runs)
    for n in names:
        if n not in base.runs:
            raise ValueError(f"scenario {base.name!r} has no run {n!r} (runs: {base.runs})")
    if not names:
        raise ValueError("collect: no runs given")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("collect: no seeds given")
    cores: dict[int, ScenarioCore] = {}
    truth_seeds: list[int | None] = []
    for s in seeds:
        cores[s], ts = reseeded(base, s, **learning)
        truth_seeds.append(ts)
    jobs = [(s, k, n) for s in seeds for k, n in enumerate(names)]

    def one(job: tuple[int, int, str]) -> dict[str, Any]:
        s, _, n = job
        return cores[s].learn(n, record_features=True)

    outs: list[dict[str, Any]] = []
    if executor != "thread":
        if not isinstance(scenario, (str, os.PathLike)):
            raise ConfigError(
                f"collect(executor={executor!r}) needs the scenario as a name or a path"
            )
        ref = os.fspath(scenario)
        ref = os.path.abspath(ref) if ref.endswith(".toml") else ref
        d = None if data_dir is None else os.path.abspath(os.fspath(data_dir))
        tasks = [(ref, variant, d, cores[s].config_json, n) for s, _, n in jobs]
        got: list[dict[str, Any] | None] = [None] * len(tasks)

        def keep(k: int, r: dict[str, Any]) -> None:
            got[k] = r

        try:
            map_tasks(_learn_task, tasks, keep, workers=workers, executor=executor, address=address)
        except KeyboardInterrupt as e:
            done = sum(r is not None for r in got)
            raise KeyboardInterrupt(
                f"{e or 'interrupted'} ({done} of {len(jobs)} sessions had finished; "
                "nothing is returned)"
            ) from None
        outs = [r for r in got if r is not None]
    try:
        if executor != "thread":
            pass
        elif workers > 1:
            pool = ThreadPoolExecutor(max_workers=int(workers))
            try:
                futures = [pool.submit(one, j) for j in jobs]
                outs = [f.result() for f in futures]
            except KeyboardInterrupt:
                # Ctrl-C reaches this thread only: stop the sessions running in the workers.
                interrupt()
                pool.shutdown(cancel_futures=True)
                outs = [
                    f.result()
                    for f in futures
                    if f.done() and not f.cancelled() and f.exception() is None
                ]
                raise
            finally:
                pool.shutdown()
        else:
            for j in jobs:
                outs.append(one(j))
    except KeyboardInterrupt as e:
        raise KeyboardInterrupt(
            f"{e or 'interrupted'} ({len(outs)} of {len(jobs)} sessions had finished; "
            "nothing is returned)"
        ) from None
    parts: dict[str, list[np.ndarray]] = {c[0]: [] for c in COLUMNS + EXTRA_COLUMNS}
    for (s, k, _), out in zip(jobs, outs, strict=True):
        f = out["features"]
        rows = len(f[TARGET])
        for c in COLUMNS:
            parts[c[0]].append(np.asarray(f[c[0]], dtype=np.float64))
        parts["seed"].append(np.full(rows, float(s)))
        parts["run_index"].append(np.full(rows, float(k)))
    data = {k: np.concatenate(v) for k, v in parts.items()}
    if meta is not None:
        meta.update(
            {
                "scenario": base.name,
                "variant": base.variant,
                "runs": names,
                "seeds": seeds,
                "truth_seeds": None if all(t is None for t in truth_seeds) else truth_seeds,
                "grids": {n: outs[k]["grid"] for k, n in enumerate(names)},
                "learning": {**(base.learning or {}), **learning},
                "rows": int(len(data[TARGET])),
            }
        )
    return data


def _learn_task(task: tuple[str, str | None, str | None, str, str]) -> dict[str, Any]:
    """One learning session in a worker process: its features and grid (picklable)."""
    ref, variant, data, config, run = task
    core = ScenarioCore.load(ref, None if data is None else Path(data), variant)
    out = core.with_config(config).learn(run, record_features=True)
    return {"features": out["features"], "grid": out["grid"]}


def _schema(meta: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "schema_version": SCHEMA_VERSION,
        "target": TARGET,
        "columns": [{"name": n, "unit": u, "meaning": m} for n, u, m in COLUMNS + EXTRA_COLUMNS],
        "meta": dict(meta),
    }


def _check_columns(data: Mapping[str, Any], where: str) -> dict[str, np.ndarray]:
    want = [c[0] for c in COLUMNS + EXTRA_COLUMNS]
    missing = [c for c in want if c not in data]
    if missing:
        raise ValueError(f"{where}: missing column(s) {missing}")
    extra = sorted(set(data) - set(want))
    if extra:
        raise ValueError(f"{where}: unknown column(s) {extra} (schema {SCHEMA_VERSION}: {want})")
    out: dict[str, np.ndarray] = {}
    n = None
    for c in want:
        a = np.asarray(data[c])
        if a.ndim != 1:
            raise ValueError(f"{where}: column {c!r} must be one-dimensional, got shape {a.shape}")
        if not np.issubdtype(a.dtype, np.number) and a.dtype != np.bool_:
            raise ValueError(f"{where}: column {c!r} must be numeric, got dtype {a.dtype}")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise ValueError(
                f"{where}: column {c!r} has {a.shape[0]} rows, column {want[0]!r} has {n}"
            )
        out[c] = a.astype(np.float64, copy=False)
    return out


def save(
    path: str | os.PathLike[str], data: Mapping[str, Any], meta: Mapping[str, Any] | None = None
) -> Path:
    """Writes ``data`` (every column of the schema, equal lengths) and the schema with ``meta``
    (JSON-serialisable) to ``path`` (a compressed ``.npz``; parent directories are created).
    Returns the path written. Raises ValueError for missing, unknown or unequal columns."""
    cols = _check_columns(data, f"dataset for {os.fspath(path)}")
    p = Path(path)
    if p.suffix != ".npz":
        p = p.with_name(p.name + ".npz")
    if p.parent and not p.parent.exists():
        p.parent.mkdir(parents=True, exist_ok=True)
    schema = json.dumps(_schema(meta or {}))
    with atomic_open(p) as f:
        # numpy's stub matches the ``**`` arrays against ``allow_pickle: bool`` (numpy >= 2.1)
        np.savez_compressed(f, **cols, **{_SCHEMA_KEY: np.asarray(schema)})  # type: ignore[arg-type]
    return p


def load(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Reads a dataset written by :func:`save`: ``(data, meta)``. Raises FileNotFoundError for
    a missing file, ValueError for a file that is not a dataset of this schema (no or bad
    ``__schema__``, another schema version, missing or unknown columns, unequal lengths)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"dataset {p}: no such file")
    try:
        z = np.load(p, allow_pickle=False)
    except Exception as e:  # a truncated or foreign file
        raise ValueError(f"dataset {p}: not an .npz file ({e})") from e
    with z:
        if _SCHEMA_KEY not in z.files:
            raise ValueError(
                f"dataset {p}: no {_SCHEMA_KEY!r} entry (not written by griprace.dataset.save)"
            )
        try:
            schema = json.loads(str(z[_SCHEMA_KEY][()]))
        except (ValueError, TypeError) as e:
            raise ValueError(f"dataset {p}: {_SCHEMA_KEY!r} is not valid JSON ({e})") from e
        if not isinstance(schema, dict):
            raise ValueError(f"dataset {p}: {_SCHEMA_KEY!r} must be a JSON object")
        version = schema.get("schema_version")
        if version != SCHEMA_VERSION:
            raise ValueError(
                f"dataset {p}: schema_version {version!r}, this build reads {SCHEMA_VERSION}"
            )
        if schema.get("target") != TARGET:
            raise ValueError(f"dataset {p}: target {schema.get('target')!r}, expected {TARGET!r}")
        named = [c.get("name") for c in schema.get("columns", []) if isinstance(c, dict)]
        want = [c[0] for c in COLUMNS + EXTRA_COLUMNS]
        if named != want:
            raise ValueError(f"dataset {p}: the schema lists columns {named}, expected {want}")
        raw = {k: z[k] for k in z.files if k != _SCHEMA_KEY}
    data = _check_columns(raw, f"dataset {p}")
    meta = schema.get("meta") or {}
    return data, dict(meta)
