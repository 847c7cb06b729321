"""CPU seconds per simulated second of whole oracle episodes, for several tasks in one run.

``stiffrl bench`` reports wall-clock real-time factors, which a loaded machine scales by its load;
this counts the process's own CPU time (``time.process_time``) around each episode, as ``train``
runs them (no contact diagnostics), so two tasks compare fairly on a shared machine::

    python benchmarks/substep_cost.py tasks/peg.yaml benchmarks/penetration/peg-zones.yaml --seeds 3

``--split`` also prints, per task, where ``stepSimulation``'s CPU time went: the ticks and CPU time
per (sub-steps, solver mode) of the step — the top-face settings (``physics.surface``) or the full
ones — which says which zone costs what.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import statistics
import time
from collections import defaultdict

import numpy as np

from stiffrl.agents.baselines import OraclePolicy
from stiffrl.config import load_task
from stiffrl.envs.insertion import InsertionEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="+")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2, help="alternate the tasks this many times")
    ap.add_argument("--split", action="store_true", help="CPU time by sub-steps and solver mode")
    args = ap.parse_args()
    envs = {t: InsertionEnv(load_task(t), diagnostics=False) for t in args.tasks}
    rtf: dict[str, list[float]] = {t: [] for t in args.tasks}
    sub: dict[str, list[int]] = {t: [] for t in args.tasks}
    cpu: dict[str, float] = defaultdict(float)
    split: dict[str, dict[tuple[int, bool], list[float]]] = {
        t: defaultdict(lambda: [0, 0.0]) for t in args.tasks
    }
    for _ in range(args.rounds):
        for t, env in envs.items():
            policy = OraclePolicy(env.task)
            for seed in range(args.seeds):
                obs, info = env.reset(seed=seed)
                if args.split:
                    _time_steps(env.episode.cell, split[t])
                c0 = time.process_time()
                done = False
                while not done:
                    obs, _, term, trunc, info = env.step(policy.act(obs, info))
                    done = term or trunc
                spent = time.process_time() - c0
                cpu[t] += spent
                rtf[t].append(env.episode.t / spent)
                sub[t].append(env.episode.summary.substep_ticks or 0)
    for t in args.tasks:
        print(
            f"{t}: median {statistics.median(rtf[t]):.2f}x real time per CPU second "
            f"(all {', '.join(f'{v:.2f}' for v in rtf[t])}); "
            f"sub-stepped ticks {np.mean(sub[t]):.0f} an episode"
        )
        if args.split:
            for (n, surface), (ticks, seconds) in sorted(split[t].items()):
                mode = "top-face settings" if surface else "full settings"
                print(
                    f"    {n:2d} sub-step(s), {mode:17s}: {ticks / len(rtf[t]):7.0f} ticks an episode, "
                    f"{1e6 * seconds / ticks:6.0f} µs a tick, {100 * seconds / cpu[t]:4.1f} % of the CPU time"
                )
    for env in envs.values():
        env.close()


def _time_steps(cell, tally) -> None:  # type: ignore[no-untyped-def]
    """Wrap the cell's physics step (this episode's cell: reset may build a new one) to add each
    step's CPU time to ``tally[(sub-steps, top-face mode)]``."""
    if getattr(cell, "_split_wrapped", False):
        return
    step = cell.step_physics

    def timed() -> None:
        key = (cell.substeps, cell.surface_mode)
        c0 = time.process_time()
        step()
        entry = tally[key]
        entry[0] += 1
        entry[1] += time.process_time() - c0

    cell.step_physics = timed
    cell._split_wrapped = True


if __name__ == "__main__":
    main()
