"""Per-call cost of each piece of the 1 kHz loop, in sliding contact (README "Speed").

Usage::

    python benchmarks/loop_costs.py [TASK] [--steps 40] [--calls 20000]
    STIFFRL_PURE_PYTHON=1 python benchmarks/loop_costs.py      # the pure-Python references

Runs an oracle episode of TASK (default tasks/peg.yaml) for ``--steps`` agent steps (40: the tip on
the block's top face, sliding toward the hole), then times each call the loop makes per tick on that
frozen state (µs per call, median of 5 repeats). The calls that write state (PD + DOB, the grasp) are
harmless to repeat: nothing is stepped. Run on an idle core: these are wall-clock times.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import statistics
import timeit

import numpy as np
import pybullet as p

from stiffrl.agents.baselines import OraclePolicy
from stiffrl.config import load_task
from stiffrl.control.kinematics import _solve, ik_step, rotvec_times_floats
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.kernels import implementation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task", nargs="?", default="tasks/peg.yaml")
    ap.add_argument("--steps", type=int, default=40, help="agent steps of the oracle episode before timing")
    ap.add_argument("--calls", type=int, default=20000, help="calls per repeat")
    args = ap.parse_args()

    task = load_task(args.task)
    env = InsertionEnv(task)
    policy = OraclePolicy(task)
    obs, info = env.reset(seed=0)
    policy.reset(np.random.default_rng(0))
    for _ in range(args.steps):
        obs, _, term, trunc, info = env.step(policy.act(obs, info))
        if term or trunc:
            raise SystemExit("the episode ended before the timing point: fewer --steps")
    ep, cell = env.episode, env.episode.cell
    q, qd = cell.read_joints()
    fk = (ep.tip, ep.rot, ep.jac)
    r_cmd = rotvec_times_floats(1e-3, 2e-3, 0.0, ep.r0_flat)
    n_points = len(p.getContactPoints(cell.part, cell.fixture, -2, -2, cell.client))
    calls = {
        "contact sums (diagnostics)": lambda: cell.contact_wrench(ep.tip),
        "  of which getContactPoints": lambda: p.getContactPoints(
            cell.part, cell.fixture, -2, -2, cell.client
        ),
        "grasp spring (4 reads, 4 writes)": cell.grasp.apply,
        "Newton IK step": lambda: ik_step(cell.chain, q, ep.x_cmd, r_cmd, fk=fk),
        "  of which the 6×6 solve": lambda: _solve(ep.jac, [1e-6] * 6),
        "joint reads": cell.read_joints,
        "torque command": lambda: cell.robot.apply_torques(ep.pd._tau),
        "true part tip": cell.part_tip_xyz,
        "forward kinematics + Jacobian + sensor": lambda: ep._sense(q),
        "admittance update": lambda: ep.adm.update(ep.f_held, 0.0),
        "PD + DOB": lambda: ep.pd.step(ep.q_cmd, q, qd),
        "command rotation": lambda: rotvec_times_floats(1e-3, 2e-3, 0.0, ep.r0_flat),
    }
    print(f"{task.name}: {implementation()} kernels, sliding contact with {n_points} contact points")
    for name, fn in calls.items():
        us = statistics.median(timeit.repeat(fn, number=args.calls, repeat=5)) / args.calls * 1e6
        print(f"  {name:42s} {us:7.2f} µs")
    env.close()


if __name__ == "__main__":
    main()
