"""Training throughput with parallel actors: episodes per minute on 1 and on W processes.

    python benchmarks/actors_scaling.py tasks/peg.yaml --episodes 24 --actors 2 --workers 1,2 \\
        --schedules rounds,pipeline --layouts shared,pool --repeats 3

For each schedule (``rounds``: ``dqn.pipeline: false``, every round acts with the weights after all
earlier rounds; ``pipeline``: ``dqn.pipeline: true``, the learner learns round r while the actors
collect round r+1) and each worker count, trains ``--episodes`` episodes of the task with
``dqn.actors`` set to ``--actors`` (one greedy evaluation, of ``--eval-episodes``, at the end; or,
with ``--task-evaluations``, the task's own, as in a real run), the
way ``stiffrl train --workers W`` does (``--layouts shared``: W − 1 pool processes and this one,
which learns, then runs episodes itself; ``pool``: W pool processes and the learner beside them, the
layout before session 16), ``--repeats`` times (the worker counts interleaved, so that
a change of the machine's load hits them alike). It prints, per schedule and worker count, the best
episodes per minute over the whole call — worker start-up and the evaluation included — and the
ratio of the best rates, checks that the runs of one schedule are identical for every worker count
(the per-episode log but for wall-clock columns, the final weights), and says where the time of
each run on W > 1 went. The load average is printed before and after: the rates are only as good as
the machine was quiet.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import os
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from stiffrl.config import load_task
from stiffrl.experiments import train as tr
from stiffrl.experiments.actors import ActorEpisode, ActorJob, parallel_collector
from stiffrl.experiments.backends import LocalBackend
from stiffrl.io.trainlog import differing_columns, read_trainlog


@dataclass
class _Times:
    """Where one run's wall time went (seconds)."""

    collect: list[float] = field(default_factory=list)  # each collect call's wall time
    meanwhile: list[float] = field(default_factory=list)  # of which the learner's steps
    slowest: list[float] = field(default_factory=list)  # the round's slowest episode (worker wall)
    episodes: list[float] = field(default_factory=list)  # the round's episodes' worker walls, summed
    evaluation: float = 0.0
    evaluating: bool = False  # a gather of the evaluation's: not a round


def _timed_steps(steps: Iterator[Any], acc: list[float]) -> Iterator[Any]:
    while True:
        t0 = time.perf_counter()
        try:
            x = next(steps)
        except StopIteration:
            acc[0] += time.perf_counter() - t0
            return
        acc[0] += time.perf_counter() - t0
        yield x


class _TimedCollector:
    """A collector (and round stream) that times every gather: its wall, the learner's steps in
    it, the episodes' walls."""

    def __init__(self, collect: Any, times: _Times) -> None:
        self._collect, self._times = collect, times

    def __call__(self, jobs: Sequence[ActorJob], meanwhile: Iterator[Any] | None = None) -> Any:
        return self.gather(self.submit(jobs), meanwhile)

    def submit(self, jobs: Sequence[ActorJob]) -> Any:
        return self._collect.submit(jobs)

    def gather(self, ticket: Any, meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]:
        if self._times.evaluating:
            return self._collect.gather(ticket, meanwhile)
        acc = [0.0]
        t0 = time.perf_counter()
        out = self._collect.gather(ticket, _timed_steps(meanwhile, acc) if meanwhile is not None else None)
        self._times.collect.append(time.perf_counter() - t0)
        self._times.meanwhile.append(acc[0])
        walls = [e.wall_s for e in out]
        self._times.slowest.append(max(walls, default=0.0))
        self._times.episodes.append(sum(walls))
        return out


def _timed_evaluator(evaluate: Callable[..., Any], times: _Times) -> Callable[..., Any]:
    def timed(agent: Any, seeds: Sequence[int]) -> Any:
        t0 = time.perf_counter()
        times.evaluating = True
        try:
            out = evaluate(agent, seeds)
        finally:
            times.evaluating = False
        times.evaluation += time.perf_counter() - t0
        return out

    return timed


