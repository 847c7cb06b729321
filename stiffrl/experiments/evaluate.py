"""The evaluation suite: offset sweeps, per-phase statistics, and the action map's regions.

What the ``evaluate``, ``sweep-offsets``, ``histogram`` and ``plot response|actions`` commands need
beyond :mod:`stiffrl.experiments.rollout` (which runs the episodes): nothing here runs the simulator
itself.

A sweep runs ``episodes_per_cell`` episodes in every cell of a grid of start offsets. Cell
``(iy, ix)`` is the ``k = iy·nx + ix``-th cell; its episodes have the run-wide indices
``k·N … k·N + N − 1`` and are seeded from ``(seed, index)`` like any rollout, so a sweep's results
depend neither on the worker count nor on how often it was interrupted and resumed.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stiffrl.config import Task, task_from_yaml_text
from stiffrl.experiments import rollout as ro
from stiffrl.experiments.backends import Backend
from stiffrl.io.results import EpisodeRecord, Sweep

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

_MAX_RANGE_POINTS = 1000

#: What a sweep's grid sets: the start offset from the believed hole, or the hole error (the paper's
#: x-y stage), as the reset option it becomes.
VARY: dict[str, str] = {"start": "offset_mm", "hole": "hole_error_mm"}


# ------------------------------------------------------------------------------------- ranges
def parse_range(text: str, option: str) -> tuple[float, ...]:
    """Parse ``START:STOP:STEP`` (STOP included) or a single value, in mm.

    Values are ``round(START + k·STEP, 9)`` for k = 0, 1, … while ≤ STOP (to within float drift), so
    ``-1:1:0.1`` ends at exactly 1.0 and has 21 points.

    Raises:
        ValueError: a malformed range; the message names ``option``.
    """
    parts = [p.strip() for p in text.split(":")]
    example = f"give START:STOP:STEP in mm, e.g. {option} -2:2:0.5 (or one value)"
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{option} {text!r}: not a range; {example}") from None
    if len(nums) == 1:
        nums = [nums[0], nums[0], 1.0]
    if len(nums) != 3:
        raise ValueError(f"{option} {text!r}: not a range; {example}")
    a, b, step = nums
    if not all(math.isfinite(v) for v in nums):
        raise ValueError(f"{option} {text!r}: values must be finite")
    if step <= 0:
        raise ValueError(f"{option} {text!r}: STEP must be positive")
    if a > b:
        raise ValueError(f"{option} {text!r}: START must not exceed STOP")
    n = math.floor((b - a) / step + 1e-9)
    if n + 1 > _MAX_RANGE_POINTS:
        raise ValueError(f"{option} {text!r}: {n + 1} points; at most {_MAX_RANGE_POINTS}")
    return tuple(round(a + k * step, 9) + 0.0 for k in range(n + 1))


# ------------------------------------------------------------------------------------- sweeps
@dataclass(frozen=True)
class SweepPlan:
    """The grid of a sweep and how its episodes are indexed and seeded.

    :param x_mm: cell centres in x (mm): start offsets from the nominal hole, or hole errors.
    :param y_mm: likewise in y.
    :param episodes_per_cell: episodes in each cell.
    :param seed: run seed; episode ``index`` is seeded from ``(seed, index)``.
    :param options: reset options shared by all cells (e.g. ``tilt_deg``); the varied one is the cell's.
    :param vary: ``start`` (the cell sets ``offset_mm``) or ``hole`` (``hole_error_mm``); see :data:`VARY`.
    """

    x_mm: tuple[float, ...]
    y_mm: tuple[float, ...]
    episodes_per_cell: int
    seed: int
    options: Mapping[str, Any] = field(default_factory=dict)
    vary: str = "start"

    def __post_init__(self) -> None:
        if self.vary not in VARY:
            raise ValueError(f"vary {self.vary!r}: use one of {', '.join(VARY)}")

    @property
    def cells(self) -> list[tuple[int, int]]:
        """All cells ``(iy, ix)``, in index order (row-major, x fastest)."""
        return [(iy, ix) for iy in range(len(self.y_mm)) for ix in range(len(self.x_mm))]

    def cell_of(self, index: int) -> tuple[int, int]:
        """The cell ``(iy, ix)`` of run-wide episode ``index``."""
        return divmod(index // self.episodes_per_cell, len(self.x_mm))

    def jobs(self, cells: Sequence[tuple[int, int]]) -> list[ro.EpisodeJob]:
        """The episodes of ``cells``, each with its cell's start offset or hole error."""
        out: list[ro.EpisodeJob] = []
        n = self.episodes_per_cell
        key = VARY[self.vary]
        for iy, ix in cells:
            opts = {**self.options, key: (self.x_mm[ix], self.y_mm[iy])}
            out += ro.make_jobs(self.seed, n, opts, start=(iy * len(self.x_mm) + ix) * n)
        return out

    def complete_cells(self, records: Sequence[EpisodeRecord]) -> set[tuple[int, int]]:
        """Cells with all their episodes among ``records`` (tagged by :meth:`tag`)."""
        count: dict[tuple[int, int], int] = {}
        for r in records:
            cell = (int(r.summary["cell_iy"]), int(r.summary["cell_ix"]))
            count[cell] = count.get(cell, 0) + 1
        return {c for c, n in count.items() if n >= self.episodes_per_cell}

    def tag(self, rec: EpisodeRecord) -> EpisodeRecord:
        """Mark a finished episode with its cell and run-wide index (from ``summary["index"]``)."""
        index = int(rec.summary.get("episode_index", rec.summary.get("index", -1)))
        iy, ix = self.cell_of(index)
        rec.summary.update(cell_ix=ix, cell_iy=iy, episode_index=index)
        return rec


