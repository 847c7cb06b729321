"""`stiffrl bench`: where the 1 kHz loop's time goes, in simulated seconds per wall second.

Phases, each timed over whole 20 ms agent steps of a real episode of the task:

* ``free``: descending in free space (K1, before contact);
* ``sliding``: K1 on the hole's top surface, sliding toward the hole;
* ``insertion``: K4 with the tip inside the hole;
* ``episode``: whole oracle episodes (the number the README reports), median over seeds, as
  ``rollout``/``evaluate`` run them, and ``episode_training`` as ``train`` runs them (no contact
  diagnostics).

``physics_share`` is the fraction of the loop's time inside ``stepSimulation`` (the cell's
:meth:`~stiffrl.sim.cells.base.AssemblyCell.step_physics`, timed on the benchmarked cell alone) and
``loop_over_step`` the ratio of the whole loop's cost to bare ``stepSimulation``.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from stiffrl.agents.baselines import OraclePolicy
from stiffrl.config import Task
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.kernels import implementation
from stiffrl.reproducible import kernel_report
from stiffrl.sim.cells import AssemblyCell


class _StepTimer:
    """Accumulates the wall time of one cell's physics steps (its ``step_physics``, wrapped on that
    instance only: other cells, clients and threads run untouched)."""

    def __init__(self, cell: AssemblyCell) -> None:
        self.total = 0.0
        self.calls = 0
        self._cell = cell

    def __enter__(self) -> _StepTimer:
        orig = self._cell.step_physics
        clock = time.perf_counter

        def timed() -> None:
            t0 = clock()
            orig()
            self.total += clock() - t0
            self.calls += 1

        self._cell.step_physics = timed  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        del self._cell.step_physics  # the class's method again


def _phase_of(info: dict[str, Any], capture_m: float) -> str:
    rel = info.get("part_tip_rel_hole_m")
    if rel is None or not info["contact"]:
        return "free"
    if rel[2] < -0.5e-3:
        return "insertion"
    if np.hypot(rel[0], rel[1]) > capture_m:
        return "sliding"
    return "transition"


def bench(task: Task, seeds: int = 5, seed: int = 0) -> dict[str, Any]:
    """Run ``seeds`` oracle episodes and time each phase (see the module docstring).

    The episodes run twice: as ``rollout``/``evaluate`` run them (contact diagnostics on, the
    figures per phase) and as ``train`` runs them (diagnostics off: ``rtf_episode_training``).
    """
    env = InsertionEnv(task)
    policy = OraclePolicy(task)
    sim_dt = task.dt * task.ticks_per_action
    phases: dict[str, dict[str, float]] = {
        k: {"wall": 0.0, "sim": 0.0, "physics": 0.0} for k in ("free", "sliding", "insertion", "transition")
    }
    totals = {"wall": 0.0, "physics": 0.0, "ticks": 0}
    try:
        with _StepTimer(env.episode.cell) as timer:
            episode_rtf = _time_episodes(env, policy, seeds, seed, timer, sim_dt, phases, totals)
            env.episode.diagnostics = False
            training_rtf = _time_episodes(env, policy, seeds, seed, timer, sim_dt)
            env.episode.diagnostics = True
            bare = _bare_step_cost(env)
    finally:
        env.close()
    out: dict[str, Any] = {
        "task": task.name,
        "seeds": seeds,
        "kernels": implementation(),  # "c": the compiled loop arithmetic; "python": the references
        "cpu_kernels": kernel_report(),  # the numerical libraries' kernels (stiffrl/reproducible.py)
        "rtf_episode": statistics.median(episode_rtf),
        "rtf_episode_all": episode_rtf,
        "rtf_episode_training": statistics.median(training_rtf),
        "rtf_episode_training_all": training_rtf,
        "physics_share": totals["physics"] / totals["wall"] if totals["wall"] else None,
        "us_per_tick": 1e6 * totals["wall"] / max(1, totals["ticks"]),
        "us_physics_per_tick": 1e6 * totals["physics"] / max(1, totals["ticks"]),
        "us_bare_step_free": bare * 1e6,
    }
    out["loop_over_step"] = (
        out["us_per_tick"] / out["us_physics_per_tick"] if out["us_physics_per_tick"] else None
    )
    for name, ph in phases.items():
        if ph["wall"] > 0:
            out[f"rtf_{name}"] = ph["sim"] / ph["wall"]
            out[f"steps_per_s_{name}"] = (ph["sim"] / task.dt) / ph["wall"]
            out[f"physics_share_{name}"] = ph["physics"] / ph["wall"]
    return out


def _time_episodes(
    env: InsertionEnv,
    policy: OraclePolicy,
    seeds: int,
    seed: int,
    timer: _StepTimer,
    sim_dt: float,
    phases: dict[str, dict[str, float]] | None = None,
    totals: dict[str, float] | None = None,
) -> list[float]:
    """Real-time factor of each of ``seeds`` oracle episodes; per-phase and total times if asked."""
    rtf: list[float] = []
    for i in range(seeds):
        obs, info = env.reset(seed=seed + i)
        policy.reset(np.random.default_rng(i))
        ep_wall = 0.0
        done = False
        while not done:
            phase = _phase_of(info, 1e-3)
            a = policy.act(obs, info)
            phys0 = timer.total
            t0 = time.perf_counter()
            obs, _, done, _, info = env.step(a)
            dt_wall = time.perf_counter() - t0
            ep_wall += dt_wall
            if phases is not None and totals is not None:
                ph = phases[phase]
                ph["wall"] += dt_wall
                ph["sim"] += sim_dt
                ph["physics"] += timer.total - phys0
                totals["physics"] += timer.total - phys0
        if totals is not None:
            totals["wall"] += ep_wall
            totals["ticks"] += round(env.episode.t / env.task.dt)
        rtf.append(env.episode.t / ep_wall if ep_wall else float("nan"))
    return rtf


def _bare_step_cost(env: InsertionEnv, n: int = 500) -> float:
    """Seconds per bare ``stepSimulation`` of the arm alone (peg and hole removed, no control)."""
    ep = env.episode
    env.reset(seed=0, options={"offset_mm": (-3.0, 3.0)})
    ep.cell.strip_to_arm()
    step = ep.cell.step_physics
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    return (time.perf_counter() - t0) / n
