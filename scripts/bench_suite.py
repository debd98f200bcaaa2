"""Benchmark-suite throughput: the same episodes of overtake-v0 with the built-in planner on
one process, a local process pool of 2, and (if Ray is installed) Ray with 2 CPUs; prints the
wall times, the speed-ups against one process and whether the records are identical.

    python scripts/bench_suite.py [SEEDS] [--full]

SEEDS episodes per situation (default 4) of the built-in situations; ``--full``: every
situation at the suite's 8 seeds (the real tracks need the data, ``$GRIPRACE_DATA``), workers
2 only.
"""

from __future__ import annotations

import sys
import time

from griprace import benchmark

BUILT_IN = ["oval-dusty-outside", "oval-wet-patch", "road-course-patchy", "road-course-dusty-side"]


def timed(**kw: object) -> tuple[float, dict]:
    t0 = time.perf_counter()
    r = benchmark.run("overtake-v0", "builtin:gripmap", **kw)  # type: ignore[arg-type]
    return time.perf_counter() - t0, r


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--full"]
    if "--full" in sys.argv:
        w, r = timed(workers=2)
        print(
            f"overtake-v0, all {len(r['episodes'])} episodes, builtin:gripmap, 2 workers: "
            f"{w:.1f} s wall ({r['timing']['episode_wall_s']:.1f} s of episodes), "
            f"headline score {r['aggregate']['score']['mean']:.1f}"
        )
        return
    seeds = int(args[0]) if args else 4
    kw = {"seeds": seeds, "situations": BUILT_IN}
    w1, r1 = timed(workers=1, **kw)
    w2, r2 = timed(workers=2, **kw)
    n = len(r1["episodes"])
    print(f"{n} episodes of overtake-v0 (built-in situations, {seeds} seeds), builtin:gripmap")
    print(f"  1 process          {w1:7.1f} s  ({w1 / n:.2f} s per episode)")
    print(
        f"  2 local processes  {w2:7.1f} s  speed-up {w1 / w2:.2f}x  identical: "
        f"{r1['episodes'] == r2['episodes']}"
    )
    try:
        import ray  # noqa: F401
    except ImportError:
        print("  ray: not installed (pip install 'griprace[ray]')")
        return
    w3, r3 = timed(workers=2, executor="ray", **kw)
    print(
        f"  Ray, 2 CPUs        {w3:7.1f} s  speed-up {w1 / w3:.2f}x  identical: "
        f"{r1['episodes'] == r3['episodes']} (includes starting Ray)"
    )


if __name__ == "__main__":
    main()
