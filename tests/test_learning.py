"""Online GripMap learning from Python: ScenarioCore.learn, Python estimators, datasets, the
grip model, the `learn` and `dataset` commands and the convergence plot.

Sessions run on the shipped grip-learning scenario with fewer laps (same set-up otherwise)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import griprace
from griprace import ConfigError, ScenarioCore, cli, dataset, learning
from griprace.plots import plot_learning


@pytest.fixture(scope="module")
def core() -> ScenarioCore:
    return ScenarioCore.load("grip-learning")


@pytest.fixture(scope="module")
def small(core: ScenarioCore) -> ScenarioCore:
    """grip-learning with 2 lap attempts per session."""
    return dataset.reseeded(core, 0, laps=2)[0]


@pytest.fixture(scope="module")
def tiny(core: ScenarioCore) -> ScenarioCore:
    """grip-learning with 1 lap attempt per session."""
    return dataset.reseeded(core, 0, laps=1)[0]


@pytest.fixture(scope="module")
def learned(tiny: ScenarioCore) -> dict:
    """A 1-lap "learned" session with its features."""
    return tiny.learn("learned", record_features=True)


def _rmse(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a[mask] - b[mask]) ** 2)))


# --- the core binding ------------------------------------------------------------------------


def test_feature_columns_and_schema():
    cols = griprace.feature_columns()
    names = [c[0] for c in cols]
    assert names[-1] == "theta_true" and len(set(names)) == len(names)
    assert all(isinstance(u, str) and m for _, u, m in cols)
    assert griprace.FEATURE_SCHEMA_VERSION == dataset.SCHEMA_VERSION >= 1
    assert "theta_true" not in dataset.FEATURE_NAMES


def test_learning_section(core: ScenarioCore, small: ScenarioCore):
    sec = core.learning
    assert sec is not None and "learned" in sec["learn"] and sec["laps"] >= 2
    assert small.learning is not None and small.learning["laps"] == 2
    assert ScenarioCore.load("lvms-outside-pass").learning is None
    with pytest.raises(ValueError, match="learning"):
        ScenarioCore.load("lvms-outside-pass").learn("gripmap")
    with pytest.raises(ValueError, match="nope"):
        small.learn("nope")


def test_with_config_rejects_bad_config(core: ScenarioCore):
    cfg = json.loads(core.config_json)
    cfg["learning"]["laps"] = 0
    with pytest.raises(ValueError, match="laps"):
        core.with_config(json.dumps(cfg))
    with pytest.raises(ValueError):
        core.with_config("{not json")


def test_learn_result_shapes(learned: dict):
    g = learned["grid"]
    shape = (g["s_dim"], 2 * g["n_dim"])
    k = learned["maps"].shape[0]
    assert learned["maps"].shape == (k, *shape) and learned["maps"].dtype == np.float64
    assert learned["map_laps"].shape == (k,) and learned["map_laps"][0] == 0
    assert learned["visited"].shape == shape and learned["visited"].dtype == np.bool_
    assert learned["truth"].shape == shape
    res = learned["result"]
    assert res["learner"] == "baseline" and len(res["laps"]) == 1
    f = learned["features"]
    assert [c[0] for c in griprace.feature_columns()] == list(f)
    assert len({len(v) for v in f.values()}) == 1 and len(f["t"]) > 1000
    # the visited flags are the cells of the logged steps
    vis = np.zeros(shape, bool)
    vis[f["cell_i"].astype(int), f["cell_j"].astype(int)] = True
    assert np.array_equal(vis, learned["visited"])


def test_learned_map_beats_its_prior_on_visited_cells(learned: dict):
    res = learned["result"]
    vis = learned["visited"]
    # the bound truth and maps reproduce the Rust errors
    assert _rmse(learned["maps"][-1], learned["truth"], vis) == pytest.approx(
        res["final_error"]["rmse_visited"], rel=1e-9
    )
    assert _rmse(learned["maps"][0], learned["truth"], vis) == pytest.approx(
        res["initial_error"]["rmse_visited"], rel=1e-9
    )
    assert res["final_error"]["rmse_visited"] < res["initial_error"]["rmse_visited"]


@pytest.fixture(scope="module")
def evaluated(tiny: ScenarioCore) -> dict:
    """``learning.evaluate`` of the 1-lap "learned" run (its session without features)."""
    return learning.evaluate(tiny, runs=["learned"])


def test_sessions_are_deterministic(learned: dict, evaluated: dict):
    # One lap attempt with the estimator in the loop, again, by another path (evaluate, without
    # the feature log; the Rust tests repeat whole sessions with their features): the same
    # result and maps, bit for bit. Recording the features changes nothing of the session.
    first = learned
    again = evaluated["sessions"]["learned"]
    assert again["result"] == first["result"] and len(first["map_laps"]) >= 2
    assert np.array_equal(again["maps"], first["maps"])
    assert again["features"] is None


class Recorder:
    """Publishes the prior unchanged and records what it was given."""

    def __init__(self) -> None:
        self.resets: list[tuple[np.ndarray, dict]] = []
        self.batches: list[dict] = []

    def reset(self, prior, grid):
        self.resets.append((np.array(prior), dict(grid)))

    def update(self, batch):
        self.batches.append({k: np.array(v) for k, v in batch.items()})
        return self.resets[-1][0]


def test_estimator_never_sees_the_truth(tiny: ScenarioCore):
    # run "truth" is a fixed belief: a recorder publishing that belief drives the same session
    builtin = tiny.learn("truth", record_features=True)
    rec = Recorder()
    out = tiny.learn("truth", estimator=rec)
    assert len(rec.resets) == 1 and rec.resets[0][0].shape == builtin["truth"].shape
    assert rec.resets[0][1]["s_dim"] == builtin["grid"]["s_dim"]
    assert len(rec.batches) == len(out["map_laps"]) - 1 >= 1
    for b in rec.batches:
        assert set(b) == set(dataset.FEATURE_NAMES) and "theta_true" not in b
    assert out["result"]["learner"] == "python:Recorder"
    assert out["result"]["laps"] == builtin["result"]["laps"]
    # the batches are the logged steps, every column but the target, bit for bit
    f = builtin["features"]
    for k in dataset.FEATURE_NAMES:
        assert np.array_equal(np.concatenate([b[k] for b in rec.batches]), f[k]), k


def test_estimator_wrong_shape_is_a_value_error(tiny: ScenarioCore):
    class Bad:
        def update(self, batch):
            return np.full((3, 4), 0.9)

    with pytest.raises(ValueError, match=r"shape \(s_dim, 2\*n_dim\).*got shape \[3, 4\]"):
        tiny.learn("learned", estimator=Bad())

    class NonFinite(Recorder):
        def update(self, batch):
            th = self.resets[-1][0].copy()
            th[2, 3] = np.nan
            return th

    with pytest.raises(ValueError, match=r"θ\[2, 3\] = NaN"):
        tiny.learn("learned", estimator=NonFinite())
    with pytest.raises(TypeError, match="update"):
        tiny.learn("learned", estimator=object())


def test_estimator_exception_propagates(tiny: ScenarioCore):
    class Boom(Exception):
        pass

    class Raising:
        calls = 0

        def update(self, batch):
            Raising.calls += 1
            raise Boom("estimator broke")

    with pytest.raises(Boom, match="estimator broke"):
        tiny.learn("learned", estimator=Raising())
    assert Raising.calls == 1  # the session stopped at the first failure

    class RaisingReset:
        def reset(self, prior, grid):
            raise KeyError("no reset")

        def update(self, batch):  # pragma: no cover - never reached
            return None

    with pytest.raises(KeyError):
        tiny.learn("learned", estimator=RaisingReset())


def test_progress_exception_propagates(tiny: ScenarioCore):
    def cb(t):
        raise RuntimeError("progress broke")

    with pytest.raises(RuntimeError, match="progress broke"):
        tiny.learn("truth", progress=cb)
    # It stops the session at once: no lap ends, so an estimator never gets a batch.
    rec = Recorder()
    with pytest.raises(RuntimeError, match="progress broke"):
        tiny.learn("truth", progress=cb, estimator=rec)
    assert len(rec.resets) == 1 and rec.batches == []


# --- datasets ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_seeds(core: ScenarioCore) -> tuple[dict, dict]:
    meta: dict = {}
    data = dataset.collect(core, runs=["learned"], seeds=(0, 1), meta=meta, workers=2, laps=1)
    return data, meta


def test_collect_seeds_change_the_road(two_seeds):
    data, meta = two_seeds
    assert set(data) == {c[0] for c in dataset.COLUMNS + dataset.EXTRA_COLUMNS}
    assert (
        meta["seeds"] == [0, 1] and meta["runs"] == ["learned"] and meta["rows"] == len(data["t"])
    )
    assert meta["truth_seeds"][1] == meta["truth_seeds"][0] + 1
    s0, s1 = data["seed"] == 0, data["seed"] == 1
    assert s0.any() and s1.any() and (s0 | s1).all()
    assert not np.array_equal(data["theta_true"][s0][:500], data["theta_true"][s1][:500])


def test_collect_on_a_process_pool_gives_the_same_data(two_seeds):
    data, meta = two_seeds
    meta2: dict = {}
    pooled = dataset.collect(
        "grip-learning", runs=["learned"], seeds=(0, 1), meta=meta2, workers=2,
        executor="local", laps=1,
    )  # fmt: skip
    assert meta2 == meta
    for k in data:
        assert np.array_equal(pooled[k], data[k]), k
    with pytest.raises(ConfigError, match="needs the scenario as a name or a path"):
        dataset.collect(ScenarioCore.load("grip-learning"), executor="local")


def test_dataset_round_trip(two_seeds, tmp_path: Path):
    data, meta = two_seeds
    path = dataset.save(tmp_path / "d.npz", data, {**meta, "note": "x"})
    back, m = dataset.load(path)
    assert m["note"] == "x" and m["seeds"] == [0, 1]
    assert list(back) == [c[0] for c in dataset.COLUMNS + dataset.EXTRA_COLUMNS]
    for k in data:
        assert back[k].dtype == np.float64 and np.array_equal(back[k], data[k]), k
    with np.load(path) as z:
        schema = json.loads(str(z["__schema__"][()]))
    assert schema["target"] == "theta_true" and schema["schema_version"] == dataset.SCHEMA_VERSION
    assert {c["name"]: c["unit"] for c in schema["columns"]}["speed"] == "m/s"


def test_an_interrupted_save_keeps_the_old_file(two_seeds, tmp_path: Path, monkeypatch, capsys):
    data, meta = two_seeds
    path = dataset.save(tmp_path / "d.npz", data, meta)
    before = path.read_bytes()

    def interrupted(f, **_cols):
        f.write(b"PK half an archive")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        dataset.save(path, data, meta)
    assert path.read_bytes() == before  # not truncated
    assert [p.name for p in tmp_path.iterdir()] == ["d.npz"]  # no temporary file left
    monkeypatch.undo()
    # An output path that cannot be written is refused before the work starts.
    assert cli.main(["dataset", "--out", str(tmp_path), "--runs", "x"]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_dataset_bad_files(two_seeds, tmp_path: Path):
    data, _ = two_seeds
    with pytest.raises(FileNotFoundError):
        dataset.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "plain.npz", t=np.zeros(3))
    with pytest.raises(ValueError, match="__schema__"):
        dataset.load(tmp_path / "plain.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="junk.npz"):
        dataset.load(tmp_path / "junk.npz")
    with pytest.raises(ValueError, match="'speed'"):
        dataset.save(tmp_path / "x.npz", {k: v for k, v in data.items() if k != "speed"})
    with pytest.raises(ValueError, match="'bogus'"):
        dataset.save(tmp_path / "x.npz", {**data, "bogus": data["t"]})
    with pytest.raises(ValueError, match="'brake' has 5 rows"):
        dataset.save(tmp_path / "x.npz", {**data, "brake": np.zeros(5)})
    # hand-made files with a wrong version, a missing or a short column
    good = dataset.save(tmp_path / "good.npz", data, {})
    with np.load(good) as z:
        entries = {k: z[k] for k in z.files}
    schema = json.loads(str(entries["__schema__"][()]))

    def write(name, **change):
        e = {**entries, **change}
        e = {k: v for k, v in e.items() if v is not None}
        np.savez(tmp_path / name, **e)
        return tmp_path / name

    bad = json.dumps({**schema, "schema_version": 999})
    with pytest.raises(ValueError, match="schema_version 999"):
        dataset.load(write("v.npz", __schema__=np.asarray(bad)))
    with pytest.raises(ValueError, match="missing column.*'lap'"):
        dataset.load(write("m.npz", lap=None))
    with pytest.raises(ValueError, match="'yaw_rate' has 2 rows"):
        dataset.load(write("u.npz", yaw_rate=np.zeros(2)))


# --- the model -------------------------------------------------------------------------------


def test_grip_model_generalises_to_another_road(two_seeds, tmp_path: Path):
    data, _ = two_seeds
    tr = {k: v[data["seed"] == 0] for k, v in data.items()}
    te = {k: v[data["seed"] == 1] for k, v in data.items()}
    model = learning.GripModel().fit(tr)
    sc = model.score(te)
    assert sc["informative_rows"] > 1000
    # honest: held-out road, the trivial baseline is the training mean
    assert sc["rmse"] < 0.8 * sc["rmse_baseline"], sc
    path = model.save(tmp_path / "m.npz")
    back = learning.GripModel.load(path)
    assert np.array_equal(back.predict(te), model.predict(te))
    with pytest.raises(FileNotFoundError):
        learning.GripModel.load(tmp_path / "none.npz")
    with pytest.raises(ValueError):
        learning.GripModel().predict(te)
    with pytest.raises(ValueError, match="theta_true"):
        learning.GripModel().fit({k: v for k, v in tr.items() if k != "theta_true"})


def test_model_estimator_in_a_session(two_seeds, tiny: ScenarioCore):
    data, _ = two_seeds
    model = learning.GripModel().fit(data)
    est = learning.ModelEstimator(model, prior_offset=0.1)
    out = tiny.learn("learned", estimator=est)
    prior = tiny.belief("learned").theta
    assert out["result"]["learner"] == "python:ModelEstimator"
    # reset's θ is the first map: the prior minus the offset
    assert np.allclose(out["maps"][0], prior - 0.1)
    assert est.counts is not None and est.cap is not None
    assert est.rows_seen > 0 and (est.counts > 0).any()
    learned_cells = est.counts >= est.min_rows
    untouched = ~learned_cells & np.isinf(est.cap)
    assert not np.allclose(out["maps"][-1][learned_cells], prior[learned_cells] - 0.1)
    assert np.allclose(out["maps"][-1][untouched], prior[untouched] - 0.1)
    assert out["maps"].min() >= 0.3 and out["maps"].max() <= 1.5


def test_reset_may_return_the_first_map(tiny: ScenarioCore):
    class Flat(Recorder):
        def reset(self, prior, grid):
            super().reset(prior, grid)
            return np.full_like(prior, 0.75)

    out = tiny.learn("learned", estimator=Flat())
    assert np.all(out["maps"][0] == 0.75)

    class BadReset:
        def reset(self, prior, grid):
            return np.zeros((2, 2))

        def update(self, batch):  # pragma: no cover - never reached
            return None

    with pytest.raises(ValueError, match=r"reset\(prior, grid\) must return"):
        tiny.learn("learned", estimator=BadReset())


# --- command line and plots ------------------------------------------------------------------


def test_cli_learn_and_dataset(tmp_path: Path, capsys, two_seeds):
    data, _ = two_seeds
    model = learning.GripModel().fit(data)
    mpath = model.save(tmp_path / "model.npz")
    out = tmp_path / "out"
    rc = cli.main(
        [
            "learn",
            "--laps",
            "1",
            "--runs",
            "learned",
            "truth",
            "--model",
            str(mpath),
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "rmse_visited" in text and "python:ModelEstimator" in text and "learner truth" in text
    res = json.loads((out / "grip-learning.learning.json").read_text())
    assert [r["run"] for r in res["runs"]] == ["learned", "truth"]
    assert res["runs"][1]["summary"]["final_rmse_visited"] == 0.0
    png = out / "grip-learning_learning.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    npz = tmp_path / "ds.npz"
    assert (
        cli.main(["dataset", "--runs", "truth", "--laps", "1", "--seeds", "0", "--out", str(npz)])
        == 0
    )
    d, meta = dataset.load(npz)
    assert meta["runs"] == ["truth"] and len(d["t"]) > 1000
    # with the truth as the belief, theta_belief is the target: why it is no model feature
    assert np.corrcoef(d["theta_belief"], d["theta_true"])[0, 1] > 0.99
    assert cli.main(["learn", "--scenario", "lvms-outside-pass"]) == 2
    assert cli.main(["dataset", "--scenario", "no-such-scenario", "--out", str(npz)]) == 2


def test_plot_learning(evaluated: dict, tmp_path: Path):
    ev = evaluated
    fig = plot_learning(ev)
    path = tmp_path / "l.png"
    fig.savefig(path)
    assert path.read_bytes()[:4] == b"\x89PNG"
    assert len(fig.axes) == 5  # RMSE, truth, first, last, colour bar
    with pytest.raises(ValueError, match="run"):
        plot_learning(ev, run="nope")
    with pytest.raises(ValueError):
        plot_learning({"runs": []})


def test_env_belief_can_change_while_it_runs():
    """``GripRaceEnv.set_belief``: the planner and the observation's belief θ use the new map
    from the next step on, versions count the swaps, the map stays across resets, and a map of
    another track is a ValueError that changes nothing."""
    from griprace import GripMap, Track
    from griprace.env import GripRaceEnv

    env = GripRaceEnv(n_cars=1, track="lvms_oval")
    obs, _ = env.reset(seed=0)
    k = env.obs_names.index("ego.theta_belief")
    assert env.belief_version() == 0
    track = Track.builtin("lvms_oval")
    half = GripMap.uniform(track, 100, 8, theta=0.5)
    assert env.set_belief(half) == 1
    obs, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert obs[k] == pytest.approx(0.5) and info["theta_belief"] == pytest.approx(0.5)
    belief = env.belief()
    assert belief is not None and belief.s_dim == 100
    env.reset(seed=1)
    obs, _, _, _, _ = env.step(np.zeros(2, dtype=np.float32))
    assert obs[k] == pytest.approx(0.5)
    other = GripMap.uniform(Track.builtin("road_course"), 50, 4, theta=0.9)
    with pytest.raises(ValueError, match="s_max"):
        env.set_belief(other)
    with pytest.raises(ValueError, match="car 3"):
        env.set_belief(half, car=3)
    assert env.belief_version() == 1
    assert env.set_belief(None) == 2 and env.belief() is None
    env.close()
