"""Can a search that ignores the contact cover the hole-error grid? Open-loop switching schedules.

    python benchmarks/open_loop_search.py tasks/peg.yaml --schedules 0,15,15 0,30,30 --tilt-deg 0 --workers 2

Each schedule ``N1,A,B`` holds K1 for N1 agent steps, then alternates K2 for A steps and K3 for B
steps (a windshield wiper between the +x and −y slides whose reach grows with the reference's
depth), and switches to K4 for good once the observed tip is ``--capture-mm`` below the hole's top
(it reads only the observation's p_z: no privileged input). Each runs one episode at every hole
error of the ±3 mm grid in 1 mm steps (the simulator is deterministic) from the task's start, and
prints the cells it inserts (``#``) — rows e_y = +3 … −3, columns e_x = −3 … +3, as in
docs/peg-evaluation.md.

What it measures: how much of the grid a policy can insert without using the force/torque reading
(only its position and its clock), the baseline a learned policy has to beat by reading the contact.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import multiprocessing as mp
from pathlib import Path
from typing import Any

import numpy as np

from stiffrl.config import load_task
from stiffrl.envs.insertion import make_env
from stiffrl.experiments.rollout import EpisodeJob, episode_seed, run_episode

GRID = tuple(range(-3, 4))


class Schedule:
    """K1 for ``n1`` steps, then K2 for ``a`` / K3 for ``b`` steps in turn; K4 once captured."""

    def __init__(self, task: Any, n1: int, a: int, b: int, capture_mm: float) -> None:
        self.n1, self.a, self.b = n1, a, b
        names = task.action_names
        self.k1, self.k2, self.k3, self.k4 = (names.index(k) for k in ("K1", "K2", "K3", "K4"))
        # the observed p_z of the tip capture_mm below the hole top (the start taken at the planned height)
        self.obs_z_limit = task.state.depth_obs(-capture_mm * 1e-3, task.trajectory.start_height_mm * 1e-3)
        self.k = 0
        self.captured = False

    def reset(self, rng: np.random.Generator) -> None:
        del rng
        self.k, self.captured = 0, False

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        k, self.k = self.k, self.k + 1
        if self.captured or float(obs[2]) < self.obs_z_limit:
            self.captured = True
            return self.k4
        if k < self.n1:
            return self.k1
        return self.k2 if (k - self.n1) % (self.a + self.b) < self.a else self.k3


def _one(args: tuple[str, tuple[int, int, int], float, float, float, float]) -> tuple[bool, float | None]:
    task_path, (n1, a, b), capture_mm, ex, ey, tilt = args
    task = load_task(Path(task_path))
    env = make_env(task)
    options = {"hole_error_mm": [ex, ey], "tilt_deg": tilt}
    policy = Schedule(task, n1, a, b, capture_mm)
    rec = run_episode(env, policy, EpisodeJob(0, episode_seed(1, 0), options), record=False)
    env.close()
    return bool(rec.summary["success"]), rec.summary.get("execution_time_s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task")
    ap.add_argument("--schedules", nargs="+", default=["0,15,15"], help="N1,A,B (agent steps) each")
    ap.add_argument("--tilt-deg", type=float, default=0.0)
    ap.add_argument("--capture-mm", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    cells = [(ex, ey) for ey in reversed(GRID) for ex in GRID]
    with mp.Pool(args.workers) as pool:
        for text in args.schedules:
            n1, a, b = (int(v) for v in text.split(","))
            jobs = [(args.task, (n1, a, b), args.capture_mm, ex, ey, args.tilt_deg) for ex, ey in cells]
            res = pool.map(_one, jobs)
            ok = [r[0] for r in res]
            times = [t for s, t in res if s and t is not None]
            mean = f"{np.mean(times):.2f} s" if times else "—"
            print(f"K1 {n1}, K2 {a} / K3 {b} steps: {sum(ok)}/{len(ok)} cells, mean execution time {mean}")
            for row in range(len(GRID)):
                print("   ", " ".join("#" if ok[row * len(GRID) + col] else "." for col in range(len(GRID))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
