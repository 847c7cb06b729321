"""The compiled kernels (stiffrl._kernels) against their pure-Python references: bit for bit.

Each kernel transcribes a Python function operation for operation (stiffrl/_kernels.c); equality
here is exact (``==`` on the floats, not ``approx``), over random inputs that reach every branch.
Then whole episodes run with and without the kernels and their 1 kHz traces are compared, and the
physics tests run once more on the pure-Python references (``STIFFRL_PURE_PYTHON=1``).

The extension is optional (an install without a C compiler skips it): without it these tests skip,
except that an install *with* a compiler must have built it.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

import stiffrl.control.dob as dob_mod
import stiffrl.control.kinematics as kin
import stiffrl.sim.contact as contact_mod
from stiffrl.control.dob import JointPDDOB, PDDOBParams
from stiffrl.kernels import KERNELS, implementation
from stiffrl.sim.grasp import spring_damper_py
from stiffrl.sim.robot import TCP_LINK, ToolSpec, _xarm6_si_tree, chain_from_urdf


def _random_chain(seed: int) -> kin.SerialChain:
    """Arbitrary origins, base and tool rotations: the FK's general-rotation branch."""
    rng = np.random.default_rng(seed)
    return kin.SerialChain(
        joint_xyz=tuple(tuple(rng.uniform(-0.2, 0.2, 3)) for _ in range(6)),
        joint_rpy=tuple(tuple(rng.uniform(-math.pi, math.pi, 3)) for _ in range(6)),
        base_pos=(0.1, -0.2, 0.3),
        base_rot=kin.rotvec_to_matrix(rng.normal(size=3)),
        tool_pos=(0.01, 0.02, 0.05),
        tool_rot=kin.rotvec_to_matrix(rng.normal(size=3)),
    )


#: the product's xArm6 chain (from pybullet_data's URDF) with a 40 mm tool
XARM6 = chain_from_urdf(_xarm6_si_tree(ToolSpec(tcp_xyz=(0.0, 0.0, 0.04))), TCP_LINK)

ROOT = Path(__file__).resolve().parents[1]
PURE = os.environ.get("STIFFRL_PURE_PYTHON", "").strip().lower() in ("1", "true", "yes", "on")
#: the extension is installed (whether or not STIFFRL_PURE_PYTHON turns it off in this process)
BUILT = importlib.util.find_spec("stiffrl._kernels") is not None
needs_kernels = pytest.mark.skipif(
    KERNELS is None, reason="compiled kernels not built (or turned off by STIFFRL_PURE_PYTHON)"
)
needs_built_kernels = pytest.mark.skipif(not BUILT, reason="compiled kernels not built")


def _c_compiler() -> str | None:
    """The C compiler setuptools would build the extension with, if it is on this machine."""
    cc = sysconfig.get_config_var("CC") or "cc"
    return shutil.which(shlex.split(cc)[0]) if cc.strip() else None


def test_the_kernels_are_built_unless_turned_off() -> None:
    """The install builds them where it can (the speed target depends on them); STIFFRL_PURE_PYTHON=1
    turns them off. Only a machine without a C compiler may lack them."""
    if PURE:
        assert implementation() == "python"
        return
    if not BUILT and _c_compiler() is None:
        pytest.skip("no C compiler here: the install skipped the optional kernels")
    assert implementation() == "c", f"a C compiler ({_c_compiler()}) is here but stiffrl._kernels is missing"