def _run(
    task: Any, workers: int, episodes: int, seed: int, run_dir: Path, here: bool = True
) -> tuple[float, _Times, Any]:
    """One training run as ``stiffrl train --workers W`` makes it (``here=False``: a pool of W
    processes and the learner beside them, the earlier layout); (wall s, times, result)."""
    times = _Times()
    with LocalBackend(workers) as engine:
        collector = evaluator = None
        if workers > 1:  # as the CLI wires it: actors and evaluations on the same worker processes
            collector = _TimedCollector(parallel_collector(task, engine, here=here), times)
            evaluator = _timed_evaluator(tr.collector_evaluator(collector), times)
        t0 = time.perf_counter()
        result = tr.train_task(task, seed, run_dir, episodes, collector=collector, evaluator=evaluator)
        wall = time.perf_counter() - t0
    return wall, times, result


def _pool_start(times: _Times, workers: int) -> float:
    """The worker pool's start (spawn, imports, env builds), estimated from the first round: its
    collect call less the busiest worker's episodes, taken as the larger of the round's slowest
    episode and its episodes shared evenly (an episode does not say which worker ran it)."""
    return max(0.0, times.collect[0] - max(times.slowest[0], times.episodes[0] / workers))


def _breakdown(wall: float, times: _Times, result: Any, workers: int, here: bool) -> str:
    """Where a run on worker processes spent its wall time (``here``: this process is one of the
    ``workers``, its learner's steps are work of a worker, not idleness)."""
    rounds = len(times.collect)  # the evaluations' gathers are not counted there
    first_start = _pool_start(times, workers)
    waiting = sum(c - m for c, m in zip(times.collect[:rounds], times.meanwhile[:rounds], strict=True))
    learner_in_rounds = sum(times.meanwhile[:rounds])
    learner_alone = result.time_in_learning_s - learner_in_rounds
    # worker-seconds of the rounds' gathers not spent in an episode (dispatch, imbalance, the
    # learner's steps outlasting the round), summed over the run (a round submitted ahead runs
    # some of its episodes in the gather before); the pool's start is not counted
    idle = sum(workers * c - e for c, e in zip(times.collect[:rounds], times.episodes[:rounds], strict=True))
    idle -= workers * first_start + (learner_in_rounds if here else 0.0)
    after = "actors (episodes here included)" if here else "waiting for the actors"
    rest = wall - sum(times.collect[:rounds]) - learner_alone - times.evaluation
    return (
        f"{wall:.1f} s = {after} {waiting:.1f} (of which the pool's start {first_start:.1f})"
        f" + learner {learner_alone:.1f} between rounds, {learner_in_rounds:.1f} while they ran"
        f" + evaluation {times.evaluation:.1f} + the rest {rest:.1f};"
        f" workers idle (not in an episode{' or learning' if here else ''}) {idle:.1f} of their"
        f" {workers * (sum(times.collect[:rounds]) - first_start):.1f} worker-s in the rounds"
        f" over {rounds} rounds"
    )


