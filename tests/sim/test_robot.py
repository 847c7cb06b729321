"""Tests of the pybullet xArm6 (stiffrl.sim.robot) in metre and millimetre worlds."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator

import numpy as np
import pybullet as pb
import pytest

from stiffrl.control.kinematics import IKError, matrix_to_rotvec, quat_to_matrix, rot_x
from stiffrl.sim.robot import HOME_Q, ToolSpec, XArm6, chain_from_urdf, xarm6_urdf
from stiffrl.sim.units import Units

DT = 1e-3  # s, the control and physics period
HOLE_TOP = np.array([0.35, 0.0, 0.10])  # m, the task's nominal hole
START = HOLE_TOP + np.array([0.0, 0.0, 0.002])  # m, 2 mm above it


def _world(units: Units) -> int:
    client = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81 * units.length, physicsClientId=client)
    pb.setPhysicsEngineParameter(fixedTimeStep=DT, physicsClientId=client)
    return client


@pytest.fixture(params=[1.0, 1000.0], ids=["m", "mm"])
def robot(request: pytest.FixtureRequest) -> Iterator[XArm6]:
    units = Units(request.param)
    client = _world(units)
    arm = XArm6(client, units)
    yield arm
    arm.close()
    pb.disconnect(client)


def _hold(
    arm: XArm6, q_ref: np.ndarray, seconds: float, wrench: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """Computed-torque hold τ = g(q) + M(q)(Kp e − Kd q̇) at 1 kHz; returns (max TCP error m, q, τ)."""
    kp, kd = 1e4, 200.0  # 1/s², 1/s: ω = 100 rad/s, critically damped, stable at 1 ms
    q, qd = np.empty(6), np.empty(6)
    p_ref, _ = arm.chain.forward(q_ref)
    worst = 0.0
    tau = np.zeros(6)
    for _ in range(round(seconds / DT)):
        arm.read_joints(q, qd)
        pos, _ = arm.chain.forward(q)
        worst = max(worst, float(np.linalg.norm(pos - p_ref)))
        tau = arm.gravity_torques(q) + arm.mass_matrix(q) @ (kp * (q_ref - q) - kd * qd)
        arm.apply_torques(tau)
        if wrench is not None:
            arm.apply_tool_wrench(wrench[0], wrench[1], point=pos)  # at the TCP
        pb.stepSimulation(physicsClientId=arm.client)
    arm.read_joints(q, qd)
    return worst, q, tau


# --- the rewritten URDF -------------------------------------------------------------------------------


def test_urdf_rewrite_scales_and_cleans() -> None:
    si = ET.fromstring(xarm6_urdf(Units(1.0)))
    mm = ET.fromstring(xarm6_urdf(Units(1000.0)))
    assert not si.findall(".//collision") and not si.findall(".//visual")
    for el in si.iter("inertia"):  # the shipped off-diagonals made the tensors indefinite
        assert float(el.get("ixy")) == float(el.get("ixz")) == float(el.get("iyz")) == 0.0
    j_si = {j.get("name"): j for j in si.findall("joint")}
    j_mm = {j.get("name"): j for j in mm.findall("joint")}
    assert j_mm["joint3"].find("origin").get("xyz") == "53.5 -284.5 0.0"  # 0.0535 −0.2845 0 m
    assert j_mm["joint3"].find("origin").get("rpy") == j_si["joint3"].find("origin").get("rpy")
    assert float(j_mm["joint1"].find("limit").get("effort")) == pytest.approx(50.0e6)  # Nm → kg·mm²/s²
    assert j_mm["joint1"].find("dynamics") is None  # URDF damping/friction removed
    l_si = {lk.get("name"): lk for lk in si.findall("link")}
    l_mm = {lk.get("name"): lk for lk in mm.findall("link")}
    assert float(l_mm["link2"].find("inertial/mass").get("value")) == 1.71  # masses unchanged
    assert float(l_mm["link2"].find("inertial/inertia").get("ixx")) == pytest.approx(0.0248674e6)
    tool = l_si["tool"].find("inertial/origin")
    assert tool.get("xyz") == "0.0 0.0 0.0"  # COM at the joint: constraint frames are COM-relative
    assert l_si["tcp"] is not None


def test_visuals_load_with_absolute_scaled_meshes() -> None:
    client = _world(Units(1000.0))
    try:
        arm = XArm6(client, Units(1000.0), visuals=True)
        shapes = pb.getVisualShapeData(arm.body_id, physicsClientId=client)
        assert len(shapes) >= 7
        for shape in shapes:
            assert shape[3] == (1000.0, 1000.0, 1000.0)  # mesh scale: m → mm
            assert shape[4].decode().startswith("/")  # absolute path, no package://
        arm.close()
    finally:
        pb.disconnect(client)


def test_chain_parsed_from_urdf_matches_its_tool_offset() -> None:
    tool = ToolSpec(tcp_xyz=(0.01, -0.02, 0.06), tcp_rpy=(0.0, 0.0, 0.3))
    mm_chain = chain_from_urdf(xarm6_urdf(Units(1000.0), tool), "tcp", length_scale=1000.0)
    si_chain = chain_from_urdf(xarm6_urdf(Units(1.0), tool), "tcp")
    np.testing.assert_allclose(si_chain.tool_pos, tool.tcp_xyz, atol=1e-16)
    np.testing.assert_allclose(mm_chain.tool_pos, tool.tcp_xyz, atol=1e-16)
    np.testing.assert_allclose(matrix_to_rotvec(np.array(si_chain.tool_rot)), [0, 0, 0.3], atol=1e-15)
    assert si_chain.joint_names == ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")


# --- kinematics against pybullet ----------------------------------------------------------------------


def test_forward_kinematics_matches_pybullet(robot: XArm6) -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 6)
        robot.reset_joints(q)
        for chain, link in ((robot.chain, robot.tcp_link_index), (robot.tool_chain, robot.tool_link_index)):
            pos, R = chain.forward(q)
            pos_pb, quat_pb = robot.link_com_pose(link)
            assert np.linalg.norm(pos - pos_pb) < 1e-9
            assert np.linalg.norm(matrix_to_rotvec(R @ quat_to_matrix(quat_pb).T)) < 1e-9


def test_read_joints_and_tool_state_in_si(robot: XArm6) -> None:
    rng = np.random.default_rng(1)
    q, qd = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    robot.reset_joints(q, qd)
    q_read, qd_read = np.empty(6), np.empty(6)
    robot.read_joints(q_read, qd_read)
    np.testing.assert_array_equal(q_read, q)
    np.testing.assert_array_equal(qd_read, qd)
    pos, quat, v, w = robot.tool_state()
    p_ref, R_ref, J = robot.tool_chain.forward_jacobian(q)
    np.testing.assert_allclose(pos, p_ref, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(quat), R_ref, atol=1e-12)
    np.testing.assert_allclose(v, J[:3] @ qd, atol=1e-12)  # m/s
    np.testing.assert_allclose(w, J[3:] @ qd, atol=1e-12)  # rad/s


def test_start_configuration(robot: XArm6) -> None:
    target = START
    q = robot.start_configuration(target)
    pos, R = robot.chain.forward(q)
    assert np.linalg.norm(pos - target) < 1e-10
    assert np.linalg.norm(matrix_to_rotvec(R @ rot_x(math.pi).T)) < 1e-10
    assert np.all(np.array(robot.chain.lower) <= q) and np.all(q <= np.array(robot.chain.upper))
    assert np.abs(q - HOME_Q).max() < 0.5  # the same branch as home
    with pytest.raises(IKError, match="start pose"):
        robot.start_configuration([1.5, 0.0, 0.1])


# --- dynamics -----------------------------------------------------------------------------------------


def test_mass_matrix_and_gravity_agree_across_scales() -> None:
    rng = np.random.default_rng(2)
    qs = [np.array(HOME_Q)] + [rng.uniform(-2, 2, 6) for _ in range(4)]
    results = []
    for scale in (1.0, 1000.0):
        client = _world(Units(scale))
        arm = XArm6(client, Units(scale))
        results.append([(arm.mass_matrix(q), arm.gravity_torques(q)) for q in qs])
        arm.close()
        pb.disconnect(client)
    for (M_m, g_m), (M_mm, g_mm) in zip(*results, strict=True):
        np.testing.assert_allclose(M_m, M_m.T, atol=1e-15)
        assert np.linalg.eigvalsh(M_m).min() > 1e-5  # kg·m²: positive definite
        np.testing.assert_allclose(M_mm, M_m, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(g_mm, g_m, rtol=1e-9, atol=1e-9)
    assert np.abs(results[0][0][1]).max() > 5.0  # Nm: the shoulder really carries the arm


@pytest.mark.parametrize("moving", [False, True], ids=["at_rest", "moving"])
def test_dynamics_predict_the_worlds_acceleration(robot: XArm6, moving: bool) -> None:
    # τ = M a + g (at rest) or the full inverse dynamics (moving) must give q̈ = a in the scaled world
    # too: this checks the dynamics computed on the metres client against the simulated mm arm, and
    # the torque units.
    q = np.array(HOME_Q) + 0.1
    qd = np.array([0.5, -0.3, 0.4, 1.0, -0.8, 2.0]) if moving else np.zeros(6)  # rad/s
    a = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6])  # rad/s²
    robot.reset_joints(q, qd)
    if moving:
        tau = robot.inverse_dynamics(q, qd, a)
    else:
        tau = robot.gravity_torques(q) + robot.mass_matrix(q) @ a
    robot.apply_torques(tau)
    pb.stepSimulation(physicsClientId=robot.client)
    q1, qd1 = np.empty(6), np.empty(6)
    robot.read_joints(q1, qd1)
    np.testing.assert_allclose((qd1 - qd) / DT, a, atol=1e-8)  # semi-implicit Euler: q̇₁ = q̇ + q̈ dt


def test_gravity_follows_the_world(robot: XArm6) -> None:
    q = np.array(HOME_Q)
    g1 = robot.gravity_torques(q)
    pb.setGravity(0, 0, -2 * 9.81 * robot.units.length, physicsClientId=robot.client)
    np.testing.assert_allclose(robot.gravity_torques(q), 2 * g1, rtol=1e-12)


def test_torque_controlled_hold(robot: XArm6) -> None:
    q_ref = robot.start_configuration(START)
    robot.reset_joints(q_ref)
    worst, _, _ = _hold(robot, q_ref, seconds=1.0)
    assert worst < 1e-6  # m; measured ≈1e-18 in both scales
    # From a 1 mrad offset on every joint the PD pulls it back to the same pose.
    robot.reset_joints(q_ref + 1e-3)
    _, q_end, _ = _hold(robot, q_ref, seconds=0.5)
    assert np.linalg.norm(robot.chain.forward(q_end)[0] - robot.chain.forward(q_ref)[0]) < 1e-6


@pytest.mark.parametrize(
    ("force", "torque"),
    [((3.0, -4.0, 9.0), (0.0, 0.0, 0.0)), ((0.0, 0.0, 0.0), (0.3, -0.2, 0.5))],
    ids=["force", "torque"],
)
def test_tool_wrench_maps_through_the_jacobian(robot: XArm6, force, torque) -> None:
    f = np.array(force)
    if f.any():
        f *= 10.0 / np.linalg.norm(f)  # 10 N
    t = np.array(torque)
    q_ref = robot.start_configuration(START)
    robot.reset_joints(q_ref)
    _, q, tau = _hold(robot, q_ref, seconds=1.0, wrench=(f, t))
    # At rest the controller's torque beyond gravity balances the wrench: Δτ = −Jᵀ w, with the
    # Jacobian at the deflected q.
    _, _, J = robot.chain.forward_jacobian(q)
    expected = -(J[:3].T @ f + J[3:].T @ t)
    dtau = tau - robot.gravity_torques(q)
    assert np.abs(dtau - expected).max() < 1e-6 * np.abs(expected).max()  # measured ≈1e-15 (brief: 1 %)


def test_torques_and_wrenches_last_one_step(robot: XArm6) -> None:
    # pybullet clears joint torques and external forces after every stepSimulation.
    q = np.array(HOME_Q)
    robot.reset_joints(q)
    robot.apply_torques(robot.gravity_torques(q))
    pb.stepSimulation(physicsClientId=robot.client)
    q1, qd1 = np.empty(6), np.empty(6)
    robot.read_joints(q1, qd1)
    assert np.abs(qd1).max() < 1e-12  # held for one step
    pb.stepSimulation(physicsClientId=robot.client)
    robot.read_joints(q1, qd1)
    assert np.abs(qd1).max() > 1e-3  # then falls under gravity
