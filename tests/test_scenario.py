"""Scenarios from Python and the command line: the shipped files load and run, the Las Vegas
scenario shows the paper's result, `--json` has the documented shape, bad files fail clearly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the backport (in the test extra)
    import tomli as tomllib

import griprace
from conftest import run_cli
from griprace.scenario import Scenario, builtin_scenarios, default_data_dir

REPO = Path(__file__).resolve().parents[1]


def cli(*args: str) -> subprocess.CompletedProcess:
    """``griprace ARGS`` in this process (see ``conftest.run_cli``)."""
    return run_cli(*args)


def cli_subprocess(*args: str) -> subprocess.CompletedProcess:
    """``python -m griprace.cli ARGS``: where the process's own exit matters."""
    return subprocess.run(
        [sys.executable, "-m", "griprace.cli", *args], capture_output=True, text=True, timeout=600
    )


@pytest.fixture(scope="module")
def lvms_result():
    return Scenario.load("lvms-outside-pass").run()


def test_shipped_scenarios_are_the_files_in_tracks():
    files = sorted(p.stem for p in (REPO / "tracks" / "scenarios").glob("*.toml"))
    assert sorted(builtin_scenarios()) == files and "lvms-outside-pass" in files


def _needs_missing_data(e: Exception) -> bool:
    """A real-data track without the data here (under CI that is a failure instead)."""
    return default_data_dir() is None and not os.environ.get("CI") and "data" in str(e)


def test_each_shipped_scenario_and_variant_loads_and_runs_briefly(tmp_path):
    for name in builtin_scenarios():
        text = (REPO / "tracks" / "scenarios" / f"{name}.toml").read_text()
        # Briefly: 0.3 s simulated, a coarse raceline OCP, a five-round planner benchmark (the
        # full ones are the Rust tests' and the golden figures'). Five paired rounds, so that
        # their median ratio survives a round the other test processes preempt (two rounds of
        # two ~1 ms cycles gave 0.37 once under `make test`'s load).
        short = {"duration =": "duration = 0.3", "ds =": "ds = 20.0"}
        short |= {"rounds =": "rounds = 5", "per_round =": "per_round = 5"}
        text = "\n".join(
            next((v for k, v in short.items() if ln.startswith(k)), ln) for ln in text.splitlines()
        )
        variants = list(tomllib.loads(text).get("variant", {}))
        # Every shipped scenario also runs on another track (built-in or real data).
        assert variants, f"{name} has no variant"
        for v in [None, *variants]:
            try:
                sc = Scenario.from_toml(text, f"{name} (short)", variant=v)
            except (ValueError, OSError) as e:
                if _needs_missing_data(e):
                    continue
                raise
            assert sc.variant == v and sc.variants == variants
            res = sc.run()
            assert res["variant"] == v and [r["belief"] for r in res["runs"]] == sc.runs
            offline_only = (sc.config.get("raceline") or {}).get("flying_lap") is False
            bench = sc.config.get("planner_bench") is not None
            for r in res["runs"]:
                if (
                    offline_only
                ):  # a raceline scenario without the flying lap: the OCP's lap time only
                    assert r["sim_time"] == 0.0 and r["offline_lap_time_s"] > 0.0
                elif bench:  # a planner benchmark: cycle times, nothing simulated
                    assert r["sim_time"] == 0.0 and r["cycle_ms_with_gripmap"] > 0.0
                    assert r["overhead_ratio"] > 0.5
                else:
                    assert r["sim_time"] == pytest.approx(0.3, abs=0.02)
                assert {c["name"] for c in r["cars"]} == set(sc.cars)


def test_lvms_outside_pass_shows_the_papers_result(lvms_result):
    """The paper's thresholds: without the map a spin and plans above 1.4 of the true grip; with
    it plans within 1.0, no spin, the corner entered at least 3 m/s slower, lower on the banking
    and still behind the defender; the scenario's own expectations agree."""
    runs = {r["belief"]: r for r in lvms_result["runs"]}
    u, g = runs["uniform"], runs["gripmap"]
    assert u["spun"] and u["peak_planned_true_utilisation"] > 1.4, u
    assert not g["spun"] and g["peak_planned_true_utilisation"] <= 1.0, g
    assert g["peak_true_utilisation"] <= 1.0, g
    assert u["entry_speed_mps"] - g["entry_speed_mps"] >= 3.0, (u, g)
    assert g["turn_n_mean"] >= u["turn_n_mean"] + 1.0, (u, g)
    assert not g["passed"], g
    verdicts = Scenario.load("lvms-outside-pass").check(lvms_result)
    assert verdicts and all(v["holds"] for v in verdicts), verdicts


