"""Tooth and shaft penetration, every 1 ms tick, in oracle episodes of a gear task (README "Gear insertion").

At every tick it compares the contact manifold's deepest reported point (what ``max_penetration_m``
records) with a fresh narrow-phase query at the bodies' present poses (``getClosestPoints``, as
``GearCell.geometric_overlap``), separately for the shaft and for the fixed gears' teeth, and where the
10 ms-mean F/T force peaks. A measuring script, not API: it wraps the cell's ``contact_wrench``.

Usage: python benchmarks/gear_penetration.py TASK SEED[,SEED...]   (one JSON line per episode)
"""

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import json
import sys

import numpy as np
import pybullet as p

from stiffrl.agents.baselines import make_baseline
from stiffrl.config import load_task
from stiffrl.envs.insertion import make_env


def _deepest(points: list, scale: float) -> float:
    return max([-c[8] / scale for c in points] + [0.0])


def main() -> None:
    task = load_task(sys.argv[1])
    seeds = [int(s) for s in sys.argv[2].split(",")]
    env = make_env(task, record=True)
    policy = make_baseline(task, "oracle")
    ep = env.episode
    cell = ep.cell
    rows: list[tuple[float, float, float, float, float]] = []
    contact_wrench = cell.contact_wrench

    def measured(about):  # the episode calls this once per tick (diagnostics on)
        out = contact_wrench(about)
        c, u = cell.client, cell.units.length
        man = [_deepest(p.getContactPoints(cell.part, b, physicsClientId=c), u) for b in cell.fixed_bodies]
        fresh = [
            _deepest(p.getClosestPoints(cell.part, b, 0.0, physicsClientId=c), u) for b in cell.fixed_bodies
        ]
        rows.append((ep.t, man[0], max(man[1:]), fresh[0], max(fresh[1:])))
        return out

    cell.contact_wrench = measured
    for seed in seeds:
        rows.clear()
        obs, info = env.reset(seed=seed)
        policy.reset(np.random.default_rng(0))
        done = False
        while not done:
            obs, _, done, _, info = env.step(policy.act(obs, info))
        s = ep.summary
        tr = ep.trace.arrays()
        w = tr["wrench"][:, :3]
        window = np.ones(ep.filter_len) / ep.filter_len
        f10 = np.sqrt(sum(np.convolve(w[:, j], window, "valid") ** 2 for j in range(3)))
        i_f = int(np.argmax(f10))
        a = np.array(rows)
        teeth = a[:, 4]
        touching = teeth > 0
        um = 1e6
        print(
            json.dumps(
                {
                    "seed": seed,
                    "success": s.success,
                    "failure": s.failure_reason,
                    "mesh_error_deg": round(s.mesh_error_deg, 2),
                    "t_search_end": s.t_search_end,
                    "t_insert_end": s.t_insert_end,
                    "t_align_end": s.t_align_end,
                    "peak_f10_N": round(float(f10[i_f]), 2),
                    "peak_f10_t": round(float(tr["t"][i_f + ep.filter_len - 1]), 3),
                    "teeth_fresh_max_um": round(float(teeth.max()) * um, 2),
                    "teeth_fresh_p99_um": round(float(np.percentile(teeth[touching], 99)) * um, 2)
                    if touching.any()
                    else 0.0,
                    "teeth_fresh_max_t": round(float(a[int(np.argmax(teeth)), 0]), 3),
                    "shaft_fresh_max_um": round(float(a[:, 3].max()) * um, 2),
                    "teeth_reported_max_um": round(float(a[:, 2].max()) * um, 2),
                    "shaft_reported_max_um": round(float(a[:, 1].max()) * um, 2),
                }
            ),
            flush=True,
        )
    env.close()


if __name__ == "__main__":
    main()
