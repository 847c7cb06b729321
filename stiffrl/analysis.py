"""Analysis of results and training logs: what the experiments report and the plots draw.

Statistics over stored numbers only (nothing here runs the simulator or a network), shared by
:mod:`stiffrl.experiments` (the ``evaluate`` table, the training summary) and :mod:`stiffrl.plots`
(the figures), the way Stable-Baselines3 keeps evaluation in ``common/`` beside the algorithms:

* learning curve: the moving mean of the training return with a Student-t band
  (:func:`learning_curve`, :func:`t_quantile`);
* phase times: execution time and its phases over the successful episodes (:func:`phase_times`,
  :func:`metric_rows`);
* action maps: where the tip was when each stiffness was chosen (:func:`action_map`).
"""

from __future__ import annotations

import functools
import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from stiffrl.config import Task, task_from_yaml_text
from stiffrl.io.results import EpisodeRecord
from stiffrl.io.trainlog import TrainLog

#: Episode phases in time order: (label, summary field). "alignment" only in files that carry it
#: (gear tasks: the bore goes over the shaft to the tooth face, then the teeth mesh and it seats).
PHASES: tuple[tuple[str, str], ...] = (
    ("search", "search_time_s"),
    ("insertion", "insert_time_s"),
    ("alignment", "align_time_s"),
)
TOTAL_FIELD = "execution_time_s"

#: The action map's regions, by where the tip is relative to the hole axis (capture radius r).
REGIONS: tuple[str, ...] = ("off on both axes", "aligned in x only", "aligned in y only", "over the hole")