def _rotations(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Random rotations, plus the branch-picking ones: near identity, near π about each axis."""
    out = [kin.rotvec_to_matrix(rng.normal(size=3) * rng.uniform(0, 3)) for _ in range(n)]
    for axis in np.eye(3):
        out.append(kin.rotvec_to_matrix(axis * (math.pi - 1e-3)))
        out.append(kin.rotvec_to_matrix(-axis * (math.pi - 1e-9)))
    out.append(kin.rotvec_to_matrix([1e-9, -2e-9, 3e-9]))
    out.append(np.eye(3))
    return out


@needs_kernels
@pytest.mark.parametrize("chain", [XARM6, _random_chain(0), _random_chain(1)], ids=["xarm6", "g0", "g1"])
def test_kinematics_is_bit_identical(chain: kin.SerialChain) -> None:
    rng = np.random.default_rng(1)
    n = chain.num_joints
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, n)
        jac: list[float] = []
        ref = chain._kinematics(q.tolist(), jac)
        out = np.empty(6 * n + 12)
        KERNELS.kinematics(chain._first, chain._links, q, out, True)
        assert out.tolist() == [*jac, *ref]
        pose = np.empty(12)
        KERNELS.kinematics(chain._first, chain._links, q.tolist(), pose, False)  # a list works too
        assert pose.tolist() == list(ref)


@needs_kernels
def test_pose_error_and_command_rotation_are_bit_identical() -> None:
    rng = np.random.default_rng(2)
    rots = _rotations(rng, 300)
    for i, r in enumerate(rots):
        d = rots[(7 * i + 3) % len(rots)]
        p, pos = rng.normal(size=3), rng.normal(size=3)
        ref = kin._pose_error_floats(p.tolist(), d.reshape(-1).tolist(), [*pos, *r.reshape(-1)])
        assert KERNELS.pose_error(p, d.reshape(-1), pos, r) == ref
        w = rng.normal(size=3) * (1e-7 if i % 3 == 0 else 1.0)  # the Taylor branch below θ² = 1e-12
        flat = tuple(r.reshape(-1).tolist())
        assert KERNELS.rotvec_times(*w.tolist(), flat) == kin._rotvec_times_py(*w.tolist(), flat)


def _pd(limit: bool, dob: bool) -> JointPDDOB:
    return JointPDDOB(
        PDDOBParams(
            kp=np.full(6, 500.0),
            kd=np.full(6, 50.0),
            jn=np.array([1.58, 2.08, 1.09, 0.081, 0.112, 0.035]),
            dob_cutoff_rad_s=200.0,
            torque_limit=np.full(6, 5.0) if limit else None,
            dob_enabled=dob,
        )
    )


@needs_kernels
@pytest.mark.parametrize(("limit", "dob"), [(False, True), (True, True), (True, False)])
def test_pd_dob_is_bit_identical(monkeypatch: pytest.MonkeyPatch, limit: bool, dob: bool) -> None:
    rng = np.random.default_rng(3)
    q0, tau0 = rng.normal(size=6), rng.normal(size=6)
    inputs = [
        (q0 + rng.normal(size=6) * 0.01, q0 + rng.normal(size=6) * 0.01, rng.normal(size=6))
        for _ in range(300)
    ]
    runs = []
    for kernels in (KERNELS, None):
        monkeypatch.setattr(dob_mod, "KERNELS", kernels)
        pd = _pd(limit, dob)
        pd.reset(q0, tau0)
        runs.append(
            [(pd.step(*x).tolist(), pd.disturbance_estimate.tolist(), pd.qdd_ref.tolist()) for x in inputs]
        )
    assert runs[0] == runs[1]
    if limit:  # the saturation branch ran
        assert any(abs(t) == 5.0 for step in runs[0] for t in step[0])


@needs_kernels
def test_grasp_spring_damper_is_bit_identical() -> None:
    rng = np.random.default_rng(4)

    def quat() -> tuple[float, ...]:
        v = rng.normal(size=4)
        return tuple((v / np.linalg.norm(v)).tolist())

    params = (
        1000.0,
        0.0,
        0.0,
        0.0593,
        *quat(),
        2e4,
        89.4,
        5.0,
        5.0,
        0.45,
        0.0102,
        0.0102,
        0.0011,
        1000.0,
        1e6,
    )
    for i in range(300):
        ls_quat = quat()
        qp = ls_quat if i % 10 == 0 else quat()  # also the s < 1e-12 branch of the orientation error
        args = [tuple(rng.normal(size=3).tolist()) for _ in range(3)]
        part = [tuple(rng.normal(size=3).tolist()) for _ in range(3)]
        outs = []
        for fn in (KERNELS.grasp, spring_damper_py):
            w, pt = np.zeros(6), np.zeros(3)
            fs, ts = fn(args[0], ls_quat, args[1], args[2], part[0], qp, part[1], part[2], params, w, pt)
            outs.append((tuple(fs), tuple(ts), w.tolist(), pt.tolist()))
        assert outs[0] == outs[1]


@needs_kernels
def test_contact_sum_is_bit_identical() -> None:
    rng = np.random.default_rng(5)

    def v3() -> tuple[float, float, float]:
        return tuple(rng.normal(size=3).tolist())  # type: ignore[return-value]

    for _ in range(100):
        points = tuple(
            (0, 1, 2, -1, -1, v3(), v3(), v3(), float(rng.normal()), float(rng.exponential()),
             float(rng.normal()), v3(), float(rng.normal()), v3())
            for _ in range(int(rng.integers(1, 20)))
        )  # fmt: skip
        about = rng.normal(size=3).tolist()
        assert KERNELS.contact_sum(points, *about) == contact_mod._sum_points_py(points, *about)


@needs_kernels
def test_sensor_and_joint_states_are_bit_identical(monkeypatch: pytest.MonkeyPatch) -> None:
    import stiffrl.sim.sensor as sensor_mod

    rng = np.random.default_rng(6)
    bias, tare = rng.normal(size=6), rng.normal(size=6)
    readings = []
    for kernels in (KERNELS, None):
        monkeypatch.setattr(sensor_mod, "KERNELS", kernels)
        sensor = sensor_mod.WristSensor(1e-3, 0.0, 0.0, bias, None, None)
        sensor.tare_value = tare
        r = np.random.default_rng(7)
        readings.append(
            [sensor.read(r.normal(size=6), r.normal(size=3), r.normal(size=3)).tolist() for _ in range(200)]
        )
    assert readings[0] == readings[1]
    states = tuple((float(a), float(b), (0.0,) * 6, 0.0) for a, b in rng.normal(size=(6, 2)))
    q, qd = np.empty(6), np.empty(6)
    KERNELS.joint_states(states, q, qd)
    assert q.tolist() == [st[0] for st in states] and qd.tolist() == [st[1] for st in states]


@needs_kernels
def test_kernels_reject_bad_input_with_an_error_not_a_crash() -> None:
    out = np.empty(12)
    with pytest.raises(ValueError, match="q: expected 6 numbers"):
        KERNELS.kinematics(XARM6._first, XARM6._links, [0.0] * 5, out, False)
    with pytest.raises(ValueError, match="writable float64 buffer of 48"):
        KERNELS.kinematics(XARM6._first, XARM6._links, [0.0] * 6, out, True)
    with pytest.raises(ValueError, match="expected a writable float64 buffer"):
        KERNELS.joint_states(((0.0, 1.0),), np.empty(1, dtype=np.float32), np.empty(1))
    with pytest.raises(ValueError, match="14-tuple"):
        KERNELS.contact_sum(((1, 2),), 0.0, 0.0, 0.0)
    with pytest.raises(TypeError):
        KERNELS.pose_error([0.0] * 3, [0.0] * 9, ["x"] * 3, [0.0] * 9)


_EPISODES = """
import json
from stiffrl.kernels import implementation
from stiffrl.testing.fingerprint import fingerprint
out = {"implementation": implementation()}
for path, policy, seed in [("tasks/peg-tilt.yaml", "oracle", 3), ("tasks/peg.yaml", "random", 4)]:
    out[f"{path}:{policy}"] = fingerprint(path, policy, seed)
print(json.dumps(out))
"""


def _episodes(pure: bool) -> dict[str, object]:
    env = {**os.environ, "STIFFRL_PURE_PYTHON": "1" if pure else "0"}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    res = subprocess.run(
        [sys.executable, "-c", _EPISODES], env=env, cwd=root, capture_output=True, text=True, check=True
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


@needs_built_kernels
@pytest.mark.slow
def test_whole_episodes_are_bit_identical_with_and_without_the_kernels() -> None:
    """Oracle at 2° tilt (contact, jam risk, the bore) and a random policy: every 1 kHz trace
    channel and every summary field identical."""
    c, py = _episodes(pure=False), _episodes(pure=True)
    assert c.pop("implementation") == "c" and py.pop("implementation") == "python"
    assert c == py
    # the episodes did something: the oracle inserted, the random policy ran its course
    assert c["tasks/peg-tilt.yaml:oracle"]["success"] == "True"


#: The physics tests run once more without the kernels: the contact rigs, the gear, the robot, the env.
PURE_PYTHON_SUBSET = (
    "tests/test_kernels.py::test_the_kernels_are_built_unless_turned_off",  # it did run pure Python
    "tests/sim",
    "tests/envs/test_env.py",
)


@needs_kernels  # without them (or with STIFFRL_PURE_PYTHON=1) the whole suite runs pure Python already
@pytest.mark.slow
def test_the_physics_tests_pass_on_the_pure_python_references() -> None:
    env = {**os.environ, "STIFFRL_PURE_PYTHON": "1"}
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *PURE_PYTHON_SUBSET],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=1200,
        check=False,
    )
    tail = res.stdout[-3000:] + res.stderr[-2000:]
    assert res.returncode == 0, tail
    assert " passed" in res.stdout and " failed" not in res.stdout, tail
