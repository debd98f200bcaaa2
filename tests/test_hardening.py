"""Hostile and careless input: tiny files that claim huge sizes, absurd numbers, interrupts,
threads, seeds. Each case is a regression test of a failure found by trying to break the package
(see docs/errors.md): the expected clean error, or the fixed behaviour."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import griprace
from griprace import GripMap, Track
from griprace.scenario import Scenario

BUILTIN = Path(__file__).resolve().parent.parent / "tracks"
LVMS = (BUILTIN / "scenarios" / "lvms-outside-pass.toml").read_text()
# The Las Vegas pass made long on any machine: 300 simulated seconds instead of 10 (the shipped
# run takes about 1 s on a slow machine, shorter than the interrupt tests wait before the signal).
LONG_LVMS = LVMS.replace("\nduration = 10.0\n", "\nduration = 300.0\n")
assert LONG_LVMS != LVMS, "lvms-outside-pass.toml no longer has `duration = 10.0`"


def run_py(code: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


# -- 1. tiny files that used to abort the process or reserve gigabytes ------------------------


def test_a_racetrack_database_csv_with_huge_coordinates_is_refused(tmp_path):
    p = tmp_path / "huge.csv"
    p.write_text(
        "# x_m,y_m,w_tr_right_m,w_tr_left_m\n0,0,5,5\n1e9,0,5,5\n1e9,1e9,5,5\n0,1e9,5,5\n0,0,5,5\n"
    )
    with pytest.raises(griprace.TrackError, match=r"huge.csv:3: column x_m: value 1e9"):
        Track.from_file(str(p))


def test_a_procedural_track_of_absurd_length_is_refused(tmp_path):
    text = (BUILTIN / "road_course.toml").read_text()
    for field in ("length", "radius"):
        bad = text.replace(f"{field} = ", f"{field} = 1e12 # ", 1)
        p = tmp_path / f"{field}.toml"
        p.write_text(bad)
        with pytest.raises(griprace.TrackError, match=rf"`{field}` = 1000000000000 must be > 0"):
            Track.from_file(str(p))


def test_a_gripmap_header_claiming_a_huge_grid_is_refused_before_allocating(tmp_path, oval):
    p = tmp_path / "big.json"
    p.write_text(
        json.dumps(
            {
                "format": "griprace.gripmap",
                "version": 1,
                "track": oval.name,
                "s_max": oval.length,
                "s_dim": 134217728,
                "n_dim": 4,
                "w_max": 10.0,
                "channels": ["theta"],
                "theta": [],
            }
        )
    )
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="memory budget"):
        GripMap.load(str(p))
    assert time.perf_counter() - t0 < 1.0  # refused, not allocated and filled


def test_grids_beyond_the_memory_budget_are_errors(oval):
    with pytest.raises(ValueError, match="memory budget"):
        GripMap.uniform(oval, 10**8, 4)
    with pytest.raises(ValueError, match="too large for this grid"):
        GripMap.random_field(oval, 200, 4, corr_length=1e300, seed=1)


# -- 2. panics never reach Python --------------------------------------------------------------


TUM_COLUMNS = [
    ("s_m", "s"), ("x_m", "x"), ("y_m", "y"), ("z_m", "z"), ("theta_rad", "theta"),
    ("mu_rad", "mu"), ("phi_rad", "phi"), ("dtheta_radpm", "dtheta"), ("dmu_radpm", "dmu"),
    ("dphi_radpm", "dphi"), ("w_tr_right_m", "w_right"), ("w_tr_left_m", "w_left"),
    ("omega_x_radpm", "omega_x"), ("omega_y_radpm", "omega_y"), ("omega_z_radpm", "omega_z"),
]  # fmt: skip


def write_tum(path: Path, nodes: dict, scale: float = 1.0, edit=None) -> Path:
    cols = {name: np.array(nodes[key], dtype=float) for name, key in TUM_COLUMNS}  # copies
    if edit:
        edit(cols)
    rows = [",".join(name for name, _ in TUM_COLUMNS)]
    for k in range(len(cols["s_m"])):
        rows.append(",".join(repr(float(cols[name][k] * scale)) for name, _ in TUM_COLUMNS))
    path.write_text("\n".join(rows) + "\n")
    return path


def test_tum_files_with_absurd_numbers_are_refused_not_a_panic(tmp_path, oval):
    nodes = oval.nodes()
    ok = Track.from_file(str(write_tum(tmp_path / "ok.csv", nodes)))
    assert abs(ok.length - oval.length) < 1e-6
    # Every number × 1e150 used to load (2.5e153 m) and panic in the raceline OCP.
    with pytest.raises(griprace.TrackError, match="implausible"):
        Track.from_file(str(write_tum(tmp_path / "big.csv", nodes, 1e150)))
    # A track of 2.5e-147 m gave a lap time of 0 s.
    with pytest.raises(griprace.TrackError, match="implausible"):
        Track.from_file(str(write_tum(tmp_path / "tiny.csv", nodes, 1e-150)))

    def one_row(col: str):
        def edit(c):
            c[col][3] = 1e308

        return edit

    for col in ("x_m", "omega_z_radpm"):
        p = write_tum(tmp_path / f"{col}.csv", nodes, edit=one_row(col))
        with pytest.raises(
            griprace.TrackError, match=rf"{col}.csv:5: column {col}: value 1e308 is implausible"
        ):
            Track.from_file(str(p))


def test_internal_errors_are_griprace_errors():
    assert issubclass(griprace.InternalError, griprace.GripRaceError)
    assert issubclass(griprace.InternalError, RuntimeError)


# -- 3. Ctrl-C stops long calls promptly -------------------------------------------------------


def interrupt_after(code: str, delay: float) -> tuple[subprocess.CompletedProcess, float]:
    """Runs `code` in a child, sends SIGINT after `delay` s; the child's result and how long it
    took to end after the signal."""
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(code)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "started"
    time.sleep(delay)
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), (
        time.perf_counter() - t0
    )


def sigint_child(call: str, setup: str = "") -> str:
    """A child program for `interrupt_after`: runs `setup`, prints "started", runs `call`; its
    SIGINT handler notes when Python saw the signal (the core polls every 20 ms) and raises
    KeyboardInterrupt, and the child prints how long after that the call returned (exit 130)."""
    return "\n".join(
        [
            "import signal, sys, time, griprace, griprace.scenario",
            "seen = []",
            "def on_sigint(signum, frame):",
            "    seen.append(time.perf_counter())",
            "    raise KeyboardInterrupt",
            "signal.signal(signal.SIGINT, on_sigint)",
            setup,
            'print("started", flush=True)',
            "try:",
            f"    {call}",
            "except KeyboardInterrupt as e:",
            '    print("interrupted:", e, "after", time.perf_counter() - seen[0], flush=True)',
            "    sys.exit(130)",
            'print("finished", flush=True)',
        ]
    )


@pytest.mark.parametrize(
    "call",
    [
        # A raceline solve of the oval. The solver checks once per iteration (tens of ms at
        # ds = 4 m); its own set-up, ordering and symbolic factorisation, has no check (see the
        # next test).
        "griprace.optimize_raceline(griprace.Track.builtin('lvms_oval'), ds=4.0, tol=1e-14)",
        # A long scenario run.
        f"griprace.scenario.Scenario.from_toml({LONG_LVMS!r}).run()",
        # The g-g-g-v generation.
        "griprace.generate_gg(n_alpha=400)",
    ],
    ids=["raceline", "scenario", "gg"],
)
def test_ctrl_c_interrupts_a_long_call_within_half_a_second(call):
    # The call must return within 0.5 s of Python seeing the signal.
    code = sigint_child(call)
    r, took = interrupt_after(code, 1.5)
    assert "PanicException" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert r.returncode == 130 and "interrupted" in r.stdout, (r.returncode, r.stdout, r.stderr)
    stopped_after = float(r.stdout.split("after")[-1])
    assert stopped_after < 0.5, r.stdout
    # From the signal to the process gone: the 0.5 s above, plus what cannot be interrupted
    # (the OCP solver's own set-up) and the interpreter's exit, on a loaded machine too.
    assert took < 5.0, took


def test_ctrl_c_during_the_solvers_set_up_returns_promptly_and_writes_nothing(tmp_path):
    """The OCP solver's set-up (ordering, symbolic factorisation: about a second on the road
    course at 0.5 m nodes) has no interrupt check: the call is left to stop at its first one in
    the background, Python gets the KeyboardInterrupt within 0.5 s, and no CSV is written."""
    out = tmp_path / "line.csv"
    code = sigint_child(
        f"griprace.optimize_raceline(track, ds=0.5, out={str(out)!r})",
        setup='track = griprace.Track.builtin("road_course")',
    )
    r, _ = interrupt_after(code, 0.2)
    assert r.returncode == 130 and "in the background" in r.stdout, (r.stdout, r.stderr)
    assert float(r.stdout.split("after")[-1]) < 0.5, r.stdout
    assert "PanicException" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


def test_a_call_after_an_interrupt_runs_normally():
    code = """
        import signal, threading, griprace
        # Python's own handler, even where the parent ignores SIGINT (a background job)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        t = griprace.Track.builtin("lvms_oval")
        threading.Timer(1.5, lambda: signal.raise_signal(signal.SIGINT)).start()
        try:
            griprace.optimize_raceline(t, ds=4.0, tol=1e-14)
        except KeyboardInterrupt:
            pass
        r = griprace.optimize_raceline(t, ds=5.0)
        print("ok", r["lap_time_s"] > 0)
    """
    r = run_py(code)
    assert r.returncode == 0 and "ok True" in r.stdout, r.stderr


# -- 4. atomic writes --------------------------------------------------------------------------


def test_gripmap_save_replaces_the_file_atomically(tmp_path, oval):
    p = tmp_path / "m.json"
    GripMap.uniform(oval, 50, 4, theta=0.9).save(str(p))
    before = p.read_bytes()
    GripMap.uniform(oval, 50, 4, theta=0.8).save(str(p))
    assert p.read_bytes() != before and GripMap.load(str(p)).lookup(10.0, 0.0) == 0.8
    assert [q.name for q in tmp_path.iterdir()] == ["m.json"]  # no temporary file left
    assert oct(p.stat().st_mode & 0o777) == "0o644"


# -- 6. bad input accepted or wrong results ----------------------------------------------------


def test_the_seed_changes_the_start_and_vector_envs_differ():
    env = gym.make("GripRace-v0", n_cars=1)
    starts = {tuple(env.reset(seed=s)[0][:4].round(4)) for s in (0, 1, 3, 5, 12345)}
    assert len(starts) == 5
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    assert np.array_equal(a, b)  # same seed, same start
    envs = gym.make_vec("GripRace-v0", num_envs=4, n_cars=1)
    obs, _ = envs.reset(seed=0)
    assert len({tuple(o[:4].round(4)) for o in obs}) == 4
    plain = gym.make("GripRace-v0", n_cars=1, start_jitter=[0.0, 0.0, 0.0])
    assert np.array_equal(plain.reset(seed=0)[0], plain.reset(seed=1)[0])


def test_theta_zero_cannot_be_driven_on():
    # A map may hold θ = 0; a world's truth or belief may not (the reward was -inf).
    zero: Any = {"kind": "uniform", "theta": 0.0}
    for key in ("truth", "belief"):
        with pytest.raises(ValueError, match=r"cannot drive below θ = 0.05"):
            gym.make("GripRace-v0", n_cars=1, **{key: zero})


def load_text(tmp_path: Path, text: str) -> Scenario:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return Scenario.load(str(p))


def edited(old: str, new: str) -> str:
    assert old in LVMS, old
    return LVMS.replace(old, new, 1)


def test_scenario_limits(tmp_path):
    with pytest.raises(ValueError, match=r"dt = 0\.0+1 must lie in \[0.0001, 0.1\]"):
        load_text(tmp_path, edited("duration = 10.0", "duration = 10.0\ndt = 1e-12"))
    with pytest.raises(ValueError, match="pair"):
        load_text(tmp_path, edited("turn = [1470.0, 2120.0]", "turn = [1470.0, 2120.0, 3.0]"))


def test_two_cars_on_one_spot_are_refused(tmp_path):
    with pytest.raises(ValueError, match="overlaps"):
        load_text(
            tmp_path,
            edited("start = { s = 1365.0, n = 6.5", "start = { s = 1345.0, n = 6.5"),
        )


def test_a_bad_belief_in_a_later_run_fails_at_load(tmp_path):
    late = 'beliefs = { ego = { kind = "file", path = "absent.json" } }'
    text = LVMS + f'\n[[run]]\nname = "late"\n{late}\n'
    with pytest.raises(FileNotFoundError, match=r'run "late" belief of "ego"'):
        load_text(tmp_path, text)


def test_bench_rounds_zero_is_an_error(data_dir):
    with pytest.raises(ValueError, match=r"rounds = 0 must lie in \[1, 100000\]"):
        griprace.bench_planner(
            griprace.Track.builtin("lvms_oval"), str(data_dir / "gg" / "dallaraAV21"), rounds=0
        )


def test_num_envs_must_be_whole_and_actions_real():
    with pytest.raises(griprace.ConfigError, match="num_envs"):
        gym.make_vec("GripRace-v0", num_envs=1.5, n_cars=1)  # type: ignore[arg-type]
    env = gym.make("GripRace-v0", n_cars=1)
    env.reset(seed=0)
    with pytest.raises(griprace.InvalidInputError, match="real numbers"):
        env.step(np.array([0.1 + 1j, 0.2]))


def test_two_threads_on_one_env_get_a_clear_error():
    env = gym.make("GripRace-v0").unwrapped  # three cars, two planners: slow steps
    env.reset(seed=0)
    errors: list[BaseException] = []

    def hammer() -> None:
        try:
            for _ in range(200):
                env.step(np.array([0.0, 0.3]))
        except BaseException as e:  # noqa: BLE001 - collected for the assertion
            errors.append(e)

    threads = [threading.Thread(target=hammer) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    busy = [e for e in errors if "in use by another thread" in str(e)]
    assert busy and all(isinstance(e, griprace.InvalidInputError) for e in busy), errors


def test_a_utf8_bom_does_not_change_the_format(tmp_path, oval):
    p = tmp_path / "bom.csv"
    xs = [100 * np.cos(a) for a in np.linspace(0, 2 * np.pi, 41)]
    ys = [100 * np.sin(a) for a in np.linspace(0, 2 * np.pi, 41)]
    rows = "\n".join(f"{x:.6f},{y:.6f},6,6" for x, y in zip(xs, ys, strict=True))
    p.write_text("\ufeff# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + rows + "\n", encoding="utf-8")
    t = Track.from_file(str(p))
    assert abs(t.length - 2 * np.pi * 100) < 5.0


def test_a_shuffled_centre_line_is_refused(tmp_path):
    xs = [100 * np.cos(a) for a in np.linspace(0, 2 * np.pi, 41)][:-1]
    ys = [100 * np.sin(a) for a in np.linspace(0, 2 * np.pi, 41)][:-1]
    order = list(range(40))
    order[5], order[25] = order[25], order[5]
    rows = "\n".join(f"{xs[i]:.6f},{ys[i]:.6f},6,6" for i in order)
    p = tmp_path / "shuffled.csv"
    p.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + rows + "\n")
    with pytest.raises(griprace.TrackError, match="crosses itself"):
        Track.from_file(str(p))


def test_a_line_turning_tighter_than_the_road_is_wide_is_refused(tmp_path):
    """A reference line of radius 8 m on a road 10 m wide to each side: the Frenet frame folds
    7 m inside the inner edge (1 − n·Ω_z = 0 at n = 8 m), within reach of a car's centre. At
    radius 12 m it stays regular up to the edge less a car's half width, and loads."""

    def circle(radius: float, name: str) -> Path:
        a = np.linspace(0, 2 * np.pi, 81)
        rows = "\n".join(f"{radius * np.cos(t):.6f},{radius * np.sin(t):.6f},10,10" for t in a[:-1])
        p = tmp_path / name
        p.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + rows + "\n")
        return p

    tight = r"turns tighter than the road is wide.*radius 8\.\d+ m"
    with pytest.raises(griprace.TrackError, match=tight):
        Track.from_file(str(circle(8.0, "tight.csv")))
    assert abs(Track.from_file(str(circle(12.0, "wide.csv"))).length - 24 * np.pi) < 1.0


