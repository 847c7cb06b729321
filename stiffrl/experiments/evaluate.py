"""The evaluation suite: offset sweeps.

What ``sweep-offsets`` needs beyond :mod:`stiffrl.experiments.rollout` (which runs the episodes);
the statistics the ``evaluate`` table, ``histogram`` and ``plot response|actions`` show (phase times,
the action map) are in :mod:`stiffrl.analysis`. Nothing here runs the simulator itself.

A sweep runs ``episodes_per_cell`` episodes in every cell of a grid of start offsets. Cell
``(iy, ix)`` is the ``k = iy·nx + ix``-th cell; its episodes have the run-wide indices
``k·N … k·N + N − 1`` and are seeded from ``(seed, index)`` like any rollout, so a sweep's results
depend neither on the worker count nor on how often it was interrupted and resumed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stiffrl.config import Task
from stiffrl.experiments import rollout as ro
from stiffrl.experiments.backends import Backend
from stiffrl.io.results import EpisodeRecord, Sweep

_MAX_RANGE_POINTS = 1000

#: What a sweep's grid sets: the start offset from the believed hole, or the hole error (the paper's
#: x-y stage), as the reset option it becomes.
VARY: dict[str, str] = {"start": "offset_mm", "hole": "hole_error_mm"}

#: The random stream of a sweep's per-episode jitter, apart from the episode's own draws.
_JITTER_STREAM = 0x5EEB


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
    :param jitter_mm: each episode's varied value is drawn uniformly, per axis, within
        ``±jitter_mm`` of its cell's centre and within the grid's span (an edge cell's episodes do
        not leave the grid: a ±3 mm grid never runs a 3.2 mm error), from the episode's own seed
        (so it depends on neither the workers nor a resume). 0 (the default) runs every episode at
        the centre. The simulator is deterministic: with a deterministic policy the episodes of a
        cell differ only through this.
    """

    x_mm: tuple[float, ...]
    y_mm: tuple[float, ...]
    episodes_per_cell: int
    seed: int
    options: Mapping[str, Any] = field(default_factory=dict)
    vary: str = "start"
    jitter_mm: float = 0.0

    def __post_init__(self) -> None:
        if self.vary not in VARY:
            raise ValueError(f"vary {self.vary!r}: use one of {', '.join(VARY)}")
        if not (math.isfinite(self.jitter_mm) and self.jitter_mm >= 0.0):
            raise ValueError(f"jitter {self.jitter_mm!r} mm: must be finite and ≥ 0")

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
            centre = (self.x_mm[ix], self.y_mm[iy])
            for job in ro.make_jobs(
                self.seed, n, {**self.options, key: centre}, start=(iy * len(self.x_mm) + ix) * n
            ):
                if self.jitter_mm > 0.0:
                    job = ro.EpisodeJob(
                        job.index, job.seed, {**job.options, key: self.jittered(centre, job.seed)}
                    )
                out.append(job)
        return out

    def jittered(self, centre: tuple[float, float], episode_seed: int) -> tuple[float, float]:
        """The varied value of the episode seeded ``episode_seed`` in the cell at ``centre`` (mm)."""
        u = np.random.default_rng([episode_seed, _JITTER_STREAM]).uniform(0.0, 1.0, 2)
        out = []
        for c, grid, ui in zip(centre, (self.x_mm, self.y_mm), u, strict=True):
            lo, hi = max(c - self.jitter_mm, min(grid)), min(c + self.jitter_mm, max(grid))
            out.append(round(lo + float(ui) * (hi - lo), 9))
        return (out[0], out[1])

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
    old_jitter = float(existing.attrs.get("cell_jitter_mm", 0.0))  # files before the jitter had none
    if old_jitter != plan.jitter_mm:
        return f"it jitters each cell by ±{old_jitter:g} mm, not ±{plan.jitter_mm:g} (--cell-jitter-mm)"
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
