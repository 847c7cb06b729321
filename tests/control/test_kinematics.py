"""Tests of stiffrl.control.kinematics against independent references (no pybullet here)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import stiffrl.control.kinematics as kin
from stiffrl.control.kinematics import (
    IKError,
    SerialChain,
    ik_solve,
    ik_step,
    matrix_to_quat,
    matrix_to_rotvec,
    orientation_error,
    pose_error,
    quat_to_matrix,
    rot_x,
    rot_y,
    rot_z,
    rotvec_to_matrix,
    rpy_to_matrix,
)

# The xArm6 of pybullet_data (joint origins as in xarm6_robot.urdf) with a 40 mm TCP offset.
XARM6 = SerialChain(
    joint_xyz=(
        (0, 0, 0.267),
        (0, 0, 0),
        (0.0535, -0.2845, 0),
        (0.0775, 0.3425, 0),
        (0, 0, 0),
        (0.076, 0.097, 0),
    ),
    joint_rpy=((0, 0, 0), (-1.5708, 0, 0), (0, 0, 0), (-1.5708, 0, 0), (1.5708, 0, 0), (-1.5708, 0, 0)),
    tool_pos=(0.0, 0.0, 0.04),
    lower=(-6.28, -2.059, -3.927, -6.28, -1.69297, -6.28),
    upper=(6.28, 2.0944, 0.19198, 6.28, 3.14159, 6.28),
)
Q_START = np.array([0.0, -0.03, -0.46, 0.0, 0.49, 0.0])  # tool down above (0.35, 0, 0.15) m


def _general_chain(seed: int = 0) -> SerialChain:
    """A chain with arbitrary origins, base and tool rotation: every FK code path."""
    rng = np.random.default_rng(seed)
    return SerialChain(
        joint_xyz=tuple(tuple(rng.uniform(-0.2, 0.2, 3)) for _ in range(6)),
        joint_rpy=tuple(tuple(rng.uniform(-math.pi, math.pi, 3)) for _ in range(6)),
        base_pos=(0.1, -0.2, 0.3),
        base_rot=rotvec_to_matrix(rng.normal(size=3)),
        tool_pos=(0.01, 0.02, 0.05),
        tool_rot=rotvec_to_matrix(rng.normal(size=3)),
    )


def _reference_fk(chain: SerialChain, q: np.ndarray) -> np.ndarray:
    """Straightforward 4×4 homogeneous product, the definition the fast loop must reproduce."""

    def hom(R: np.ndarray, p) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p
        return T

    T = hom(np.array(chain.base_rot), chain.base_pos)
    for xyz, rpy, qi in zip(chain.joint_xyz, chain.joint_rpy, q, strict=True):
        T = T @ hom(rpy_to_matrix(rpy), xyz) @ hom(rot_z(qi), (0, 0, 0))
    return T @ hom(np.array(chain.tool_rot), chain.tool_pos)


# --- rotations ------------------------------------------------------------------------------------


def test_elementary_rotations_and_rpy() -> None:
    a = 0.3
    assert rot_x(a) @ np.array([0, 1, 0]) == pytest.approx([0, math.cos(a), math.sin(a)], abs=1e-15)
    assert rot_y(a) @ np.array([0, 0, 1]) == pytest.approx([math.sin(a), 0, math.cos(a)], abs=1e-15)
    assert rot_z(a) @ np.array([1, 0, 0]) == pytest.approx([math.cos(a), math.sin(a), 0], abs=1e-15)
    r, p, y = 0.1, -0.7, 2.0  # URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)
    np.testing.assert_allclose(rpy_to_matrix((r, p, y)), rot_z(y) @ rot_y(p) @ rot_x(r), atol=1e-15)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 1e-3, 0.5, 2.0, math.pi - 1e-6, math.pi - 1e-10])
def test_rotvec_round_trip(angle: float) -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        axis = rng.normal(size=3)
        w = axis / np.linalg.norm(axis) * angle
        R = rotvec_to_matrix(w)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(matrix_to_rotvec(R), w, atol=1e-12 if angle < 3 else 1e-6)
        np.testing.assert_allclose(rotvec_to_matrix(matrix_to_rotvec(R)), R, atol=1e-14)


def test_rotvec_at_pi_and_known_values() -> None:
    np.testing.assert_allclose(rotvec_to_matrix([0, 0, math.pi / 2]), rot_z(math.pi / 2), atol=1e-15)
    w = matrix_to_rotvec(rot_x(math.pi))
    assert np.linalg.norm(w) == pytest.approx(math.pi, abs=1e-15)
    assert abs(w[0]) == pytest.approx(math.pi, abs=1e-15)


def test_quaternion_round_trip_and_pybullet_order() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        quat *= np.sign(quat[3])  # matrix_to_quat returns the w ≥ 0 representative
        R = quat_to_matrix(quat)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(matrix_to_quat(R), quat, atol=1e-14)
    # (x, y, z, w) order: a rotation θ about z is (0, 0, sin θ/2, cos θ/2).
    th = 0.8
    np.testing.assert_allclose(
        matrix_to_quat(rot_z(th)), [0, 0, math.sin(th / 2), math.cos(th / 2)], atol=1e-15
    )
    np.testing.assert_allclose(
        quat_to_matrix([0, 0, math.sin(th / 2), math.cos(th / 2)]), rot_z(th), atol=1e-15
    )
    for R in (rot_x(math.pi), rot_y(math.pi), rot_z(math.pi), rot_x(3.0) @ rot_y(0.1)):  # trace ≤ 0 branches
        np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(R)), R, atol=1e-15)


def test_orientation_error_is_the_rotation_onto_the_target() -> None:
    R = rotvec_to_matrix([0.2, -0.1, 0.4])
    w = np.array([1e-3, -2e-3, 5e-4])
    R_des = rotvec_to_matrix(w) @ R  # a world-frame rotation w applied to R
    np.testing.assert_allclose(orientation_error(R_des, R), w, atol=1e-15)
    e = pose_error([1, 2, 3], R_des, [1, 2, 2.5], R)
    np.testing.assert_allclose(e, [0, 0, 0.5, *w], atol=1e-15)


# --- forward kinematics and Jacobian ----------------------------------------------------------------


@pytest.mark.parametrize("chain", [XARM6, _general_chain()], ids=["xarm6", "general"])
def test_forward_matches_homogeneous_product(chain: SerialChain) -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 6)
        T = _reference_fk(chain, q)
        pos, R = chain.forward(q)
        np.testing.assert_allclose(pos, T[:3, 3], atol=1e-15)
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-15)
        pos2, R2, _ = chain.forward_jacobian(list(q))  # plain sequences work too
        np.testing.assert_array_equal(pos2, pos)
        np.testing.assert_array_equal(R2, R)


@pytest.mark.parametrize("chain", [XARM6, _general_chain()], ids=["xarm6", "general"])
def test_jacobian_matches_finite_differences(chain: SerialChain) -> None:
    rng = np.random.default_rng(4)
    h = 1e-5  # central differences: truncation error ≈ h² ≈ 1e-10
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, 6)
        _, _, J = chain.forward_jacobian(q)
        J_fd = np.empty((6, 6))
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            p1, R1 = chain.forward(q + dq)
            p0, R0 = chain.forward(q - dq)
            J_fd[:3, i] = (p1 - p0) / (2 * h)
            J_fd[3:, i] = matrix_to_rotvec(R1 @ R0.T) / (2 * h)  # world-frame angular velocity
        np.testing.assert_allclose(J, J_fd, atol=1e-7)


def test_out_arrays_are_filled_in_place() -> None:
    q = Q_START + 0.1
    pos, R, J = XARM6.forward_jacobian(q)
    out_p, out_R, out_J = np.zeros(3), np.zeros((3, 3)), np.zeros((6, 6))
    res = XARM6.forward_jacobian(q, out_p, out_R, out_J)
    assert res[0] is out_p and res[1] is out_R and res[2] is out_J
    np.testing.assert_array_equal(out_p, pos)
    np.testing.assert_array_equal(out_R, R)
    np.testing.assert_array_equal(out_J, J)
    out_p2, out_R2 = np.zeros(3), np.zeros((3, 3))
    XARM6.forward(q, out_p2, out_R2)
    np.testing.assert_array_equal(out_p2, pos)
    np.testing.assert_array_equal(out_R2, R)


def test_with_tool_moves_the_tcp_along_the_flange_axis() -> None:
    flange = XARM6.with_tool((0, 0, 0))
    p_f, R_f = flange.forward(Q_START)
    p_t, R_t = XARM6.forward(Q_START)
    np.testing.assert_allclose(p_t, p_f + 0.04 * R_f[:, 2], atol=1e-15)
    np.testing.assert_array_equal(R_t, R_f)
    assert XARM6.with_tool((0, 0, 0.04)) == XARM6


def test_chain_validation() -> None:
    with pytest.raises(ValueError, match="equal"):
        SerialChain(joint_xyz=((0, 0, 0),), joint_rpy=())
    with pytest.raises(ValueError, match="rotation"):
        SerialChain(joint_xyz=((0, 0, 0),), joint_rpy=((0, 0, 0),), base_rot=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="lower"):
        SerialChain(joint_xyz=((0, 0, 0),), joint_rpy=((0, 0, 0),), lower=(1.0,), upper=(0.0,))
    with pytest.raises(ValueError):
        XARM6.forward(np.zeros(5))  # one angle per joint


# --- inverse kinematics -------------------------------------------------------------------------------


def test_ik_solve_reaches_pose_from_nearby_q() -> None:
    rng = np.random.default_rng(5)
    for _ in range(10):
        q_true = Q_START + rng.uniform(-0.3, 0.3, 6)
        pos, R = XARM6.forward(q_true)
        q = ik_solve(XARM6, q_true + rng.uniform(-0.1, 0.1, 6), pos, R)
        p2, R2 = XARM6.forward(q)
        assert np.linalg.norm(p2 - pos) < 1e-9
        assert np.linalg.norm(orientation_error(R, R2)) < 1e-9


def test_ik_solve_task_start_pose() -> None:
    target, R_down = np.array([0.35, 0.0, 0.10]), rot_x(math.pi)
    q = ik_solve(XARM6, Q_START, target, R_down)
    pos, R = XARM6.forward(q)
    assert np.linalg.norm(pos - target) < 1e-10
    assert np.linalg.norm(orientation_error(R_down, R)) < 1e-10


def test_ik_unreachable_target_raises() -> None:
    with pytest.raises(IKError, match="reach"):
        ik_solve(XARM6, Q_START, [2.0, 0.0, 0.3], rot_x(math.pi))  # 2 m away
    # Inside the crude reach bound but still out of reach: Newton cannot converge.
    shoulder = XARM6.shoulder
    with pytest.raises(IKError):
        ik_solve(XARM6, Q_START, shoulder + np.array([0.0, 0.0, 0.97 * XARM6.reach]), rot_x(math.pi))


def test_ik_solution_outside_joint_limits_raises() -> None:
    tight = SerialChain(
        XARM6.joint_xyz, XARM6.joint_rpy, tool_pos=XARM6.tool_pos, lower=(-0.1,) * 6, upper=(0.1,) * 6
    )
    pos, R = XARM6.forward(Q_START)  # joint 3 at −0.46 rad: outside ±0.1
    with pytest.raises(IKError, match="limits"):
        ik_solve(tight, Q_START, pos, R)


def test_one_ik_step_tracks_a_5um_step() -> None:
    # The 1 kHz loop: one Newton step from the measured q to a command 5 µm away.
    # DESIGN §3: pybullet's calculateInverseKinematics made 8 µm of error here; the budget is 0.1 µm.
    q_meas = ik_solve(XARM6, Q_START, [0.35, 0.0, 0.12], rot_x(math.pi))
    pos, R = XARM6.forward(q_meas)
    for step in ([5e-6, 0, 0], [0, 0, -5e-6], [3e-6, -3e-6, 2e-6]):
        target = pos + np.array(step)
        R_target = rotvec_to_matrix([1e-6, 0, 0]) @ R  # and a 1 µrad tilt
        q_new = ik_step(XARM6, q_meas, target, R_target)
        p_new, R_new = XARM6.forward(q_new)
        assert np.linalg.norm(p_new - target) < 1e-9  # measured ≈1e-11 m
        assert np.linalg.norm(orientation_error(R_target, R_new)) < 1e-9
        # Reusing this tick's forward_jacobian gives the identical step.
        fk = XARM6.forward_jacobian(q_meas)
        np.testing.assert_array_equal(ik_step(XARM6, q_meas, target, R_target, fk=fk), q_new)


def test_damped_ik_step_shrinks_the_error() -> None:
    pos, R = XARM6.forward(Q_START)
    target = pos + np.array([1e-3, -1e-3, 2e-3])
    q_undamped = ik_step(XARM6, Q_START, target, R)
    q_damped = ik_step(XARM6, Q_START, target, R, damping=1e-3)
    for q in (q_undamped, q_damped):
        assert np.linalg.norm(XARM6.forward(q)[0] - target) < 3e-5  # from 2.4 mm: Newton's quadratic error
    assert 0 < np.linalg.norm(q_damped - q_undamped) < 1e-3  # damping biases the step slightly


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # LAPACK on a singular J
def test_ik_step_at_singularity() -> None:
    # Six parallel axes: a planar arm whose Jacobian has rank 3 at every q.
    planar = SerialChain(joint_xyz=((0.1, 0, 0),) * 6, joint_rpy=((0, 0, 0),) * 6)
    q = np.full(6, 0.2)
    pos, R = planar.forward(q)
    target = pos + np.array([1e-3, 0.0, 0.0])
    with pytest.raises(IKError, match="singular"):
        ik_step(planar, q, target, R)
    q_new = ik_step(planar, q, target, R, damping=1e-2)  # DLS stays finite and moves
    assert np.all(np.isfinite(q_new))
    assert np.linalg.norm(planar.forward(q_new)[0] - target) < 1e-4


def test_public_solver_fallback_gives_the_same_step(monkeypatch: pytest.MonkeyPatch) -> None:
    pos, R = XARM6.forward(Q_START)
    target = pos + np.array([5e-6, 0.0, 0.0])
    fast = ik_step(XARM6, Q_START, target, R)
    monkeypatch.setattr(kin, "_lapack_solve1", None)  # as if numpy's private gufunc were gone
    np.testing.assert_allclose(ik_step(XARM6, Q_START, target, R), fast, atol=1e-15)
    planar = SerialChain(joint_xyz=((0.1, 0, 0),) * 6, joint_rpy=((0, 0, 0),) * 6)
    with pytest.raises(IKError, match="singular"):
        ik_step(planar, np.full(6, 0.2), planar.forward(np.full(6, 0.2))[0], np.eye(3))
