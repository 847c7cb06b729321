"""Run policies for many episodes, in parallel processes, with results identical for any worker count.

Episode ``i`` of a run with seed ``S`` is seeded from ``SeedSequence([S, i])`` alone (its env reset,
its hole error and start draws, its sensor noise, a random policy's choices), and results are
reassembled in index order, so 1 worker and N workers, local or on Ray
(:mod:`stiffrl.experiments.backends`), give the same file.
"""

from __future__ import annotations

import math
import statistics
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stiffrl.agents.baselines import Policy, make_baseline
from stiffrl.config import Task, TaskError, task_from_yaml_text
from stiffrl.experiments.backends import Backend, Work, as_backend
from stiffrl.experiments.backends import default_workers as default_workers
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


@dataclass(frozen=True)
class PolicySource:
    """A policy as shipped to workers: its spec and, for a policy file, the file's bytes.

    Workers never open the file (it may not exist on their machine): they load the bytes.
    """

    spec: str
    content: bytes | None = None


def _is_file_spec(spec: str) -> bool:
    return not spec.startswith("tcp://") and (spec.endswith(".pt") or "/" in spec)


def policy_source(spec: str | PolicySource) -> PolicySource:
    """The spec with, for a policy file, its bytes (read once, here).

    Raises:
        ValueError: a policy file that cannot be read (one line).
    """
    if isinstance(spec, PolicySource):
        return spec
    if not _is_file_spec(spec):
        return PolicySource(spec)
    from stiffrl.agents.dqn import PolicyFileError

    try:
        return PolicySource(spec, Path(spec).read_bytes())
    except FileNotFoundError:
        raise PolicyFileError(f"{spec}: no such policy file") from None
    except OSError as exc:
        raise PolicyFileError(f"{spec}: cannot read the policy file ({exc.strerror})") from None


def make_policy(task: Task, spec: str | PolicySource) -> Policy:
    """A policy from its spec: ``oracle``, ``random``, ``fixed:NAME``, a policy file (``*.pt``) or
    ``tcp://HOST:PORT`` (a ``stiffrl serve`` server, :class:`stiffrl.deploy.policy.TcpPolicy`).

    A policy file is loaded without unpickling (tensors and plain values only) and checked against
    the task's observation and action sizes; a :class:`PolicySource` with bytes is loaded from them.

    Raises:
        ValueError: an unknown spec, stiffness name, or a bad/mismatched policy file (one line).
    """
    content = None
    if isinstance(spec, PolicySource):
        spec, content = spec.spec, spec.content
    if spec.startswith("tcp://"):
        from stiffrl.deploy.policy import TcpPolicy

        return TcpPolicy(task, spec)
    if _is_file_spec(spec):
        from stiffrl.agents.dqn import PolicyFileError, load_policy

        policy = load_policy(spec, expect_obs_dim=8, expect_n_actions=task.n_actions, content=content)
        why = state_mismatch(policy.meta, task)
        if why is not None:
            raise PolicyFileError(f"{spec}: {why}")
        return policy
    return make_baseline(task, spec)


def state_mismatch(meta: dict[str, Any], task: Task) -> str | None:
    """Why a policy whose file metadata is ``meta`` must not run on ``task`` (None: it may).

    A policy sees the observation as its training task scaled it (``state``: the position, force
    and torque scales, the goal depth and the bound). Run on a task that scales it otherwise, the
    same contact would read as another state and the policy would act on numbers it never saw, with
    nothing to show for it but wrong results. So the two ``state`` sections must be equal. A file
    without its training task (``task_yaml``) is not checked.
    """
    text = meta.get("task_yaml")
    if not text:
        return None
    try:
        trained = task_from_yaml_text(str(text), "the policy file's task_yaml").state
    except TaskError:  # a stored task this version cannot read: not this check's business
        return None
    have, want = trained.model_dump(mode="json"), task.state.model_dump(mode="json")
    for key, value in have.items():
        if want.get(key) != value:
            return (
                f"trained with state.{key} {value}, task {task.name!r} has {want.get(key)}: the policy would "
                "read its observations on another scale; run it on the task it was trained on (its run "
                "folder's task.yaml) or give the task that state section"
            )
    return None


