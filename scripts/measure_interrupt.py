"""How promptly a long call returns after ``griprace._core.interrupt()`` (what Ctrl-C does from
another thread): a raceline solve is started on a thread and interrupted after each delay; the
time from the interrupt to the call's return is printed. The solver's set-up (ordering,
symbolic factorisation) has no interrupt check, so early delays measure the detached-call path.

    python scripts/measure_interrupt.py                 # the built-in road course at 0.5 m nodes
    python scripts/measure_interrupt.py --yas           # Yas Marina at 2 m (needs $GRIPRACE_DATA)
"""

from __future__ import annotations

import argparse
import os
import threading
import time

import griprace
from griprace._core import interrupt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--yas", action="store_true", help="Yas Marina (real data) at ds = 2 m")
    args = ap.parse_args()
    if args.yas:
        root = os.environ.get("GRIPRACE_DATA", "../shared/data")
        track = griprace.Track.from_file(os.path.join(root, "racetrack_database/YasMarina.csv"))
        ds = 2.0
    else:
        track, ds = griprace.Track.builtin("road_course"), 0.5
    for delay in (0.02, 0.2, 0.5, 1.0, 2.0):
        out: dict[str, str] = {}

        def run(out: dict[str, str] = out) -> None:
            try:
                griprace.optimize_raceline(track, ds=ds)
                out["result"] = "finished"
            except KeyboardInterrupt:
                out["result"] = "KeyboardInterrupt"

        th = threading.Thread(target=run)
        th.start()
        time.sleep(delay)
        t0 = time.perf_counter()
        interrupt()
        th.join()
        took = time.perf_counter() - t0
        print(f"interrupt after {delay:.2f} s: {out['result']} {took:.3f} s later")
        time.sleep(3.0)  # let an abandoned call stop before the next


if __name__ == "__main__":
    main()
