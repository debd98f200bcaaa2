"""g-g-g-v tables from Python: loading the shipped AV21 tables and generating our own."""

from __future__ import annotations

import numpy as np
import pytest

import griprace
from conftest import run_cli

V = [20.0, 50.0, 80.0]
G = [9.81, 19.62]


def test_load_shipped_tables_and_repairs(data_dir):
    raw = griprace.load_gg(data_dir / "gg" / "dallaraAV21")
    assert raw["rho"].shape == (20, 20, 250)
    assert raw["ax_max"].shape == (20, 20)
    assert raw["repairs"] == []
    ref = np.load(data_dir / "gg" / "dallaraAV21" / "rho.npy")
    assert np.array_equal(raw["rho"], ref)
    fixed = griprace.load_gg(data_dir / "gg" / "dallaraAV21", repair=True)
    assert len(fixed["repairs"]) > 0
    for iv, ig, field, old, new, reason in fixed["repairs"]:
        assert field in {"ax_max", "ax_min", "ay_max", "p"}
        assert fixed[field][iv, ig] == new and raw[field][iv, ig] == old and reason


def test_generate_matches_the_shipped_rows(data_dir, tmp_path):
    ref_dir = data_dir / "gg" / "dallaraAV21"
    v_ref = np.load(ref_dir / "v_list.npy")
    g_ref = np.load(ref_dir / "g_list.npy")
    rho_ref = np.load(ref_dir / "rho.npy")
    iv, ig = [2, 10], [3, 8]
    res = griprace.generate_gg(v=list(v_ref[iv]), g=list(g_ref[ig]), out_dir=tmp_path / "gg")
    assert res["failed"] == 0
    assert res["rho"].shape == (2, 2, 250)
    sub = rho_ref[np.ix_(iv, ig)]
    rel = np.abs(res["rho"] - sub) / sub
    assert np.sqrt(np.mean(rel**2)) < 0.02
    # The written files are plain numpy tables and load back identically.
    assert np.array_equal(np.load(tmp_path / "gg" / "rho.npy"), res["rho"])
    again = griprace.load_gg(tmp_path / "gg")
    assert np.array_equal(again["ax_min"], res["ax_min"])


def test_generation_is_deterministic_and_grip_scales_the_envelope():
    a = griprace.generate_gg(v=V, g=G, n_alpha=64, threads=1)
    b = griprace.generate_gg(v=V, g=G, n_alpha=64, threads=2)
    assert np.array_equal(a["rho"], b["rho"])
    low = griprace.generate_gg(v=V, g=G, n_alpha=64, theta=0.7)
    ratio = low["rho"] / a["rho"]
    # Power-limited directions stay (within the velocity-frame rotation by the larger body slip
    # at low grip, < 1 %); the tyre-limited ones (braking and cornering) shrink with θ.
    assert np.all(ratio <= 1.01)
    alpha = a["alpha"]
    tyre_limited = (alpha >= -np.pi / 2) & (alpha <= 0.2)
    assert abs(np.mean(ratio[:, :, tyre_limited]) - 0.7) < 0.05


def test_bad_options_raise():
    with pytest.raises(ValueError, match="n_alpha"):
        griprace.generate_gg(v=V, g=G, n_alpha=2)
    with pytest.raises(ValueError):
        griprace.generate_gg(v=[], g=G)
    with pytest.raises(FileNotFoundError):
        griprace.generate_gg(vehicle="/nonexistent/car.toml")
    with pytest.raises(FileNotFoundError):
        griprace.load_gg("/nonexistent/gg")


def test_cli_gg(tmp_path, data_dir):
    r = run_cli(
        "gg",
        "--v",
        "30,60",
        "--g",
        "9.81,19.62",
        "--n-alpha",
        "64",
        "--out",
        str(tmp_path / "t"),
    )
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "grid         2 V x 2 g x 64 alpha" in out
    assert (tmp_path / "t" / "gg_exponent.npy").is_file()
