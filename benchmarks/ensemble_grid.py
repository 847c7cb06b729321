"""The hole-error grid of an ensemble of policy files: argmax of their mean Q (issue 15, a lead).

Runs exactly the episodes of ``stiffrl sweep-offsets TASK --vary hole --x-mm A:B:S --y-mm A:B:S
--episodes-per-cell N --cell-jitter-mm J --seed SEED --tilt-deg T`` (the same seeds and hole
errors, :class:`stiffrl.experiments.evaluate.SweepPlan`), with the greedy action of the policies'
mean Q-values; with one policy file it is that sweep's policy. Prints the overall success and the
grid of successes per cell (rows from +y down)::

    python benchmarks/ensemble_grid.py tasks/peg.yaml RUN1/best.pt RUN2/best.pt RUN3/best.pt --tilt-deg 0

The ensemble of three seeds' policies is three training runs' budget: it asks whether the seeds'
misses, which lie in different cells, cancel, not whether one run can reach the grid.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from stiffrl.config import load_task, task_from_yaml_text
from stiffrl.experiments.backends import Work, as_backend
from stiffrl.experiments.evaluate import SweepPlan, parse_range
from stiffrl.experiments.rollout import EpisodeJob, run_episode


class MeanQ:
    """argmax of the mean of several greedy policies' Q-values (first index on ties)."""

    name = "ensemble"

    def __init__(self, policies: list[Any]) -> None:
        self.policies = policies

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def act(self, obs: np.ndarray, info: dict[str, Any] | None = None) -> int:
        del info
        return int(np.argmax(np.mean([p.q_values(obs) for p in self.policies], axis=0)))


class _Worker:
    def __init__(self, task_yaml: str, files: list[tuple[str, bytes]]) -> None:
        from stiffrl.agents.dqn import load_policy
        from stiffrl.envs.insertion import InsertionEnv

        task = task_from_yaml_text(task_yaml, "<task>")
        self.env = InsertionEnv(task, diagnostics=False)
        self.policy = MeanQ(
            [load_policy(name, 8, task.n_actions, content=content) for name, content in files]
        )

    def close(self) -> None:
        self.env.close()


def _run(worker: _Worker, job: EpisodeJob) -> bool:
    return bool(run_episode(worker.env, worker.policy, job, record=False).summary["success"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task")
    ap.add_argument("policies", nargs="+", help="policy files (best.pt)")
    ap.add_argument("--x-mm", default="-3:3:1")
    ap.add_argument("--y-mm", default="-3:3:1")
    ap.add_argument("--episodes-per-cell", type=int, default=3)
    ap.add_argument("--cell-jitter-mm", type=float, default=0.25)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tilt-deg", type=float, default=0.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    try:
        xs, ys = parse_range(args.x_mm, "--x-mm"), parse_range(args.y_mm, "--y-mm")
        task = load_task(args.task)
        files = [(p, Path(p).read_bytes()) for p in args.policies]
    except (ValueError, OSError) as exc:  # TaskError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    plan = SweepPlan(
        xs, ys, args.episodes_per_cell, args.seed, {"tilt_deg": args.tilt_deg}, "hole", args.cell_jitter_mm
    )
    jobs = plan.jobs(plan.cells)
    ok = as_backend(args.workers).map(Work(_Worker, _run, (task.to_yaml(), files), "episode"), jobs)
    grid = np.zeros((len(ys), len(xs)), dtype=int)
    for job, success in zip(jobs, ok, strict=True):
        iy, ix = plan.cell_of(job.index)
        grid[iy, ix] += int(success)
    n = len(jobs)
    print(f"{len(files)} policies, tilt {args.tilt_deg:g}°: {sum(ok)}/{n} = {100 * sum(ok) / n:.1f} %")
    print("e_y \\ e_x " + " ".join(f"{x:>5g}" for x in xs))
    per = args.episodes_per_cell
    for iy in reversed(range(len(ys))):
        print(f"{ys[iy]:>9g} " + " ".join(f"{grid[iy, ix]:>3d}/{per}" for ix in range(len(xs))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
