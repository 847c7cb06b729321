"""What ε-greedy exploration does to the gear task: the oracle with its actions replaced at random.

    python benchmarks/gear_exploration.py tasks/gear.yaml --eps 0,0.1,0.3 --episodes 10 --workers 2

Each step the privileged oracle's action is replaced, with probability ε, by a uniformly random one
(the same rule as DQN training's ε-greedy acting). A task whose success collapses at the ε a
learner explores with gives the learner few successes to learn from in that phase — and, where the
successes need one action held for a long time (K5's rocking), shows why. Prints, per ε: success,
failure reasons, mean execution time, mean alignment time of the successes, and the mean length of
the unbroken runs of the alignment action once the part is on the shaft. Episodes use held-out
seeds of ``--seed``; the same seed gives the same table.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import multiprocessing as mp
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from stiffrl.agents.baselines import OraclePolicy
from stiffrl.config import load_task
from stiffrl.envs.insertion import make_env
from stiffrl.experiments.rollout import EpisodeJob, episode_seed, run_episode


class EpsilonOracle:
    """The oracle's action, or with probability ε a uniformly random one."""

    def __init__(self, task: Any, eps: float) -> None:
        self.oracle = OraclePolicy(task)
        self.eps = eps
        self.n = task.n_actions
        self.rng = np.random.default_rng(0)
        self.name = f"oracle+eps{eps}"

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.oracle.reset(rng)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        if self.rng.random() < self.eps:
            return int(self.rng.integers(self.n))
        return self.oracle.act(obs, info)


def _runs_of(actions: list[int], value: int) -> list[int]:
    runs, n = [], 0
    for a in actions:
        if a == value:
            n += 1
        elif n:
            runs.append(n)
            n = 0
    if n:
        runs.append(n)
    return runs


def _one(args: tuple[str, float, int, int]) -> dict[str, Any]:
    task_path, eps, seed, index = args
    task = load_task(Path(task_path))
    env = make_env(task)
    policy = EpsilonOracle(task, eps)
    rec = run_episode(env, policy, EpisodeJob(index, episode_seed(seed, index), {}), record=False)
    env.close()
    s = rec.summary
    k_align = task.action_names.index(task.oracle.alignment_action) if task.oracle.alignment_action else -1
    acts = list(rec.actions)
    # the steps after the search ended (the bore on the shaft), where the alignment action matters
    after = acts[round((s.get("t_search_end_s") or 1e9) / task.agent.period_ms * 1e3) :]
    return {
        "success": bool(s["success"]),
        "reason": s.get("failure_reason") or "success",
        "time": s.get("execution_time_s"),
        "align": s.get("align_time_s"),
        "runs": _runs_of(after, k_align),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="+", type=Path)
    ap.add_argument("--eps", default="0,0.1,0.3")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=7001)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    eps_list = [float(e) for e in args.eps.split(",")]
    jobs = [(str(t), e, args.seed, i) for t in args.tasks for e in eps_list for i in range(args.episodes)]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        out = pool.map(_one, jobs, chunksize=1)
    cols = ["task", "ε", "success", "failures", "mean time (s)", "mean alignment (s)"]
    print("| " + " | ".join([*cols, "mean K_align run after the search (steps)"]) + " |")
    print("|---|---|---|---|---|---|---|")
    for t in args.tasks:
        for e in eps_list:
            rows = [o for (tt, ee, _, _), o in zip(jobs, out, strict=True) if tt == str(t) and ee == e]
            ok = [r for r in rows if r["success"]]
            fails = Counter(r["reason"] for r in rows if not r["success"])
            runs = [x for r in rows for x in r["runs"]]
            times = [r["time"] for r in ok if r["time"] is not None]
            aligns = [r["align"] for r in ok if r["align"] is not None]
            print(
                f"| {t.name} | {e:g} | {len(ok)}/{len(rows)} | {dict(fails) or '-'} | "
                f"{np.mean(times) if times else float('nan'):.2f} | "
                f"{np.mean(aligns) if aligns else float('nan'):.2f} | "
                f"{np.mean(runs) if runs else float('nan'):.1f} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
