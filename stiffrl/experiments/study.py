"""The sampling-period study (the paper's Table II): the same episodes at several admittance periods.

For each admittance-model period ``admittance.period_ms`` the task is re-validated with that period
(everything else unchanged), and the *same* episode jobs — the same seeds, so the same hole errors,
start offsets and sensor-noise streams — are run through :func:`stiffrl.experiments.rollout.run_episodes`
with the 1 kHz traces on. A paired comparison: the period is the only thing that differs.

Metrics per episode (``docs/study.md`` defines them with units and windows):

* **recognition time of contact** — from the contact time (first 1 kHz sample with the true
  contact force above ``termination.contact_threshold_N``; see :func:`touch_time`) to the start of
  the first agent step whose stiffness differs from the one in effect at contact (DESIGN §4; the
  paper: "the time interval between the contact time and the time the agent selected the action for
  contact"). ``None`` when the policy never switched after contact.
* **max / mean force deviation during contact** — max and mean of |f_z − f̄_z| over the contact
  window [t_touch, t_search_end] (to the episode's end where the search never ended), f_z the wrist
  F/T reading the controller sees (1 kHz samples), f̄_z its mean over the same window.

Nothing here runs the simulator directly; the episodes go through ``run_episodes``.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import ValidationError

from stiffrl.config import Task, TaskError
from stiffrl.experiments import rollout as ro
from stiffrl.experiments.backends import Backend
from stiffrl.io.results import EpisodeRecord

#: Failure reasons counted as an unstable loop (the force or moment limit, or a non-finite state).
UNSTABLE_REASONS = ("force", "torque", "unstable")

#: Per-episode metric columns the study adds to each period's episode rows, with units.
METRIC_UNITS: dict[str, str] = {
    "t_touch_s": "s",
    "recognition_s": "s",
    "max_dev_N": "N",
    "mean_dev_N": "N",
    "max_dev_contact_N": "N",
    "mean_dev_contact_N": "N",
    "contact_window_s": "s",
    "ripple_rms_N": "N",
}

#: The definitions stored with every study file (docs/study.md has them in full).
METRIC_DEFINITIONS: dict[str, str] = {
    "t_touch_s": (
        "contact time: first 1 kHz sample whose true contact force |F_contact| (simulator ground truth) "
        "exceeds termination.contact_threshold_N, s"
    ),
    "recognition_s": (
        "from t_touch to the start j*T_agent of the first agent step whose stiffness index differs "
        "from the one in effect at t_touch (step ceil(t_touch/T_agent)-1), s; NaN: no switch"
    ),
    "max_dev_N": (
        "max over [t_touch, t_search_end] (to t_end if the search never ended) of |f_z - mean f_z|, "
        "f_z the F/T reading at the tip (world z, 1 kHz), N"
    ),
    "mean_dev_N": "mean over the same window of |f_z - mean f_z|, N",
    "max_dev_contact_N": "as max_dev_N on the true contact force (simulator ground truth), N",
    "mean_dev_contact_N": "as mean_dev_N on the true contact force, N",
    "contact_window_s": "length of that window, s",
    "ripple_rms_N": (
        "diagnostic: RMS over the same window of f_z minus its centred 50 ms moving mean (the "
        "oscillation without the slow rise of the pressing force), N"
    ),
    "execution_time_s": "t_insert_end - t_contact (successes only), s",
}

_MAX_PERIODS = 32


# ------------------------------------------------------------------------------------ parsing
def parse_periods_ms(text: str, option: str = "--periods") -> tuple[float, ...]:
    """Parse a comma-separated list of positive periods in milliseconds (``"1,2,5,20"``).

    Raises:
        ValueError: not numbers, not positive or finite, repeated, or none; one line naming ``option``.
    """
    try:
        periods = tuple(float(p) for p in text.split(",") if p.strip())
    except ValueError:
        raise ValueError(f"{option}: {text!r} is not a comma-separated list of milliseconds") from None
    if not periods or any(not (math.isfinite(p) and p > 0) for p in periods):
        raise ValueError(f"{option}: {text!r}: give positive periods in ms, e.g. 1,2,5,20")
    if len(set(periods)) != len(periods):
        raise ValueError(f"{option}: {text!r}: a period is repeated")
    if len(periods) > _MAX_PERIODS:
        raise ValueError(f"{option}: {text!r}: at most {_MAX_PERIODS} periods")
    return periods


def with_overrides(task: Task, overrides: dict[str, Any], label: str = "") -> Task:
    """``task`` with dotted-path settings replaced (``{"admittance.period_ms": 5.0}``), validated again.

    Raises:
        TaskError: an unknown path or a value the schema refuses (one line).
    """
    data = task.model_dump(mode="python", by_alias=True)
    for path, value in overrides.items():
        keys = path.split(".")
        node = data
        for k in keys[:-1]:
            if not isinstance(node.get(k), dict):
                raise TaskError(f"{label or task.name}: {path}: no such task section")
            node = node[k]
        if keys[-1] not in node:
            raise TaskError(f"{label or task.name}: {path}: no such task setting")
        node[keys[-1]] = value
    try:
        return Task.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = ".".join(str(p) for p in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        raise TaskError(f"{label or task.name}: {loc + ': ' if loc else ''}{msg}") from None


def period_task(task: Task, period_ms: float) -> Task:
    """``task`` with ``admittance.period_ms = period_ms``, validated again (the period must be a whole
    multiple of the controller period).

    Raises:
        TaskError: the period does not fit the task (one line naming the field).
    """
    return with_overrides(
        task, {"admittance.period_ms": float(period_ms)}, f"task {task.name!r} at {period_ms:g} ms"
    )


# ------------------------------------------------------------------------------------ metrics
def recognition_time(actions: Sequence[int], t_contact: float | None, agent_period_s: float) -> float | None:
    """Contact → the start of the first agent step whose action differs from the one at contact (s).

    Agent step ``j`` is chosen at ``j·T`` and is in effect for ``(j·T, (j+1)·T]`` (the 1 kHz samples at
    the end of ticks ``j·n + 1 … (j+1)·n``), so the step in effect at a contact sampled at ``t_c`` is
    ``ceil(t_c / T) − 1``.

    Args:
        actions: the action index of each agent step, in order.
        t_contact: contact time (s from the episode start), or None (no contact).
        agent_period_s: the agent's decision period T (s).

    Returns:
        ``j·T − t_c`` for the first such step ``j``; None without contact or without a change.
    """
    if t_contact is None or not math.isfinite(t_contact):
        return None
    # a contact exactly at the end of step j's window (t_c = (j+1)·T, to rounding) is still step j
    j_c = max(0, math.ceil(t_contact / agent_period_s - 1e-9) - 1)
    if j_c >= len(actions):
        return None
    at_contact = int(actions[j_c])
    for j in range(j_c + 1, len(actions)):
        if int(actions[j]) != at_contact:
            return j * agent_period_s - t_contact
    return None


def force_deviation(
    t: np.ndarray, fz: np.ndarray, t_start: float | None, t_stop: float | None
) -> tuple[float | None, float | None]:
    """Max and mean of |f_z − f̄_z| over the samples with ``t_start ≤ t ≤ t_stop`` (N).

    f̄_z is the mean of f_z over the same samples. ``t_stop`` None: to the last sample.

    Returns:
        (max, mean), or (None, None) without contact or without samples in the window.
    """
    if t_start is None or not math.isfinite(t_start):
        return None, None
    t = np.asarray(t, dtype=float)
    stop = t[-1] if t_stop is None or not math.isfinite(t_stop) or len(t) == 0 else t_stop
    sel = (t >= t_start - 1e-12) & (t <= stop + 1e-12)
    if not np.any(sel):
        return None, None
    f = np.asarray(fz, dtype=float)[sel]
    dev = np.abs(f - f.mean())
    return float(dev.max()), float(dev.mean())


#: Length of the moving mean that :func:`ripple_rms` removes (s).
RIPPLE_WINDOW_S = 0.05


def ripple_rms(t: np.ndarray, fz: np.ndarray, t_start: float, t_stop: float, dt: float) -> float | None:
    """RMS of f_z minus its centred :data:`RIPPLE_WINDOW_S` moving mean over ``[t_start, t_stop]`` (N).

    A diagnostic beside the paper's deviations: it keeps the oscillation and drops the slow rise of
    the pressing force. The moving mean is taken over the whole trace (edges: the available samples).
    """
    t = np.asarray(t, dtype=float)
    f = np.asarray(fz, dtype=float)
    n = max(1, round(RIPPLE_WINDOW_S / dt))
    kernel = np.ones(n)
    smooth = np.convolve(f, kernel, mode="same") / np.convolve(np.ones_like(f), kernel, mode="same")
    sel = (t >= t_start - 1e-12) & (t <= t_stop + 1e-12)
    if not np.any(sel):
        return None
    r = f[sel] - smooth[sel]
    return float(np.sqrt(np.mean(r * r)))


def _finite(v: Any) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def touch_time(t: np.ndarray, contact_wrench: np.ndarray, threshold_N: float) -> float | None:
    """First sample time (s) whose true contact force magnitude exceeds ``threshold_N``; None if none.

    The episode's own ``t_contact`` is judged on the F/T reading, which a noisy sensor (σ ≳ 0.2 N per
    axis against a 0.5 N threshold) crosses in free flight; the simulator's contact force does not.
    """
    f = np.asarray(contact_wrench, dtype=float)[:, :3]
    above = np.flatnonzero(np.einsum("ij,ij->i", f, f) > threshold_N * threshold_N)
    return float(t[above[0]]) if above.size else None


def episode_metrics(rec: EpisodeRecord, agent_period_s: float, threshold_N: float) -> dict[str, float | None]:
    """The study's metrics for one recorded episode (keys :data:`METRIC_UNITS`).

    Args:
        rec: the episode, with its 1 kHz traces (``t``, ``wrench``, ``contact_wrench``).
        agent_period_s: the agent's decision period (s).
        threshold_N: the contact threshold (the task's ``termination.contact_threshold_N``).

    Raises:
        ValueError: the record has no traces (the study needs them).
    """
    s = rec.summary
    out: dict[str, float | None] = dict.fromkeys(METRIC_UNITS)
    tr = rec.traces
    if tr is None or not {"t", "wrench", "contact_wrench"} <= set(tr):
        if s.get("failure_reason") in ("error", "unreachable") or not s.get("steps"):
            return out
        raise ValueError("the sampling study needs the episodes' 1 kHz traces (record=True)")
    t = np.asarray(tr["t"], dtype=float)
    if len(t) == 0:
        return out
    t_c = touch_time(t, tr["contact_wrench"], threshold_N)
    out["t_touch_s"] = t_c
    out["recognition_s"] = recognition_time(rec.actions, t_c, agent_period_s)
    if t_c is None:
        return out
    t_stop = _finite(s.get("t_search_end_s"))
    if t_stop is None or t_stop < t_c:
        t_stop = float(t[-1])
    out["max_dev_N"], out["mean_dev_N"] = force_deviation(t, tr["wrench"][:, 2], t_c, t_stop)
    out["max_dev_contact_N"], out["mean_dev_contact_N"] = force_deviation(
        t, tr["contact_wrench"][:, 2], t_c, t_stop
    )
    out["contact_window_s"] = t_stop - t_c
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    out["ripple_rms_N"] = ripple_rms(t, tr["wrench"][:, 2], t_c, t_stop, dt)
    return out


# ------------------------------------------------------------------------------------ the study
@dataclass
class PeriodResult:
    """One admittance period: its validated task, episode records and per-episode metrics."""

    period_ms: float
    task: Task
    records: list[EpisodeRecord]
    metrics: list[dict[str, float | None]] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """Per-period figures (see :func:`summarise_period`)."""
        return summarise_period(self.period_ms, self.records, self.metrics)


@dataclass
class SamplingStudy:
    """The whole study: the base task, the policy, the seed, and one :class:`PeriodResult` per period."""

    task: Task
    policy: str
    seed: int
    episodes: int
    periods: list[PeriodResult]

    def summaries(self) -> list[dict[str, Any]]:
        """One summary per period, in the order given."""
        return [p.summary() for p in self.periods]


def _mean(v: list[float]) -> float | None:
    return statistics.fmean(v) if v else None


def summarise_period(
    period_ms: float, records: Sequence[EpisodeRecord], metrics: Sequence[dict[str, float | None]]
) -> dict[str, Any]:
    """Success, execution time, recognition and deviation figures of one period.

    Deviations and recognition are averaged over the episodes that made contact (failed ones too: an
    unstable loop still has a contact phase up to the failure); execution time over the successes.
    """
    base = ro.summarise(records)

    def col(key: str) -> list[float]:
        return [float(m[key]) for m in metrics if m.get(key) is not None]

    contacted = sum(1 for m in metrics if m.get("t_touch_s") is not None)
    unstable = sum(base["failures"].get(k, 0) for k in UNSTABLE_REASONS)
    rec_t = col("recognition_s")
    return {
        "period_ms": period_ms,
        "episodes": base["episodes"],
        "successes": base["successes"],
        "success_rate": base["success_rate"],
        "unstable": unstable,
        "failures": base["failures"],
        "mean_time_s": base["mean_time_s"],
        "median_time_s": base["median_time_s"],
        "contacted": contacted,
        "recognised": len(rec_t),
        "recognition_mean_ms": None if not rec_t else 1e3 * statistics.fmean(rec_t),
        "recognition_median_ms": None if not rec_t else 1e3 * statistics.median(rec_t),
        "max_dev_mean_N": _mean(col("max_dev_N")),
        "max_dev_max_N": max(col("max_dev_N"), default=None),
        "mean_dev_mean_N": _mean(col("mean_dev_N")),
        "max_dev_contact_mean_N": _mean(col("max_dev_contact_N")),
        "mean_dev_contact_mean_N": _mean(col("mean_dev_contact_N")),
        "ripple_rms_mean_N": _mean(col("ripple_rms_N")),
        "max_force_N": base["max_force_N"],
    }


def run_sampling_study(
    task: Task,
    periods_ms: Sequence[float],
    policy: str,
    episodes: int,
    seed: int = 0,
    workers: int | Backend = 1,
    reset_options: dict[str, Any] | None = None,
    on_result: Callable[[float, EpisodeRecord], None] | None = None,
    on_period: Callable[[SamplingStudy], None] | None = None,
) -> SamplingStudy:
    """Run the same ``episodes`` jobs at every admittance period in ``periods_ms``.

    Args:
        task: the validated base task (its own ``admittance.period_ms`` is ignored).
        periods_ms: the admittance-model periods (ms), each a whole multiple of the controller's.
        policy: ``oracle``, ``random``, ``fixed:NAME`` or a policy file.
        episodes: episodes per period.
        seed: run seed; episode ``i`` is seeded from ``(seed, i)`` at every period.
        workers: processes, or a backend (results are the same for any count and backend).
        reset_options: per-episode reset options shared by all (``offset_mm``, ``tilt_deg``).
        on_result: called with (period, record) as each episode completes.
        on_period: called with the study so far after each period (e.g. to save it).

    Raises:
        TaskError: a period that does not fit the task (checked for all before any episode runs).
    """
    tasks = [(float(p), period_task(task, p)) for p in periods_ms]
    jobs = ro.make_jobs(seed, episodes, reset_options)  # the same seeds at every period: paired
    agent_period_s = task.agent.period_ms * 1e-3
    threshold = task.termination.contact_threshold_N
    study = SamplingStudy(task, policy, seed, episodes, [])
    for period, t_p in tasks:
        cb = None if on_result is None else (lambda rec, _p=period: on_result(_p, rec))
        records = ro.run_episodes(t_p, policy, jobs, workers=workers, record=True, on_result=cb)
        metrics = [episode_metrics(r, agent_period_s, threshold) for r in records]
        study.periods.append(PeriodResult(period, t_p, records, metrics))
        if on_period is not None:
            on_period(study)
    return study


def study_json(study: SamplingStudy, per_episode: bool = True) -> dict[str, Any]:
    """The ``study sampling --json`` object: settings, per-period summaries and (optionally) rows."""
    periods = []
    for p in study.periods:
        entry = p.summary()
        if per_episode:
            entry["results"] = [
                {**ro._jsonable(r.summary), **{k: m[k] for k in METRIC_UNITS}}
                for r, m in zip(p.records, p.metrics, strict=True)
            ]
        periods.append(entry)
    return {
        "study": "sampling",
        "task": study.task.name,
        "policy": study.policy,
        "seed": study.seed,
        "episodes": study.episodes,
        "periods": periods,
    }