def _need_data() -> None:
    if default_data_dir() is None:
        if os.environ.get("CI"):
            pytest.fail("test data (../shared/data or $GRIPRACE_DATA) missing under CI")
        pytest.skip("test data missing")


def test_lvms_outside_pass_on_the_real_tum_track(tmp_path):
    """The paper's Las Vegas result on the real TUM LVMS track (variant tum): `--check` holds."""
    _need_data()
    r = cli("scenario", "run", "lvms-outside-pass", "--variant", "tum", "--check", "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    obj = json.loads(r.stdout)
    assert obj["variant"] == "tum" and obj["track"].startswith("lvms_3d")
    runs = {x["belief"]: x for x in obj["runs"]}
    assert runs["uniform"]["spun"] and not runs["gripmap"]["spun"]


def test_scenario_run_is_reproducible(lvms_result):
    again = Scenario.load("lvms-outside-pass").run(["gripmap"])
    assert again["runs"][0] == [r for r in lvms_result["runs"] if r["belief"] == "gripmap"][0]


def test_cli_json_has_the_documented_shape(tmp_path):
    r = cli("scenario", "run", "lvms-outside-pass", "--json", "--out", str(tmp_path), "--no-plots")
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert obj["scenario"] == "lvms-outside-pass"
    assert [x["belief"] for x in obj["runs"]] == ["uniform", "gripmap"]
    for x in obj["runs"]:
        assert isinstance(x["spun"], bool) and isinstance(x["passed"], bool)
        assert isinstance(x["peak_true_utilisation"], float) and isinstance(
            x["entry_speed_mps"], float
        )
        assert "cars" not in x  # the logs go to the file
    full = json.loads((tmp_path / "lvms-outside-pass.json").read_text())
    assert len(full["runs"][0]["cars"][0]["t"]) > 100


def test_cli_check_and_demo_write_plots(tmp_path):
    r = cli("demo", "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "reproduced" in r.stdout and "NOT" not in r.stdout
    # The table shows the file's metrics.report, in order, and nothing else.
    rows = [ln.split()[0] for ln in r.stdout.splitlines()[2:] if ln and not ln.startswith("paper")]
    assert rows == [
        "spun",
        "spin_time",
        "peak_true_utilisation",
        "peak_planned_true_utilisation",
        "entry_speed_mps",
        "turn_n_min",
        "turn_n_mean",
        "passed",
        "position_end",
    ], r.stdout
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 5 and all((tmp_path / p).read_bytes()[:4] == b"\x89PNG" for p in pngs)
    r = cli("scenario", "run", "lvms-outside-pass", "--belief", "gripmap", "--check")
    # The file's [[expect]] tables need both runs: the uniform ones fail without it.
    assert r.returncode == 1 and "uniform" in r.stderr and "not in the results" in r.stderr


def test_cli_list_and_unknown_names():
    r = cli("scenario", "list")
    assert r.returncode == 0 and "lvms-outside-pass" in r.stdout
    # The list reads the files alone (no track loaded, no raceline solved).
    from griprace._core import scenario_info

    info = scenario_info("yas-lap", "road-course")
    assert (info["name"], info["track"], info["runs"]) == (
        "yas-lap",
        "road_course",
        ["uniform", "gripmap"],
    )
    assert info["variants"] == ["road-course"]
    with pytest.raises(ValueError, match="moon"):
        scenario_info("yas-lap", "moon")
    with pytest.raises(ValueError, match="no-such"):
        scenario_info("no-such")
    assert "--variant road-course" in r.stdout and "track road_course" in r.stdout
    r = cli("scenario", "run", "lvms-outside-pass", "--variant", "moon")
    assert r.returncode == 2 and 'no variant "moon"' in r.stderr
    r = cli("scenario", "run", "no-such-scenario")
    assert r.returncode == 2 and "no-such-scenario" in r.stderr
    r = cli("scenario", "run", "lvms-outside-pass", "--belief", "psychic")
    assert r.returncode == 2 and "psychic" in r.stderr


def test_truth_line_is_the_line_the_truth_is_built_around():
    """``truth_around``: the ground truth is a plateau of full grip around the uniform run's
    raceline (θ = 1 on it, the floor 0.75 more than half-width + fall-off = 5.5 m off it), and
    ``Scenario.truth_line`` is that raceline; a scenario without it has none."""
    text = (REPO / "tracks" / "scenarios" / "yas-lap.toml").read_text()
    assert "\nds = 4.0\n" in text and 'truth_around = "uniform"' in text
    sc = Scenario.from_toml(text.replace("\nds = 4.0\n", "\nds = 20.0\n"), "yas", "road-course")
    line = sc.truth_line
    assert line is not None and line["run"] == "uniform"
    assert line["status"] in ("optimal", "acceptable") and line["lap_time_s"] > 0.0
    s, n = line["s"], line["n"]
    assert np.ptp(n) > 4.0  # a racing line, not the centre line
    truth = sc.truth
    on = truth.lookup(s, n)
    off = truth.lookup(s, n + np.where(n < 0.0, 6.0, -6.0))
    assert np.all(on == 1.0), on.min()
    assert np.all(off == 0.75), off.max()
    assert Scenario.load("lvms-outside-pass").truth_line is None


def test_cli_runs_a_variant_with_flying_laps(tmp_path):
    """yas-lap's built-in road-course variant (no data needed): the offline raceline and a
    flying lap under each belief; the variant is named in the JSON and the output files. The
    GripMap's lap is faster offline and on the ground truth, and neither run spins. The file
    with 8 m raceline nodes instead of its 4 m (the 4 m comparison, on the real Yas Marina data,
    is the Rust scenario test's)."""
    text = (REPO / "tracks" / "scenarios" / "yas-lap.toml").read_text()
    assert "\nds = 4.0\n" in text
    path = tmp_path / "yas-lap.toml"
    path.write_text(text.replace("\nds = 4.0\n", "\nds = 8.0\n"))
    out = tmp_path / "out"
    r = cli("scenario", "run", str(path), "--variant", "road-course", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert (obj["scenario"], obj["variant"], obj["track"]) == (
        "yas-lap",
        "road-course",
        "road_course",
    )
    runs = {x["belief"]: x for x in obj["runs"]}
    u, g = runs["uniform"], runs["gripmap"]
    assert g["offline_lap_time_s"] < u["offline_lap_time_s"]
    assert not u["spun"] and not g["spun"]
    assert g["flying_lap_time_s"] < u["flying_lap_time_s"]
    for x in (u, g):  # the flying lap is close to the offline line's time
        assert 1.0 <= x["flying_lap_time_s"] / x["offline_lap_time_s"] < 1.05, x
    assert (out / "yas-lap.road-course.json").is_file()
    assert (out / "yas-lap.road-course_speed.png").is_file()


def test_a_raising_sim_progress_stops_the_run_at_once():
    """``sim_progress`` raising ends the run at its next step with that exception: a Python
    driver of the ego sees a second of the run, not the whole of it."""
    calls = []

    def ego(obs, info):
        calls.append(info.get("t"))
        return np.zeros(2, dtype=np.float32)

    def broke(name, t):
        raise RuntimeError("sim progress broke")

    sc = Scenario.load("lvms-outside-pass")
    with pytest.raises(RuntimeError, match="sim progress broke"):
        sc.run(["uniform"], sim_progress=broke, drivers={"ego": ego})
    assert 0 < len(calls) < 50, len(calls)


def test_progress_bar_on_a_terminal_and_lines_otherwise():
    import io
    import time

    from griprace.cli import _Progress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty, log = Tty(), io.StringIO()
    for stream in (tty, log):
        with _Progress("sc", 10.0, stream, tick=0.01) as p:
            p.run("run 'a'", 0, 2)
            p.sim("a", 5.0)
            assert p.line().startswith(
                "[1/2] sc: run 'a' [" + "#" * 15 + "." * 15 + "]    5.0/10.0 s  ("
            )
            time.sleep(0.05)  # the ticker redraws meanwhile
            p.run("run 'b'", 1, 2)
            p.sim("b", 10.0)
    out = tty.getvalue()
    assert out.count("\r\033[K[1/2] sc: run 'a'") >= 2  # redrawn by the ticker
    assert "[" + "#" * 30 + "]   10.0/10.0 s" in out and out.endswith("\n")
    assert log.getvalue() == "[1/2] sc: run 'a' ...\n[2/2] sc: run 'b' ...\n"  # no bar in logs
    # Without simulated time (an OCP, a benchmark): the task and its elapsed time only.
    p = _Progress("raceline", None, Tty())
    p.run("minimum-lap-time OCP on ring")
    assert p.line().startswith("raceline: minimum-lap-time OCP on ring  (") and p.line().endswith(
        " s)"
    )


def test_variants_from_python():
    sc = Scenario.load("yas-lap", variant="road-course")
    assert (
        sc.variant == "road-course"
        and "road-course" in sc.variants
        and sc.track.name == "road_course"
    )
    with pytest.raises(ValueError, match="no variant"):
        Scenario.load("yas-lap", variant="nope")


GOOD = """
name = "t"
version = 1
track = "lvms_oval"
duration = 1.0
[truth]
kind = "uniform"
theta = 1.0
[[car]]
name = "a"
start = { s = 100.0, n = 0.0, speed = 40.0 }
[[run]]
name = "r"
"""


@pytest.mark.parametrize(
    ("edit", "exc", "needles"),
    [
        (
            ("duration = 1.0", "duration = 1.0\ncolour = 3"),
            griprace.TrackError,
            ["bad.toml:6:", "colour"],
        ),
        (("speed = 40.0", "speed = 400.0"), griprace.ConfigError, ["start.speed"]),
        (("n = 0.0", "n = 30.0"), ValueError, ["off the track"]),
        (('name = "r"', 'name = "r"\nbeliefs = { b = "truth" }'), griprace.ConfigError, ["no car"]),
        (
            ('track = "lvms_oval"', 'track = "nowhere.csv"'),
            griprace.DataNotFoundError,
            ["nowhere.csv"],
        ),
        (("theta = 1.0", "theta = 1.0\npeak = 2.0"), griprace.TrackError, ["peak"]),
        (
            ("speed = 40.0 }", "speed = 40.0 }\nline_offset = 8.0"),
            ValueError,
            ["line_offset = 8", "7.50"],
        ),
    ],
)
def test_malformed_scenarios_are_rejected(edit, exc, needles):
    with pytest.raises(exc) as e:
        Scenario.from_toml(GOOD.replace(*edit), "bad.toml")
    for n in needles:
        assert n in str(e.value), str(e.value)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        Scenario.load(tmp_path / "absent.toml")
    assert griprace.ScenarioCore is not None


class LaneKeeperCounting(griprace.drivers.LaneKeeper):
    """The shipped lane keeper, counting its calls."""

    def __init__(self) -> None:
        super().__init__(n_ref=6.5, v_ref=70.0)
        self.calls = 0
        self.spec: dict = {}

    def reset(self, spec: dict) -> None:
        super().reset(spec)
        self.spec = spec

    def act(self, obs, info):
        self.calls += 1
        assert obs.dtype.name == "float32" and obs.shape == (len(self.spec["obs_names"]),)
        assert info["car"] == "ego" and info["index"] == 0 and info["t"] >= 0.0
        return super().act(obs, info)


def test_a_python_driver_drives_a_scenario_car_with_the_full_metrics(lvms_result):
    sc = Scenario.load("lvms-outside-pass")
    drv = LaneKeeperCounting()
    res = sc.run(["gripmap"], drivers={"ego": drv})
    r = res["runs"][0]
    built_in = [x for x in lvms_result["runs"] if x["belief"] == "gripmap"][0]
    assert set(r) == set(built_in)  # the same metrics whoever drives
    assert res["drivers"] == {"ego": "LaneKeeperCounting"}
    assert r["plan_cycles"] == 0 and built_in["plan_cycles"] > 0
    assert not r["spun"] and r["sim_time"] == pytest.approx(sc.config["duration"])
    assert r["turn_n_min"] > 4.5 and r["mean_speed_mps"] > 60.0  # it kept its lane
    # Called every planning period (0.1 s) of the 10 s run, never with the truth.
    assert drv.calls == pytest.approx(100, abs=1)
    assert not any(n.startswith("truth.") for n in drv.spec["obs_names"])
    # A callable works as well; the same driver gives the same numbers.
    keeper = griprace.drivers.LaneKeeper(n_ref=6.5, v_ref=70.0)
    keeper.reset({"obs_names": drv.spec["obs_names"]})
    again = sc.run(["gripmap"], drivers={"ego": keeper.act})["runs"][0]
    assert again["peak_true_utilisation"] == r["peak_true_utilisation"]


class Boom(RuntimeError):
    pass


def test_a_driver_exception_stops_the_run_and_writes_nothing(tmp_path):
    sc = Scenario.load("lvms-outside-pass")

    def failing(obs, info):
        if info["t"] > 0.5:
            raise Boom("the driver gave up")
        return (0.0, 0.5)

    with pytest.raises(Boom, match="gave up"):
        sc.run(drivers={"ego": failing})
    with pytest.raises(griprace.InvalidInputError, match=r"\[-1, 1\]"):
        sc.run(["gripmap"], drivers={"ego": lambda obs, info: (3.0, 0.0)})
    with pytest.raises(TypeError, match="two floats"):
        sc.run(["gripmap"], drivers={"ego": lambda obs, info: "left"})
    with pytest.raises(griprace.ConfigError, match="nobody"):
        sc.run(drivers={"nobody": failing})
    # From the command line: a driver module that raises leaves no result behind.
    mod = tmp_path / "mydrivers.py"
    mod.write_text(
        "class Fails:\n"
        "    def act(self, obs, info):\n"
        "        raise RuntimeError('driver failed on purpose')\n"
    )
    out = tmp_path / "out"
    r = cli_subprocess(
        "scenario", "run", "lvms-outside-pass", "--driver", f"ego={mod}:Fails", "--out", str(out)
    )
    assert r.returncode != 0 and "driver failed on purpose" in r.stderr
    assert not out.exists() or not any(out.iterdir())
    r = cli("scenario", "run", "lvms-outside-pass", "--driver", "ego=no_such_module:X")
    assert r.returncode == 2 and "no_such_module" in r.stderr


def test_cli_driver_option_runs_the_lane_keeper(tmp_path):
    r = cli(
        "scenario",
        "run",
        "lvms-outside-pass",
        "--belief",
        "gripmap",
        "--driver",
        "ego=griprace.drivers:LaneKeeper",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert obj["drivers"] == {"ego": "LaneKeeper"} and obj["runs"][0]["plan_cycles"] == 0


def test_expectations_are_the_files_and_checked_in_rust(lvms_result):
    sc = Scenario.load("lvms-outside-pass")
    assert sc.kind == "race" and len(sc.expectations) == 8
    verdicts = sc.check(lvms_result)
    assert len(verdicts) == 8 and all(v["holds"] for v in verdicts), verdicts
    # Flip a result: the check names what failed.
    bad = json.loads(json.dumps(lvms_result))
    for r in bad["runs"]:
        if r["belief"] == "gripmap":
            r["peak_true_utilisation"] = 1.2
    failed = [v for v in sc.check(bad) if not v["holds"]]
    assert len(failed) == 1 and "peak_true_utilisation = 1.2" in failed[0]["detail"]
    # A difference to another run (`diff_to`): the same entry speed as without the map fails.
    same = json.loads(json.dumps(lvms_result))
    runs = {r["belief"]: r for r in same["runs"]}
    runs["gripmap"]["entry_speed_mps"] = runs["uniform"]["entry_speed_mps"]
    failed = [v for v in sc.check(same) if not v["holds"]]
    assert len(failed) == 1 and "entry_speed_mps − uniform's = 0.0000" in failed[0]["detail"]
    with pytest.raises(griprace.ConfigError, match="diff_to"):
        expect = '[[expect]]\nrun = "r"\nmetric = "sim_time"\ndiff_to = "nope"\nmax = 1.0\n'
        Scenario.from_toml(GOOD + expect, "bad.toml")
    text = GOOD + '[[expect]]\nrun = "r"\nmetric = "no_such_metric"\nmax = 1.0\n'
    with pytest.raises(griprace.ConfigError, match="no_such_metric"):
        Scenario.from_toml(text, "bad.toml")


def test_errors_are_griprace_errors_and_keep_their_builtin_bases():
    assert issubclass(griprace.ConfigError, ValueError)
    assert issubclass(griprace.DataNotFoundError, FileNotFoundError)
    assert issubclass(griprace.GripRaceIOError, OSError)
    for cls in (griprace.ConfigError, griprace.TrackError, griprace.SolverError):
        assert issubclass(cls, griprace.GripRaceError)
    with pytest.raises(griprace.ConfigError, match="n_cars"):
        griprace.GripRaceEnv(n_cars=0)
    with pytest.raises(griprace.ConfigError, match="action_mode"):
        griprace.GripRaceEnv(action_mode="fly")  # type: ignore[arg-type]
    with pytest.raises(griprace.DataNotFoundError):
        griprace.Track.from_file("/no/such/track.csv")
