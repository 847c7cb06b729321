"""Training throughput with parallel actors: episodes per minute on 1 and on W processes.

    python benchmarks/actors_scaling.py tasks/peg.yaml --episodes 24 --actors 2 --workers 1,2

For each worker count, trains ``--episodes`` episodes of the task with ``dqn.actors`` set to
``--actors`` (one greedy evaluation, of ``--eval-episodes``, at the end), prints the episodes per
minute over the whole call — worker start-up and the evaluation included — and checks that the runs
are identical (the per-episode log but for wall-clock columns, and the final weights).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from stiffrl.config import load_task
from stiffrl.experiments import train as tr
from stiffrl.experiments.actors import parallel_collector
from stiffrl.experiments.backends import LocalBackend
from stiffrl.io.trainlog import read_trainlog


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", type=Path)
    ap.add_argument("--episodes", type=int, default=24)
    ap.add_argument("--actors", type=int, default=2)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--eval-episodes", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(1)
    task = load_task(args.task)
    dqn = task.dqn.model_copy(
        update={
            "actors": args.actors,
            "eval_every_episodes": args.episodes,
            "eval_episodes": args.eval_episodes,
        }
    )
    task = task.model_copy(update={"dqn": dqn})
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for w in (int(x) for x in args.workers.split(",")):
            run_dir = Path(scratch) / f"w{w}"
            with LocalBackend(w) as engine:
                collector = parallel_collector(task, engine) if w > 1 else None
                evaluator = tr.parallel_evaluator(task, engine) if w > 1 else None
                t0 = time.perf_counter()
                tr.train_task(
                    task, args.seed, run_dir, args.episodes, collector=collector, evaluator=evaluator
                )
            log = read_trainlog(run_dir / "train.h5").episodes()
            ck = tr.load_checkpoint(run_dir / "latest.pt")
            rows.append((w, log, ck, time.perf_counter() - t0))
            wall = rows[-1][3]
            steps = int(log["steps"].sum())
            rate = 60 * args.episodes / wall
            print(
                f"workers {w}:"
                f" {args.episodes} episodes ({steps} steps), {wall:.1f} s: {rate:.1f} episodes / min"
            )
    base = rows[0]
    for w, log, ck, wall in rows[1:]:
        same = all(np.array_equal(base[1][k], log[k], equal_nan=True) for k in log if k != "wall_s") and all(
            torch.equal(base[2]["agent"]["q"][k], ck["agent"]["q"][k]) for k in ck["agent"]["q"]
        )
        verdict = "identical" if same else "DIFFER"
        print(f"workers {w} vs {base[0]}: {base[3] / wall:.2f}× the rate; runs {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
