"""The command line (`griprace map`, `griprace tracks`, ...), run in this process
(`conftest.run_cli`); the entry points (`python -m griprace`, `python -m griprace.cli`, the
console script) in subprocesses. `demo` and `scenario` are in test_scenario.py."""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import pytest

import griprace
from conftest import run_cli

SUMMARY_KEYS = [
    "track",
    "length",
    "width",
    "banking",
    "z",
    "grid",
    "ds, dn",
    "theta",
    "memory",
    "wrote",
]


def run(*args: str, module: str | None = None) -> subprocess.CompletedProcess:
    """``griprace ARGS``: in this process, or with ``module`` as ``python -m MODULE ARGS``."""
    if module is None:
        return run_cli(*args)
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def png_size(path: Path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_map(tmp_path):
    out = tmp_path / "tmp" / "x.png"
    r = run("map", "--out", str(out))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    starts = [ln.split("  ")[0].strip() for ln in lines if not ln.startswith(" ")]
    for key in SUMMARY_KEYS:
        assert key in starts, (key, r.stdout)
    text = r.stdout
    track = griprace.Track.builtin("lvms_oval")
    assert re.search(r"^track\s+lvms_oval$", text, re.M)
    assert f"{track.length:.3f} m" in text
    # the demo map: plateau peak 1.0, low-grip zone 0.5
    m = re.search(r"^theta\s+([0-9.]+) \.\. ([0-9.]+)$", text, re.M)
    assert m, text
    assert float(m.group(1)) == pytest.approx(0.5, abs=1e-3)
    assert float(m.group(2)) == pytest.approx(1.0, abs=1e-3)
    assert re.search(r"^grid\s+\d+ x 64 cells", text, re.M)
    assert "Cartesian" in text and "% saved" in text
    assert png_size(out) == (1200, 900)


def test_map_options(tmp_path):
    out = tmp_path / "rc.png"
    r = run(
        "map",
        "--track",
        "road_course",
        "--out",
        str(out),
        "--s-dim",
        "500",
        "--n-dim",
        "10",
        "--width",
        "400",
        "--height",
        "300",
    )
    assert r.returncode == 0, r.stderr
    assert re.search(r"^track\s+road_course$", r.stdout, re.M)
    assert re.search(r"^grid\s+500 x 20 cells", r.stdout, re.M)
    assert png_size(out) == (400, 300)


def test_tracks():
    r = run("tracks")
    assert r.returncode == 0, r.stderr
    names = [ln.split()[0] for ln in r.stdout.splitlines() if ln.strip()]
    assert names == griprace.builtin_tracks()


def test_python_m_griprace():
    for module in ("griprace", "griprace.cli"):
        r = run("tracks", module=module)
        assert r.returncode == 0, r.stderr
        assert "lvms_oval" in r.stdout
    r = run("map", "--s-dim", "-5", module="griprace.cli")  # a usage error's exit code
    assert r.returncode == 2 and "out of range" in r.stderr and "Traceback" not in r.stderr


def test_unknown_track_fails_cleanly(tmp_path):
    r = run("map", "--track", "atlantis", "--out", str(tmp_path / "a.png"))
    assert r.returncode == 2
    assert "atlantis" in r.stderr
    assert "Traceback" not in r.stderr


def test_no_command_is_usage_error():
    r = run()
    assert r.returncode == 2
    assert "usage" in r.stderr


def test_console_script_installed():
    script = Path(sys.executable).with_name("griprace")
    if not script.exists():
        msg = f"console script not found next to {sys.executable}"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    r = subprocess.run([str(script), "tracks"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "lvms_oval" in r.stdout


@pytest.mark.parametrize(
    "args, needle",
    [
        (["map", "--s-dim", "-5"], "--s-dim: -5 is out of range [1, 1000000]"),
        (["map", "--s-dim", "100000000"], "out of range"),
        (["gg", "--n-alpha", "-1"], "--n-alpha: -1 is out of range"),
        (["gg", "--threads", "-3"], "--threads: -3 is out of range"),
        (["raceline", "--max-iter", "-1"], "--max-iter: -1 is out of range"),
        (["bench", "planner", "--gg", ".", "--rounds", "-1"], "--rounds: -1 is out of range"),
        (["bench", "planner", "--gg", ".", "--rounds", "1e9"], "expected a whole number"),
        (["dataset", "--out", "x.npz", "--workers", "-5"], "--workers: -5 is out of range"),
        (["dataset", "--out", "x.npz", "--seeds", "-1"], "--seeds: -1 is out of range"),
    ],
)
def test_bad_counts_are_usage_errors_with_exit_2(args, needle, tmp_path):
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not any(tmp_path.iterdir())  # nothing written
