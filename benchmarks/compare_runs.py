"""How reliably a training setup learns: greedy evaluations of several runs, per run and per setup.

    python benchmarks/compare_runs.py runs/a/peg-actors4-pipeline__* runs/b/peg__* \
        --threshold 0.9 --from-episode 250

Reads each run folder's ``train.h5`` and groups the runs by task name (the ``name`` of the task file
they were trained from; ``--group-by folder`` groups by the parent folder instead). Prints one
markdown row per run: episodes, wall time, the best greedy evaluation and after which episode, the
first evaluation at or above ``--threshold`` (episode and the run's wall clock there, from
``evals/wall_s``; ``—`` where the run never got there, or its log predates that column), and the
mean success of the evaluations after ``--from-episode`` episodes (the plateau: a 20-episode
evaluation swings ±10 points, the mean of ten of them much less). Then one row per group: how many
of its seeds reached the threshold, the median episode of those that did, and the mean and range
of the plateaus over the seeds. Seeds, not single runs, say whether one setup learns better than
another.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from stiffrl.io.trainlog import TrainLogError, read_trainlog


def _fmt_s(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{x:.0f} s"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--threshold", type=float, default=0.9, help="success rate of 'learnt' (0-1)")
    ap.add_argument("--from-episode", type=int, default=250, help="plateau: evaluations after this episode")
    ap.add_argument("--group-by", choices=("task", "folder"), default="task")
    args = ap.parse_args()
    groups: dict[str, list[tuple[int | None, int | None, float]]] = defaultdict(list)
    head = [
        "run",
        "seed",
        "episodes",
        "wall",
        "best (after episode)",
        "first ≥ threshold: episode, wall",
        "plateau",
    ]
    print("| " + " | ".join(head) + " |")
    print("|---|---|---|---|---|---|---|")
    for run in args.runs:
        if not (run / "train.h5").is_file():  # a run that has not written its first log yet
            print(f"{run}: no train.h5 yet, left out", file=sys.stderr)
            continue
        try:
            log = read_trainlog(run / "train.h5")
        except TrainLogError as exc:
            raise SystemExit(f"{run}: {exc}") from None
        ev = log.evals()
        if not len(ev["episode"]):
            raise SystemExit(f"{run}: no greedy evaluations in train.h5")
        ep, sr, wall = ev["episode"], ev["success_rate"], ev["wall_s"]
        best = json.loads(log.attrs.get("best") or "null")  # the evaluation best.pt holds, as training chose
        best_s = f"{best['success_rate']:.0%} ({best['episode']})" if best else "—"
        hit = np.flatnonzero(sr >= args.threshold - 1e-12)
        first = int(ep[hit[0]]) if hit.size else None
        first_wall = float(wall[hit[0]]) if hit.size else math.nan
        late = sr[ep > args.from_episode]
        plateau = float(late.mean()) if late.size else math.nan
        seed = log.attrs.get("seed")
        name = str(log.attrs.get("task_name", "?")) if args.group_by == "task" else run.parent.name
        groups[name].append((seed, first, plateau))
        print(
            f"| {run.name} | {seed} | {len(log)} | {_fmt_s(float(log.attrs.get('wall_s', math.nan)))} |"
            f" {best_s} | {first if first is not None else '—'}, {_fmt_s(first_wall)} |"
            f" {f'{plateau:.2f}' if late.size else '—'} ({late.size}) |"
        )
    print()
    print(f"| setup | seeds | reached {args.threshold:.0%} | median episode there | plateau mean (range) |")
    print("|---|---|---|---|---|")
    for name, rows in groups.items():
        firsts = [f for _, f, _ in rows if f is not None]
        plats = np.array([p for _, _, p in rows if math.isfinite(p)])
        med = f"{np.median(firsts):.0f}" if firsts else "—"
        spread = f"{plats.mean():.2f} ({plats.min():.2f}–{plats.max():.2f})" if plats.size else "—"
        print(
            f"| {name} | {', '.join(str(s) for s, _, _ in rows)} | {len(firsts)} of {len(rows)} | {med} |"
            f" {spread} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
