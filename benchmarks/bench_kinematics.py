"""Cost of the kinematics and robot calls of the 1 kHz loop, in µs per call, in metre and mm worlds.

Run: ``python benchmarks/bench_kinematics.py [--number 5000] [--repeat 5]``. Prints one table;
each entry is the best of ``repeat`` timings of ``number`` calls (the best, because the machine is
shared and slower runs only measure the neighbours).
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import math
import timeit
from collections.abc import Callable

import numpy as np
import pybullet as pb

from stiffrl.control.kinematics import ik_step, rot_x
from stiffrl.sim.robot import XArm6
from stiffrl.sim.units import Units

SCALES = (1.0, 1000.0)


def _us(fn: Callable[[], object], number: int, repeat: int) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def _us_or_nan(fn: Callable[[], object], number: int, repeat: int) -> float:
    # pybullet's Jacobian, mass matrix and inverse dynamics raise on the mm-scaled arm (robot.py).
    try:
        fn()
    except (pb.error, SystemError):
        return math.nan
    return _us(fn, number, repeat)


def bench(units: Units, number: int, repeat: int) -> dict[str, float]:
    """µs per call of each operation in a world of the given units."""
    client = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81 * units.length, physicsClientId=client)
    pb.setPhysicsEngineParameter(fixedTimeStep=1e-3, physicsClientId=client)
    arm = XArm6(client, units)
    chain = arm.chain
    q = arm.start_configuration([0.35, 0.0, 0.102], rot_x(math.pi))
    arm.reset_joints(q)
    pos, R = chain.forward(q)
    target = pos + np.array([5e-6, 0.0, 0.0])  # one tick of a 5 mm/s command
    fk = chain.forward_jacobian(q)
    out_q, out_qd = np.empty(6), np.empty(6)
    out_p, out_R, out_J = np.empty(3), np.empty((3, 3)), np.empty((6, 6))
    tau = arm.gravity_torques(q)
    force, torque = np.array([0.0, 0.0, 10.0]), np.array([0.0, 0.0, 0.1])
    slow = max(1, number // 10)  # pybullet dynamics calls cost more: fewer calls
    body, tcp = arm.body_id, arm.tcp_link_index
    zeros = [0.0] * 6

    def pybullet_fk_jacobian() -> None:  # DESIGN §3's reference: pybullet's own pose + Jacobian
        pb.getLinkState(body, tcp, computeForwardKinematics=1, physicsClientId=client)
        pb.calculateJacobian(body, tcp, (0.0, 0.0, 0.0), q.tolist(), zeros, zeros, physicsClientId=client)

    table = {
        "forward": _us(lambda: chain.forward(q), number, repeat),
        "forward (out arrays)": _us(lambda: chain.forward(q, out_p, out_R), number, repeat),
        "forward_jacobian": _us(lambda: chain.forward_jacobian(q), number, repeat),
        "forward_jacobian (out arrays)": _us(
            lambda: chain.forward_jacobian(q, out_p, out_R, out_J), number, repeat
        ),
        "(pybullet getLinkState + calculateJacobian)": _us_or_nan(pybullet_fk_jacobian, number, repeat),
        "ik_step": _us(lambda: ik_step(chain, q, target, R), number, repeat),
        "ik_step (reusing fk)": _us(lambda: ik_step(chain, q, target, R, fk=fk), number, repeat),
        "read_joints": _us(lambda: arm.read_joints(out_q, out_qd), number, repeat),
        "apply_torques": _us(lambda: arm.apply_torques(tau), number, repeat),
        "tool_state": _us(arm.tool_state, number, repeat),
        "apply_tool_wrench": _us(lambda: arm.apply_tool_wrench(force, torque, pos), number, repeat),
        "mass_matrix": _us(lambda: arm.mass_matrix(q), slow, repeat),
        "gravity_torques": _us(lambda: arm.gravity_torques(q), slow, repeat),
    }

    def step() -> None:  # the bare arm under its gravity torques, as in a hold
        arm.apply_torques(tau)
        pb.stepSimulation(physicsClientId=client)

    arm.reset_joints(q)
    table["apply_torques + stepSimulation"] = _us(step, slow, repeat)
    arm.close()
    pb.disconnect(client)
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=5000, help="calls per timing")
    parser.add_argument("--repeat", type=int, default=5, help="timings per entry (best is kept)")
    args = parser.parse_args()
    results = {s: bench(Units(s), args.number, args.repeat) for s in SCALES}
    names = list(results[SCALES[0]])
    width = max(len(n) for n in names)
    print(f"{'µs per call':<{width}}  {'metres':>8}  {'mm':>8}")
    for name in names:
        cells = (
            f"{v:8.2f}" if math.isfinite(v) else f"{'fails':>8}" for v in (results[s][name] for s in SCALES)
        )
        print(f"{name:<{width}}  " + "  ".join(cells))


if __name__ == "__main__":
    main()
