"""Time the 1 kHz hot path of the control core: admittance update and PD+DOB step.

Run: ``python benchmarks/bench_control.py``. Prints µs per call (best of 5 repeats).
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import math
import timeit

import numpy as np

from stiffrl.control.admittance import AdmittanceModel
from stiffrl.control.dob import JointPDDOB, PDDOBParams
from stiffrl.control.stiffness import TimeVaryingStiffness, stiffness_from_blocks
from stiffrl.control.trajectory import LinearDescent

M = np.diag([1.0, 1.0, 1.0, 0.01, 0.01, 0.01])
K2 = stiffness_from_blocks(
    np.array([[525.0, 0.0, -275.0], [0.0, 800.0, 0.0], [-275.0, 0.0, 525.0]]), np.diag([50.0] * 3)
)
K5 = TimeVaryingStiffness(
    stiffness_from_blocks(np.diag([300.0, 300.0, 400.0]), np.diag([5.0] * 3)),
    ((5, 2, 200.0, 2.0 * math.pi, 0.0),),
)


def per_call_us(fn: object, number: int = 20000) -> float:
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6  # type: ignore[arg-type]


def main() -> None:
    f = np.array([0.1, -0.2, 3.0, 0.0, 0.01, 0.0])
    for disc in ("exact", "euler"):
        model = AdmittanceModel(M, 0.001, disc)  # type: ignore[arg-type]
        model.set_stiffness_ratio(K2, 2.5, key=1)
        print(f"admittance update, constant K, {disc:5s}: {per_call_us(lambda m=model: m.update(f)):7.2f} µs")
        model.set_stiffness_ratio(K5, 2.5, key=5)
        clock = {"on_grid": 0.0, "off_grid": 0.5e-3}

        def tv(m: AdmittanceModel = model, grid: str = "on_grid", clock: dict = clock) -> None:
            clock[grid] += 1e-3
            m.update(f, clock[grid])

        # On the update grid the per-phase matrices are cached after the first 1 s period;
        # off the grid every update computes its own matrix exponential (the first-period cost).
        print(f"admittance update, K5 on grid (cached), {disc:5s}: {per_call_us(tv, 5000):7.2f} µs")
        off = per_call_us(lambda: tv(grid="off_grid"), 2000)
        print(f"admittance update, K5 off grid (recomputed), {disc:5s}: {off:7.2f} µs")
    model = AdmittanceModel(M, 0.001, "exact")
    model.set_stiffness_ratio(K2, 2.5, key=1)
    model.set_stiffness_ratio(K5, 2.5, key=5)

    def switch() -> None:
        model.set_stiffness_ratio(K2, 2.5, key=1)

    print(f"cached stiffness switch (every 20 ms): {per_call_us(switch, 5000):7.2f} µs")

    jn = np.array([1.58, 2.08, 1.09, 0.081, 0.112, 0.035])
    params = PDDOBParams(kp=np.full(6, 500.0), kd=np.full(6, 50.0), jn=jn, torque_limit=np.full(6, 50.0))
    ctrl = JointPDDOB(params)
    ctrl.reset(np.zeros(6), np.zeros(6))
    q_cmd, q, qd = np.full(6, 0.01), np.zeros(6), np.zeros(6)
    print(f"PD+DOB step (sim velocity, torque limit): {per_call_us(lambda: ctrl.step(q_cmd, q, qd)):7.2f} µs")

    traj = LinearDescent(np.array([0.4, 0.0, 0.3]), speed_m_s=0.005, floor_z=0.28)
    out = np.empty(3)
    print(f"LinearDescent.position(out=): {per_call_us(lambda: traj.position(0.5, out)):7.2f} µs")


if __name__ == "__main__":
    main()