def test_a_fifo_is_refused_not_read(tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="not a regular file"):
        Track.from_file(str(fifo))


def test_interrupt_stops_long_calls_running_in_other_threads():
    """What Ctrl-C does on the main thread, `griprace._core.interrupt()` does from any thread
    (dataset collection with workers uses it): every running long call stops."""
    from griprace._core import interrupt

    caught: list[BaseException] = []
    # Each run signals once it simulates: an interrupt before a long call starts is cleared by
    # it (a loaded machine can take over a second to load and prepare the scenario).
    simulating = [threading.Event() for _ in range(2)]

    def long_run(k: int) -> None:
        try:
            Scenario.from_toml(LONG_LVMS).run(sim_progress=lambda _n, _t: simulating[k].set())
        except BaseException as e:  # noqa: BLE001 - collected for the assertion
            caught.append(e)

    threads = [threading.Thread(target=long_run, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    assert all(e.wait(timeout=120) for e in simulating), "the runs never started simulating"
    t0 = time.perf_counter()
    interrupt()
    for t in threads:
        t.join(timeout=30)
    assert time.perf_counter() - t0 < 0.5
    assert len(caught) == 2 and all(isinstance(e, KeyboardInterrupt) for e in caught), caught
    assert "runs finished" in str(caught[0])
    # The next call runs normally.
    assert Scenario.load("lvms-outside-pass").run(["gripmap"])["runs"][0]["sim_time"] > 0
