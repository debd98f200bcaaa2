"""Learning the GripMap online from Python: a small numpy grip model, an estimator that plugs
it into a learning session, and lap tables of sessions.

* :class:`GripModel`: ridge regression of the ground-truth θ under the car on engineered
  features of one step (tyre utilisation, lateral acceleration, slip angles, the lateral
  acceleration per slip angle — the tyre's apparent cornering stiffness, which drops as the
  car nears the grip limit of the road — speed, the slide flag and products). It is fitted
  on, and meant for, *informative* steps only: cornering (``|ã_y|/g̃ ≥ lat_min``) at speed;
  on a straight the car's motion says little about the road's grip.
  ``theta_belief`` (the map the car planned on: the truth itself in a true-map run) and the
  pose (``s``, ``n``, cells: they would memorise one road) are deliberately not features.
* :class:`ModelEstimator`: the estimator protocol of :meth:`griprace.ScenarioCore.learn`
  (``reset(prior, grid)``, ``update(batch) -> θ``): per cell of the learner's grid a running
  mean of the model's predictions over the informative steps in that cell; cells without any
  keep the prior.
* :func:`evaluate`: the learning sessions of a scenario's runs (optionally with an estimator
  in place of the built-in one) as lap tables (lap time, spin, slides, RMSE of the map driven
  on over the visited / all cells).

Example (see also ``scripts/train_grip_model.py``)::

    from griprace import dataset, learning
    train = dataset.collect("grip-learning", seeds=(0, 1))
    model = learning.GripModel().fit(train)
    ev = learning.evaluate("grip-learning", estimator=learning.ModelEstimator(model))
    for r in ev["runs"]:
        print(r["run"], r["summary"])
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._io import atomic_open
from .dataset import TARGET, reseeded, scenario_core

__all__ = [
    "FEATURES",
    "GripModel",
    "ModelEstimator",
    "evaluate",
    "lap_table",
    "summary",
    "to_json",
]

_F64 = npt.NDArray[np.float64]
_Bool = npt.NDArray[np.bool_]

#: The engineered features of :class:`GripModel`, in order.
FEATURES: tuple[str, ...] = (
    "util_base",
    "lat",  # |ã_y| / g̃
    "lon",  # |ã_x| / g̃
    "abs_alpha_f",
    "abs_alpha_r",
    "abs_beta",
    "speed_50",  # speed / 50 m/s
    "stiff_f",  # lat / |α_f| / 100 (clipped)
    "stiff_r",  # lat / |α_r| / 100 (clipped)
    "slip_f_per_lat",  # |α_f| / lat
    "slip_r_per_lat",
    "lat^2",
    "util_base^2",
    "lat*abs_alpha_f",
    "lat*abs_alpha_r",
    "sliding",
    "sliding*util_base",
    "speed_50*lat",
    "slip_f_per_lat^2",
    "slip_r_per_lat^2",
    "stiff_f^2",
    "stiff_r^2",
    "util_base*speed_50",
    "abs_yaw_rate",
)

#: The batch columns the features are computed from.
INPUTS: tuple[str, ...] = (
    "util_base",
    "ay_tilde",
    "ax_tilde",
    "g_tilde",
    "alpha_f",
    "alpha_r",
    "beta",
    "speed",
    "sliding",
    "yaw_rate",
)


def _col(batch: Mapping[str, Any], name: str) -> _F64:
    if name not in batch:
        raise ValueError(f"batch has no column {name!r} (the model needs {list(INPUTS)})")
    return np.asarray(batch[name], dtype=np.float64)


def features(batch: Mapping[str, Any]) -> _F64:
    """The :data:`FEATURES` of every row of ``batch`` (a dict of columns): an array
    (rows, len(FEATURES)). Raises ValueError for a missing input column."""
    g = np.maximum(_col(batch, "g_tilde"), 1.0)
    lat = np.abs(_col(batch, "ay_tilde")) / g
    lon = np.abs(_col(batch, "ax_tilde")) / g
    af = np.abs(_col(batch, "alpha_f"))
    ar = np.abs(_col(batch, "alpha_r"))
    be = np.abs(_col(batch, "beta"))
    v = _col(batch, "speed") / 50.0
    u = _col(batch, "util_base")
    sl = (_col(batch, "sliding") != 0).astype(np.float64)
    yaw = np.abs(_col(batch, "yaw_rate"))
    kf = np.minimum(lat / np.maximum(af, 2e-3), 200.0) / 100.0
    kr = np.minimum(lat / np.maximum(ar, 2e-3), 200.0) / 100.0
    sf = af / np.maximum(lat, 0.05)
    sr = ar / np.maximum(lat, 0.05)
    x = np.column_stack(
        [
            u,
            lat,
            lon,
            af,
            ar,
            be,
            v,
            kf,
            kr,
            sf,
            sr,
            lat**2,
            u**2,
            lat * af,
            lat * ar,
            sl,
            sl * u,
            v * lat,
            sf**2,
            sr**2,
            kf**2,
            kr**2,
            u * v,
            yaw,
        ]
    )
    return np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0)


class GripModel:
    """Ridge regression of θ on :data:`FEATURES` over the informative steps (cornering with
    ``|ã_y|/g̃ ≥ lat_min`` at ``speed ≥ speed_min``); ``ridge`` is the L2 weight on the
    standardised features (not on the intercept)."""

    def __init__(self, ridge: float = 10.0, lat_min: float = 0.6, speed_min: float = 20.0) -> None:
        if not (np.isfinite(ridge) and ridge >= 0):
            raise ValueError(f"ridge must be finite and >= 0, got {ridge}")
        self.ridge, self.lat_min, self.speed_min = float(ridge), float(lat_min), float(speed_min)
        self.mean: _F64 | None = None
        self.scale: _F64 | None = None
        self.weights: _F64 | None = None
        self.intercept = 0.0
        self.train_rows = 0

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` (or :meth:`load`) has set the weights."""
        return self.weights is not None

    def informative(self, batch: Mapping[str, Any]) -> _Bool:
        """The rows the model is meant for (a bool array)."""
        g = np.maximum(_col(batch, "g_tilde"), 1.0)
        lat = np.abs(_col(batch, "ay_tilde")) / g
        return (lat >= self.lat_min) & (_col(batch, "speed") >= self.speed_min)

    def fit(self, data: Mapping[str, Any]) -> GripModel:
        """Fits on the informative rows of ``data`` (a dataset: the batch columns and the target
        ``theta_true``). Raises ValueError without a target or with fewer informative rows
        than twice the features."""
        if TARGET not in data:
            raise ValueError(f"fit: the data has no target column {TARGET!r}")
        y = np.asarray(data[TARGET], dtype=np.float64)
        m = self.informative(data) & np.isfinite(y)
        if m.sum() < 2 * len(FEATURES):
            raise ValueError(
                f"fit: {int(m.sum())} informative rows, need at least {2 * len(FEATURES)}"
            )
        x = features(data)[m]
        y = y[m]
        self.mean = x.mean(axis=0)
        self.scale = x.std(axis=0)
        self.scale[self.scale < 1e-12] = 1.0
        z = (x - self.mean) / self.scale
        ym = float(y.mean())
        a = z.T @ z + self.ridge * np.eye(z.shape[1])
        self.weights = np.linalg.solve(a, z.T @ (y - ym))
        self.intercept = ym
        self.train_rows = int(m.sum())
        return self

    def predict(self, batch: Mapping[str, Any]) -> _F64:
        """θ predicted for every row of ``batch``: the regression on the :meth:`informative`
        rows, the training mean (the model has no information) on the others. Raises
        ValueError before :meth:`fit`."""
        if self.weights is None or self.mean is None or self.scale is None:
            raise ValueError("GripModel.predict: the model is not fitted (fit or load it first)")
        z = (features(batch) - self.mean) / self.scale
        return np.where(self.informative(batch), self.intercept + z @ self.weights, self.intercept)

    def score(self, data: Mapping[str, Any], baseline: float | None = None) -> dict[str, float]:
        """Per-row RMSE against ``theta_true`` on the informative rows of ``data``: the model's
        and the trivial baseline's (predicting ``baseline``, default the training mean), with
        the row counts."""
        y = np.asarray(data[TARGET], dtype=np.float64)
        m = self.informative(data)
        p = self.predict(data)
        b = self.intercept if baseline is None else float(baseline)
        n = int(m.sum())
        return {
            "rows": int(len(y)),
            "informative_rows": n,
            "rmse": float(np.sqrt(np.mean((p[m] - y[m]) ** 2))) if n else float("nan"),
            "rmse_baseline": float(np.sqrt(np.mean((b - y[m]) ** 2))) if n else float("nan"),
        }

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the fitted model to ``path`` (``.npz``)."""
        if self.weights is None or self.mean is None or self.scale is None:
            raise ValueError("GripModel.save: the model is not fitted")
        p = Path(path)
        cfg = {
            "features": list(FEATURES),
            "ridge": self.ridge,
            "lat_min": self.lat_min,
            "speed_min": self.speed_min,
            "intercept": self.intercept,
            "train_rows": self.train_rows,
            "kind": "griprace.GripModel",
            "version": 1,
        }
        with atomic_open(p) as f:
            np.savez(
                f,
                weights=self.weights,
                mean=self.mean,
                scale=self.scale,
                config=np.asarray(json.dumps(cfg)),
            )
        return p

    @staticmethod
    def load(path: str | os.PathLike[str]) -> GripModel:
        """Reads a model written by :meth:`save`. Raises FileNotFoundError for a missing file,
        ValueError for a file that is not such a model (or one of other features)."""
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"grip model {p}: no such file")
        try:
            with np.load(p, allow_pickle=False) as z:
                cfg = json.loads(str(z["config"][()]))
                w, mu, sd = (
                    np.asarray(z[k], dtype=np.float64) for k in ("weights", "mean", "scale")
                )
        except (KeyError, ValueError, OSError) as e:
            raise ValueError(f"grip model {p}: not a GripModel file ({e})") from e
        if cfg.get("kind") != "griprace.GripModel" or cfg.get("features") != list(FEATURES):
            raise ValueError(f"grip model {p}: another model kind or feature set than this build's")
        if not (w.shape == mu.shape == sd.shape == (len(FEATURES),)):
            raise ValueError(
                f"grip model {p}: arrays of shape {w.shape}, expected ({len(FEATURES)},)"
            )
        m = GripModel(cfg["ridge"], cfg["lat_min"], cfg["speed_min"])
        m.weights, m.mean, m.scale = w, mu, sd
        m.intercept, m.train_rows = float(cfg["intercept"]), int(cfg["train_rows"])
        return m


class ModelEstimator:
    """A :class:`GripModel` as an online estimator (the protocol of
    :meth:`griprace.ScenarioCore.learn`): per cell the running mean of the model's predictions
    over the informative steps seen in it; the published θ of a cell with ``k`` such steps is
    ``prior + blend·(mean − prior) − margin``, cells without keep the prior minus
    ``prior_offset`` (the built-in estimator starts at ``prior − κσ₀``); clipped to
    ``theta_range``. ``min_rows``: steps a cell needs before it leaves the prior. A slide is an
    upper bound on the road's θ: a cell where the car slid is capped at ``slide_factor`` × the
    lowest base utilisation of its sliding steps (``slide_factor=None``: no cap)."""

    def __init__(
        self,
        model: GripModel,
        blend: float = 1.0,
        margin: float = 0.0,
        min_rows: int = 3,
        theta_range: tuple[float, float] = (0.3, 1.5),
        slide_factor: float | None = 0.95,
        prior_offset: float = 0.0,
    ) -> None:
        if not model.fitted:
            raise ValueError("ModelEstimator: the model is not fitted")
        if not 0.0 <= blend <= 1.0:
            raise ValueError(f"blend must lie in [0, 1], got {blend}")
        lo, hi = theta_range
        if not 0.0 < lo < hi <= 3.0:
            raise ValueError(f"theta_range must satisfy 0 < low < high <= 3, got {theta_range}")
        self.model, self.blend, self.margin = model, float(blend), float(margin)
        self.min_rows, self.theta_range = int(min_rows), (float(lo), float(hi))
        self.slide_factor = None if slide_factor is None else float(slide_factor)
        self.prior_offset = float(prior_offset)
        self.prior: _F64 | None = None
        self.cap: _F64 | None = None
        self.sums: _F64 | None = None
        self.counts: npt.NDArray[np.int64] | None = None
        self.rows_seen = 0

    def reset(self, prior: npt.ArrayLike, grid: Mapping[str, Any]) -> _F64:
        """A new session: the prior θ (s_dim, 2·n_dim) of the learner's grid; returns the
        first map (the prior minus ``prior_offset``)."""
        self.prior = np.array(prior, dtype=np.float64)
        self.sums = np.zeros_like(self.prior)
        self.counts = np.zeros(self.prior.shape, dtype=np.int64)
        self.cap = np.full(self.prior.shape, np.inf)
        self.rows_seen = 0
        return self.map()

    def update(self, batch: Mapping[str, npt.ArrayLike]) -> _F64:
        """Takes the steps since the last call and returns the map to plan on."""
        if self.prior is None or self.sums is None or self.counts is None:
            raise ValueError("ModelEstimator.update before reset (the session calls reset first)")
        n = len(np.asarray(batch["t"]))
        self.rows_seen += n
        if n:
            m = self.model.informative(batch)
            p = self.model.predict(batch)[m]
            i = np.asarray(batch["cell_i"])[m].astype(np.int64)
            j = np.asarray(batch["cell_j"])[m].astype(np.int64)
            np.add.at(self.sums, (i, j), p)
            np.add.at(self.counts, (i, j), 1)
            if self.slide_factor is not None and self.cap is not None:
                sl = np.asarray(batch["sliding"]) != 0
                if sl.any():
                    u = self.slide_factor * np.asarray(batch["util_base"], dtype=np.float64)[sl]
                    ci = np.asarray(batch["cell_i"])[sl].astype(np.int64)
                    cj = np.asarray(batch["cell_j"])[sl].astype(np.int64)
                    np.minimum.at(self.cap, (ci, cj), u)
        return self.map()

    def map(self) -> _F64:
        """The map published now."""
        assert self.prior is not None and self.sums is not None and self.counts is not None
        ok = self.counts >= max(self.min_rows, 1)
        mean = np.where(ok, self.sums / np.maximum(self.counts, 1), self.prior)
        theta = np.where(
            ok,
            self.prior + self.blend * (mean - self.prior) - self.margin,
            self.prior - self.prior_offset,
        )
        if self.cap is not None:
            theta = np.minimum(theta, self.cap)
        return np.clip(theta, *self.theta_range)


# ---------------------------------------------------------------------------------------------
# lap tables


def lap_table(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The lap attempts of a session result (``ScenarioCore.learn(...)["result"]``) as rows:
    lap, time_s, spun, slides, rmse_visited, rmse_all, peak_true_utilisation."""
    rows = []
    for lap in result["laps"]:
        e = lap["error"]
        rows.append(
            {
                "lap": lap["lap"],
                "time_s": lap["time_s"],
                "spun": lap["spun"],
                "slides": lap["slides"],
                "rmse_visited": e["rmse_visited"],
                "rmse_all": e["rmse_all"],
                "peak_true_utilisation": lap["peak_true_utilisation"],
            }
        )
    return rows


