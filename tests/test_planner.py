"""The planner benchmark from Python and as `griprace bench planner`."""

from __future__ import annotations

import json

import pytest

import griprace
from conftest import run_cli


@pytest.fixture(scope="module")
def gg_dir(data_dir):
    return data_dir / "gg" / "dallaraAV21"


def test_bench_planner_dict(gg_dir):
    res = griprace.bench_planner(griprace.Track.builtin("lvms_oval"), gg_dir, rounds=1, per_round=2)
    assert res["candidates"] == 1200 and res["points"] == 30 and res["cycles"] == 2
    assert res["cycle_ms_with_gripmap"] > 0 and res["cycle_ms_without_gripmap"] > 0
    assert res["overhead_ratio"] == pytest.approx(
        res["cycle_ms_with_gripmap"] / res["cycle_ms_without_gripmap"]
    )


def test_cli_bench_planner_json(gg_dir):
    proc = run_cli(
        "bench",
        "planner",
        "--gg",
        str(gg_dir),
        "--rounds",
        "1",
        "--per-round",
        "2",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    for key in (
        "cycle_ms_with_gripmap",
        "cycle_ms_without_gripmap",
        "overhead_ratio",
        "candidates",
        "points",
    ):
        assert key in res
    assert res["candidates"] == 1200


def test_bench_planner_bad_input(gg_dir, tmp_path):
    track = griprace.Track.builtin("lvms_oval")
    with pytest.raises(FileNotFoundError):
        griprace.bench_planner(track, tmp_path / "missing")
    with pytest.raises((ValueError, FileNotFoundError)):
        griprace.bench_planner(track, gg_dir, raceline=tmp_path / "missing.csv")