def run_episode(
    env: Any, policy: Policy, job: EpisodeJob, record: bool, observer: Callable[[Any], None] | None = None
) -> EpisodeRecord:
    """Run one episode to its end and package it.

    An exception inside the episode ends that episode with ``failure_reason="error"`` and the
    message in ``detail``: one bad episode never loses the others. ``observer(env)``, if given, is
    called after the reset and after every step (e.g. to render a frame).
    """
    actions: list[int] = []
    ret = 0.0
    try:
        obs, info = env.reset(seed=job.seed, options=job.options)
        policy.reset(np.random.default_rng([job.seed, 1]))
        done = env.episode.done
        if observer is not None:
            observer(env)
        while not done:
            a = policy.act(obs, info)
            actions.append(a if isinstance(a, int) else a.action)
            obs, r, term, trunc, info = env.step(a)
            ret += r
            done = term or trunc
            if observer is not None:
                observer(env)
        summary = env.episode.summary.as_dict()
    except Exception as exc:
        summary = {
            "success": False,
            "failure_reason": "error",
            "detail": f"{type(exc).__name__}: {exc}",
            "steps": len(actions),
        }
        traceback.print_exc()
    extra = getattr(policy, "episode_summary", None)  # e.g. the tcp:// policy's watchdog events
    if extra is not None:
        summary.update(extra())
    opts = getattr(env.episode, "options", None)
    if opts is not None:
        summary["offset_mm"] = [v * 1e3 for v in opts.offset_m]
        summary["hole_error_mm"] = [v * 1e3 for v in opts.hole_error_m]
        summary["tilt_deg"] = math.degrees(opts.tilt_rad)
    if summary.get("failure_reason") != "error" and env.episode.part_placed:
        # where the part's tip ended, from the true hole's top centre: where a failure stopped
        summary["end_tip_mm"] = [v * 1e3 for v in env.episode.privileged()["part_tip_rel_hole"].tolist()]
    summary["episode_seed"] = job.seed
    summary["index"] = job.index
    summary["return"] = ret
    tr = env.episode.trace
    traces = tr.arrays() if (record and tr is not None) else None
    return episode_record(summary, actions, traces)


# ------------------------------------------------------------------------------ worker processes
class _EpisodeWorker:
    """A worker's env and policy, built once from the shipped task YAML and policy."""

    def __init__(self, task_yaml: str, policy: PolicySource, record: bool) -> None:
        from stiffrl.envs.insertion import InsertionEnv

        task = task_from_yaml_text(task_yaml, "<task>")
        self.env = InsertionEnv(task, record=record)
        self.policy = make_policy(task, policy)
        self.record = record

    def close(self) -> None:
        self.env.close()


def _run_episode_job(worker: _EpisodeWorker, job: EpisodeJob) -> EpisodeRecord:
    return run_episode(worker.env, worker.policy, job, worker.record)


def episode_work(task: Task, policy_spec: str | PolicySource, record: bool = False) -> Work:
    """What a backend needs to run episodes of ``task`` with the policy: plain data only."""
    return Work(
        _EpisodeWorker, _run_episode_job, (task.to_yaml(), policy_source(policy_spec), record), "episode"
    )


def run_episodes(
    task: Task,
    policy_spec: str | PolicySource,
    jobs: Sequence[EpisodeJob],
    workers: int | Backend = 1,
    record: bool = False,
    on_result: Callable[[EpisodeRecord], None] | None = None,
) -> list[EpisodeRecord]:
    """Run ``jobs`` and return their records in job order.

    Args:
        task: the validated task.
        policy_spec: ``oracle``, ``random``, ``fixed:NAME`` or a policy file (its bytes are read
            here and shipped; each worker builds the policy from them).
        jobs: the episodes.
        workers: a worker count (the local process pool; 1: in this process) or a
            :class:`~stiffrl.experiments.backends.Backend` (e.g. Ray). The records are the same.
        record: keep the 1 kHz traces.
        on_result: called with each record as it completes (any order), e.g. for a progress bar.

    On KeyboardInterrupt the records finished so far are available as the exception's
    ``partial`` attribute (in job order), so a caller can save them.

    Raises:
        BackendError: an episode whose worker process kept dying.
    """
    source = policy_source(policy_spec)
    make_policy(task, source)  # fail fast in this process on a bad spec
    return as_backend(workers).map(episode_work(task, source, record), jobs, on_result)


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
        **_watchdog_totals(rows),
        **_substep_totals(rows),
        "results": [_jsonable(r) for r in rows],
    }


def _watchdog_totals(rows: list[dict[str, Any]]) -> dict[str, int]:
    """``tcp://`` policies: the watchdog's events over all episodes (absent for other policies)."""
    keys = ("watchdog_events", "watchdog_late", "watchdog_lost")
    if not any("watchdog_events" in r for r in rows):
        return {}
    return {k: sum(int(r.get(k, 0)) for r in rows) for k in keys}


def _substep_totals(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Tasks with ``physics.substep_zones``: the ticks that ran sub-stepped, in all and per episode
    (absent for other tasks)."""
    counted = [int(r["substep_ticks"]) for r in rows if r.get("substep_ticks") is not None]
    if not counted:
        return {}
    return {"substep_ticks": sum(counted), "mean_substep_ticks": statistics.fmean(counted)}


def _jsonable(row: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in row.items():
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and math.isnan(v):
            v = None
        out[k] = v
    return out