def resume_mismatch(existing: Sweep, attrs: Mapping[str, Any], plan: SweepPlan) -> str | None:
    """Why ``existing`` cannot be continued by a sweep with ``attrs`` and ``plan`` (None: it can)."""
    for key, what in (("task_yaml", "task"), ("policy", "policy"), ("seed", "seed")):
        if str(existing.attrs.get(key)) != str(attrs.get(key)):
            old = "another task" if key == "task_yaml" else repr(existing.attrs.get(key))
            return f"it was made with {old} ({what} differs)"
    if existing.episodes_per_cell != plan.episodes_per_cell:
        return f"it has {existing.episodes_per_cell} episodes per cell, not {plan.episodes_per_cell}"
    same_grid = (
        len(existing.x_mm) == len(plan.x_mm)
        and len(existing.y_mm) == len(plan.y_mm)
        and np.allclose(existing.x_mm, plan.x_mm, rtol=0, atol=1e-9)
        and np.allclose(existing.y_mm, plan.y_mm, rtol=0, atol=1e-9)
    )
    if not same_grid:
        return "its grid (--x-mm, --y-mm) differs"
    old_vary = str(existing.attrs.get("vary", "start"))  # files before `vary` swept the start
    if old_vary != plan.vary:
        return f"it varies the {old_vary} (--vary {old_vary}), not the {plan.vary}"
    if str(existing.attrs.get("reset_options")) != str(attrs.get("reset_options")):
        return "its reset options (--tilt-deg, --offset-mm, --hole-error-mm) differ"
    return None


def run_sweep(
    task: Task,
    policy: str,
    plan: SweepPlan,
    workers: int | Backend,
    done: Sequence[EpisodeRecord] = (),
    save: Callable[[list[EpisodeRecord]], None] | None = None,
    on_result: Callable[[EpisodeRecord], None] | None = None,
) -> list[EpisodeRecord]:
    """Run the cells of ``plan`` that ``done`` does not complete; return all records, index order.

    Args:
        task: the validated task.
        policy: the policy spec.
        plan: the grid.
        workers: processes, or a backend (:mod:`stiffrl.experiments.backends`).
        done: records of an earlier, interrupted sweep (tagged); only its complete cells are kept.
        save: called with all complete cells' records each time a cell completes.
        on_result: called with every finished episode (progress).

    On KeyboardInterrupt the exception's ``partial`` attribute holds the records of the complete
    cells (already passed to ``save``).
    """
    complete = plan.complete_cells(done)
    kept: dict[int, EpisodeRecord] = {}
    for r in done:
        if (int(r.summary["cell_iy"]), int(r.summary["cell_ix"])) in complete:
            kept[int(r.summary["episode_index"])] = r
    missing = [c for c in plan.cells if c not in complete]
    pending: dict[tuple[int, int], list[EpisodeRecord]] = {}

    def ordered() -> list[EpisodeRecord]:
        return [kept[i] for i in sorted(kept)]

    def collect(rec: EpisodeRecord) -> None:
        plan.tag(rec)
        cell = (int(rec.summary["cell_iy"]), int(rec.summary["cell_ix"]))
        pending.setdefault(cell, []).append(rec)
        if len(pending[cell]) == plan.episodes_per_cell:
            for r in pending.pop(cell):
                kept[int(r.summary["episode_index"])] = r
            if save is not None:
                save(ordered())
        if on_result is not None:
            on_result(rec)

    if missing:
        try:
            ro.run_episodes(task, policy, plan.jobs(missing), workers=workers, on_result=collect)
        except KeyboardInterrupt as exc:
            exc.partial = ordered()  # type: ignore[attr-defined]
            raise
    return ordered()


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
    # sampled where Bullet's depth peaked, or every contact tick with --penetration-audit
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
