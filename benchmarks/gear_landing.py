"""Where a learned gear policy's force peaks come from, and whether a softer landing removes them.

    python benchmarks/gear_landing.py tasks/gear.yaml RUN/best.pt [RUN2/best.pt …] \
        --episodes 100 --seed 1 --workers 2

Runs each policy twice on the same held-out episodes (``--seed``, the seeds ``stiffrl evaluate``
uses): as trained, and with one rule on top — once the observed tip is more than ``--depth-mm``
below the shaft top, the capture matrix (K4, z 800 N/m) is replaced by the alignment matrix (K5, z
400 N/m), as the oracle does. The rule reads only the observation (the depth p_z: the hole error is
lateral), so it is not privileged; it is a diagnosis of where the peaks come from, not a policy.
Prints per policy and variant: success, mean execution time, the peak 10 ms-mean force (median,
max, episodes above ``--limit-n``) and the action at the step of each episode's peak.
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

from stiffrl.config import load_task
from stiffrl.envs.insertion import make_env
from stiffrl.experiments.rollout import EpisodeJob, episode_seed, make_policy, run_episode


class SoftLanding:
    """A policy whose K4 becomes K5 once the observed tip is ``depth_m`` below the shaft top."""

    def __init__(self, task: Any, inner: Any, depth_m: float) -> None:
        self.inner = inner
        self.k4 = task.action_names.index("K4")
        self.k5 = task.action_names.index(task.oracle.alignment_action or "K5")
        # the observed p_z of the tip depth_m below the shaft top (the start taken at the planned height)
        self.obs_z_limit = task.state.depth_obs(-depth_m, task.trajectory.start_height_mm * 1e-3)

    def reset(self, rng: np.random.Generator) -> None:
        self.inner.reset(rng)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        a = int(self.inner.act(obs, info))
        if a == self.k4 and float(obs[2]) < self.obs_z_limit:
            return self.k5
        return a


def _one(args: tuple[str, str, bool, float, int, int]) -> dict[str, Any]:
    task_path, policy_path, soft, depth_mm, seed, index = args
    task = load_task(Path(task_path))
    env = make_env(task)
    policy: Any = make_policy(task, policy_path)
    if soft:
        policy = SoftLanding(task, policy, depth_mm * 1e-3)
    peaks: list[float] = []  # the episode's peak after the reset and after every step
    rec = run_episode(
        env,
        policy,
        EpisodeJob(index, episode_seed(seed, index), {}),
        record=False,
        observer=lambda e: peaks.append(e.episode.summary.peak_force_N),
    )
    env.close()
    s = rec.summary
    # the step that last raised the peak: the first at which it reached its final value
    raised = int(np.argmax(peaks)) if peaks and max(peaks) > peaks[0] else 0
    return {
        "success": bool(s["success"]),
        "time": s.get("execution_time_s"),
        "peak": float(s.get("peak_force_N", float("nan"))),
        "peak_action": task.action_names[rec.actions[raised - 1]] if raised else "-",
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", type=Path)
    ap.add_argument("policies", nargs="+")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--depth-mm", type=float, default=0.1, help="the oracle's alignment depth (gear.yaml)")
    ap.add_argument("--limit-n", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument(
        "--variants",
        default="trained,soft",
        help="trained (the policy as trained), soft (with the rule), or both (the default); the "
        "trained variant's episodes are those of `stiffrl evaluate --seed` with the same seed",
    )
    args = ap.parse_args()
    variants = [v == "soft" for v in args.variants.split(",") if v in ("trained", "soft")]
    jobs = [
        (str(args.task), p, soft, args.depth_mm, args.seed, i)
        for p in args.policies
        for soft in variants
        for i in range(args.episodes)
    ]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        out = pool.map(_one, jobs, chunksize=1)
    print(
        "| policy | variant | success | mean time (s) | peak median / max (N) | "
        f"> {args.limit_n:g} N | action at the peak |"
    )
    print("|---|---|---|---|---|---|---|")
    for p in args.policies:
        for soft in variants:
            rows = [o for j, o in zip(jobs, out, strict=True) if j[1] == p and j[2] == soft]
            ok = [r for r in rows if r["success"]]
            peaks = np.array([r["peak"] for r in rows])
            times = [r["time"] for r in ok if r["time"] is not None]
            variant = f"K4→K5 below {args.depth_mm:g} mm" if soft else "as trained"
            at = dict(Counter(r["peak_action"] for r in rows if r["peak"] > args.limit_n))
            mean_time = np.mean(times) if times else float("nan")
            over = int((peaks > args.limit_n).sum())
            print(
                f"| {p} | {variant} | {len(ok)}/{len(rows)} | {mean_time:.2f} | "
                f"{np.median(peaks):.2f} / {peaks.max():.2f} | {over} | {at or '-'} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
