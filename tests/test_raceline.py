"""Racelines from Python and the `griprace raceline` command."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

import griprace
from conftest import run_cli

if TYPE_CHECKING:
    from griprace._core import Zone


@pytest.fixture(scope="module")
def gg_dir(data_dir):
    return data_dir / "gg" / "dallaraAV21"


def test_fixed_path_profile_and_csv(gg_dir, tmp_path):
    track = griprace.Track.builtin("ring")
    out = tmp_path / "ring.csv"
    res = griprace.optimize_raceline(track, gg_dir, fixed_path=0.0, ds=4.0, out=out)
    assert res["status"] == "fixed_path"
    n = res["s"].shape[0]
    assert n == int(np.ceil(track.length / 4.0))
    assert np.all(res["n"] == 0.0)
    assert res["v"].min() > 10.0 and res["v"].max() <= 90.0 + 1e-9
    assert res["max_violation"] < 1e-6
    # The lap time integrates 1/ṡ: on the centre line, Σ Δs / V (trapezoid) matches closely.
    ds = track.length / n
    v = res["v"]
    approx = np.sum(ds * 0.5 * (1 / v + 1 / np.roll(v, -1)))
    assert abs(res["lap_time_s"] - approx) / approx < 1e-6
    # The reference layout: an unnamed index column, then s_opt … t_opt, and a closing row.
    header = out.read_text().splitlines()[0].split(",")
    assert header == [
        "",
        "s_opt",
        "v_opt",
        "n_opt",
        "chi_opt",
        "ax_opt",
        "ay_opt",
        "jx_opt",
        "jy_opt",
        "t_opt",
    ]
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (n + 1, 10)
    assert np.allclose(table[:n, 2], res["v"], atol=1e-6)
    assert np.allclose(table[:n, 9], res["t"], atol=1e-6)
    assert abs(table[n, 9] - res["lap_time_s"]) < 1e-5


def test_optimal_line_beats_the_centre_line(gg_dir):
    track = griprace.Track.builtin("ring")
    centre = griprace.optimize_raceline(track, gg_dir, fixed_path=0.0, ds=5.0)
    best = griprace.optimize_raceline(track, gg_dir, ds=5.0)
    assert best["status"] in ("optimal", "acceptable")
    assert best["lap_time_s"] < centre["lap_time_s"]
    assert best["max_violation"] < 1e-4
    # The line uses the width of the track (cuts the corners).
    assert np.ptp(best["n"]) > 2.0


def test_bad_input_raises(gg_dir, tmp_path):
    track = griprace.Track.builtin("ring")
    with pytest.raises(ValueError, match="ds"):
        griprace.optimize_raceline(track, gg_dir, ds=-1.0)
    with pytest.raises(FileNotFoundError):
        griprace.optimize_raceline(track, tmp_path / "nothing", fixed_path=0.0)
    with pytest.raises(ValueError, match="fixed_path"):
        griprace.optimize_raceline(track, gg_dir, fixed_path=np.zeros(7), ds=4.0)


def _cli_ring(gg_dir, out, *options: str) -> dict:
    """``griprace raceline ring --gg GG --ds 5 OPTIONS --out OUT --json``: its JSON summary."""
    proc = run_cli(
        "raceline", "ring", "--gg", str(gg_dir), "--ds", "5", *options, "--out", str(out), "--json"
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_cli_raceline_json(gg_dir, tmp_path):
    out = tmp_path / "r.csv"
    summary = _cli_ring(gg_dir, out, "--fixed-path", "0")
    for key in ("lap_time_s", "status", "iterations", "solve_time_s"):
        assert key in summary
    assert summary["status"] == "fixed_path" and out.is_file()


def _apex(res, a=300.0, b=420.0):
    m = (res["s"] >= a) & (res["s"] <= b)
    return float(res["n"][m].mean()), float(res["v"][m].mean())


def test_gripmap_zone_moves_the_line_and_costs_time(gg_dir):
    track = griprace.Track.builtin("ring")
    base = griprace.optimize_raceline(track, gg_dir, ds=5.0)
    zone: Zone = {
        "s_start": 300.0,
        "s_end": 420.0,
        "n_min": 0.0,
        "n_max": 8.0,
        "value": 0.6,
        "soft": 2.0,
    }
    gm = griprace.GripMap.uniform(track, 400, 16, w_max=8.0).with_zones([zone])
    res = griprace.optimize_raceline(track, gg_dir, gm, ds=5.0)
    assert res["status"] in ("optimal", "acceptable") and res["max_violation"] < 1e-4
    n0, _ = _apex(base)
    n1, _ = _apex(res)
    assert n0 > 1.0 and n1 < n0 - 2.0  # off the slippery apex half, toward the grip
    assert res["lap_time_s"] > base["lap_time_s"]
    grippier = griprace.optimize_raceline(
        track, gg_dir, griprace.GripMap.uniform(track, 400, 16, 1.1, w_max=8.0), ds=5.0
    )
    assert grippier["lap_time_s"] < base["lap_time_s"]
    # Started from its own solution (at 2.5 m, another spacing): the same lap, fewer
    # iterations than from the band centre.
    fine = griprace.optimize_raceline(track, gg_dir, gm, ds=2.5)
    warm = griprace.optimize_raceline(track, gg_dir, gm, ds=5.0, start=fine)
    assert warm["lap_time_s"] == pytest.approx(res["lap_time_s"], rel=1e-4)
    assert warm["iterations"] < res["iterations"], (warm["iterations"], res["iterations"])
    for bad, needle in (
        ({"s": fine["s"]}, 'no "n"'),
        ({"s": fine["s"], "n": fine["n"][:-1]}, "as many s as n"),
        ({"s": fine["s"][::-1], "n": fine["n"]}, "increasing"),
    ):
        with pytest.raises(ValueError, match=needle):
            griprace.optimize_raceline(track, gg_dir, gm, ds=5.0, start=bad)
    with pytest.raises(ValueError, match="not both"):
        griprace.optimize_raceline(track, gg_dir, gm, ds=5.0, start=fine, fixed_path=0.0)


def test_failed_solve_says_so(gg_dir):
    track = griprace.Track.builtin("ring")
    with pytest.raises(ValueError, match="MaximumIterationsExceeded"):
        griprace.optimize_raceline(track, gg_dir, ds=5.0, max_iter=3)


def test_cli_raceline_ocp_with_gripmap(gg_dir, tmp_path):
    track = griprace.Track.builtin("ring")
    gm_file = tmp_path / "gm.json"
    griprace.GripMap.uniform(track, 200, 8, 0.8, w_max=8.0).save(gm_file)
    out = tmp_path / "r.csv"
    summary = _cli_ring(gg_dir, out, "--gripmap", str(gm_file))
    assert summary["status"] in ("optimal", "acceptable")
    assert summary["iterations"] > 0 and summary["solve_time_s"] > 0
    full = griprace.optimize_raceline(track, gg_dir, ds=5.0)
    assert summary["lap_time_s"] > full["lap_time_s"]  # θ = 0.8 everywhere is slower
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert abs(table[-1, 9] - summary["lap_time_s"]) < 1e-5


def test_cli_raceline_from_a_scenario(tmp_path, capsys):
    """`griprace raceline --scenario`: the scenario's track, the ego's belief in the chosen run,
    its [raceline] options and the embedded AV21 tables; the lap time is the scenario's own
    offline lap time for that run, and bad combinations are usage errors (exit 2)."""
    import os

    from griprace.scenario import Scenario, default_data_dir

    if default_data_dir() is None:  # yas-lap is on the real Yas Marina data
        if os.environ.get("CI"):
            pytest.fail("test data (../shared/data or $GRIPRACE_DATA) missing under CI")
        pytest.skip("test data missing")
    text = (
        Path(__file__).resolve().parents[1] / "tracks" / "scenarios" / "yas-lap.toml"
    ).read_text()
    assert "ds = 4.0" in text  # a coarser OCP than the file's, on both sides (seconds, not tens)
    # The GripMap run's OCP starts from the uniform run's raceline (start_from_truth_line), so
    # the command line's OCP must too: the same file on both sides.
    assert "start_from_truth_line = true" in text
    coarse = tmp_path / "yas-lap-16.toml"
    coarse.write_text(
        text.replace("flying_lap = true", "flying_lap = false").replace("ds = 4.0", "ds = 16.0")
    )
    out = tmp_path / "line.csv"
    args = ["raceline", "--scenario", str(coarse)]
    proc = run_cli(*args, "--belief", "gripmap", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["track"] == "YasMarina" and out.is_file()
    offline = Scenario.load(str(coarse))
    scenario = offline.run(["gripmap"])["runs"][0]
    assert summary["lap_time_s"] == pytest.approx(scenario["offline_lap_time_s"], rel=1e-9)
    # the usage errors in-process (the same main() as above, without a new interpreter each)
    from griprace import cli

    scenario_args = ["raceline", "--scenario", str(coarse)]
    for bad, needle in (
        ([*scenario_args, "--belief", "psychic"], "psychic"),
        ([*scenario_args, "ring"], "come from the scenario"),
        (["raceline", "ring", "--belief", "x"], "need --scenario"),
        (["raceline"], "give a track"),
    ):
        assert cli.main(bad) == 2, bad
        assert needle in capsys.readouterr().err, bad