# --------------------------------------------------------------------------------------------------
# learning curve
# --------------------------------------------------------------------------------------------------
def _t_two_sided_cdf(t: float, nu: int) -> float:
    """P(|T| ≤ t) for Student's t with integer ``nu`` (Abramowitz & Stegun 26.7.3–4, exact series)."""
    theta = math.atan(t / math.sqrt(nu))
    s, c = math.sin(theta), math.cos(theta)
    c2 = c * c
    if nu % 2 == 1:
        total, term = 0.0, 1.0
        if nu > 1:
            total = 1.0
            for k in range(1, (nu - 1) // 2):
                term *= (2 * k) / (2 * k + 1) * c2
                total += term
        return 2.0 / math.pi * (theta + s * c * total)
    total, term = 1.0, 1.0
    for k in range(1, nu // 2):
        term *= (2 * k - 1) / (2 * k) * c2
        total += term
    return s * total


@functools.lru_cache(maxsize=256)
def t_quantile(confidence: float, nu: int) -> float:
    """Half-width factor of the two-sided ``confidence`` t-interval with ``nu`` degrees of freedom.

    E.g. ``t_quantile(0.9, 19) = 1.729`` (the 95th percentile of t₁₉). Bisection on the exact CDF.
    """
    if not 0.0 < confidence < 1.0 or nu < 1:
        raise ValueError("need 0 < confidence < 1 and nu ≥ 1")
    lo, hi = 0.0, 1.0
    while _t_two_sided_cdf(hi, nu) < confidence:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _t_two_sided_cdf(mid, nu) < confidence:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * hi:
            break
    return 0.5 * (lo + hi)


def learning_curve(
    log: TrainLog | Mapping[str, np.ndarray], window: int = 20, confidence: float = 0.9
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Moving mean of the training return with a Student-t confidence band.

    At episode i the window is the trailing ``min(window, i)`` episodes (fewer at the start). The
    band is the two-sided ``confidence`` t-interval of that window's mean, mean ± t·s/√n with the
    sample standard deviation s and n − 1 degrees of freedom; NaN where n < 2. Returns are often
    bimodal (success vs −1), so read the band as a guide to the noise, not an exact coverage.

    Args:
        log: a :class:`TrainLog`, or columns with ``episode`` and ``return``.
        window: episodes in the window (20: the paper-scale ``≈150 episodes`` curve stays readable).
        confidence: two-sided level of the band (0.9 → 90 %).

    Returns:
        (episode, moving_mean, lo, hi), each of shape (n_episodes,).
    """
    cols = log.episodes() if isinstance(log, TrainLog) else log
    episode = np.asarray(cols["episode"])
    r = np.asarray(cols["return"], dtype=float)
    n = len(r)
    mean = np.full(n, np.nan)
    lo = np.full(n, np.nan)
    hi = np.full(n, np.nan)
    for i in range(n):
        x = r[max(0, i - window + 1) : i + 1]
        mean[i] = x.mean()
        if len(x) >= 2:
            half = t_quantile(confidence, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
            lo[i], hi[i] = mean[i] - half, mean[i] + half
    return episode, mean, lo, hi


# ------------------------------------------------------------------------------ phase statistics
def _values(rows: Sequence[Mapping[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        v = r.get(key)
        if v is not None and not math.isnan(float(v)):
            out.append(float(v))
    return out


def phase_times(rows: Sequence[Mapping[str, Any]]) -> dict[str, list[float]]:
    """Times of the successful episodes: ``total`` and each phase present (simulated s)."""
    ok = [r for r in rows if r.get("success")]
    out = {"total": _values(ok, TOTAL_FIELD)}
    for label, key in PHASES:
        vals = _values(ok, key)
        if vals or (label != "alignment" and ok):
            out[label] = vals
    return out


@dataclass(frozen=True)
class MetricRow:
    """One row of the evaluation table: a label, its unit, and mean / median / max (None: no data)."""

    label: str
    unit: str
    digits: int
    mean: float | None
    median: float | None
    max: float | None


def metric_rows(records: Sequence[EpisodeRecord]) -> list[MetricRow]:
    """Execution and phase times (successes) and per-episode peak F/T readings (all episodes)."""
    rows = [r.summary for r in records]

    def row(label: str, unit: str, digits: int, vals: list[float], scale: float = 1.0) -> MetricRow:
        vals = [v * scale for v in vals]
        return MetricRow(
            label,
            unit,
            digits,
            statistics.fmean(vals) if vals else None,
            statistics.median(vals) if vals else None,
            max(vals) if vals else None,
        )

    times = phase_times(rows)
    parts = " + ".join(label for label, _ in PHASES if label in times or label != "alignment")
    out = [row(f"execution time ({parts})", "s", 3, times["total"])]
    out += [
        row(f"{label} time", "s", 3, times.get(label, []))
        for label, _ in PHASES
        if label in times or label != "alignment"
    ]
    ok = [r for r in rows if r.get("success")]
    out.append(row("contact at", "s", 3, _values(ok, "t_contact_s")))
    out.append(row("peak |F| (10 ms mean, F/T)", "N", 2, _values(rows, "peak_force_N")))
    out.append(row("peak |τ| (10 ms mean, F/T)", "Nm", 3, _values(rows, "peak_torque_Nm")))
    out.append(row("peak raw contact |F|", "N", 2, _values(rows, "peak_contact_force_N")))
    # sampled where Bullet's depth peaked, or every tick with --penetration-audit
    out.append(row("worst geometric overlap", "µm", 2, _values(rows, "max_penetration_geometric_m"), 1e6))
    return out


# ----------------------------------------------------------------------------------- action map
def task_of(attrs: Mapping[str, Any], path: object) -> Task:
    """The task a results file was made with (its ``task_yaml`` attribute).

    Raises:
        TaskError: the stored task does not validate (one line naming the file).
    """
    return task_from_yaml_text(str(attrs.get("task_yaml", "")), f"{path} (task_yaml)")


def hole_outline(task: Task) -> tuple[float, str]:
    """Radius (mm) and name of the circle the tip must reach: the hole, or the gear's shaft."""
    geo = task.geometry
    if geo.kind == "peg_in_hole":
        return geo.hole_diam_m * 500.0, "hole"
    return geo.shaft_diameter_mm / 2.0, "shaft"


def agent_step_samples(
    traces: Mapping[str, np.ndarray], actions: np.ndarray, ticks_per_action: int, channel: str = "tip_pos"
) -> tuple[np.ndarray, np.ndarray]:
    """The tip's (x, y) where each agent step's action was chosen, and that action.

    Step k's action acts on trace rows ``k·T … k·T + T − 1`` (T ticks per action); it was chosen
    from the state after row ``k·T − 1`` (row 0 for the first step). Steps beyond the trace are
    dropped.

    Returns:
        ``xy`` (n, 2) in the trace's unit (m) and ``k`` (n,) action indices.
    """
    pos = np.asarray(traces[channel])
    actions = np.asarray(actions, dtype=int)
    rows = np.maximum(np.arange(len(actions)) * ticks_per_action - 1, 0)
    keep = rows < len(pos)
    return pos[rows[keep], :2], actions[keep]


def region_index(x_mm: np.ndarray, y_mm: np.ndarray, radius_mm: float) -> np.ndarray:
    """Index into :data:`REGIONS` of each point (within the radius counts as aligned)."""
    ax = np.abs(np.asarray(x_mm)) <= radius_mm
    ay = np.abs(np.asarray(y_mm)) <= radius_mm
    return np.where(ax & ay, 3, np.where(ax, 1, np.where(ay, 2, 0)))


def count_regions(
    x_mm: np.ndarray, y_mm: np.ndarray, k: np.ndarray, names: Sequence[str], radius_mm: float
) -> dict[str, dict[str, int]]:
    """How often each stiffness was chosen in each region: ``{region: {name: count}}``.

    Raises:
        ValueError: an action index outside ``names``.
    """
    k = np.asarray(k, dtype=int)
    if k.size and (k.min() < 0 or k.max() >= len(names)):
        raise ValueError(f"action index {int(k.max())} outside the task's {len(names)} actions")
    reg = region_index(x_mm, y_mm, radius_mm)
    return {
        region: {name: int(np.sum((reg == ri) & (k == ki))) for ki, name in enumerate(names)}
        for ri, region in enumerate(REGIONS)
    }


@dataclass
class ActionMap:
    """Every agent step of the episodes with traces: where the tip was and what it chose."""

    x_mm: np.ndarray
    y_mm: np.ndarray
    k: np.ndarray
    names: list[str]
    capture_radius_mm: float
    hole_radius_mm: float
    hole_label: str
    frame: str
    episodes: int
    skipped: int
    counts: dict[str, dict[str, int]]

    def to_json(self) -> dict[str, Any]:
        """The region counts as printed by ``plot actions --json``."""
        return {
            "capture_radius_mm": self.capture_radius_mm,
            "frame": self.frame,
            "episodes": self.episodes,
            "episodes_without_traces": self.skipped,
            "steps": int(self.k.size),
            "actions": list(self.names),
            "regions": self.counts,
        }


#: Trace channel per frame: the tip from FK relative to the nominal hole, or the true part tip
#: relative to the true hole.
FRAMES = {"nominal": "tip_pos", "true": "part_tip_pos"}


def action_map(
    episodes: Sequence[EpisodeRecord], task: Task, radius_mm: float = 0.5, frame: str = "nominal"
) -> ActionMap:
    """Collect the action map of ``episodes`` (those with traces).

    Raises:
        ValueError: no episode has traces, or an unknown frame.
    """
    if frame not in FRAMES:
        raise ValueError(f"frame {frame!r}: use one of {', '.join(FRAMES)}")
    xs, ks = [], []
    used = 0
    for ep in episodes:
        if ep.traces is None or FRAMES[frame] not in ep.traces:
            continue
        xy, k = agent_step_samples(ep.traces, ep.actions, task.ticks_per_action, FRAMES[frame])
        xs.append(xy * 1e3)
        ks.append(k)
        used += 1
    if not used:
        raise ValueError("no episode has traces (was it run with --no-traces?)")
    xy = np.concatenate(xs) if xs else np.zeros((0, 2))
    k = np.concatenate(ks).astype(int) if ks else np.zeros(0, dtype=int)
    names = list(task.action_names)
    radius, label = hole_outline(task)
    return ActionMap(
        x_mm=xy[:, 0],
        y_mm=xy[:, 1],
        k=k,
        names=names,
        capture_radius_mm=radius_mm,
        hole_radius_mm=radius,
        hole_label=label,
        frame=frame,
        episodes=used,
        skipped=len(episodes) - used,
        counts=count_regions(xy[:, 0], xy[:, 1], k, names, radius_mm),
    )
