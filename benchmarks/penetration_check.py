"""Reported contact depth vs geometric overlap in one oracle episode of tasks/peg.yaml.

Drives the loop tick by tick (private Episode/InsertionEnv methods: a measuring script, not API) and,
at every tick with contact, compares Bullet's deepest contactDistance with the overlap computed
from the poses (stiffrl.sim.contact.peg_hole_overlap_m). Usage: python benchmarks/penetration_check.py
"""

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import numpy as np
import pybullet as p

from stiffrl.agents.baselines import OraclePolicy
from stiffrl.config import load_task
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.sim.bodies import get_tip_pose
from stiffrl.sim.contact import peg_hole_overlap_m
from stiffrl.sim.scene import HoleGeometry

task = load_task("tasks/peg.yaml")
g = task.geometry
env = InsertionEnv(task)
pol = OraclePolicy(task)
hole = HoleGeometry(g.hole_diam_m, g.hole_depth_mm * 1e-3, g.hole_wall_mm * 1e-3, g.hole_sides, 0.0, True)
ep = env.episode
cell = ep.cell
obs, info = env.reset(seed=11)
worst_rep = (0, 0, 0)
worst_geo = (0, 0, 0)
done = False
while not done:
    a = pol.act(obs, info)
    ep.set_action(a)
    ep.steps += 1
    for _ in range(20):
        ep._tick()
        _, n, pen = cell.contact_wrench(cell.part_tip())
        if n:
            pos, quat = get_tip_pose(cell.client, cell.part, cell.com_from_tip, cell.units)
            axis = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]
            geo = peg_hole_overlap_m(cell.peg_geometry, pos, axis, hole, ep.true_hole, n_samples=360)
            if pen > worst_rep[0]:
                worst_rep = (pen, geo, ep.t)
            if geo > worst_geo[1]:
                worst_geo = (pen, geo, ep.t)
        if ep.done:
            break
    done = ep.done
    obs = ep.observation().copy()
    info = env._info()
print("success", ep.summary.success, "t", ep.t)
rep_um, geo_um, at = worst_rep[0] * 1e6, worst_rep[1] * 1e6, worst_rep[2]
print(f"worst reported: reported {rep_um:.2f} um, geometric {geo_um:.2f} um at t={at:.3f}")
rep_um, geo_um, at = worst_geo[0] * 1e6, worst_geo[1] * 1e6, worst_geo[2]
print(f"worst geometric: reported {rep_um:.2f} um, geometric {geo_um:.2f} um at t={at:.3f}")
