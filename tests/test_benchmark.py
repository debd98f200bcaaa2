"""The benchmark suites (griprace.benchmark): a Python driver through the suite, the
executors' equivalence (one process, a process pool, a local Ray instance), bad drivers, the
results' schema, compare, the CLI and Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from griprace import ConfigError, benchmark
from griprace.cli import main

HERE = Path(__file__).resolve().parent
DRIVERS = HERE / "bench_drivers.py"
# A suite file of the tests' own: overtake-v0's two oval situations, 4 s each (most tests run
# it; about 1 s an episode).
MINI = str(HERE / "suites" / "mini.toml")
TWO = ["oval-dusty-outside", "oval-wet-patch"]

EPISODE_KEYS = {
    "suite", "situation", "index", "seed", "params", "driver", "ok", "error", "cars_ahead",
    "cars_passed", "pass_completed", "time_to_pass_s", "closest_approach_m", "contacts", "spun",
    "spin_time_s", "off_track_s", "peak_planned_true_utilisation", "peak_true_utilisation",
    "overuse_s", "time_lost_s", "progress", "distance_m", "sim_time_s", "score",
}  # fmt: skip


def _same(a: dict, b: dict) -> None:
    """Two results agree on everything but the timing."""
    assert a["episodes"] == b["episodes"]
    assert a["aggregate"] == b["aggregate"]


def test_the_shipped_suite_lists_its_situations(capsys: pytest.CaptureFixture[str]) -> None:
    suites = benchmark.list_suites()
    ov = next(s for s in suites if s["id"] == "overtake-v0")
    names = [s["name"] for s in ov["situations"]]
    assert len(names) >= 7 and set(TWO) <= set(names)
    assert any(str(s["track"]).startswith("data:") for s in ov["situations"])
    assert ov["episodes"] == 8 * len(names)
    assert main(["benchmark", "list"]) == 0
    out = capsys.readouterr().out
    assert "overtake-v0" in out and "oval-wet-patch" in out and "builtin:truth" in out


def test_a_python_driver_runs_through_the_suite(tmp_path: Path) -> None:
    spec = f"{DRIVERS}:SetupLaneKeeper"
    res = benchmark.run("overtake-v0", spec, seeds=1, situations=TWO, out=tmp_path)
    assert res["complete"] and not res["errors"]
    assert [e["situation"] for e in res["episodes"]] == TWO
    for e in res["episodes"]:
        assert set(e) == EPISODE_KEYS
        assert e["ok"] and e["driver"] == "SetupLaneKeeper"
        assert e["peak_planned_true_utilisation"] == 0.0  # no planner: nothing planned
        assert 0.0 <= e["score"] <= 100.0
        assert e["params"]["defender_cap_mps"] > 60.0
    # The same driver as a class and as an object: the same results.
    sys.path.insert(0, str(HERE))
    try:
        import bench_drivers

        by_spec = benchmark.run(MINI, spec, seeds=1)
        by_class = benchmark.run(MINI, bench_drivers.SetupLaneKeeper, seeds=1)
        by_object = benchmark.run(MINI, bench_drivers.SetupLaneKeeper(), seeds=1)
    finally:
        sys.path.remove(str(HERE))
    assert by_spec["suite"] == "mini-v0"
    _same(by_spec, by_class)
    _same(by_spec, by_object)
    # What was written: the results, the table, the pictures.
    assert benchmark.load_results(tmp_path) == json.loads((tmp_path / "results.json").read_text())
    assert "headline score" in (tmp_path / "table.txt").read_text()
    for png in ["score.png", "outcomes.png", *(f"trajectory-{s}.png" for s in TWO)]:
        assert (tmp_path / png).stat().st_size > 1000, png


def test_results_schema_and_compare(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    one = ["oval-dusty-outside"]
    a = benchmark.run("overtake-v0", "builtin:global", seeds=1, situations=one, out=tmp_path / "a")
    b = benchmark.run("overtake-v0", "builtin:gripmap", seeds=1, situations=one, out=tmp_path / "b")
    for r in (a, b):
        assert r["schema"] == benchmark.SCHEMA_VERSION
        assert r["suite"] == "overtake-v0" and r["suite_version"] == 0
        assert r["griprace_version"]
        assert r["situations"] == one
        agg = r["aggregate"]
        assert agg["episodes"] == 1 and len(agg["situations"]) == 1
        s = agg["score"]
        assert s["lo"] <= s["mean"] <= s["hi"]
        assert s["mean"] == agg["situations"][0]["score"]["mean"]
    # The paper's incident: one global model spins on the dusty outside, the GripMap does not.
    ga = {e["situation"]: e for e in a["episodes"]}
    gb = {e["situation"]: e for e in b["episodes"]}
    assert ga["oval-dusty-outside"]["spun"] and ga["oval-dusty-outside"]["score"] == 0.0
    assert not gb["oval-dusty-outside"]["spun"] and gb["oval-dusty-outside"]["score"] > 50.0
    c = benchmark.compare(tmp_path / "a", tmp_path / "b")
    assert c["a"] == "builtin:global" and c["b"] == "builtin:gripmap"
    assert c["diff"]["mean"] > 0
    other = benchmark.run(MINI, "builtin:global", seeds=1, situations=one)
    with pytest.raises(ConfigError, match="different suites"):
        benchmark.compare(a, other)
    assert main(["benchmark", "compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    assert "builtin:gripmap − builtin:global" in capsys.readouterr().out
    (tmp_path / "bad.json").write_text('{"schema": 99}')
    with pytest.raises(ConfigError, match="not a results file"):
        benchmark.load_results(tmp_path / "bad.json")
    assert main(["benchmark", "compare", str(tmp_path / "a")]) == 2


class _FakeModel:
    """Stable-Baselines3's policy interface: ``predict(obs, deterministic) -> (action, state)``
    (SB3 itself, with torch, is not in the test extra)."""

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        import numpy as np

        assert deterministic and obs.dtype == np.float32
        self.calls += 1
        return np.array([0.0, 0.3], dtype=np.float32), None


def test_a_trained_policy_drives_through_the_suite() -> None:
    from griprace.drivers import PolicyDriver

    model = _FakeModel()
    res = benchmark.run(MINI, PolicyDriver(model), seeds=1, situations=TWO[:1])
    (e,) = res["episodes"]
    assert e["ok"], e["error"]
    assert e["driver"] == "PolicyDriver" and model.calls > 10
    # A plain callable obs -> action too, with the same (float32) actions: the same record.
    import numpy as np

    act = PolicyDriver(lambda obs: np.array([0.0, 0.3], dtype=np.float32))
    same = benchmark.run(MINI, act, seeds=1, situations=TWO[:1])
    assert same["episodes"] == res["episodes"]


def test_bad_drivers_fail_their_episodes_and_the_rest_runs() -> None:
    for cls, want in [
        ("Raises", "boom in the wet"),
        ("ReturnsNaN", "must be finite"),
        ("WrongShape", "returned 3 values"),
        ("SetupRaises", "no setup today"),
        ("Peeks", "never sees the ground truth"),
    ]:
        res = benchmark.run(MINI, f"{DRIVERS}:{cls}", seeds=1)
        assert res["complete"], cls
        bad = [e for e in res["episodes"] if not e["ok"]]
        assert bad, cls
        for e in bad:
            assert want in e["error"], (cls, e["error"])
            assert e["score"] == 0.0
        assert {x["episode"] for x in res["errors"]} == {f"{e['situation']}/0" for e in bad}
        if cls == "Raises":
            # Only the wet patch raised: the dusty outside ran to its end.
            ok = [e for e in res["episodes"] if e["ok"]]
            assert [e["situation"] for e in ok] == ["oval-dusty-outside"]
    with pytest.raises(ConfigError, match="no such built-in driver"):
        benchmark.run("overtake-v0", "builtin:nope", seeds=1)
    with pytest.raises(ConfigError, match="no situation"):
        benchmark.run("overtake-v0", "builtin:truth", seeds=1, situations=["nope"])
    with pytest.raises(ConfigError, match="executor"):
        benchmark.run(MINI, "builtin:truth", seeds=1, executor="x")


def test_executors_give_the_same_results() -> None:
    one = benchmark.run(MINI, "builtin:gripmap")
    two = benchmark.run(MINI, "builtin:gripmap", workers=2)
    assert len(one["episodes"]) == 4
    _same(one, two)
    assert two["timing"]["workers"] == 2
    # Options over a baseline reach the planner (and its name).
    kw1: dict[str, Any] = {"seeds": 1, "situations": TWO[:1]}
    opt = benchmark.run(MINI, "builtin:gripmap", planner_options={"friction_filter": True}, **kw1)
    hard = benchmark.run(MINI, "builtin:hard", **kw1)
    assert opt["driver"] == "builtin:gripmap[friction_filter=True]"
    assert [e["score"] for e in opt["episodes"]] == [e["score"] for e in hard["episodes"]]
    # A Planner of one's own: a uniform θ = 0.8 belief is the cautious baseline.
    mine = benchmark.run(MINI, benchmark.Planner(belief=0.8), **kw1)
    cautious = benchmark.run(MINI, "builtin:cautious", **kw1)
    assert mine["driver"] == "planner[theta=0.8]"
    strip = [{k: v for k, v in e.items() if k != "driver"} for e in mine["episodes"]]
    assert strip == [{k: v for k, v in e.items() if k != "driver"} for e in cautious["episodes"]]
    with pytest.raises(ConfigError, match="Planner belief"):
        benchmark.Planner(belief="magic")


def test_the_ray_executor_gives_the_same_results() -> None:
    if os.environ.get("CI"):
        import ray  # CI installs the Ray extra: a missing Ray fails here
    else:
        ray = pytest.importorskip("ray")
    kw: dict[str, Any] = {"seeds": 1}
    spec = f"{DRIVERS}:SetupLaneKeeper"
    local = benchmark.run(MINI, spec, **kw)
    on_ray = benchmark.run(MINI, spec, workers=2, executor="ray", **kw)
    _same(local, on_ray)
    assert on_ray["timing"]["executor"] == "ray"
    assert not ray.is_initialized(), "the run shuts down the Ray instance it started"


def test_ctrl_c_stops_the_workers_and_keeps_finished_episodes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["benchmark", "run", MINI, "--driver", "builtin:gripmap", "--seeds", "8"]
    args += ["--workers", "2", "--out", str(out)]
    # Python's own SIGINT handler, even where the parent ignores SIGINT (a background job).
    code = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        f"from griprace.cli import main; sys.exit(main({args!r}))"
    )
    cmd = [sys.executable, "-c", code]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    t0 = time.monotonic()
    # Non-terminal progress: a line per tenth of the episodes; wait for the first one.
    for line in proc.stderr:
        if "episodes" in line or time.monotonic() - t0 > 120:
            break
    time.sleep(1.0)
    # The pool's worker processes (children of the run).
    kids = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True)
    workers = [
        int(p)
        for p in kids.stdout.split()
        if b"spawn_main" in Path(f"/proc/{p}/cmdline").read_bytes()
    ]
    assert len(workers) == 2, kids
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    res = benchmark.load_results(out)
    assert not res["complete"]
    assert 1 <= len(res["episodes"]) < 16
    assert res["suite"] == "mini-v0"
    # The pool's workers are gone with it.
    alive = [p for p in workers if Path(f"/proc/{p}").exists()]
    assert not alive, alive
