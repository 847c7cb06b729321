"""CPU seconds per simulated second of whole oracle episodes, for several tasks in one run.

``stiffrl bench`` reports wall-clock real-time factors, which a loaded machine scales by its load;
this counts the process's own CPU time (``time.process_time``) around each episode, as ``train``
runs them (no contact diagnostics), so two tasks compare fairly on a shared machine::

    python benchmarks/substep_cost.py tasks/peg.yaml benchmarks/penetration/peg-zones.yaml --seeds 3
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from stiffrl.agents.baselines import OraclePolicy
from stiffrl.config import load_task
from stiffrl.envs.insertion import InsertionEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="+")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2, help="alternate the tasks this many times")
    args = ap.parse_args()
    envs = {t: InsertionEnv(load_task(t), diagnostics=False) for t in args.tasks}
    rtf: dict[str, list[float]] = {t: [] for t in args.tasks}
    sub: dict[str, list[int]] = {t: [] for t in args.tasks}
    for _ in range(args.rounds):
        for t, env in envs.items():
            policy = OraclePolicy(env.task)
            for seed in range(args.seeds):
                obs, info = env.reset(seed=seed)
                c0 = time.process_time()
                done = False
                while not done:
                    obs, _, term, trunc, info = env.step(policy.act(obs, info))
                    done = term or trunc
                rtf[t].append(env.episode.t / (time.process_time() - c0))
                sub[t].append(env.episode.summary.substep_ticks or 0)
    for t in args.tasks:
        print(
            f"{t}: median {statistics.median(rtf[t]):.2f}x real time per CPU second "
            f"(all {', '.join(f'{v:.2f}' for v in rtf[t])}); "
            f"sub-stepped ticks {np.mean(sub[t]):.0f} an episode"
        )
    for env in envs.values():
        env.close()


if __name__ == "__main__":
    main()
