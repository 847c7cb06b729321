"""What the force/torque sensor reads while the peg searches the top face, by distance from the hole.

    python benchmarks/search_readings.py tasks/peg.yaml --policy oracle --errors 3,-3 0,3 -2,-3 3,0 0,0 2,-1 \
        --tilt-deg 0 2

Runs one episode per hole error and tilt, and after every agent step files the sensor's reading (the
wrench the agent observes, before its scaling) by the true tip's distance from the true hole's axis,
while the tip is within 0.3 mm of the top face's height (searching, not inserted). Prints the
median |f_x|, |f_y|, f_z (N) and |τ_x|, |τ_y| (mNm) per distance band, and what they are as state
numbers at the task's scales (``state.force_scale_N``, ``torque_scale_Nm``).

What it shows: how large the contact's signature of a nearby hole is, against the reading far from
it and against the scale the observation divides it by.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
from pathlib import Path

import numpy as np

from stiffrl.config import load_task
from stiffrl.envs.insertion import make_env
from stiffrl.experiments.rollout import EpisodeJob, episode_seed, make_policy, run_episode

BANDS_MM = ((5.5, np.inf), (4.5, 5.5), (3.0, 4.5), (1.0, 3.0), (0.0, 1.0))


def _row(env: object) -> np.ndarray:
    """Distance of the true tip from the true axis and its height (mm), then the wrench (N, Nm)."""
    ep = env.episode  # type: ignore[attr-defined]
    rel = ep.privileged()["part_tip_rel_hole"]
    return np.array([1e3 * np.hypot(rel[0], rel[1]), 1e3 * rel[2], *ep.wrench[:5]])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task")
    ap.add_argument("--policy", default="oracle")
    ap.add_argument("--errors", nargs="+", default=["3,-3", "0,3", "-2,-3", "3,0", "0,0", "2,-1"])
    ap.add_argument("--tilt-deg", nargs="+", type=float, default=[0.0, 2.0])
    args = ap.parse_args()
    task = load_task(Path(args.task))
    env = make_env(task)
    policy = make_policy(task, args.policy)
    scale = np.array([*task.state.force_scale_N, *task.state.torque_scale_Nm])
    print(f"{task.name}, policy {args.policy}: median readings on the top face (state numbers in brackets)")
    for text in args.errors:
        ex, ey = (float(v) for v in text.split(","))
        for tilt in args.tilt_deg:
            rows: list[np.ndarray] = []
            job = EpisodeJob(0, episode_seed(1, 0), {"hole_error_mm": [ex, ey], "tilt_deg": tilt})
            rec = run_episode(env, policy, job, record=False, observer=lambda e, r=rows: r.append(_row(e)))
            a = np.array(rows)
            s = rec.summary
            print(f"e = ({ex:g}, {ey:g}) mm, {tilt:g}°: success {s['success']}")
            for lo, hi in BANDS_MM:
                on = (a[:, 0] >= lo) & (a[:, 0] < hi) & (a[:, 1] > -0.3)
                if not on.any():
                    continue
                med = np.median(np.abs(a[on, 2:]), axis=0)
                state = med / scale
                band = f"{lo:g}+ mm" if np.isinf(hi) else f"{lo:g}-{hi:g} mm"
                print(
                    f"   {band:>9} ({on.sum():3d} steps): |f_x| {med[0]:.2f} |f_y| {med[1]:.2f} "
                    f"f_z {med[2]:.2f} N [{state[0]:.3f} {state[1]:.3f} {state[2]:.3f}], "
                    f"|tau_x| {1e3 * med[3]:.1f} |tau_y| {1e3 * med[4]:.1f} mNm "
                    f"[{state[3]:.4f} {state[4]:.4f}]"
                )
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
