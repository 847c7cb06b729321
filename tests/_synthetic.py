"""Synthetic results and sweep files for the evaluation-suite tests (no simulator)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from stiffrl.config import Task, load_task
from stiffrl.io.results import EpisodeRecord, Results, Sweep, write_results, write_sweep

TASKS = Path(__file__).resolve().parents[1] / "tasks"


def region_action(x_mm: float, y_mm: float, r: float = 0.5) -> int:
    """The synthetic policy: K1 off on both axes, K2 aligned in y only, K3 in x only, K4 over the hole."""
    ax, ay = abs(x_mm) <= r, abs(y_mm) <= r
    return 3 if ax and ay else 2 if ax else 1 if ay else 0


def synthetic_episode(
    task: Task, i: int, success: bool, traces: bool = True, align: bool = False
) -> EpisodeRecord:
    """Episode ``i``: the tip moves in a straight line from (−3 + 0.2 i, +3) mm to the hole axis and down.

    The action at each agent step is :func:`region_action` of the tip where it was chosen (the
    trace row before the step), so region counts are known exactly.
    """
    tpa = task.ticks_per_action
    steps = 30 + 3 * i
    ticks = steps * tpa
    t = np.arange(1, ticks + 1) * task.dt
    frac = np.linspace(0.0, 1.0, ticks)
    x0 = -3.0 + 0.2 * i
    tip = np.stack([x0 * (1 - frac), 3.0 * (1 - frac) ** 2, 1.0 - 6.0 * frac**3], axis=1) * 1e-3
    rows = np.maximum(np.arange(steps) * tpa - 1, 0)
    actions = np.array([region_action(tip[r, 0] * 1e3, tip[r, 1] * 1e3) for r in rows], dtype=np.int16)
    k_index = np.repeat(actions, tpa)[:ticks]
    wrench = np.zeros((ticks, 6))
    wrench[:, 2] = 5.0 * np.sin(2 * np.pi * t) ** 2
    wrench[:, 0] = np.cos(7 * t)
    wrench[:, 3] = 0.01 * np.sin(3 * t)
    search, insert, contact = 1.5 + 0.1 * i, 0.3 + 0.02 * i, 0.29
    summary: dict[str, Any] = {
        "success": success,
        "failure_reason": None if success else "timeout",
        "steps": steps,
        "t_end_s": float(t[-1]),
        "t_contact_s": contact,
        "t_search_end_s": contact + search,
        "t_insert_end_s": contact + search + insert if success else None,
        "search_time_s": search,
        "insert_time_s": insert if success else None,
        "execution_time_s": search + insert if success else None,
        "peak_force_N": 5.0 + i,
        "peak_torque_Nm": 0.02 + 0.001 * i,
        "peak_contact_force_N": 9.0 + i,
        "max_penetration_m": 1e-5,
        "switches": int(np.count_nonzero(np.diff(actions))),
        "offset_mm": [x0, 3.0],
        "hole_error_mm": [0.0, 0.0],
        "tilt_deg": 0.0,
        "episode_seed": 1000 + i,
    }
    if align:
        summary["align_time_s"] = 0.2 + 0.01 * i if success else None
    tr = None
    if traces:
        tr = {
            "t": t,
            "tip_pos": tip,
            "part_tip_pos": tip + np.array([1e-4, 0.0, 0.0]),
            "wrench": wrench,
            "k_index": k_index.astype(np.int16),
        }
    return EpisodeRecord(summary, actions, tr)


def synthetic_results(
    path: Path,
    n: int = 6,
    task_file: str = "peg.yaml",
    traces: bool = True,
    align: bool = False,
    kind: str = "evaluate",
) -> Results:
    """Write ``n`` synthetic episodes (every third one a timeout) to ``path``; returns them."""
    task = load_task(TASKS / task_file)
    eps = [synthetic_episode(task, i, success=i % 3 != 2, traces=traces, align=align) for i in range(n)]
    attrs = {
        "kind": kind,
        "task_name": task.name,
        "task_yaml": task.to_yaml(),
        "seed": 0,
        "policy": "synthetic",
    }
    res = Results(attrs, eps)
    write_results(path, res, traces=traces)
    return res


def synthetic_sweep(path: Path, rates: np.ndarray, x_mm: list[float], y_mm: list[float], n: int) -> Sweep:
    """Write a sweep whose cell (iy, ix) has ``round(rates[iy, ix]·n)`` successes; NaN: not run."""
    task = load_task(TASKS / "peg.yaml")
    eps = []
    for iy in range(len(y_mm)):
        for ix in range(len(x_mm)):
            if np.isnan(rates[iy, ix]):
                continue
            ok = round(rates[iy, ix] * n)
            for j in range(n):
                index = (iy * len(x_mm) + ix) * n + j
                ep = synthetic_episode(task, j, success=j < ok, traces=False)
                ep.summary.update(cell_ix=ix, cell_iy=iy, episode_index=index)
                eps.append(ep)
    attrs = {"task_name": task.name, "task_yaml": task.to_yaml(), "seed": 0, "policy": "synthetic"}
    sweep = Sweep(attrs, np.array(x_mm), np.array(y_mm), n, eps)
    write_sweep(path, sweep)
    return sweep
