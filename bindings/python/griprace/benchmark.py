"""Benchmark suites: anyone's driver measured on versioned overtaking situations.

A suite (shipped: ``overtake-v0``; or a suite file) lists situations — scenarios with seeded
variations of start gaps, speed caps, dusty sides and kinds of ground truth — on the built-in
oval and road course and on the real Las Vegas, Red Bull Ring and Yas Marina tracks (those
need the data, ``$GRIPRACE_DATA``). The ego's driver is what is measured; the other cars are
the suite's. One call runs every episode and aggregates them::

    from griprace import benchmark
    res = benchmark.run("overtake-v0", driver="builtin:gripmap", seeds=2, workers=2)
    res["aggregate"]["score"]          # {"mean", "lo", "hi"}: the headline score, 95 % CI
    benchmark.write(res, "out/bench")  # results.json, table.txt, plots

**Drivers.** ``driver`` is one of

* ``"builtin:NAME"``: the built-in planner agent as a baseline (:func:`builtin_drivers`:
  ``gripmap`` the soft-cost planner on the situation's GripMap belief, ``global`` one global
  grip model, ``hard`` the reference's hard friction filter, ``cautious`` a global θ = 0.8,
  ``truth`` the planner on the ground truth: an upper bound), with ``planner_options`` over its
  options; or a :class:`Planner` (any belief, any options);
* ``"module:Class"`` or ``"path/to/file.py:Class"`` (instantiated for every episode), a class,
  or an object: a Python driver with ``act(obs, info) -> action`` (as in
  :meth:`griprace.scenario.Scenario.run`) and optionally ``setup(ctx)``, called before every
  episode with a dict: ``situation``, ``index``, ``seed``, ``params`` (the variations drawn),
  ``car``, ``model``, ``opponents``, ``dt``, ``duration``, ``period``, ``track``
  (:class:`griprace.Track`), ``belief`` (:class:`griprace.GripMap`: the situation's estimate,
  never the truth), ``racing_line`` (the columns of the ego's offline racing line under the
  belief) and ``vehicle`` (the car's parameters). A trained Gymnasium policy is an object whose
  ``act`` calls it (:class:`griprace.drivers.PolicyDriver`). A driver asking for the truth
  (``privileged = True``) is refused.

**Metrics per episode** (``res["episodes"]``, the Rust ``EpisodeResult``): ``pass_completed``,
``time_to_pass_s``, ``closest_approach_m``, ``contacts``, ``spun``, ``off_track_s``,
``peak_planned_true_utilisation``, ``peak_true_utilisation``, ``overuse_s`` (sliding or true
utilisation above 1), ``time_lost_s`` and ``progress`` against the solo reference (the ego
alone, the built-in planner on the truth), ``score``. **The score** of an episode is 0 if it
failed, spun or touched a car, else ``100 × min(progress, 1) − 20 × overuse_s − 20 ×
off_track_s`` clipped to [0, 100]; the **headline score** is the mean over situations of the
mean episode score, with a percentile-bootstrap interval (episodes resampled within
situations; seeded). A driver that raises, returns NaN or the wrong shape fails that episode
(``ok = false``, ``error`` says what and where, score 0); the rest still runs.

**Executors** (:mod:`griprace.executor`): ``workers`` processes on this machine (the default),
or ``executor="ray"`` (``pip install 'griprace[ray]'``; ``address`` a cluster's). Results are
identical whatever the executor and the number of workers. Ctrl-C stops the workers and raises
:class:`BenchmarkInterrupted` carrying the finished episodes (written too when ``out`` is
given).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ._core import SuiteCore, builtin_drivers, builtin_suites, suite_aggregate, suite_compare
from ._io import atomic_open, check_output_dir
from .exceptions import ConfigError
from .executor import map_tasks
from .scenario import default_data_dir, load_driver

__all__ = [
    "SCHEMA_VERSION",
    "BenchmarkInterrupted",
    "Planner",
    "builtin_drivers",
    "builtin_suites",
    "compare",
    "format_comparison",
    "format_table",
    "leaderboard",
    "list_suites",
    "load_results",
    "run",
    "write",
    "write_leaderboard",
]

#: The version of the results' layout (bumped when a key changes).
SCHEMA_VERSION = 1

#: The drivers of the leaderboard, in its order.
LEADERBOARD = ("truth", "gripmap", "hard", "global", "cautious")


class BenchmarkInterrupted(KeyboardInterrupt):
    """A Ctrl-C stopped a benchmark: ``results`` holds the episodes finished before it."""

    def __init__(self, message: str, results: dict[str, Any]) -> None:
        super().__init__(message)
        self.results = results


class Planner:
    """The built-in planner agent as the benchmarked driver: ``belief`` is ``"gripmap"`` (the
    situation's GripMap belief), ``"global"`` (θ ≡ 1), ``"truth"`` or a number (a uniform θ);
    ``options`` are planner options over the scenario's (e.g. ``w_grip=1e3``,
    ``friction_filter=True``)."""

    def __init__(
        self, belief: str | float = "gripmap", name: str | None = None, **options: Any
    ) -> None:
        if isinstance(belief, str) and belief not in ("gripmap", "global", "truth"):
            raise ConfigError(
                f"Planner belief = {belief!r}: expected 'gripmap', 'global', 'truth' or a θ"
            )
        self.belief = belief
        self.options = dict(options)
        self.name = name or _planner_name(belief, self.options)

    def spec_json(self) -> str:
        """The spec the Rust core reads (``griprace_agents::suite::PlannerSpec``)."""
        b: Any = self.belief if isinstance(self.belief, str) else {"uniform": float(self.belief)}
        return json.dumps({"name": self.name, "belief": b, "planner": self.options})


def _planner_name(belief: str | float, options: Mapping[str, Any]) -> str:
    b = belief if isinstance(belief, str) else f"theta={belief:g}"
    opts = ",".join(f"{k}={v}" for k, v in sorted(options.items()))
    return f"planner[{b}{',' + opts if opts else ''}]"


def list_suites() -> list[dict[str, Any]]:
    """The shipped suites: ``id``, ``description``, ``situations`` (name, description, track,
    seeds), ``episodes`` (at the default seeds)."""
    out = []
    for sid in builtin_suites():
        core = SuiteCore.load(sid)
        out.append(
            {
                "id": core.id,
                "description": core.description,
                "situations": core.situations,
                "episodes": len(core.episodes()),
            }
        )
    return out


# -- drivers as picklable references ------------------------------------------------------


def _driver_ref(driver: Any, planner_options: Mapping[str, Any] | None) -> tuple[str, Any, str]:
    """``(kind, payload, name)``: what a worker needs to make the driver of an episode."""
    if planner_options and not (isinstance(driver, str) and driver.startswith("builtin:")):
        raise ConfigError("planner_options apply to a built-in driver ('builtin:NAME') only")
    if isinstance(driver, Planner):
        return "planner", driver.spec_json(), driver.name
    if isinstance(driver, str):
        if driver.startswith("builtin:"):
            base = driver.removeprefix("builtin:")
            if base not in builtin_drivers():
                raise ConfigError(
                    f"driver {driver!r}: no such built-in driver (built-in: "
                    f"{['builtin:' + d for d in builtin_drivers()]})"
                )
            opts = dict(planner_options or {})
            listed = ",".join(f"{k}={v}" for k, v in sorted(opts.items()))
            name = f"{driver}[{listed}]" if opts else driver
            return "builtin", (base, json.dumps(opts)), name
        mod, sep, attr = driver.rpartition(":")
        if not sep:
            raise ConfigError(
                f"driver {driver!r}: expected builtin:NAME, module:Class or path/to/file.py:Class"
            )
        if mod.endswith(".py"):
            driver = f"{os.path.abspath(mod)}:{attr}"
        load_driver(driver)  # fails here, not in every episode
        return "spec", driver, attr
    if isinstance(driver, type):
        return "class", driver, driver.__qualname__
    if not (hasattr(driver, "act") or callable(driver)):
        raise ConfigError(
            f"driver: expected builtin:NAME, a Planner, module:Class, a class, an object with "
            f"act(obs, info) or a callable, got {type(driver).__name__}"
        )
    own = None if hasattr(driver, "act") else getattr(driver, "__qualname__", None)
    return "object", driver, str(own or type(driver).__qualname__)


_SUITES: dict[tuple[str, str | None], SuiteCore] = {}


def _suite(ref: str, data: str | None) -> SuiteCore:
    """The suite of this process (its solo references are kept across episodes)."""
    key = (ref, data)
    if key not in _SUITES:
        _SUITES[key] = SuiteCore.load(ref, None if data is None else Path(data))
    return _SUITES[key]


def _episode(task: tuple[Any, ...]) -> tuple[str, float]:
    """One episode (a worker's task): its record as JSON and its wall time."""
    ref, data, kind, payload, name, situation, index, traces = task
    core = _suite(ref, data)
    t0 = time.perf_counter()
    if kind == "builtin":
        base, opts = payload
        out = core.run_episode_json(
            situation, index, builtin=base, options_json=opts, name=name, traces=traces
        )
    elif kind == "planner":
        out = core.run_episode_json(situation, index, builtin=payload, traces=traces)
    else:
        if kind == "spec":
            drv = load_driver(payload)
        elif kind == "class":
            drv = payload()
        else:
            drv = payload
        out = core.run_episode_json(situation, index, driver=drv, name=name, traces=traces)
    return out, time.perf_counter() - t0


# -- running --------------------------------------------------------------------------------


class _Bar:
    """A progress bar over episodes on stderr (a line per tenth when it is not a terminal)."""

    def __init__(self, total: int, label: str) -> None:
        self.total, self.label, self.t0 = total, label, time.monotonic()
        self.tty = sys.stderr.isatty()
        self.last_tenth = -1
        self.errors = 0

    def __call__(self, done: int, total: int, record: Mapping[str, Any]) -> None:
        self.errors += 0 if record.get("ok") else 1
        errors = self.errors
        el = time.monotonic() - self.t0
        w = 30
        fill = int(w * done / max(total, 1))
        line = (
            f"{self.label} [{'#' * fill}{'.' * (w - fill)}] {done}/{total} episodes"
            f"{f', {errors} failed' if errors else ''}, {el:.0f} s"
        )
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if done == total else ""))
            sys.stderr.flush()
        elif (tenth := 10 * done // max(total, 1)) != self.last_tenth:
            self.last_tenth = tenth
            sys.stderr.write(line + "\n")


def run(
    suite: str | os.PathLike[str] = "overtake-v0",
    driver: Any = "builtin:gripmap",
    seeds: int | None = None,
    situations: Sequence[str] | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: bool | Callable[[int, int, Mapping[str, Any]], object] = False,
    data_dir: str | os.PathLike[str] | None = None,
    planner_options: Mapping[str, Any] | None = None,
    traces: bool | None = None,
    resamples: int = 2000,
) -> dict[str, Any]:
    """Runs every episode of ``suite`` (``seeds`` per situation, default the suite's; only the
    ``situations`` named) with ``driver`` (see the module docs) and aggregates them. Returns
    the results dict: ``schema``, ``suite``, ``suite_version``, ``griprace_version``,
    ``driver``, ``seeds``, ``situations``, ``complete``, ``episodes`` (records in suite
    order), ``errors`` (``{"episode", "error"}``), ``aggregate`` (per situation and the
    headline score with intervals), ``timing`` (wall time, workers, executor; not part of the
    comparison of results). ``out``: also :func:`write` them there (with one trajectory
    picture per situation, from its first episode: ``traces`` defaults to ``out is not
    None``). ``progress``: a bar on stderr (True) or ``f(done, total, record)``."""
    from . import __version__

    ref = os.fspath(suite)
    if ref.endswith(".toml"):
        ref = os.path.abspath(ref)
    d = data_dir if data_dir is not None else default_data_dir()
    data = None if d is None else os.path.abspath(os.fspath(d))
    core = _suite(ref, data)
    kind, payload, name = _driver_ref(driver, planner_options)
    eps = core.episodes(seeds, None if situations is None else list(situations))
    keep = (out is not None) if traces is None else traces
    tasks = [(ref, data, kind, payload, name, sit, idx, keep and idx == 0) for sit, idx, _ in eps]
    records: list[dict[str, Any] | None] = [None] * len(tasks)
    walls: list[float] = [0.0] * len(tasks)
    bar: Callable[[int, int, Mapping[str, Any]], object] | None
    bar = _Bar(len(tasks), f"{core.id} {name}") if progress is True else progress or None
    done = 0

    def on_result(k: int, r: tuple[str, float]) -> None:
        nonlocal done
        records[k] = json.loads(r[0])
        walls[k] = r[1]
        done += 1
        if bar is not None:
            bar(done, len(tasks), records[k] or {})

    t0 = time.perf_counter()
    interrupted = False
    try:
        map_tasks(_episode, tasks, on_result, workers=workers, executor=executor, address=address)
    except KeyboardInterrupt:
        interrupted = True
    finished = [r for r in records if r is not None]
    trace_map = {r["situation"]: r.pop("traces") for r in finished if r.get("traces")}
    results: dict[str, Any] = {
        "schema": SCHEMA_VERSION,
        "suite": core.id,
        "suite_version": core.version,
        "griprace_version": __version__,
        "driver": name,
        "seeds": seeds,
        "situations": list(dict.fromkeys(s for s, _, _ in eps)),
        "complete": not interrupted and len(finished) == len(tasks),
        "episodes": finished,
        "errors": [
            {"episode": f"{r['situation']}/{r['index']}", "error": r["error"]}
            for r in finished
            if not r["ok"]
        ],
        "aggregate": (
            json.loads(suite_aggregate(json.dumps(finished), resamples)) if finished else None
        ),
        "timing": {
            "wall_s": time.perf_counter() - t0,
            "episode_wall_s": sum(walls),
            "workers": workers,
            "executor": executor,
            "episodes": len(finished),
        },
    }
    if out is not None:
        write(results, out, trace_map)
    if interrupted:
        raise BenchmarkInterrupted(
            f"benchmark {core.id} interrupted: {len(finished)} of {len(tasks)} episodes "
            f"finished{f', written to {out}' if out is not None else ''}",
            results,
        )
    return results


# -- results --------------------------------------------------------------------------------


def load_results(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A results file written by :func:`write` (``results.json``, or its directory)."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    try:
        r = json.loads(p.read_text())
    except FileNotFoundError:
        from .exceptions import DataNotFoundError

        raise DataNotFoundError(f"no benchmark results at {p}") from None
    except json.JSONDecodeError as e:
        raise ConfigError(f"{p}: not a results file ({e})") from None
    if not isinstance(r, dict) or r.get("schema") != SCHEMA_VERSION or "episodes" not in r:
        raise ConfigError(
            f"{p}: not a results file of schema {SCHEMA_VERSION} (keys: "
            f"{sorted(r) if isinstance(r, dict) else type(r).__name__})"
        )
    return r


def _fmt(v: Any, spec: str = ".1f") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v, spec)


def format_table(results: Mapping[str, Any]) -> str:
    """The results as a text table: one row per situation and the headline score."""
    agg = results.get("aggregate")
    head = (
        f"{results['suite']} · driver {results['driver']} · griprace {results['griprace_version']}"
    )
    if not agg:
        return head + "\n(no episodes)"
    lines = [
        head,
        f"{'situation':<24} {'n':>3} {'score [95% CI]':>20} {'pass':>5} {'spin':>5} "
        f"{'contact':>7} {'t_pass':>6} {'closest':>7} {'overuse':>7} {'lost':>6} {'u_plan':>6}",
    ]
    for s in agg["situations"]:
        sc = s["score"]
        lines.append(
            f"{s['situation']:<24} {s['episodes']:>3} "
            f"{_fmt(sc['mean']):>6} [{_fmt(sc['lo'])}, {_fmt(sc['hi'])}]".ljust(51)
            + f" {_fmt(s['pass_rate'], '.2f'):>5} {_fmt(s['spin_rate'], '.2f'):>5} "
            f"{_fmt(s['contact_rate'], '.2f'):>7} {_fmt(s['mean_time_to_pass_s']):>6} "
            f"{_fmt(s['mean_closest_approach_m']):>7} {_fmt(s['mean_overuse_s'], '.2f'):>7} "
            f"{_fmt(s['mean_time_lost_s'], '.2f'):>6} "
            f"{_fmt(s['peak_planned_true_utilisation'], '.2f'):>6}"
        )
    sc = agg["score"]
    lines.append(
        f"{'headline score':<24} {agg['episodes']:>3} {_fmt(sc['mean']):>6} "
        f"[{_fmt(sc['lo'])}, {_fmt(sc['hi'])}]"
        + (f"   ({agg['errors']} failed episodes)" if agg["errors"] else "")
    )
    if not results.get("complete", True):
        lines.append("(incomplete: interrupted)")
    return "\n".join(lines)


def write(
    results: Mapping[str, Any],
    out: str | os.PathLike[str],
    traces: Mapping[str, Any] | None = None,
) -> Path:
    """Writes ``results.json``, ``table.txt`` and the pictures (``score.png``: score with
    interval per situation; ``outcomes.png``: pass / stayed behind / spin / contact / failed
    shares per situation; ``trajectory-SITUATION.png`` for each situation ``traces`` holds)
    into the directory ``out``; returns it."""
    d = check_output_dir(out, "benchmark output")
    d.mkdir(parents=True, exist_ok=True)
    with atomic_open(d / "results.json", "w") as f:
        json.dump(results, f, indent=1)
    with atomic_open(d / "table.txt", "w") as f:
        f.write(format_table(results) + "\n")
    if results.get("aggregate"):
        from . import plots

        plots.benchmark_figures([results], d, traces or {})
    return d


def compare(
    a: Mapping[str, Any] | str | os.PathLike[str],
    b: Mapping[str, Any] | str | os.PathLike[str],
    resamples: int = 2000,
) -> dict[str, Any]:
    """Driver ``b`` against driver ``a`` (results dicts or files) on their common episodes,
    paired by situation and seed: the headline score difference ``b − a`` with its interval,
    a verdict, and per situation (the Rust ``Comparison``). Different suite versions raise
    :class:`griprace.ConfigError`."""
    ra = a if isinstance(a, Mapping) else load_results(a)
    rb = b if isinstance(b, Mapping) else load_results(b)
    return dict(
        json.loads(suite_compare(json.dumps(ra["episodes"]), json.dumps(rb["episodes"]), resamples))
    )


def format_comparison(c: Mapping[str, Any]) -> str:
    """A comparison as text."""
    d = c["diff"]
    lines = [
        f"{c['suite']}: {c['b']} − {c['a']} = {d['mean']:+.1f} [{d['lo']:+.1f}, {d['hi']:+.1f}] "
        f"({c['level']:.0%} CI): {c['verdict']}",
    ]
    for s in c["situations"]:
        x = s["diff"]
        lines.append(
            f"  {s['situation']:<24} {x['mean']:+6.1f} [{x['lo']:+.1f}, {x['hi']:+.1f}] "
            f"({s['pairs']} pairs)"
        )
    if c["unpaired"]:
        lines.append(f"  ({c['unpaired']} episodes without a partner left out)")
    return "\n".join(lines)


def leaderboard(
    suite: str = "overtake-v0",
    out: str | os.PathLike[str] = "docs/leaderboard",
    seeds: int | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: bool = False,
    data_dir: str | os.PathLike[str] | None = None,
) -> str:
    """Runs the baselines (:data:`LEADERBOARD`) on ``suite`` and writes the leaderboard into
    ``out``: ``SUITE.md`` (the table), ``SUITE-score.png`` and each baseline's results
    (``SUITE-NAME.json``). Returns the table's Markdown."""
    d = check_output_dir(out, "leaderboard output")
    d.mkdir(parents=True, exist_ok=True)
    all_results = []
    for name in LEADERBOARD:
        r = run(
            suite,
            f"builtin:{name}",
            seeds=seeds,
            workers=workers,
            executor=executor,
            address=address,
            progress=progress,
            data_dir=data_dir,
            traces=False,
        )
        all_results.append(r)
        with atomic_open(d / f"{r['suite']}-{name}.json", "w") as f:
            json.dump(r, f, indent=1)
    return write_leaderboard(
        all_results,
        d,
        f"griprace benchmark leaderboard {suite}"
        f"{f' --seeds {seeds}' if seeds else ''} --workers {workers} --out {out}",
    )


def write_leaderboard(
    all_results: Sequence[Mapping[str, Any]], out: str | os.PathLike[str], command: str
) -> str:
    """Writes the leaderboard of ``all_results`` (one per driver, the same suite) into ``out``:
    ``SUITE.md`` and ``SUITE-score.png``; ``command`` is what regenerates it. Returns the
    Markdown."""
    from . import __version__, plots

    d = Path(out)
    sid = all_results[0]["suite"]
    sits = all_results[0]["situations"]
    rows = sorted(all_results, key=lambda r: -r["aggregate"]["score"]["mean"])
    md = [
        f"# Leaderboard: {sid}",
        "",
        f"griprace {__version__}; {all_results[0]['aggregate']['episodes']} episodes per driver "
        f"({len(sits)} situations); regenerate with `{command}`.",
        "",
        "Score: 0 for a spin or a contact, else 100 × progress against the solo reference − "
        "20 per second of grip overuse or off track ([docs/benchmark.md](../benchmark.md)); "
        "95 % bootstrap intervals. Planned u: the median over episodes of the peak utilisation "
        "the chosen plans demanded on the ground truth.",
        "",
        "| driver | score [95 % CI] | "
        + " | ".join(sits)
        + " | passes | spins | contacts | planned u |",
        "|---|---|" + "---|" * len(sits) + "---|---|---|---|",
    ]
    for r in rows:
        a = r["aggregate"]
        sc = a["score"]
        per = {s["situation"]: s for s in a["situations"]}
        eps = r["episodes"]
        peaks = sorted(e["peak_planned_true_utilisation"] for e in eps)
        md.append(
            f"| `{r['driver']}` | **{sc['mean']:.1f}** [{sc['lo']:.1f}, {sc['hi']:.1f}] | "
            + " | ".join(f"{per[s]['score']['mean']:.1f}" if s in per else "-" for s in sits)
            + f" | {sum(e['pass_completed'] for e in eps)}/{len(eps)}"
            f" | {sum(e['spun'] for e in eps)} | {sum(e['contacts'] > 0 for e in eps)}"
            f" | {peaks[len(peaks) // 2]:.2f} |"
        )
    text = "\n".join(md) + "\n"
    with atomic_open(d / f"{sid}.md", "w") as f:
        f.write(text)
    plots.benchmark_figures(all_results, d, {}, prefix=f"{sid}-")
    return text
