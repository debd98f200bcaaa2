"""The ``griprace`` command line: ``demo``, ``scenario``, ``map``, ``tracks``, ``gg``,
``raceline``, ``bench``, ``learn``, ``dataset``.

Exit codes: 0 success, 1 a scenario check failed (``scenario run --check``), 2 bad input
(unknown names, malformed files, missing files).

Run as ``griprace ...`` (installed script), ``python -m griprace ...`` or
``python -m griprace.cli ...``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from . import (
    GripMap,
    Track,
    __version__,
    bench_planner,
    builtin_tracks,
    generate_gg,
    optimize_raceline,
)
from ._io import atomic_open, check_output_dir, check_output_file
from .exceptions import ConfigError

if TYPE_CHECKING:
    from ._core import Zone
    from .scenario import Scenario

#: Ground-truth map of the demo (the Las Vegas-style map): plateau around the reference line.
DEMO_PLATEAU = {"n_ref": 0.0, "half_width": 4.0, "falloff": 3.0, "peak": 1.0, "floor": 0.65}
#: Target longitudinal cell size of the demo when --s-dim is not given [m].
DEMO_DS = 2.0


def demo_zone(length: float) -> Zone:
    """The demo's one low-grip zone: a slippery patch over the whole width, 60–70 % of the lap."""
    return {
        "s_start": 0.60 * length,
        "s_end": 0.70 * length,
        "n_min": -100.0,
        "n_max": 100.0,
        "value": 0.5,
        "soft": 5.0,
    }


def build_demo_map(track: Track, s_dim: int, n_dim: int) -> GripMap:
    """The demo GripMap: plateau (peak 1.0, floor 0.65) plus one low-grip zone."""
    gm = GripMap.plateau(track, s_dim, n_dim, **DEMO_PLATEAU)
    return gm.with_zones([demo_zone(track.length)])


def _fmt_bytes(n: int) -> str:
    if n >= 1 << 20:
        return f"{n / (1 << 20):.2f} MiB"
    return f"{n / 1024:.1f} KiB"


def _summary(track: Track, gm: GripMap) -> list[str]:
    nodes = track.nodes()
    width = nodes["w_left"] - nodes["w_right"]
    bank = np.degrees(nodes["phi"])
    theta = gm.theta
    mem = gm.memory_report(track)
    return [
        f"track        {track.name}",
        f"length       {track.length:.3f} m ({track.n_nodes} nodes)",
        f"width        {width.min():.2f} .. {width.max():.2f} m",
        f"banking      {bank.min():.2f} .. {bank.max():.2f} deg",
        f"z            {nodes['z'].min():.2f} .. {nodes['z'].max():.2f} m",
        f"grid         {gm.s_dim} x {2 * gm.n_dim} cells (s_dim x 2*n_dim), w_max {gm.w_max:.2f} m",
        f"ds, dn       {gm.ds:.3f} m, {gm.dn:.3f} m",
        f"theta        {theta.min():.3f} .. {theta.max():.3f}",
        f"memory       Frenet {mem['frenet_cells']:,} cells = {_fmt_bytes(mem['frenet_bytes'])}"
        f" at {mem['cell_size_m']:.3f} m cells",
        f"  vs bbox    Cartesian {mem['cartesian_bbox_cells']:,} cells ="
        f" {_fmt_bytes(mem['cartesian_bbox_bytes'])} ({100 * mem['saving_vs_bbox']:.1f} % saved)",
        f"  vs track   Cartesian {mem['cartesian_track_cells']:,} cells ="
        f" {_fmt_bytes(mem['cartesian_track_bytes'])} ({100 * mem['saving_vs_track']:.1f} % saved)",
    ]


def cmd_map(args: argparse.Namespace) -> int:
    track = Track.builtin(args.track)
    s_dim = args.s_dim if args.s_dim is not None else max(1, math.ceil(track.length / DEMO_DS))
    gm = build_demo_map(track, s_dim, args.n_dim)
    for line in _summary(track, gm):
        print(line)
    out_dir = os.path.dirname(args.out)
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
    gm.render_png(track, args.out, width=args.width, height=args.height)
    print(f"wrote        {args.out} ({args.width} x {args.height} px)")
    return 0