def _same(a: tuple[Any, Any], b: tuple[Any, Any]) -> bool:
    (la, ca), (lb, cb) = a, b
    return not differing_columns(la, lb) and all(
        torch.equal(ca["agent"]["q"][k], cb["agent"]["q"][k]) for k in ca["agent"]["q"]
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", type=Path)
    ap.add_argument("--episodes", type=int, default=24)
    ap.add_argument("--actors", type=int, default=2)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument(
        "--schedules", default="rounds,pipeline", help="rounds, pipeline or both (comma-separated)"
    )
    ap.add_argument(
        "--repeats", type=int, default=3, help="runs per schedule and worker count (the best counts)"
    )
    ap.add_argument(
        "--layouts",
        default="shared",
        help="for W > 1: shared (W − 1 pool processes and this one, as train runs), pool (W pool"
        " processes and the learner beside them, the earlier layout), or both (comma-separated)",
    )
    ap.add_argument("--eval-episodes", type=int, default=2)
    ap.add_argument(
        "--task-evaluations",
        action="store_true",
        help="keep the task's greedy evaluations (eval_every_episodes, eval_episodes), as a real run"
        " has them, instead of one of --eval-episodes at the end",
    )
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(1)
    worker_counts = [int(x) for x in args.workers.split(",")]
    schedules = [s.strip() for s in args.schedules.split(",")]
    layouts = [s.strip() for s in args.layouts.split(",")]
    if set(schedules) - {"rounds", "pipeline"} or args.repeats < 1:
        ap.error("--schedules: rounds and/or pipeline; --repeats ≥ 1")
    if set(layouts) - {"shared", "pool"}:
        ap.error("--layouts: shared and/or pool")
    base_task = load_task(args.task)
    from stiffrl.envs.insertion import InsertionEnv

    InsertionEnv(base_task, diagnostics=False).close()  # imports and first-build costs, for no run
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} CPUs)")
    summary = []
    with tempfile.TemporaryDirectory() as scratch:
        for schedule in schedules:
            dqn = base_task.dqn.model_copy(
                update={
                    "actors": args.actors,
                    "pipeline": schedule == "pipeline",
                    **(
                        {}
                        if args.task_evaluations
                        else {"eval_every_episodes": args.episodes, "eval_episodes": args.eval_episodes}
                    ),
                }
            )
            task = base_task.model_copy(update={"dqn": dqn})
            # a configuration: (workers, layout); one process has no layout
            configs = [(w, lay) for w in worker_counts for lay in (layouts if w > 1 else ["-"])]
            best: dict[tuple[int, str], float] = {}
            best_run: dict[tuple[int, str], float] = {}  # the rate without the worker pool's start
            runs: dict[tuple[int, str], tuple[Any, Any]] = {}
            for rep in range(args.repeats):
                for w, lay in configs:
                    run_dir = Path(scratch) / f"{schedule}-w{w}-{lay}-{rep}"
                    here = lay != "pool"
                    wall, times, result = _run(task, w, args.episodes, args.seed, run_dir, here)
                    log = read_trainlog(run_dir / "train.h5").episodes()
                    runs.setdefault((w, lay), (log, tr.load_checkpoint(run_dir / "latest.pt")))
                    rate = 60 * args.episodes / wall
                    best[w, lay] = max(best.get((w, lay), 0.0), rate)
                    start = _pool_start(times, w) if w > 1 else 0.0
                    best_run[w, lay] = max(best_run.get((w, lay), 0.0), 60 * args.episodes / (wall - start))
                    steps = int(log["steps"].sum())
                    name = f"workers {w}" + (f" ({lay})" if w > 1 else "")
                    line = f"{schedule} {name} run {rep + 1}: {args.episodes} episodes ({steps} steps), "
                    line += f"{rate:.1f} episodes/min"
                    if w > 1:
                        line += f"; {_breakdown(wall, times, result, w, here)}"
                    else:
                        line += (
                            f"; {wall:.1f} s = env {result.time_in_env_s:.1f} + learner"
                            f" {result.time_in_learning_s:.1f} + the rest"
                            f" {wall - result.time_in_env_s - result.time_in_learning_s:.1f}"
                        )
                    print(line, flush=True)
            c0 = configs[0]
            for c in configs[1:]:
                verdict = "identical" if _same(runs[c0], runs[c]) else "DIFFER"
                name = f"workers {c[0]}" + (f" ({c[1]})" if c[0] > 1 else "")
                summary.append(
                    f"{schedule}: best of {args.repeats}: workers {c0[0]} {best[c0]:.1f}, {name}"
                    f" {best[c]:.1f} episodes/min: {best[c] / best[c0]:.2f}×"
                    f" (without the pool's start: {best_run[c0]:.1f}, {best_run[c]:.1f}:"
                    f" {best_run[c] / best_run[c0]:.2f}×); runs {verdict}"
                )
    for line in summary:
        print(line)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
