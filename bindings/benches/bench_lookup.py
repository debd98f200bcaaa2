"""Python-side hot paths of GripRace, each against a baseline measured in the same run.

    .venv/bin/python bindings/benches/bench_lookup.py

* GripMap.lookup on 40 000 points (the paper's 1000 candidates x 40 points) through the
  bindings, against the same formula written in numpy (floor, clip, fancy indexing) and against
  a Python loop of scalar look-ups.
* Track.to_frenet on 10 000 points along a car's path (warm-started inside Rust) against a
  Python loop of scalar calls.
Prints the best of several repeats, per point, and the ratios.
"""

from __future__ import annotations

import time

import numpy as np

import griprace


def best(fn, repeat: int = 7) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    track = griprace.Track.builtin("lvms_oval")
    gm = griprace.GripMap.random_field(
        track, 2417, 20, seed=7, corr_length=30.0, mean=0.85, std=0.08, min=0.5, max=1.0
    )
    rng = np.random.default_rng(0)
    n_pts = 40_000
    s = rng.uniform(0.0, track.length, n_pts)
    n = rng.uniform(-9.0, 9.0, n_pts)
    theta = gm.theta
    ds, dn, w_max = gm.ds, gm.dn, gm.w_max

    def numpy_formula() -> np.ndarray:
        i = np.clip(np.floor(np.mod(s, gm.s_max) / ds).astype(np.int64), 0, gm.s_dim - 1)
        j = np.clip(np.floor((n + w_max) / dn).astype(np.int64), 0, 2 * gm.n_dim - 1)
        return theta[i, j]

    assert np.array_equal(gm.lookup(s, n), numpy_formula())
    t_rust = best(lambda: gm.lookup(s, n))
    t_numpy = best(numpy_formula)
    few = 4000
    t_loop = best(lambda: [gm.lookup(float(a), float(b)) for a, b in zip(s[:few], n[:few])], 3)
    t_loop *= n_pts / few
    print(f"GripMap.lookup, {n_pts} points")
    print(f"  griprace batch      {t_rust / n_pts * 1e9:8.1f} ns/pt")
    print(f"  numpy formula       {t_numpy / n_pts * 1e9:8.1f} ns/pt   ratio numpy/griprace {t_numpy / t_rust:6.1f}x")
    print(f"  python scalar loop  {t_loop / n_pts * 1e9:8.1f} ns/pt   ratio loop/griprace  {t_loop / t_rust:6.1f}x")
    t_smooth = best(lambda: gm.lookup_smooth(s, n))
    print(f"  griprace smooth     {t_smooth / n_pts * 1e9:8.1f} ns/pt")

    m = 10_000
    sp = np.arange(m) * 0.9
    npth = 3.0 * np.sin(sp / 80.0)
    x, y, z = track.to_world(sp, npth)
    t_batch = best(lambda: track.to_frenet(x, y, z))
    few = 2000
    t_sloop = best(lambda: [track.to_frenet(float(a), float(b), float(c)) for a, b, c in zip(x[:few], y[:few], z[:few])], 3)
    t_sloop *= m / few
    s2, n2, _ = track.to_frenet(x, y, z)
    assert np.max(np.abs(n2 - npth)) < 1e-6
    print(f"Track.to_frenet, {m} points along a path")
    print(f"  griprace batch      {t_batch / m * 1e9:8.1f} ns/pt")
    print(f"  python scalar loop  {t_sloop / m * 1e9:8.1f} ns/pt   ratio loop/griprace  {t_sloop / t_batch:6.1f}x")


if __name__ == "__main__":
    main()
