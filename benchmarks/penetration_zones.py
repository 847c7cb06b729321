"""Where in an episode the part overlaps the hole: the audited overlap at every contact tick, with the
part's true pose relative to the hole geometry.

For each episode it prints the worst tick and the ticks above ``--over`` µm, each with the pose
features the sub-step schedule (``physics.substep_zones``, docs/physics.md) decides from: the tip
centre's depth below the top face, its distance from the hole axis, the tilt, the heights of the
chamfer end's lowest and highest points relative to the top face, and whether the tick ran
sub-stepped::

    python benchmarks/penetration_zones.py tasks/peg.yaml --episodes 4 --seed 1 --tilt-deg 0
    python benchmarks/penetration_zones.py tasks/peg.yaml --episodes 4 --seed 1 --tilt-deg 2 --over 5
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import math

import numpy as np

from stiffrl.config import load_task
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.experiments.rollout import EpisodeJob, episode_seed, make_policy, run_episode


def _audited(task):  # type: ignore[no-untyped-def]
    diag = task.diagnostics.model_copy(update={"penetration_check": "every_tick"})
    return task.model_copy(update={"diagnostics": diag})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task")
    ap.add_argument("--policy", default="oracle")
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--first", type=int, default=0, help="index of the first episode")
    ap.add_argument("--tilt-deg", type=float, default=None)
    ap.add_argument("--over", type=float, default=5.0, help="list ticks above this overlap (µm)")
    args = ap.parse_args()
    task = _audited(load_task(args.task))
    env = InsertionEnv(task)
    policy = make_policy(task, args.policy)
    cell = env.episode.cell
    peg = cell.peg_geometry
    r, c = peg.radius_m, peg.tip_chamfer_m
    rows: list[tuple] = []
    original = cell.geometric_overlap

    def logged(n_samples: int = 240) -> float:
        geo = original(n_samples)
        ep = env.episode
        tip = np.array(cell.part_tip_xyz()) - ep.true_hole
        _, quat = __import__("pybullet").getBasePositionAndOrientation(cell.part, physicsClientId=cell.client)
        axis = np.asarray(__import__("pybullet").getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]
        lean = math.sqrt(max(0.0, 1.0 - axis[2] ** 2))
        end_z = tip[2] + c * axis[2]
        rows.append(
            (
                ep.t,
                geo,
                -tip[2],
                math.hypot(tip[0], tip[1]),
                math.degrees(math.acos(min(1.0, axis[2]))),
                end_z - r * lean,
                end_z + r * lean,
                cell.stepped_substeps,
            )
        )
        return geo

    cell.geometric_overlap = logged  # type: ignore[method-assign]
    options = {} if args.tilt_deg is None else {"tilt_deg": args.tilt_deg}
    worst_all = []
    for i in range(args.first, args.first + args.episodes):
        rows.clear()
        job = EpisodeJob(i, episode_seed(args.seed, i), dict(options))
        rec = run_episode(env, policy, job, record=False)
        s = rec.summary
        a = np.array(rows) if rows else np.zeros((0, 8))
        k = int(np.argmax(a[:, 1])) if len(a) else -1
        head = (
            f"ep {i}: success {s['success']} exec {s.get('execution_time_s')} "
            f"t_contact {s.get('t_contact')} t_search_end {s.get('t_search_end')} "
            f"worst {a[k, 1] * 1e6 if k >= 0 else 0:.2f} um  substep_ticks {s.get('substep_ticks')}"
        )
        print(head)
        worst_all.append(a[k, 1] * 1e6 if k >= 0 else 0.0)
        print("   t(s)   overlap(um) depth(mm) lateral(mm) tilt(deg) end_low(mm) end_high(mm) substeps")
        for row in a[a[:, 1] * 1e6 > args.over] if len(a) else []:
            t, geo, depth, lat, tilt, lo, hi, n = row
            print(
                f"  {t:6.3f} {geo * 1e6:9.2f} {depth * 1e3:9.3f} {lat * 1e3:9.3f} {tilt:8.2f} "
                f"{lo * 1e3:9.3f} {hi * 1e3:9.3f} {int(n):4d}"
            )
    print("worst per episode (um):", " ".join(f"{w:.2f}" for w in worst_all))
    env.close()


if __name__ == "__main__":
    main()
