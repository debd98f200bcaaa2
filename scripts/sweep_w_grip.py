"""How the planner's grip-overuse weight ``w_grip`` was chosen: a sweep over the shipped
``lvms-outside-pass`` scenario (the built-in oval and, with the data, the TUM Las Vegas track),
the ego's ``planner.w_grip`` set to each value in both runs, everything else as shipped.

    python scripts/sweep_w_grip.py [--out docs/img/w_grip_sweep.png] [--no-tum]
        [--workers N] [--executor local|ray]

Prints one row per weight and track (the peak utilisation the chosen plans demand of the true
grip, spin, corner-entry speed of each run) and draws them (matplotlib, the ``human`` extra).
The paper's thresholds are the dotted lines: > 1.4 without the GripMap, ≤ 1.0 with it.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from griprace.executor import map_tasks
from griprace.scenario import Scenario, default_data_dir

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "tracks" / "scenarios" / "lvms-outside-pass.toml"
WEIGHTS = [0.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0, 100000.0]
EGO_PLANNER = re.compile(r"^planner = \{ v_max = 78\.0 \}$", re.M)


def with_weight(text: str, w: float) -> str:
    """The scenario with the ego's ``w_grip`` set (the ego's planner line, as shipped)."""
    out, n = EGO_PLANNER.subn(f"planner = {{ v_max = 78.0, w_grip = {w} }}", text, count=1)
    if n != 1:
        raise SystemExit(f"{SCENARIO}: the ego's `planner = {{ v_max = 78.0 }}` line is gone")
    return out


def one(task: tuple[str | None, float]) -> dict[str, dict]:
    """Both runs of one (variant, weight), their metrics without the logs (a worker's task)."""
    v, w = task
    sc = Scenario.from_toml(with_weight(SCENARIO.read_text(), w), str(SCENARIO), SCENARIO.parent,
                            None, v)  # fmt: skip
    return {r["belief"]: {k: x for k, x in r.items() if k != "cars"} for r in sc.run()["runs"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "img" / "w_grip_sweep.png"))
    ap.add_argument("--no-tum", action="store_true", help="only the built-in oval")
    ap.add_argument("--workers", type=int, default=1, help="scenario runs in parallel")
    ap.add_argument("--executor", default="local", choices=["local", "ray"])
    args = ap.parse_args()
    variants: list[str | None] = [None]
    if not args.no_tum and default_data_dir() is not None:
        variants.append("tum")
    rows: dict[str | None, list[tuple[float, dict[str, dict]]]] = {v: [] for v in variants}
    head = "uniform: planned-true spun entry | gripmap: planned-true spun entry"
    print(f"{'track':6} {'w_grip':>8} | {head}")
    tasks = [(v, w) for v in variants for w in WEIGHTS]
    got: dict[int, dict[str, dict]] = {}
    map_tasks(one, tasks, got.__setitem__, workers=args.workers, executor=args.executor)
    for k, (v, w) in enumerate(tasks):
        runs = got[k]
        rows[v].append((w, runs))
        u, g = runs["uniform"], runs["gripmap"]
        print(
            f"{v or 'oval':6} {w:8g} | {u['peak_planned_true_utilisation']:8.3f} "
            f"{u['spun']!s:5} {u['entry_speed_mps']:6.2f} | "
            f"{g['peak_planned_true_utilisation']:8.3f} {g['spun']!s:5} "
            f"{g['entry_speed_mps']:6.2f}"
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    for k, v in enumerate(variants):
        xs = [max(w, 1.0) for w, _ in rows[v]]
        for run, ls in (("uniform", "--"), ("gripmap", "-")):
            ys = [r[run]["peak_planned_true_utilisation"] for _, r in rows[v]]
            spun = [r[run]["spun"] for _, r in rows[v]]
            label = f"{v or 'oval'} {run}"
            ax.plot(xs, ys, ls=ls, color=f"C{k}", marker="o", label=label)
            hit = [(x, y) for x, y, s in zip(xs, ys, spun, strict=True) if s]
            ax.scatter(
                [x for x, _ in hit], [y for _, y in hit], marker="x", s=80, color="k", zorder=3
            )
        dv = [r["gripmap"]["entry_speed_mps"] - r["uniform"]["entry_speed_mps"] for _, r in rows[v]]
        bx.plot(xs, dv, color=f"C{k}", marker="o", label=v or "oval")
    panels = [
        (
            ax,
            (1.4, 1.0),
            "peak planned utilisation on the truth",
            "chosen plans' demand on the true grip (x: spun)",
        ),
        (
            bx,
            (-3.0,),
            "entry speed, gripmap − uniform [m/s]",
            "corner-entry speed with the map vs without",
        ),
    ]
    for axes, thresholds, ylabel, title in panels:
        for y in thresholds:  # the paper's thresholds
            axes.axhline(y, color="k", ls=":", lw=0.9)
        axes.set(xscale="log", xlabel="w_grip (0 drawn at 1)", ylabel=ylabel, title=title)
        axes.legend(fontsize=8)
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