def summary(result: Mapping[str, Any]) -> dict[str, Any]:
    """The summary of a session result: completed laps, best and last lap, spins, the initial
    and final RMSE (visited cells and all)."""
    return {
        "learner": result["learner"],
        "completed_laps": result["completed_laps"],
        "attempts": len(result["laps"]),
        "best_lap_s": result["best_lap_s"],
        "last_lap_s": result["last_lap_s"],
        "spins": result["spins"],
        "initial_rmse_visited": result["initial_error"]["rmse_visited"],
        "final_rmse_visited": result["final_error"]["rmse_visited"],
        "final_rmse_all": result["final_error"]["rmse_all"],
        "visited_cells": result["final_error"]["visited_cells"],
    }


def evaluate(
    scenario: Any,
    variant: str | None = None,
    estimator: Any = None,
    runs: Sequence[str] | None = None,
    data_dir: str | os.PathLike[str] | None = None,
    seed: int = 0,
    progress: Callable[[str, int, int], None] | None = None,
    sim_progress: Callable[[str, float], object] | None = None,
    **learning: Any,
) -> dict[str, Any]:
    """Runs the learning session of each run (default: all) and tabulates it. ``estimator``
    (an object with ``update``, e.g. a :class:`ModelEstimator`) replaces the built-in
    estimator in the runs of ``learning.learn``; the other runs keep their fixed belief.
    ``seed`` is a dataset seed (:func:`griprace.dataset.reseeded`: 0 = the scenario as written),
    ``learning`` overrides ``[learning]`` options (e.g. ``laps=3``). ``progress(run, k, total)``
    before each run, ``sim_progress(run, t)`` with the simulated time.

    Returns ``{"scenario", "variant", "description", "learning", "runs": [{"run", "learner",
    "laps": lap_table, "summary", "result"}], "sessions": {run: the raw dict of
    ScenarioCore.learn (numpy arrays: maps, truth, visited…)}}``; :func:`to_json` drops the
    arrays."""
    base = scenario_core(scenario, variant, data_dir)
    if base.learning is None:
        raise ValueError(f"scenario {base.name!r} has no [learning] section")
    core, _ = reseeded(base, seed, **learning)
    cfg = core.learning or {}
    names = list(core.runs if runs is None else runs)
    for n in names:
        if n not in core.runs:
            raise ValueError(f"scenario {core.name!r} has no run {n!r} (runs: {core.runs})")
    out_runs, sessions = [], {}
    for k, n in enumerate(names):
        if progress is not None:
            progress(n, k, len(names))
        est = estimator if (estimator is not None and n in cfg.get("learn", [])) else None
        cb = None if sim_progress is None else (lambda t, n=n: sim_progress(n, t))
        s = core.learn(n, est, False, cb)
        sessions[n] = s
        r = s["result"]
        out_runs.append(
            {
                "run": n,
                "learner": r["learner"],
                "laps": lap_table(r),
                "summary": summary(r),
                "result": r,
            }
        )
    return {
        "scenario": core.name,
        "variant": core.variant,
        "description": core.description,
        "learning": cfg,
        "runs": out_runs,
        "sessions": sessions,
    }


def to_json(evaluation: Mapping[str, Any]) -> dict[str, Any]:
    """An :func:`evaluate` result without the numpy sessions (JSON-ready)."""
    return {k: v for k, v in evaluation.items() if k != "sessions"}
