"""Run policies for many episodes, in parallel processes, with results identical for any worker count.

Episode ``i`` of a run with seed ``S`` is seeded from ``SeedSequence([S, i])`` alone (its env reset,
its hole error and start draws, its sensor noise, a random policy's choices), and results are
reassembled in index order, so 1 worker and N workers give the same file.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import statistics
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stiffrl.agents.baselines import Policy, make_baseline
from stiffrl.config import Task, task_from_yaml_text
from stiffrl.io.results import EpisodeRecord, episode_record


@dataclass(frozen=True)
class EpisodeJob:
    """One episode to run: its index, seed, and reset options (``offset_mm``, ``tilt_deg`` …)."""

    index: int
    seed: int
    options: dict[str, Any] = field(default_factory=dict)


def episode_seed(seed: int, index: int) -> int:
    """The reset seed of episode ``index`` of a rollout/evaluation seeded ``seed``.

    Independent streams per episode, and always ≥ 2³¹: training episodes are seeded below 2³¹
    (:func:`stiffrl.experiments.train.train_episode_seed`), so an evaluation never replays a
    training episode, whatever the two seeds.
    """
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint32)[0]) | 0x8000_0000


def make_jobs(seed: int, n: int, options: dict[str, Any] | None = None, start: int = 0) -> list[EpisodeJob]:
    """``n`` jobs with the same reset options, indices ``start … start + n − 1``."""
    return [EpisodeJob(i, episode_seed(seed, i), dict(options or {})) for i in range(start, start + n)]


def make_policy(task: Task, spec: str) -> Policy:
    """A policy from its spec: ``oracle``, ``random``, ``fixed:NAME`` or a policy file (``*.pt``).

    A policy file is loaded without unpickling (tensors and plain values only) and checked against
    the task's observation and action sizes.

    Raises:
        ValueError: an unknown spec, stiffness name, or a bad/mismatched policy file (one line).
    """
    if spec.endswith(".pt") or "/" in spec:
        from stiffrl.agents.dqn import load_policy

        return load_policy(spec, expect_obs_dim=8, expect_n_actions=task.n_actions)
    return make_baseline(task, spec)


def run_episode(env: Any, policy: Policy, job: EpisodeJob, record: bool) -> EpisodeRecord:
    """Run one episode to its end and package it.

    An exception inside the episode ends that episode with ``failure_reason="error"`` and the
    message in ``detail``: one bad episode never loses the others.
    """
    actions: list[int] = []
    ret = 0.0
    try:
        obs, info = env.reset(seed=job.seed, options=job.options)
        policy.reset(np.random.default_rng([job.seed, 1]))
        done = env.episode.done
        while not done:
            a = policy.act(obs, info)
            actions.append(a)
            obs, r, term, trunc, info = env.step(a)
            ret += r
            done = term or trunc
        summary = env.episode.summary.as_dict()
    except Exception as exc:
        summary = {
            "success": False,
            "failure_reason": "error",
            "detail": f"{type(exc).__name__}: {exc}",
            "steps": len(actions),
        }
        traceback.print_exc()
    opts = getattr(env.episode, "options", None)
    if opts is not None:
        summary["offset_mm"] = [v * 1e3 for v in opts.offset_m]
        summary["hole_error_mm"] = [v * 1e3 for v in opts.hole_error_m]
        summary["tilt_deg"] = math.degrees(opts.tilt_rad)
    summary["episode_seed"] = job.seed
    summary["index"] = job.index
    summary["return"] = ret
    tr = env.episode.trace
    traces = tr.arrays() if (record and tr is not None) else None
    return episode_record(summary, actions, traces)


# ------------------------------------------------------------------------------ worker processes
_WORKER: dict[str, Any] = {}


def _worker_init(task_yaml: str, policy_spec: str, record: bool) -> None:
    import torch

    from stiffrl.envs.insertion import InsertionEnv

    torch.set_num_threads(1)  # one core per worker; also what `train` uses, so Q-values match bit for bit

    task = task_from_yaml_text(task_yaml, "<task>")
    _WORKER["env"] = InsertionEnv(task, record=record)
    _WORKER["policy"] = make_policy(task, policy_spec)
    _WORKER["record"] = record


def _worker_run(job: EpisodeJob) -> EpisodeRecord:
    return run_episode(_WORKER["env"], _WORKER["policy"], job, _WORKER["record"])


def default_workers() -> int:
    """The number of CPUs this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def run_episodes(
    task: Task,
    policy_spec: str,
    jobs: Sequence[EpisodeJob],
    workers: int = 1,
    record: bool = False,
    on_result: Callable[[EpisodeRecord], None] | None = None,
) -> list[EpisodeRecord]:
    """Run ``jobs`` and return their records in job order.

    Args:
        task: the validated task.
        policy_spec: ``oracle``, ``random`` or ``fixed:NAME`` (resolved in each worker).
        jobs: the episodes.
        workers: processes (1: in this process).
        record: keep the 1 kHz traces.
        on_result: called with each record as it completes (any order), e.g. for a progress bar.

    On KeyboardInterrupt the records finished so far are available as the exception's
    ``partial`` attribute (in job order), so a caller can save them.
    """
    make_policy(task, policy_spec)  # fail fast in this process on a bad spec
    done: dict[int, EpisodeRecord] = {}
    order = {job.index: k for k, job in enumerate(jobs)}
    try:
        if workers <= 1 or len(jobs) <= 1:
            from stiffrl.envs.insertion import InsertionEnv

            env = InsertionEnv(task, record=record)
            policy = make_policy(task, policy_spec)
            try:
                for job in jobs:
                    rec = run_episode(env, policy, job, record)
                    done[job.index] = rec
                    if on_result:
                        on_result(rec)
            finally:
                env.close()
        else:
            ctx = mp.get_context("spawn")
            with ctx.Pool(
                processes=min(workers, len(jobs)),
                initializer=_worker_init,
                initargs=(task.to_yaml(), policy_spec, record),
            ) as pool:
                for rec in pool.imap_unordered(_worker_run, jobs):
                    done[int(rec.summary["index"])] = rec
                    if on_result:
                        on_result(rec)
    except KeyboardInterrupt as exc:
        exc.partial = [done[i] for i in sorted(done, key=order.__getitem__)]  # type: ignore[attr-defined]
        raise
    return [done[job.index] for job in jobs]