def _fmt(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def _table(result: dict) -> list[str]:
    """The metrics of every run as aligned text rows: the scenario's ``metrics.report`` list, or
    the default keys some run has a value for."""
    from .scenario import METRIC_KEYS

    runs = result["runs"]
    report = result.get("report")
    keys = (
        list(report)
        if report
        else [k for k in METRIC_KEYS if any(r.get(k) is not None for r in runs)]
    )
    w = max([len(k) for k in keys] + [6])
    lines = [f"{'belief':<{w}} " + " ".join(f"{r['belief']:>12}" for r in runs)]
    for k in keys:
        lines.append(f"{k:<{w}} " + " ".join(f"{_fmt(r.get(k)):>12}" for r in runs))
    return lines


class _Stream(Protocol):
    """What :class:`_Progress` writes to (``sys.stderr``, :class:`_Quiet`)."""

    def write(self, text: str, /) -> object: ...
    def flush(self) -> object: ...


class _Quiet:
    """A stream that drops what it is given (no progress line while a solver log prints)."""

    def write(self, _text: str) -> None:
        pass

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


class _Progress:
    """Progress of long work on stderr. On a terminal a line redrawn five times a second: the
    task, a bar over simulated time when there is one, the elapsed wall time; otherwise one
    line per task (logs stay readable). Use as a context manager around the work; ``run``
    starts a task, ``sim`` reports simulated time (any thread)."""

    WIDTH = 30

    def __init__(
        self,
        scenario: str,
        duration: float | None = None,
        stream: _Stream | None = None,
        tick: float = 0.2,
    ) -> None:
        import threading
        import time

        self.scenario, self.duration = scenario, duration
        self.stream: _Stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.head = ""
        self.t: float | None = None
        self._clock = time.monotonic
        self._t0 = self._clock()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._tick = tick
        self._thread: threading.Thread | None = None

    def __enter__(self) -> _Progress:
        import threading

        if self.tty:
            self._thread = threading.Thread(target=self._ticker, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _ticker(self) -> None:
        while not self._stop.wait(self._tick):
            self.draw()

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()

    def line(self) -> str:
        """The current status line (without the carriage return)."""
        with self._lock:
            head, t = self.head, self.t
        text = head
        if t is not None and self.duration:
            f = min(max(t / self.duration, 0.0), 1.0)
            done = int(round(f * self.WIDTH))
            text += f" [{'#' * done}{'.' * (self.WIDTH - done)}] {t:6.1f}/{self.duration:.1f} s"
        return text + f"  ({self._clock() - self._t0:.1f} s)"

    def draw(self) -> None:
        """Redraws the status line (terminals only)."""
        if self.tty and self.head:
            self._write("\r\033[K" + self.line())

    def run(self, name: str, k: int = 0, total: int = 1) -> None:
        """A task (a scenario run) starts."""
        if self.tty and self.head:
            self.draw()
            self._write("\n")
        with self._lock:
            self.head = (
                f"[{k + 1}/{total}] {self.scenario}: {name}"
                if total > 1 or k
                else f"{self.scenario}: {name}"
            )
            self.t = None
            self._t0 = self._clock()
        if self.tty:
            self.draw()
        else:
            self._write(f"{self.head} ...\n")

    def sim(self, _name: str, t: float) -> None:
        """The task reached simulated time ``t``."""
        with self._lock:
            self.t = t

    def close(self) -> None:
        """All tasks are done."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self.tty and self.head:
            self.draw()
            self._write("\n")
            self.head = ""


def _run_scenario(
    name: str,
    runs: list[str] | None,
    out: str | None,
    as_json: bool,
    data: str | None,
    plots: bool = True,
    variant: str | None = None,
    drivers: dict[str, Any] | None = None,
) -> tuple[Scenario, dict]:
    """Loads and runs a scenario (or one of its variants) with the given ``drivers`` (car →
    driver); shows progress on stderr; writes result JSON, logs and plots into ``out`` — only
    once every run has finished (a failing run writes nothing)."""
    import json

    from .scenario import Scenario

    sc = Scenario.load(name, data_dir=data, variant=variant)
    label = sc.name if sc.variant is None else f"{sc.name} ({sc.variant})"
    cfg = sc.config
    simulated = sc.kind in ("race", "learning") or (
        sc.kind == "raceline" and (cfg.get("raceline") or {}).get("flying_lap", True)
    )
    with _Progress(label, float(cfg["duration"]) if simulated else None) as bar:
        result = sc.run(
            runs,
            progress=lambda n, k, total: bar.run(f"run {n!r}", k, total),
            sim_progress=bar.sim,
            drivers=drivers,
        )
    if out:
        os.makedirs(out, exist_ok=True)
        stem = sc.name if sc.variant is None else f"{sc.name}.{sc.variant}"
        path = os.path.join(out, f"{stem}.json")
        with atomic_open(path, "w") as f:
            json.dump(result, f)
        written = [path]
        if plots:
            from .plots import scenario_figures

            written += [
                str(p) for p in scenario_figures(result, out, track=sc.track, truth=sc.truth)
            ]
        for p in written:
            print(f"wrote {p}", file=sys.stderr)
    if as_json:
        slim = {
            **result,
            "runs": [{k: v for k, v in r.items() if k != "cars"} for r in result["runs"]],
        }
        print(json.dumps(slim))
    else:
        print(f"{label}: {sc.description} (track {sc.track.name})")
        for line in _table(result):
            print(line)
    return sc, result


def _check(sc: Scenario, result: dict, quiet: bool = False) -> list[str]:
    """The scenario's ``[[expect]]`` tables on ``result``: what fails (empty: all hold);
    prints one line per expectation unless ``quiet``."""
    if not sc.expectations:
        raise ConfigError(f"scenario {sc.name!r} declares no [[expect]] tables: nothing to check")
    bad = []
    for o in sc.check(result):
        line = f"{o['run']}: {o['why'] or 'expectation'}"
        if o["holds"]:
            if not quiet:
                print(f"check ok:     {line}", file=sys.stderr)
        else:
            bad.append(f"{line} ({o['detail']})")
            print(f"check FAILED: {line} ({o['detail']})", file=sys.stderr)
    return bad


def cmd_demo(args: argparse.Namespace) -> int:
    sc, result = _run_scenario(
        "lvms-outside-pass", None, args.out, False, args.data, variant=args.variant
    )
    bad = _check(sc, result, quiet=True)
    print(
        "paper's result (no map: spin or > 1.3; GripMap: <= 1.0, no spin): "
        + ("reproduced" if not bad else "NOT reproduced: " + "; ".join(bad))
    )
    return 0 if not bad else 1


def _drivers(specs: list[str] | None) -> dict[str, Any]:
    """``--driver CAR=module:Name`` options as car → driver."""
    from .scenario import load_driver

    out: dict[str, Any] = {}
    for spec in specs or []:
        car, sep, target = spec.partition("=")
        if not sep or not car or not target:
            raise ConfigError(f"--driver {spec!r}: expected CAR=module:Name")
        if car in out:
            raise ConfigError(f"--driver: car {car!r} is given twice")
        out[car] = load_driver(target)
    return out


def cmd_scenario(args: argparse.Namespace) -> int:
    from .scenario import builtin_scenarios

    if args.action == "list":
        from ._core import scenario_info
        from .scenario import default_data_dir

        # From the files alone: loading a scenario may solve a raceline (truth_around).
        def track(spec: str) -> str:
            data = spec.startswith("data:") and (args.data or default_data_dir()) is None
            return spec + (" (needs the data: --data or $GRIPRACE_DATA)" if data else "")

        for name in builtin_scenarios():
            info = scenario_info(name)
            print(
                f"{name:<24} runs {','.join(info['runs']):<24} "
                f"track {track(info['track'])}: {info['description']}"
            )
            for v in info["variants"]:
                print(f"  --variant {v:<13} track {track(scenario_info(name, v)['track'])}")
        return 0
    if not args.name:
        raise ValueError(
            "scenario run: give a scenario name or file (see `griprace scenario list`)"
        )
    runs = [b for b in args.belief.split(",") if b] if args.belief else None
    sc, result = _run_scenario(
        args.name,
        runs,
        args.out,
        args.json,
        args.data,
        plots=not args.no_plots,
        variant=args.variant,
        drivers=_drivers(args.driver),
    )
    if args.check:
        return 0 if not _check(sc, result) else 1
    return 0


def cmd_tracks(_args: argparse.Namespace) -> int:
    for name in builtin_tracks():
        t = Track.builtin(name)
        print(f"{name:<16} {t.length:10.3f} m  {t.n_nodes:6d} nodes")
    return 0


def _generate(args: argparse.Namespace, v: list[float] | None, g: list[float] | None) -> dict:
    """``generate_gg`` with the command line's options."""
    return generate_gg(
        vehicle=args.vehicle,
        out_dir=args.out,
        v=v,
        g=g,
        n_alpha=args.n_alpha,
        theta=args.theta,
        threads=args.threads,
        reference=args.compare,
    )


def cmd_gg(args: argparse.Namespace) -> int:
    v = [float(x) for x in args.v.split(",")] if args.v else None
    g = [float(x) for x in args.g.split(",")] if args.g else None
    with _Progress("gg") as bar:
        bar.run("g-g-g-v tables")
        res = _generate(args, v, g)
    rho = res["rho"]
    print(f"vehicle      {args.vehicle or 'builtin:av21'}")
    print(f"grid         {rho.shape[0]} V x {rho.shape[1]} g x {rho.shape[2]} alpha")
    print(f"time         {res['seconds']:.2f} s ({res['failed']} rays failed)")
    print(f"rho          {rho.min():.3f} .. {rho.max():.3f} m/s^2")
    if "rms_rel" in res:
        iv, ig, ia = res["worst_cell"]
        print(
            f"vs reference RMS {100 * res['rms_rel']:.2f} %, worst {100 * res['worst_rel']:.1f} % "
            f"at V={res['v'][iv]:.2f}, g={res['g'][ig]:.3f}, alpha={res['alpha'][ia]:.4f}"
        )
    if args.out:
        print(f"wrote        {args.out}/*.npy")
    return 0


def _track(spec: str) -> Track:
    """A built-in track name or a track file."""
    if os.path.exists(spec):
        return Track.from_file(spec)
    if spec in builtin_tracks():
        return Track.builtin(spec)
    raise FileNotFoundError(
        f"{spec}: neither a track file nor a built-in track ({', '.join(builtin_tracks())})"
    )


def _raceline_setup(args: argparse.Namespace) -> tuple[Track, GripMap | None, dict]:
    """The track, belief map and OCP options of ``griprace raceline``: from the command line,
    or from a scenario (its track, the measured car's belief in run ``--belief``, its
    ``[raceline]`` ds and margin and the car's speed cap, unless given)."""
    opts: dict[str, Any] = {"ds": args.ds, "gg_margin": args.gg_margin, "v_max": args.v_max}
    start = None
    if args.scenario is None:
        if args.track is None:
            raise ValueError("raceline: give a track (built-in name or file) or --scenario NAME")
        if args.variant is not None or args.belief is not None:
            raise ValueError("raceline: --variant and --belief need --scenario")
        track = _track(args.track)
        gm = GripMap.load(args.gripmap, track=track) if args.gripmap else None
    else:
        from .scenario import Scenario

        if args.track is not None or args.gripmap is not None:
            raise ValueError(
                "raceline: with --scenario the track and the belief map come from the scenario"
            )
        sc = Scenario.load(args.scenario, data_dir=args.data, variant=args.variant)
        run = args.belief if args.belief is not None else sc.runs[0]
        gm = sc.belief(run)
        track = sc.track
        cfg = sc.config
        rl = cfg.get("raceline") or {}
        ego = (cfg.get("metrics") or {}).get("ego") or cfg["car"][0]["name"]
        car = next(c for c in cfg["car"] if c["name"] == ego)
        defaults = {
            "ds": rl.get("ds"),
            "gg_margin": rl.get("gg_margin"),
            "v_max": car["planner"]["v_max"],
        }
        opts = {k: v if v is not None else defaults[k] for k, v in opts.items()}
        # As the scenario solves it: from the truth's reference line where the file says so.
        line = sc.truth_line
        if rl.get("start_from_truth_line") and line is not None and line["run"] != run:
            start = line
        print(
            f"scenario     {sc.name}{'' if sc.variant is None else ' (' + sc.variant + ')'}, "
            f"belief of {ego!r} in run {run!r}",
            file=sys.stderr,
        )
    opts["ds"] = 2.0 if opts["ds"] is None else opts["ds"]
    opts["gg_margin"] = 0.1 if opts["gg_margin"] is None else opts["gg_margin"]
    opts["start"] = start
    return track, gm, opts


def _optimize(track: Track, args: argparse.Namespace, gm: GripMap | None, opts: dict) -> dict:
    """``optimize_raceline`` with the command line's options."""
    return optimize_raceline(
        track,
        args.gg,
        gm,
        vehicle=args.vehicle,
        ds=opts["ds"],
        gg_margin=opts["gg_margin"],
        safety_margin=args.safety_margin,
        v_max=opts["v_max"],
        max_iter=args.max_iter,
        verbose=args.verbose,
        fixed_path=np.asarray(args.fixed_path) if args.fixed_path is not None else None,
        start=opts["start"] if args.fixed_path is None else None,
        out=args.out,
    )


def cmd_raceline(args: argparse.Namespace) -> int:
    import json

    track, gm, opts = _raceline_setup(args)
    with _Progress("raceline", stream=None if not args.verbose else _Quiet()) as bar:
        what = "speed profile" if args.fixed_path is not None else "minimum-lap-time OCP"
        bar.run(f"{what} on {track.name}")
        res = _optimize(track, args, gm, opts)
    summary = {
        "track": track.name,
        "lap_time_s": res["lap_time_s"],
        "status": res["status"],
        "iterations": res["iterations"],
        "solve_time_s": res["solve_time_s"],
        "max_violation": res["max_violation"],
        "nodes": int(res["s"].shape[0]),
        "v_min": float(res["v"].min()),
        "v_max": float(res["v"].max()),
        "out": args.out,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"track        {track.name} ({track.length:.3f} m, {summary['nodes']} nodes)")
        print(
            f"lap time     {res['lap_time_s']:.4f} s ({res['status']}, "
            f"{res['iterations']} iterations, {res['solve_time_s']:.2f} s)"
        )
        print(f"speed        {summary['v_min']:.2f} .. {summary['v_max']:.2f} m/s")
        if args.out:
            print(f"wrote        {args.out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    import json

    if args.what != "planner":
        raise ValueError(f"unknown benchmark {args.what!r}; available: planner")
    track = _track(args.track)
    with _Progress("bench") as bar:
        bar.run(f"planner cycles on {track.name}")
        res = bench_planner(
            track, args.gg, raceline=args.raceline, rounds=args.rounds, per_round=args.per_round
        )
    res = {"benchmark": "planner", "track": track.name, **res}
    if args.json:
        print(json.dumps(res))
    else:
        print(
            f"planner cycle ({res['candidates']} candidates x {res['points']} points, "
            f"1 opponent, {track.name})"
        )
        print(f"with GripMap     {res['cycle_ms_with_gripmap']:.3f} ms")
        print(f"without GripMap  {res['cycle_ms_without_gripmap']:.3f} ms")
        print(f"overhead         {100 * (res['overhead_ratio'] - 1):+.2f} % (paper: 0.77 %)")
    return 0


def _learn_lines(run: dict) -> list[str]:
    """The lap table and summary of one run of a learning evaluation."""

    def num(v: object, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    lines = [
        f"run {run['run']!r} (learner {run['learner']})",
        f"  {'lap':>4} {'time_s':>9} {'spun':>5} {'slides':>6} "
        f"{'rmse_visited':>13} {'rmse_all':>9}",
    ]
    for lap in run["laps"]:
        lines.append(
            f"  {lap['lap']:>4} {num(lap['time_s'], '9.3f')} {'yes' if lap['spun'] else 'no':>5} "
            f"{lap['slides']:>6} {num(lap['rmse_visited'], '13.4f')} {num(lap['rmse_all'], '9.4f')}"
        )
    sm = run["summary"]
    lines.append(
        f"  completed {sm['completed_laps']}/{sm['attempts']} laps, "
        f"best {num(sm['best_lap_s'], '.3f')} s, "
        f"last {num(sm['last_lap_s'], '.3f')} s, spins {sm['spins']}, RMSE visited "
        f"{num(sm['initial_rmse_visited'], '.4f')} -> {num(sm['final_rmse_visited'], '.4f')}, "
        f"all {num(sm['final_rmse_all'], '.4f')}"
    )
    return lines


def cmd_learn(args: argparse.Namespace) -> int:
    import json

    from .learning import GripModel, ModelEstimator, evaluate, to_json
    from .scenario import Scenario

    sc = Scenario.load(args.scenario, data_dir=args.data, variant=args.variant)
    if sc.core.learning is None:
        raise ValueError(f"scenario {sc.name!r} has no [learning] section (try grip-learning)")
    est = (
        ModelEstimator(GripModel.load(args.model), prior_offset=args.prior_offset)
        if args.model
        else None
    )
    overrides = {} if args.laps is None else {"laps": args.laps}
    label = sc.name if sc.variant is None else f"{sc.name} ({sc.variant})"
    with _Progress(label) as bar:
        ev = evaluate(
            sc.core,
            estimator=est,
            runs=args.runs,
            seed=args.seed,
            progress=lambda n, k, total: bar.run(f"learning run {n!r}", k, total),
            sim_progress=bar.sim,
            **overrides,
        )
    print(f"{label}: {sc.description}")
    for r in ev["runs"]:
        for line in _learn_lines(r):
            print(line)
    if args.out:
        from .plots import DPI, _file_stem, plot_learning

        os.makedirs(args.out, exist_ok=True)
        stem = _file_stem(sc.name if sc.variant is None else f"{sc.name}.{sc.variant}")
        path = os.path.join(args.out, f"{stem}.learning.json")
        with atomic_open(path, "w") as f:
            json.dump(to_json(ev), f)
        png = os.path.join(args.out, f"{stem}_learning.png")
        with atomic_open(png) as f:
            plot_learning(ev).savefig(f, dpi=DPI, format="png")
        for p in (path, png):
            print(f"wrote {p}", file=sys.stderr)
    return 0


def cmd_dataset(args: argparse.Namespace) -> int:
    from .dataset import collect, save, scenario_core

    core = scenario_core(args.scenario, args.variant, args.data)
    overrides = {} if args.laps is None else {"laps": args.laps}
    meta: dict = {}
    label = core.name if core.variant is None else f"{core.name} ({core.variant})"
    with _Progress(label) as bar:
        bar.run(f"datasets of {len(args.runs or core.runs)} run(s) x {len(args.seeds)} seed(s)")
        data = collect(
            core if args.executor == "thread" else args.scenario,
            runs=args.runs,
            variant=args.variant,
            seeds=args.seeds,
            data_dir=args.data,
            workers=args.workers,
            executor=args.executor,
            address=args.address,
            meta=meta,
            **overrides,
        )
    path = save(args.out, data, meta)
    print(
        f"{label}: {meta['rows']} rows x {len(data)} columns (runs {','.join(meta['runs'])}, "
        f"seeds {' '.join(map(str, meta['seeds']))})"
    )
    print(f"wrote {path}")
    return 0


def _planner_opts(items: list[str] | None) -> dict[str, Any]:
    """``KEY=VALUE`` planner options, the values read as JSON (numbers, true/false) or kept
    as strings."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--planner {item!r}: expected KEY=VALUE, e.g. w_grip=1000")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def cmd_benchmark(args: argparse.Namespace) -> int:
    from . import benchmark

    if args.action == "list":
        for s in benchmark.list_suites():
            print(f"{s['id']}: {s['description']} ({s['episodes']} episodes)")
            for sit in s["situations"]:
                data = "  (needs the data)" if str(sit["track"]).startswith("data:") else ""
                print(f"  {sit['name']:<24} {sit['seeds']} seeds  {sit['description']}{data}")
        print(
            "drivers: "
            + ", ".join(f"builtin:{d}" for d in benchmark.builtin_drivers())
            + ", MODULE:CLASS or path/to/file.py:CLASS"
        )
        return 0
    if args.action == "compare":
        if len(args.names) != 2:
            raise ConfigError("benchmark compare takes two results files: A.json B.json")
        c = benchmark.compare(args.names[0], args.names[1])
        print(json.dumps(c, indent=1) if args.json else benchmark.format_comparison(c))
        return 0
    suite = args.names[0] if args.names else "overtake-v0"
    if len(args.names) > 1:
        raise ConfigError(f"benchmark {args.action} takes one suite, got {args.names}")
    sits = None if args.situations is None else args.situations.split(",")
    if args.action == "leaderboard":
        text = benchmark.leaderboard(
            suite,
            out=args.out or "docs/leaderboard",
            seeds=args.seeds,
            workers=args.workers,
            executor=args.executor,
            address=args.address,
            progress=not args.quiet,
            data_dir=args.data,
        )
        print(text)
        return 0
    try:
        res = benchmark.run(
            suite,
            args.driver,
            seeds=args.seeds,
            situations=sits,
            workers=args.workers,
            executor=args.executor,
            address=args.address,
            out=args.out,
            progress=not args.quiet,
            data_dir=args.data,
            planner_options=_planner_opts(args.planner),
        )
    except benchmark.BenchmarkInterrupted as e:
        print(benchmark.format_table(e.results), file=sys.stderr)
        print(f"griprace: {e}", file=sys.stderr)
        return 130
    print(json.dumps(res, indent=1) if args.json else benchmark.format_table(res))
    for err in res["errors"]:
        print(f"episode {err['episode']} failed: {err['error']}", file=sys.stderr)
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _count(lo: int, hi: int) -> Any:
    """An argparse type: a whole number in [lo, hi] (else a usage error, exit 2)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is out of range [{lo}, {hi}]")
        return v

    parse.__name__ = f"whole number in [{lo}, {hi}]"
    return parse


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="griprace", description="GripRace command line")
    p.add_argument("--version", action="version", version=f"griprace {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    dm = sub.add_parser(
        "demo",
        help="the paper's Las Vegas outside pass, without and with the GripMap: a table and plots",
    )
    dm.add_argument(
        "--out", default="out", help="directory for the result JSON and the plots (default: out)"
    )
    dm.add_argument(
        "--variant",
        default=None,
        help="a variant of lvms-outside-pass, e.g. tum (the real TUM track; needs the data)",
    )
    dm.add_argument(
        "--data", default=None, help="data directory (default $GRIPRACE_DATA or ../shared/data)"
    )
    dm.set_defaults(func=cmd_demo)
    sc = sub.add_parser("scenario", help="list or run scenarios (shipped names or .toml files)")
    sc.add_argument(
        "action", choices=["list", "run"], help="list the shipped scenarios, or run one"
    )
    sc.add_argument("name", nargs="?", default=None, help="shipped scenario name or scenario file")
    sc.add_argument(
        "--belief",
        default=None,
        help="comma-separated runs to do (default: all), e.g. uniform,gripmap",
    )
    sc.add_argument(
        "--out", default=None, help="directory for the result JSON (with logs) and the plots"
    )
    sc.add_argument(
        "--variant",
        default=None,
        help="one of the scenario's variants "
        "(e.g. the same race on a real track; see `scenario list`)",
    )
    sc.add_argument("--no-plots", action="store_true", help="with --out: only the JSON")
    sc.add_argument(
        "--data",
        default=None,
        help="data directory for data: track paths (default $GRIPRACE_DATA or ../shared/data)",
    )
    sc.add_argument(
        "--json", action="store_true", help="print one JSON object (metrics of every run, no logs)"
    )
    sc.add_argument(
        "--check",
        action="store_true",
        help="exit 1 unless every [[expect]] table of the scenario holds",
    )
    sc.add_argument(
        "--driver",
        action="append",
        default=None,
        metavar="CAR=MODULE:NAME",
        help="drive CAR with your driver: an object with act(obs, info) or a callable "
        "(a class is instantiated without arguments; MODULE may be a path to a .py file); "
        "repeatable, e.g. --driver ego=griprace.drivers:LaneKeeper",
    )
    sc.set_defaults(func=cmd_scenario)
    d = sub.add_parser("map", help="build the demo GripMap on a built-in track and render it")
    d.add_argument("--track", default="lvms_oval", help="built-in track (default: lvms_oval)")
    d.add_argument("--out", default="gripmap.png", help="PNG to write (default: gripmap.png)")
    d.add_argument(
        "--s-dim",
        type=_count(1, 1_000_000),
        default=None,
        help=f"cells along s (default: length/{DEMO_DS:g} m)",
    )
    d.add_argument(
        "--n-dim",
        type=_count(1, 4096),
        default=32,
        help="cells per side across the track (default: 32)",
    )
    d.add_argument("--width", type=_count(16, 16384), default=1200, help="image width in px")
    d.add_argument("--height", type=_count(16, 16384), default=900, help="image height in px")
    d.set_defaults(func=cmd_map)
    t = sub.add_parser("tracks", help="list the built-in tracks")
    t.set_defaults(func=cmd_tracks)
    gg = sub.add_parser("gg", help="generate the g-g-g-v tables of a vehicle (.npy)")
    gg.add_argument(
        "--vehicle", default=None, help="vehicle TOML file (default: the embedded AV21)"
    )
    gg.add_argument("--out", default=None, help="directory to write the eight .npy tables to")
    gg.add_argument(
        "--v", default=None, help="comma-separated speeds [m/s] (default: 20 from 10 to 90)"
    )
    gg.add_argument(
        "--g",
        default=None,
        help="comma-separated g-tilde values [m/s^2] (default: 20 from 0.5 g to 3.5 g)",
    )
    gg.add_argument(
        "--n-alpha", type=_count(4, 100_000), default=250, help="polar angles (default: 250)"
    )
    gg.add_argument(
        "--theta", type=float, default=1.0, help="grip factor of the tyres (default: 1)"
    )
    gg.add_argument(
        "--threads", type=_count(1, 1024), default=None, help="worker threads (default: all cores)"
    )
    gg.add_argument("--compare", default=None, help="reference table directory on the same grid")
    gg.set_defaults(func=cmd_gg)
    r = sub.add_parser(
        "raceline",
        help="minimum-lap-time raceline under a GripMap (reference CSV), of a track or a scenario",
    )
    r.add_argument(
        "track",
        nargs="?",
        default=None,
        help="built-in track name or track file (or use --scenario)",
    )
    r.add_argument(
        "--gg",
        default=None,
        help="directory of the g-g-g-v tables (.npy) (default: the embedded AV21's)",
    )
    r.add_argument("--gripmap", default=None, help="belief GripMap file (default: theta = 1)")
    r.add_argument(
        "--scenario",
        default=None,
        help="take track, belief and options from this scenario (name or .toml)",
    )
    r.add_argument("--variant", default=None, help="with --scenario: one of its variants")
    r.add_argument(
        "--belief",
        default=None,
        help="with --scenario: the run whose belief to use (default: its first)",
    )
    r.add_argument(
        "--data",
        default=None,
        help="data directory for data: tracks (default $GRIPRACE_DATA or ../shared/data)",
    )
    r.add_argument("--vehicle", default=None, help="vehicle TOML file (default: the embedded AV21)")
    r.add_argument(
        "--ds", type=float, default=None, help="node spacing [m] (default 2, or the scenario's)"
    )
    r.add_argument(
        "--gg-margin",
        type=float,
        default=None,
        help="relative g-g-g-v margin (default 0.1, or the scenario's)",
    )
    r.add_argument(
        "--safety-margin", type=float, default=0.5, help="car side to track edge [m] (default 0.5)"
    )
    r.add_argument(
        "--v-max",
        type=float,
        default=None,
        help="speed cap [m/s] (default: the vehicle's, or the scenario car's)",
    )
    r.add_argument(
        "--max-iter",
        type=_count(1, 1_000_000),
        default=3000,
        help="solver iteration limit (default 3000)",
    )
    r.add_argument(
        "--verbose", type=_count(0, 12), default=0, help="solver log level 0..12 (default 0)"
    )
    r.add_argument(
        "--fixed-path",
        type=float,
        default=None,
        help="only the speed profile along this lateral offset [m]",
    )
    r.add_argument("--out", default=None, help="CSV to write (reference column layout)")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=cmd_raceline)
    b = sub.add_parser(
        "bench", help="benchmarks (planner: one planning cycle with and without the GripMap)"
    )
    b.add_argument("what", choices=["planner"], help="what to time")
    b.add_argument(
        "--track", default="lvms_oval", help="built-in track name or track file (default lvms_oval)"
    )
    b.add_argument("--gg", required=True, help="directory of the g-g-g-v tables (.npy)")
    b.add_argument(
        "--raceline",
        default=None,
        help="racing-line CSV on the track's grid (default: centre-line speed profile)",
    )
    b.add_argument(
        "--rounds",
        type=_count(1, 100_000),
        default=21,
        help="alternations of the two variants (default 21)",
    )
    b.add_argument(
        "--per-round",
        type=_count(1, 100_000),
        default=10,
        help="cycles per variant and round (default 10)",
    )
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=cmd_bench)
    ln = sub.add_parser(
        "learn", help="online GripMap learning sessions: lap tables, map error, a convergence plot"
    )
    ln.add_argument(
        "--scenario",
        default="grip-learning",
        help="shipped scenario name or file with a [learning] section (default grip-learning)",
    )
    ln.add_argument("--variant", default=None, help="one of the scenario's variants")
    ln.add_argument("--runs", nargs="+", default=None, help="runs to do (default: all)")
    ln.add_argument(
        "--model",
        default=None,
        help="a GripModel (.npz, griprace.learning) to learn with "
        "in place of the built-in estimator",
    )
    ln.add_argument(
        "--prior-offset",
        type=float,
        default=0.0,
        help="with --model: cells without evidence plan on prior - OFFSET (default 0)",
    )
    ln.add_argument(
        "--laps",
        type=_count(1, 10_000),
        default=None,
        help="lap attempts per session (default: the scenario's)",
    )
    ln.add_argument(
        "--seed",
        type=_count(0, 2**32 - 1),
        default=0,
        help="dataset seed: another random-field ground truth (default 0: the file's)",
    )
    ln.add_argument(
        "--out", default=None, help="directory for NAME.learning.json and NAME_learning.png"
    )
    ln.add_argument(
        "--data", default=None, help="data directory (default $GRIPRACE_DATA or ../shared/data)"
    )
    ln.set_defaults(func=cmd_learn)
    ds = sub.add_parser(
        "dataset", help="per-step features of learning sessions with the true theta (.npz)"
    )
    ds.add_argument(
        "--scenario",
        default="grip-learning",
        help="shipped scenario name or file (default grip-learning)",
    )
    ds.add_argument("--variant", default=None, help="one of the scenario's variants")
    ds.add_argument("--runs", nargs="+", default=None, help="runs to roll out (default: all)")
    ds.add_argument(
        "--seeds",
        nargs="+",
        type=_count(0, 2**32 - 1),
        default=[0],
        help="dataset seeds: k sets the world seed and the random-field truth seed "
        "to the file's + k (default 0)",
    )
    ds.add_argument(
        "--laps",
        type=_count(1, 10_000),
        default=None,
        help="lap attempts per session (default: the scenario's)",
    )
    ds.add_argument(
        "--workers",
        type=_count(1, 1024),
        default=1,
        help="sessions in parallel (default 1; same data)",
    )
    ds.add_argument(
        "--executor",
        choices=["thread", "local", "ray"],
        default="thread",
        help="threads in this process (default), local processes, or Ray tasks "
        "(pip install 'griprace[ray]'); the same data",
    )
    ds.add_argument("--address", default=None, help="with --executor ray: the cluster's address")
    ds.add_argument("--out", required=True, help=".npz file to write")
    ds.add_argument(
        "--data", default=None, help="data directory (default $GRIPRACE_DATA or ../shared/data)"
    )
    ds.set_defaults(func=cmd_dataset)
    bm = sub.add_parser(
        "benchmark", help="run a driver on a benchmark suite (overtake-v0), compare results"
    )
    bm.add_argument(
        "action",
        choices=["list", "run", "compare", "leaderboard"],
        help="list the suites; run one; compare two results files; regenerate the leaderboard",
    )
    bm.add_argument(
        "names",
        nargs="*",
        default=[],
        help="run/leaderboard: the suite (default overtake-v0) "
        "or a suite file; compare: A.json B.json (results files or their directories)",
    )
    bm.add_argument(
        "--driver",
        default="builtin:gripmap",
        help="builtin:NAME (gripmap, global, hard, cautious, truth), MODULE:CLASS or "
        "path/to/file.py:CLASS (default builtin:gripmap)",
    )
    bm.add_argument(
        "--planner",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="a planner option over a built-in driver's (repeatable), e.g. w_grip=1000",
    )
    bm.add_argument(
        "--seeds",
        type=_count(1, 10_000),
        default=None,
        help="episodes per situation (default: the suite's)",
    )
    bm.add_argument("--situations", default=None, help="comma-separated situations (default all)")
    bm.add_argument(
        "--workers",
        type=_count(1, 1024),
        default=1,
        help="episodes in parallel (default 1; the same results)",
    )
    bm.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="local processes (default) or Ray tasks (pip install 'griprace[ray]')",
    )
    bm.add_argument("--address", default=None, help="with --executor ray: the cluster's address")
    bm.add_argument(
        "--out", default=None, help="directory for results.json, table.txt and the plots"
    )
    bm.add_argument("--json", action="store_true", help="print the results as JSON")
    bm.add_argument("--quiet", action="store_true", help="no progress bar")
    bm.add_argument(
        "--data", default=None, help="data directory (default $GRIPRACE_DATA or ../shared/data)"
    )
    bm.set_defaults(func=cmd_benchmark)
    return p


#: The commands whose ``--out`` is a directory; the others' is a file.
_OUT_DIRS = {"demo", "scenario", "gg", "learn", "benchmark"}


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        # Output paths are checked before the work starts (nothing is computed for nothing).
        if getattr(args, "out", None):
            check = check_output_dir if args.command in _OUT_DIRS else check_output_file
            check(args.out, "--out")
        return int(args.func(args))
    except (ValueError, OSError) as e:
        print(f"griprace: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        # Ctrl-C: the long call stopped at its next check (within 0.5 s); nothing was written.
        print(f"griprace: {e or 'interrupted'}; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
