"""Figures in the style of the GripMap paper (Werner et al.), drawn with matplotlib.

Every function works on :class:`matplotlib.figure.Figure` objects with an Agg canvas attached
and never touches ``matplotlib.pyplot``: no global figure state, no GUI backend, no display
needed. Pass ``ax`` to draw into an existing :class:`~matplotlib.axes.Axes`; without it a new
figure of :data:`FIGSIZE` inches is created (reach it through ``ax.figure``).

Plots of a scenario result take the dict printed by ``griprace scenario run NAME --json``
(``{"scenario", "description", "track", "runs": [{"belief", "ego", "spun", "spin_time", …,
"cars": [{"name", "t", "s", "n", "speed", "utilisation_true", "utilisation_belief", …}]}]}``).

**Start-line wraps.** The arc length ``s`` of a car wraps at the lap length: crossing the start
line it jumps from ≈ L to ≈ 0. Lines over ``s`` are therefore broken there: :func:`break_wraps`
inserts a NaN sample wherever ``|Δs|`` exceeds half the largest ``s`` of the trace (a forward
crossing drops by ≈ L, a car rolling backwards over the line rises by ≈ L), and matplotlib
leaves a gap at NaN instead of drawing a line back across the whole plot.

Malformed input (a result without ``runs``, a run without its ego car, series of different
lengths, an unknown view …) raises :class:`ValueError` with a message naming the problem.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ._io import atomic_open

if TYPE_CHECKING:
    from os import PathLike

    from ._core import GripMap, Track

__all__ = [
    "DPI",
    "FIGSIZE",
    "break_wraps",
    "plot_gripmap",
    "plot_learning",
    "plot_speed",
    "plot_trajectories",
    "plot_utilisation",
    "scenario_figures",
]

_F64 = npt.NDArray[np.float64]
GripMapView = Literal["frenet", "cartesian"]

FIGSIZE: tuple[float, float] = (9.0, 4.5)
"""Size of the figures created here [in]."""
DPI: int = 110
"""Resolution of the figures created and written here [dots per inch]."""

_THETA_CMAP = "RdYlGn"
_OTHER_CAR_COLOUR = "0.6"
_MAX_EDGE_SAMPLES = 4000


# ---------------------------------------------------------------------------------------------
# helpers


def _new_figure() -> tuple[Figure, Axes]:
    """A fresh Agg-backed Figure of :data:`FIGSIZE` with one Axes (no pyplot involved)."""
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _new_axes() -> Axes:
    """A single Axes on a fresh Agg-backed Figure."""
    return _new_figure()[1]


def break_wraps(s: npt.ArrayLike, *ys: npt.ArrayLike) -> tuple[_F64, ...]:
    """Breaks a trace over the wrapping arc length ``s`` at start-line crossings.

    A NaN is inserted into ``s`` and into every ``ys`` series before each sample where ``s``
    jumps by more than half the largest ``s`` of the trace (``|s[i] − s[i−1]| > max(s)/2``:
    forward crossings, where s drops from ≈ L to ≈ 0, and backward ones). Plotting the result
    leaves gaps at the crossings instead of lines across the whole lap.

    Returns ``(s, *ys)`` as float64 arrays, all of the same new length. Raises ValueError if
    an input is not one-dimensional or the lengths differ.
    """
    s_arr = np.asarray(s, dtype=np.float64)
    y_arrs = [np.asarray(y, dtype=np.float64) for y in ys]
    if s_arr.ndim != 1:
        raise ValueError(f"break_wraps: s must be one-dimensional, got shape {s_arr.shape}")
    for k, y in enumerate(y_arrs):
        if y.shape != s_arr.shape:
            raise ValueError(
                f"break_wraps: series {k} has shape {y.shape}, expected {s_arr.shape} like s"
            )
    finite = s_arr[np.isfinite(s_arr)]
    if finite.size < 2:
        return (s_arr, *y_arrs)
    half = 0.5 * float(np.max(np.abs(finite)))
    with np.errstate(invalid="ignore"):
        jumps = np.flatnonzero(np.abs(np.diff(s_arr)) > half) + 1
    if jumps.size == 0:
        return (s_arr, *y_arrs)
    return (
        np.insert(s_arr, jumps, np.nan),
        *(np.insert(y, jumps, np.nan) for y in y_arrs),
    )


def _runs(result: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """The validated list of runs of a scenario result."""
    if not isinstance(result, Mapping):
        raise ValueError(f"result must be a dict (scenario JSON), got {type(result).__name__}")
    if "runs" not in result:
        raise ValueError("result has no 'runs' key: expected the output of `scenario run --json`")
    runs = result["runs"]
    if not isinstance(runs, Sequence) or isinstance(runs, (str, bytes)) or len(runs) == 0:
        raise ValueError("result['runs'] must be a non-empty list of runs")
    for k, run in enumerate(runs):
        if not isinstance(run, Mapping):
            raise ValueError(f"run {k} must be a dict, got {type(run).__name__}")
        for key in ("belief", "ego", "cars"):
            if key not in run:
                raise ValueError(f"run {k} has no {key!r} key")
        cars = run["cars"]
        if not isinstance(cars, Sequence) or isinstance(cars, (str, bytes)) or len(cars) == 0:
            raise ValueError(f"run {k} ({run['belief']!r}): 'cars' must be a non-empty list")
        for j, car in enumerate(cars):
            if not isinstance(car, Mapping) or "name" not in car:
                raise ValueError(f"run {k} ({run['belief']!r}): car {j} is not a dict with 'name'")
    return list(runs)


def _car(run: Mapping[str, Any], k: int, name: str | None = None) -> Mapping[str, Any]:
    """The car ``name`` (default: the run's ego) of run ``k``."""
    wanted = str(run["ego"]) if name is None else name
    for car in run["cars"]:
        if car["name"] == wanted:
            return car  # type: ignore[no-any-return]
    names = [str(c["name"]) for c in run["cars"]]
    role = "ego car" if name is None else "car"
    raise ValueError(f"run {k} ({run['belief']!r}) has no {role} named {wanted!r}; cars: {names}")


def _series(car: Mapping[str, Any], k: int, *keys: str) -> list[_F64]:
    """The 1-D float series ``keys`` of a car, checked to have the length of its ``s``."""
    out: list[_F64] = []
    length: int | None = None
    for key in ("s", *keys):
        if key not in car:
            raise ValueError(f"run {k}: car {car['name']!r} has no {key!r} series")
        try:
            arr = np.asarray(car[key], dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"run {k}: car {car['name']!r} series {key!r} is not numeric") from exc
        if arr.ndim != 1:
            raise ValueError(f"run {k}: car {car['name']!r} series {key!r} must be a flat list")
        if length is None:
            length = arr.size
        elif arr.size != length:
            raise ValueError(
                f"run {k}: car {car['name']!r} series {key!r} has {arr.size} samples, "
                f"'s' has {length}"
            )
        out.append(arr)
    return out[1:] if keys else out


def _title(ax: Axes, result: Mapping[str, Any], what: str) -> None:
    scenario = result.get("scenario")
    ax.set_title(f"{scenario}: {what}" if scenario else what)


def _theta_grid(gripmap: GripMap) -> _F64:
    """θ of channel 0 as an ``(s_dim, 2·n_dim)`` array."""
    theta = np.asarray(gripmap.theta, dtype=np.float64)
    if theta.ndim == 3:
        theta = theta[0]
    expected = (int(gripmap.s_dim), 2 * int(gripmap.n_dim))
    if theta.shape != expected:
        raise ValueError(f"GripMap theta has shape {theta.shape}, expected {expected}")
    return theta


def _edge_s(track: Track, s_dim: int) -> _F64:
    """Arc lengths ``0 … L`` (closed) for drawing the track edges."""
    length = float(track.length)
    n = int(min(_MAX_EDGE_SAMPLES, max(2 * s_dim, math.ceil(length / 2.0), 200)))
    return np.linspace(0.0, length, n + 1)


# ---------------------------------------------------------------------------------------------
# GripMap


def plot_gripmap(
    gripmap: GripMap,
    track: Track,
    view: GripMapView = "frenet",
    ax: Axes | None = None,
    *,
    cmap: str = _THETA_CMAP,
    theta_range: tuple[float, float] | None = None,
) -> Axes:
    """Draws the grip map θ (channel 0) of ``gripmap`` over ``track``.

    ``view="frenet"``: the grid as an image with s [m] on x and n [m] on y, one pixel per
    cell centred at ``s_i = (i+½)·ds``, ``n_j = −w_max + (j+½)·dn``, with the track edges
    ``w_left(s)`` and ``w_right(s)`` as black lines.

    ``view="cartesian"``: the track surface in world x, y (equal aspect) as a mesh of quads
    spanning ``w_right(s) … w_left(s)`` (at least one quad per grid cell along s and
    ``2·n_dim`` across), each coloured by ``gripmap.lookup`` at its centre, with the edges.

    Both views add a colorbar labelled θ; ``theta_range`` fixes the colour scale (default: the
    map's range) and ``cmap`` the colour map. Returns the Axes drawn into (a new one on a
    :data:`FIGSIZE` figure when ``ax`` is None). Raises ValueError for an unknown ``view`` or a
    map built for a track of another length.
    """
    if view not in ("frenet", "cartesian"):
        raise ValueError(f"unknown view {view!r}: expected 'frenet' or 'cartesian'")
    length = float(track.length)
    if not math.isclose(float(gripmap.s_max), length, rel_tol=1e-6, abs_tol=1e-6):
        raise ValueError(
            f"GripMap covers s_max = {gripmap.s_max:.3f} m but the track is {length:.3f} m long"
        )
    theta = _theta_grid(gripmap)
    if theta_range is None:
        vmin, vmax = float(theta.min()), float(theta.max())
    else:
        vmin, vmax = float(theta_range[0]), float(theta_range[1])
        if not vmin < vmax:
            raise ValueError(f"theta_range must be (low, high) with low < high, got {theta_range}")
    if ax is None:
        ax = _new_axes()
    w_max = float(gripmap.w_max)
    s_edge = _edge_s(track, int(gripmap.s_dim))

    if view == "frenet":
        mappable: Any = ax.imshow(
            theta.T,
            origin="lower",
            extent=(0.0, float(gripmap.s_max), -w_max, w_max),
            aspect="auto",
            interpolation="nearest",
            cmap=cmap,
            vmin=vmin,
            vmax=vmax,
        )
        sample = track.sample(s_edge)
        w_left = np.asarray(sample["w_left"], dtype=np.float64)
        w_right = np.asarray(sample["w_right"], dtype=np.float64)
        ax.plot(s_edge, w_left, color="k", lw=1.0, label="left edge")
        ax.plot(s_edge, w_right, color="k", lw=1.0, ls="--", label="right edge")
        ax.set_xlim(0.0, length)
        ax.set_ylim(min(-w_max, float(w_right.min())), max(w_max, float(w_left.max())))
        ax.set_xlabel("s [m]")
        ax.set_ylabel("n [m] (left +)")
        ax.legend(loc="upper right", fontsize="small")
    else:
        n_s = int(min(_MAX_EDGE_SAMPLES, max(int(gripmap.s_dim), math.ceil(length / 2.0))))
        n_n = max(2 * int(gripmap.n_dim), 8)
        s_c = np.linspace(0.0, length, n_s + 1)  # quad corners along s, closed loop
        sample = track.sample(s_c)
        w_l = np.asarray(sample["w_left"], dtype=np.float64)
        w_r = np.asarray(sample["w_right"], dtype=np.float64)
        frac = np.linspace(0.0, 1.0, n_n + 1)
        n_c = w_r[:, None] + frac[None, :] * (w_l - w_r)[:, None]
        x, y, _ = track.to_world(np.broadcast_to(s_c[:, None], n_c.shape), n_c)
        s_mid = 0.5 * (s_c[1:] + s_c[:-1])
        n_mid = 0.25 * (n_c[1:, 1:] + n_c[1:, :-1] + n_c[:-1, 1:] + n_c[:-1, :-1])
        colour = np.asarray(
            gripmap.lookup(np.broadcast_to(s_mid[:, None], n_mid.shape), n_mid),
            dtype=np.float64,
        )
        mappable = ax.pcolormesh(
            np.asarray(x), np.asarray(y), colour, shading="flat", cmap=cmap, vmin=vmin, vmax=vmax
        )
        left, right = track.edges(s_edge)
        ax.plot(left[:, 0], left[:, 1], color="k", lw=0.8, label="left edge")
        ax.plot(right[:, 0], right[:, 1], color="k", lw=0.8, ls="--", label="right edge")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    ax.figure.colorbar(mappable, ax=ax, label="θ")
    if not ax.get_title():
        ax.set_title(f"GripMap θ on {track.name} ({view})")
    return ax


# ---------------------------------------------------------------------------------------------
# scenario results


def _finish(ax: Axes, result: Mapping[str, Any], ylabel: str, what: str) -> None:
    """The common labels of a plot over s: axes, grid, legend and the scenario title."""
    ax.set_xlabel("s [m]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    _title(ax, result, what)


def plot_speed(result: Mapping[str, Any], ax: Axes | None = None, car: str | None = None) -> Axes:
    """Speed [m/s] over s of one car in every run of a scenario result.

    ``car`` names the car (default: each run's ego, ``run["ego"]``); one line per run,
    labelled by ``run["belief"]``, broken at start-line wraps (see :func:`break_wraps`).
    Returns the Axes; ValueError for a malformed result or a run without that car.
    """
    runs = _runs(result)
    if ax is None:
        ax = _new_axes()
    for k, run in enumerate(runs):
        rec = _car(run, k, car)
        s, v = _series(rec, k, "s", "speed")
        s, v = break_wraps(s, v)
        ax.plot(s, v, color=f"C{k % 10}", lw=1.2, label=str(run["belief"]))
    _finish(ax, result, "speed [m/s]", f"speed of {'ego' if car is None else car}")
    return ax


def plot_utilisation(result: Mapping[str, Any], ax: Axes | None = None) -> Axes:
    """Tyre utilisation over s of the ego car in every run of a scenario result.

    Per run (one colour each) the true utilisation (solid, labelled ``"<belief> true"``) and
    the utilisation the car believes under its GripMap (dashed, ``"<belief> believed"``) and,
    when the logs have it (``planned_true_utilisation``), the peak its current plan demands of
    the true grip (dash-dotted, ``"<belief> planned (true)"``, the paper's measure);
    a dotted horizontal line (not in the legend) marks the grip limit 1.0. Lines are broken
    at start-line wraps (see :func:`break_wraps`). Returns the Axes; ValueError for a
    malformed result or a run without its ego car.
    """
    runs = _runs(result)
    if ax is None:
        ax = _new_axes()
    for k, run in enumerate(runs):
        rec = _car(run, k)
        s, u_true, u_belief = _series(rec, k, "s", "utilisation_true", "utilisation_belief")
        s, u_true, u_belief = break_wraps(s, u_true, u_belief)
        colour = f"C{k % 10}"
        belief = str(run["belief"])
        ax.plot(s, u_true, color=colour, lw=1.2, ls="-", label=f"{belief} true")
        ax.plot(s, u_belief, color=colour, lw=1.2, ls="--", label=f"{belief} believed")
        if "planned_true_utilisation" in rec:  # what its plans demanded of the true grip
            s_p, u_plan = _series(rec, k, "s", "planned_true_utilisation")
            s_p, u_plan = break_wraps(s_p, u_plan)
            ax.plot(s_p, u_plan, color=colour, lw=0.9, ls="-.", label=f"{belief} planned (true)")
    ax.axhline(1.0, color="k", lw=0.9, ls=":", label="_grip limit")
    _finish(
        ax,
        result,
        "tyre utilisation [-]",
        "tyre utilisation of ego (true — / believed -- / plan on the truth -.)",
    )
    return ax


def _spin_index(run: Mapping[str, Any], k: int, car: Mapping[str, Any], n: int) -> int:
    """Sample of the ego's spin: the first with ``t ≥ spin_time`` (the last without a time)."""
    spin_time = run.get("spin_time")
    if spin_time is None or "t" not in car:
        return n - 1
    (t,) = _series(car, k, "t")
    idx = int(np.searchsorted(t, float(spin_time), side="left"))
    return min(max(idx, 0), n - 1)


def plot_trajectories(result: Mapping[str, Any], ax: Axes | None = None) -> Axes:
    """Lateral offset n [m] over s of every car in every run (Frenet view).

    The ego of each run is drawn in that run's colour and labelled by ``run["belief"]``;
    every other car is a thin grey line (one legend entry ``"other cars"``). When
    ``run["spun"]`` is true the ego's position at ``run["spin_time"]`` (its last sample when
    the time is missing) is marked with an X in the run's colour, labelled
    ``"<belief> spin"``. Lines are broken at start-line wraps (see :func:`break_wraps`).
    Returns the Axes; ValueError for a malformed result or a run without its ego car.
    """
    runs = _runs(result)
    if ax is None:
        ax = _new_axes()
    other_labelled = False
    for k, run in enumerate(runs):
        ego = _car(run, k)
        colour = f"C{k % 10}"
        for rec in run["cars"]:
            if rec is ego:
                continue
            s, n = break_wraps(*_series(rec, k, "s", "n"))
            label = "_other" if other_labelled else "other cars"
            other_labelled = True
            ax.plot(s, n, color=_OTHER_CAR_COLOUR, lw=0.8, label=label, zorder=1)
        s_raw, n_raw = _series(ego, k, "s", "n")
        s, n = break_wraps(s_raw, n_raw)
        belief = str(run["belief"])
        ax.plot(s, n, color=colour, lw=1.4, label=belief, zorder=2)
        if run.get("spun") and s_raw.size > 0:
            i = _spin_index(run, k, ego, s_raw.size)
            ax.scatter(
                [s_raw[i]],
                [n_raw[i]],
                marker="X",
                s=90,
                color=colour,
                edgecolors="k",
                linewidths=0.8,
                label=f"{belief} spin",
                zorder=3,
            )
    _finish(ax, result, "n [m] (left +)", "trajectories (Frenet)")
    return ax


# ---------------------------------------------------------------------------------------------
# all figures of a scenario


def _file_stem(name: str) -> str:
    """A scenario name made safe as a file-name stem."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._")
    return stem or "scenario"


def scenario_figures(
    result: Mapping[str, Any],
    out_dir: str | PathLike[str],
    track: Track | None = None,
    truth: GripMap | None = None,
) -> list[Path]:
    """Writes the figures of a scenario result as PNG files into ``out_dir`` (created).

    A result of a variant uses ``<scenario>.<variant>`` in place of ``<scenario>``.
    Always ``<scenario>_speed.png``, ``<scenario>_utilisation.png`` and
    ``<scenario>_trajectories.png``; with both ``track`` and ``truth`` (the ground-truth
    GripMap) also ``<scenario>_gripmap_frenet.png`` and ``<scenario>_gripmap_cartesian.png``.
    Figures are :data:`FIGSIZE` inches at :data:`DPI` dpi and their titles name the scenario
    (characters other than letters, digits, ``._-`` become ``_`` in the file names).
    Returns the written paths in that order. Raises ValueError for a malformed result (no
    ``scenario`` name, no runs …) or when only one of ``track`` and ``truth`` is given.
    """
    _runs(result)
    scenario = result.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise ValueError("result has no 'scenario' name (a non-empty string)")
    if (track is None) != (truth is None):
        raise ValueError("scenario_figures: pass both track and truth for the GripMap figures")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    variant = result.get("variant")
    stem = _file_stem(scenario if not variant else f"{scenario}.{variant}")

    figures: list[tuple[str, Figure]] = []
    for suffix, plot in (
        ("speed", plot_speed),
        ("utilisation", plot_utilisation),
        ("trajectories", plot_trajectories),
    ):
        fig, ax = _new_figure()
        plot(result, ax)
        figures.append((suffix, fig))
    if track is not None and truth is not None:
        views: tuple[GripMapView, ...] = ("frenet", "cartesian")
        for view in views:
            fig, ax = _new_figure()
            ax.set_title(f"{scenario}: ground-truth GripMap θ on {track.name} ({view})")
            plot_gripmap(truth, track, view, ax=ax)
            figures.append((f"gripmap_{view}", fig))

    paths: list[Path] = []
    for suffix, fig in figures:
        fig.tight_layout()
        path = out / f"{stem}_{suffix}.png"
        with atomic_open(path) as f:
            fig.savefig(f, dpi=DPI, format="png")
        paths.append(path)
    return paths


# ---------------------------------------------------------------------------------------------
# online learning


def plot_learning(evaluation: Mapping[str, Any], run: str | None = None) -> Figure:
    """The convergence of online grip learning (the output of
    :func:`griprace.learning.evaluate`) as one figure: on top the RMSE of the map each lap
    attempt was driven on against the ground truth, over the cells visited so far (solid) and
    over all cells (dashed), per run, spins marked ×; below, over s × n, the ground truth, the
    first published map and the last one of ``run`` (default: the first run of
    ``learning.learn``, else the first run), on one colour scale.

    Returns the figure (:data:`DPI`, Agg canvas). Raises ValueError for a malformed evaluation
    or an unknown ``run``.
    """
    if (
        not isinstance(evaluation, Mapping)
        or "runs" not in evaluation
        or "sessions" not in evaluation
    ):
        raise ValueError(
            "plot_learning: expected the output of griprace.learning.evaluate "
            "(with 'runs' and 'sessions')"
        )
    runs = list(evaluation["runs"])
    sessions = evaluation["sessions"]
    if not runs:
        raise ValueError("plot_learning: the evaluation has no runs")
    names = [r["run"] for r in runs]
    if run is None:
        learn = [n for n in (evaluation.get("learning") or {}).get("learn", []) if n in names]
        run = learn[0] if learn else names[0]
    if run not in sessions:
        raise ValueError(f"plot_learning: no session of run {run!r} (runs: {names})")
    fig = Figure(figsize=(FIGSIZE[0] * 1.4, FIGSIZE[1] * 1.8), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 3, height_ratios=(1.0, 1.0))
    ax = fig.add_subplot(grid[0, :])
    for k, r in enumerate(runs):
        laps = r["laps"]
        if not laps:
            continue
        x = np.array([lap["lap"] for lap in laps], dtype=np.float64)
        vis = np.array(
            [np.nan if lap["rmse_visited"] is None else lap["rmse_visited"] for lap in laps],
            dtype=np.float64,
        )
        alls = np.array([lap["rmse_all"] for lap in laps], dtype=np.float64)
        colour = f"C{k}"
        ax.plot(
            x, vis, "-o", color=colour, ms=3, label=f"{r['run']} ({r['learner']}): visited cells"
        )
        ax.plot(x, alls, "--", color=colour, lw=1.0, label=f"{r['run']}: all cells")
        spun = np.array([bool(lap["spun"]) for lap in laps])
        if spun.any():
            ax.plot(x[spun], vis[spun], "x", color="k", ms=7)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("lap attempt")
    ax.set_ylabel("RMSE of θ vs ground truth")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="x-small", ncol=2)
    scen = evaluation.get("scenario") or "learning"
    ax.set_title(f"{scen}: map error per lap attempt (× spin)")
    s = sessions[run]
    maps = np.asarray(s["maps"], dtype=np.float64)
    truth = np.asarray(s["truth"], dtype=np.float64)
    if maps.ndim != 3 or maps.shape[1:] != truth.shape:
        raise ValueError(
            f"plot_learning: maps of shape {maps.shape} do not match the truth {truth.shape}"
        )
    g = s["grid"]
    extent = (0.0, float(g["s_max"]), -float(g["w_max"]), float(g["w_max"]))
    vmin = float(min(truth.min(), maps[0].min(), maps[-1].min()))
    vmax = float(max(truth.max(), maps[0].max(), maps[-1].max()))
    if not vmin < vmax:
        vmin, vmax = vmin - 0.05, vmax + 0.05
    laps_of = np.asarray(s["map_laps"])
    panels = (
        ("ground truth", truth),
        ("first map (before driving)", maps[0]),
        (f"last map (after attempt {int(laps_of[-1])})", maps[-1]),
    )
    image: Any = None
    for col, (title, th) in enumerate(panels):
        a = fig.add_subplot(grid[1, col])
        image = a.imshow(
            th.T,
            origin="lower",
            extent=extent,
            aspect="auto",
            interpolation="nearest",
            cmap=_THETA_CMAP,
            vmin=vmin,
            vmax=vmax,
        )
        a.set_title(f"{run}: {title}", fontsize="small")
        a.set_xlabel("s [m]")
        if col == 0:
            a.set_ylabel("n [m] (left +)")
    fig.colorbar(image, ax=fig.axes[1:], label="θ", shrink=0.9)
    return fig


# ---------------------------------------------------------------------------------------------
# benchmark suites


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    with atomic_open(path) as f:
        fig.savefig(f, dpi=DPI, format="png")
    return path


def plot_benchmark_scores(results: Sequence[Mapping[str, Any]], ax: Axes | None = None) -> Axes:
    """The mean score with its interval per situation and overall, one bar group per driver
    (``results``: what :func:`griprace.benchmark.run` returned, one per driver)."""
    ax = ax if ax is not None else _new_axes()
    sits = list(results[0]["aggregate"]["situations"])
    names = [s["situation"] for s in sits] + ["headline"]
    x = np.arange(len(names), dtype=float)
    width = 0.8 / max(len(results), 1)
    for k, r in enumerate(results):
        agg = r["aggregate"]
        per = {s["situation"]: s["score"] for s in agg["situations"]}
        iv = [per.get(n, {"mean": np.nan, "lo": np.nan, "hi": np.nan}) for n in names[:-1]]
        iv.append(agg["score"])
        mean = np.array([v["mean"] for v in iv], dtype=float)
        err = np.array([[v["mean"] - v["lo"] for v in iv], [v["hi"] - v["mean"] for v in iv]])
        ax.bar(
            x + (k - (len(results) - 1) / 2) * width,
            mean,
            width,
            yerr=err,
            capsize=2,
            label=str(r["driver"]),
        )
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel("score (mean, 95 % CI)")
    ax.set_title(f"{results[0]['suite']}: score per situation")
    ax.legend(fontsize=7)
    return ax


def plot_benchmark_outcomes(results: Mapping[str, Any], ax: Axes | None = None) -> Axes:
    """Per situation, the shares of its episodes that passed, stayed behind cleanly, spun,
    touched a car, or failed."""
    ax = ax if ax is not None else _new_axes()
    sits = list(dict.fromkeys(e["situation"] for e in results["episodes"]))
    kinds = ("passed", "stayed behind", "spun", "contact", "failed")
    colours = ("tab:green", "tab:blue", "tab:red", "tab:orange", "0.5")
    shares = np.zeros((len(kinds), len(sits)))
    for j, s in enumerate(sits):
        eps = [e for e in results["episodes"] if e["situation"] == s]
        for e in eps:
            if not e["ok"]:
                k = 4
            elif e["spun"]:
                k = 2
            elif e["contacts"] > 0:
                k = 3
            elif e["pass_completed"]:
                k = 0
            else:
                k = 1
            shares[k, j] += 1 / len(eps)
    bottom = np.zeros(len(sits))
    for k, (kind, c) in enumerate(zip(kinds, colours, strict=True)):
        ax.bar(np.arange(len(sits)), shares[k], bottom=bottom, color=c, label=kind)
        bottom += shares[k]
    ax.set_xticks(np.arange(len(sits)), sits, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("share of episodes")
    ax.set_title(f"{results['suite']} · {results['driver']}: outcomes")
    ax.legend(fontsize=7)
    return ax


def plot_benchmark_trace(
    situation: str, traces: Sequence[Mapping[str, Any]], ax: Axes | None = None
) -> Axes:
    """The cars' lateral offset over arc length in one episode (the ego first, bold)."""
    ax = ax if ax is not None else _new_axes()
    for k, tr in enumerate(traces):
        s, n = break_wraps(tr["s"], tr["n"])
        ax.plot(
            s,
            n,
            lw=2.0 if k == 0 else 1.2,
            color=None if k == 0 else _OTHER_CAR_COLOUR,
            ls="-" if k == 0 else ("--", ":", "-.")[(k - 1) % 3],
            label=tr["name"],
        )
    ax.set_xlabel("s [m]")
    ax.set_ylabel("n [m] (left +)")
    ax.set_title(f"{situation}: trajectories (episode 0)")
    ax.legend(fontsize=7)
    return ax


def benchmark_figures(
    results: Sequence[Mapping[str, Any]],
    out_dir: str | PathLike[str],
    traces: Mapping[str, Sequence[Mapping[str, Any]]],
    prefix: str = "",
) -> list[Path]:
    """Writes ``PREFIXscore.png`` (every driver of ``results``), for a single driver
    ``PREFIXoutcomes.png``, and ``PREFIXtrajectory-SITUATION.png`` for each situation in
    ``traces``, into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = _new_figure()
    plot_benchmark_scores(results, ax)
    paths = [_save(fig, out / f"{prefix}score.png")]
    if len(results) == 1:
        fig, ax = _new_figure()
        plot_benchmark_outcomes(results[0], ax)
        paths.append(_save(fig, out / f"{prefix}outcomes.png"))
    for sit, tr in traces.items():
        fig, ax = _new_figure()
        plot_benchmark_trace(sit, tr, ax)
        paths.append(_save(fig, out / f"{prefix}trajectory-{_file_stem(sit)}.png"))
    return paths