# ------------------------------------------------------------------------------------ summaries
def _mean(values: list[float]) -> float | None:
    return statistics.fmean(values) if values else None


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def summarise(records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """The summary object ``rollout --json`` and ``evaluate --json`` print.

    Times (simulated seconds) are over successful episodes: execution = search + insertion,
    from contact to the success depth (DESIGN §4).
    """
    rows = [r.summary for r in records]
    ok = [r for r in rows if r.get("success")]

    def col(rs: list[dict[str, Any]], key: str) -> list[float]:
        return [float(r[key]) for r in rs if r.get(key) is not None and not math.isnan(float(r[key]))]

    geometric = col(rows, "max_penetration_geometric_m")
    failures: dict[str, int] = {}
    for r in rows:
        if not r.get("success"):
            reason = r.get("failure_reason") or "unknown"
            failures[reason] = failures.get(reason, 0) + 1
    exec_t = col(ok, "execution_time_s")
    align = col(ok, "align_time_s")  # gear tasks only
    extra = {"mean_align_s": _mean(align), "median_align_s": _median(align)} if align else {}
    return {
        "episodes": len(rows),
        "successes": len(ok),
        "success_rate": (len(ok) / len(rows)) if rows else None,
        "mean_time_s": _mean(exec_t),
        "median_time_s": _median(exec_t),
        "mean_search_s": _mean(col(ok, "search_time_s")),
        "median_search_s": _median(col(ok, "search_time_s")),
        "mean_insert_s": _mean(col(ok, "insert_time_s")),
        "median_insert_s": _median(col(ok, "insert_time_s")),
        **extra,
        "mean_contact_s": _mean(col(ok, "t_contact_s")),
        "max_force_N": max(col(rows, "peak_force_N"), default=None),
        "max_torque_Nm": max(col(rows, "peak_torque_Nm"), default=None),
        "max_contact_force_N": max(col(rows, "peak_contact_force_N"), default=None),
        "max_penetration_um": (max(col(rows, "max_penetration_m"), default=0.0) * 1e6) if rows else None,
        "max_penetration_geometric_um": (max(geometric) * 1e6) if geometric else None,
        "failures": failures,
        "results": [_jsonable(r) for r in rows],
    }


def _jsonable(row: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in row.items():
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and math.isnan(v):
            v = None
        out[k] = v
    return out
