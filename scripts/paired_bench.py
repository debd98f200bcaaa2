"""Two builds of a throughput bench, run at the same time, each pinned to one core (then the
cores swapped), so that this VM's speed swings fall on both: the medians of every
"NAME: N env-steps/s" line and the range of the new/old ratios of the pairs.

    python scripts/paired_bench.py OLD_BINARY OLD_DIR NEW_BINARY NEW_DIR [--rounds 3]

e.g. the env bench of a worktree at 28de8d6 against this tree's, both built with
`cargo bench -p griprace-agents --no-run` (the binaries are target/release/deps/env-<hash>):
each binary runs `--bench` in its own directory. Linux only (`taskset`).
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess

LINE = re.compile(r"^(.*?): ([0-9.]+) env-steps/s", re.M)


def start(binary: str, cwd: str, core: int) -> subprocess.Popen[str]:
    return subprocess.Popen(
        ["taskset", "-c", str(core), binary, "--bench"], cwd=cwd, stdout=subprocess.PIPE, text=True
    )


def figures(proc: subprocess.Popen[str]) -> dict[str, float]:
    out, _ = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"{proc.args} exited with {proc.returncode}")
    return {name: float(v) for name, v in LINE.findall(out)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("old_dir")
    ap.add_argument("new")
    ap.add_argument("new_dir")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    old: list[dict[str, float]] = []
    new: list[dict[str, float]] = []
    for _ in range(a.rounds):
        for old_core, new_core in ((0, 1), (1, 0)):
            po, pn = start(a.old, a.old_dir, old_core), start(a.new, a.new_dir, new_core)
            old.append(figures(po))
            new.append(figures(pn))
    print("figure | old, median | new, median | pairs new/old")
    for name in old[0]:
        o = [r[name] for r in old]
        n = [r[name] for r in new]
        q = [b / x for x, b in zip(o, n, strict=True)]
        print(
            f"{name} | {statistics.median(o):.0f} | {statistics.median(n):.0f} | "
            f"{min(q):.2f}-{max(q):.2f}"
        )


if __name__ == "__main__":
    main()
