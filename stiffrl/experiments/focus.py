"""``dqn.focus``: training episodes drawn where the learner has been failing (not the paper's).

The hole error is never observed, so a policy has to learn a search that works for every error the
task can draw; uniform draws visit the square's edges and corners — where the learned searches of
the default miss (docs/peg-evaluation.md) — as rarely as its middle. With ``dqn.focus`` a fraction
of the training episodes draws its error from a cell of a ``bins`` × ``bins`` grid over the task's
hole-error square, chosen in proportion to the cell's failure rate over its last ``window``
training episodes, or to a power of it (prioritised level replay, Jiang et al. 2021, with the hole
error as the level).

Deterministic: episode ``i``'s draw depends on its own stream :func:`focus_rng` ``(seed, i)`` and
on the outcomes of the episodes the learner has taken before its round was made (the run's log),
which the checkpoint holds, so the run is the same for any number of processes and after a resume.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from stiffrl.config import FocusConfig, HoleErrorDistribution

_FOCUS_STREAM = 0xF0C05  # entropy of the focused draws

#: The log's columns of each training episode's hole error (``train._episode_columns``).
ERROR_COLUMNS = ("hole_error_x_mm", "hole_error_y_mm")


def focus_rng(seed: int, index: int) -> np.random.Generator:
    """The stream of training episode ``index``'s focused draw in a run seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([_FOCUS_STREAM, seed, index]))


def _edges(dist: HoleErrorDistribution, bins: int) -> tuple[np.ndarray, np.ndarray]:
    h = float(dist.half_width_mm or 0.0)
    cx, cy = dist.center_mm
    return np.linspace(cx - h, cx + h, bins + 1), np.linspace(cy - h, cy + h, bins + 1)


def cell_of(dist: HoleErrorDistribution, bins: int, ex: np.ndarray, ey: np.ndarray) -> np.ndarray:
    """The cell index ``iy·bins + ix`` of each error (mm), −1 where NaN or outside the square."""
    xe, ye = _edges(dist, bins)
    ex, ey = np.asarray(ex, dtype=float), np.asarray(ey, dtype=float)
    ok = np.isfinite(ex) & np.isfinite(ey) & (ex >= xe[0]) & (ex <= xe[-1]) & (ey >= ye[0]) & (ey <= ye[-1])
    ix = np.clip(np.searchsorted(xe, np.where(ok, ex, xe[0]), side="right") - 1, 0, bins - 1)
    iy = np.clip(np.searchsorted(ye, np.where(ok, ey, ye[0]), side="right") - 1, 0, bins - 1)
    return np.where(ok, iy * bins + ix, -1)


def failure_rates(
    cfg: FocusConfig,
    dist: HoleErrorDistribution,
    ex: Sequence[float],
    ey: Sequence[float],
    success: Sequence[float],
) -> np.ndarray:
    """Each cell's (failures + 1) / (episodes + 2) over its last ``cfg.window`` episodes, ``(bins²,)``.

    ``ex``, ``ey``, ``success``: the training episodes so far, in order (NaN errors are skipped).
    """
    cells = cell_of(dist, cfg.bins, np.asarray(ex), np.asarray(ey))
    ok = np.asarray(success, dtype=float) > 0.5
    rates = np.empty(cfg.bins * cfg.bins)
    for k in range(rates.size):
        mine = ok[cells == k][-cfg.window :]
        rates[k] = (mine.size - int(mine.sum()) + 1) / (mine.size + 2)
    return rates


def draw_focus(
    cfg: FocusConfig, dist: HoleErrorDistribution, seed: int, index: int, rates: np.ndarray
) -> tuple[float, float] | None:
    """Episode ``index``'s hole error (mm) if it is a focused one, else None (the task draws it)."""
    rng = focus_rng(seed, index)
    if rng.random() >= cfg.fraction:
        return None
    weights = rates**cfg.power  # x ** 1.0 is x exactly: power 1 draws as before
    k = int(rng.choice(rates.size, p=weights / weights.sum()))
    iy, ix = divmod(k, cfg.bins)
    xe, ye = _edges(dist, cfg.bins)
    return float(rng.uniform(xe[ix], xe[ix + 1])), float(rng.uniform(ye[iy], ye[iy + 1]))
