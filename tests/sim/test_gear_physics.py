"""Physics of the gear cell (issue #6): the gears transmit rotation, and the teeth decide the seat.

All checks run the task's own physics settings (``tasks/gear.yaml``): a millimetre world, the
module-2, 20-tooth gears of the task file with 0.1 mm backlash and 0.2 mm tooth-end chamfers.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from stiffrl.config import load_task
from stiffrl.sim import gear as G
from stiffrl.sim import world
from stiffrl.sim.cells import physics_settings

MM = 1e-3
UM = 1e-6
TASK = load_task("tasks/gear.yaml")
CELL = G.from_task(TASK.geometry)
SETTINGS = physics_settings(TASK.physics)
UNITS = SETTINGS.units


@pytest.fixture
def client():
    c = world.connect(SETTINGS)
    yield c
    world.disconnect(c)


def _on_axle(c: int, gear: G.SpurGear, x_m: float, yaw: float) -> int:
    """A gear on a revolute joint about the world z axis at (x, 0) (its link is the gear)."""
    s = UNITS.length

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "g.obj"
        path.write_text(G.gear_obj(gear, s, None))
        shape = p.createCollisionShape(
            p.GEOM_MESH, fileName=str(path), flags=p.URDF_INITIALIZE_SAT_FEATURES, physicsClientId=c
        )
    inertia = 1e-5 * UNITS.inertia
    body = p.createMultiBody(
        baseMass=0,
        basePosition=[x_m * s, 0.0, 0.0],
        linkMasses=[0.1],
        linkCollisionShapeIndices=[shape],
        linkVisualShapeIndices=[-1],
        linkPositions=[[0, 0, 0]],
        linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[[0, 0, 0]],
        linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0],
        linkJointTypes=[p.JOINT_REVOLUTE],
        linkJointAxis=[[0, 0, 1]],
        physicsClientId=c,
    )
    p.changeDynamics(body, 0, localInertiaDiagonal=[inertia] * 3, lateralFriction=0.3, physicsClientId=c)
    p.changeDynamics(body, 0, jointDamping=0.0, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
    p.resetJointState(body, 0, yaw, physicsClientId=c)
    return body


def test_driven_pair_transmits_rotation_at_ratio_one():
    c = world.connect(SETTINGS)
    try:
        p.setGravity(0, 0, 0, physicsClientId=c)
        gear = CELL.fixed
        cd = gear.module_m * gear.teeth  # centre distance of two equal gears
        yaw_b = G.fixed_gear_yaw(gear, gear.teeth, 0.0, 0.0)  # B at +cd meshes with A at yaw 0
        a = _on_axle(c, gear, 0.0, 0.0)
        b = _on_axle(c, gear, cd, yaw_b)
        # A is driven at 1 rad/s; B carries a 0.05 Nm friction load so its flanks stay in contact
        p.setJointMotorControl2(
            a, 0, p.VELOCITY_CONTROL, targetVelocity=1.0, force=5.0 * UNITS.torque, physicsClientId=c
        )
        p.setJointMotorControl2(
            b, 0, p.VELOCITY_CONTROL, targetVelocity=0.0, force=0.05 * UNITS.torque, physicsClientId=c
        )
        angles, pen = [], 0.0
        n_turn = round(2 * gear.pitch_angle_rad / SETTINGS.time_step_s)  # two whole tooth pitches
        for k in range(100 + n_turn + 1):
            p.stepSimulation(physicsClientId=c)
            angles.append(
                (p.getJointState(a, 0, physicsClientId=c)[0], p.getJointState(b, 0, physicsClientId=c)[0])
            )
            if k >= 100:
                for cp in p.getContactPoints(a, b, physicsClientId=c):
                    pen = max(pen, -cp[8] / UNITS.length)
        th = np.array(angles)
        # after the backlash is taken up (100 ms), two pitches of rotation (the sampled involute's
        # ratio ripples within a pitch: over 1.5 pitches it read 0.99962): B turns back as far as A
        da, db = th[-1, 0] - th[100, 0], th[-1, 1] - th[100, 1]
        assert da == pytest.approx(2 * gear.pitch_angle_rad, rel=0.01)
        assert -db / da == pytest.approx(1.0, abs=1e-3)
        assert pen < 1 * UM
    finally:
        world.disconnect(c)


def _drop(c: int, phase_error_rad: float, t_s: float = 0.4) -> tuple[float, float]:
    """A free gear released with its bore on the shaft, 1 mm above the fixed gears' faces, rotated
    ``phase_error_rad`` out of mesh: (depth of its bottom face below the shaft top (m), final yaw)."""
    top = np.array([0.35, 0.0, 0.10])
    G.build_fixed_parts(c, UNITS, CELL, top, 0.0, TASK.geometry.friction, SETTINGS.collision_margin_m)
    tip = top + np.array([0.0, 0.0, -CELL.shaft_above_gears_m + 1 * MM])
    yaw = phase_error_rad
    gear = G.build_moving_gear(
        c,
        UNITS,
        CELL.moving,
        CELL.bore_radius_m,
        CELL.bore_segments,
        CELL.mass_kg,
        1.0,
        tip,
        [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)],
        SETTINGS.collision_margin_m,
    )
    for _ in range(round(t_s / SETTINGS.time_step_s)):
        p.stepSimulation(physicsClientId=c)
    pos, q = p.getBasePositionAndOrientation(gear, physicsClientId=c)
    bottom = pos[2] / UNITS.length - CELL.moving.width_m / 2
    return float(top[2] - bottom), p.getEulerFromQuaternion(q)[2]


def test_gear_in_phase_drops_to_the_seat(client):
    depth, yaw = _drop(client, 0.0)
    assert depth == pytest.approx(CELL.seat_depth_m, abs=5 * UM)
    assert abs(yaw) < 1e-4


def test_gear_half_a_tooth_out_rests_on_the_tooth_tops(client):
    half = CELL.moving.pitch_angle_rad / 2
    depth, yaw = _drop(client, half)
    # the tooth ends touch: bottom face at the fixed gears' top face, within the two chamfers
    assert CELL.shaft_above_gears_m - 5 * UM < depth < CELL.shaft_above_gears_m + 2 * CELL.moving.chamfer_m
    assert yaw == pytest.approx(half, abs=1e-3)


def test_mesh_yaw_places_the_fixed_gears_in_mesh():
    # moving tooth 0 on +x faces a gap of the gear at +x; rolling the moving gear by δ rolls it by −δ
    gear = CELL.fixed
    assert G.fixed_gear_yaw(gear, 20, 0.0, 0.0) % gear.pitch_angle_rad == pytest.approx(
        gear.pitch_angle_rad / 2
    )
    d = math.radians(3.0)
    assert G.fixed_gear_yaw(gear, 20, 0.0, d) - G.fixed_gear_yaw(gear, 20, 0.0, 0.0) == pytest.approx(-d)
    assert G.phase_error_rad(0.0, math.radians(17.0), 20) == pytest.approx(math.radians(-1.0))


@pytest.mark.parametrize("substeps", [1, 2, 3])
def test_physics_substeps_are_bullet_sub_steps(substeps):
    # semi-implicit Euler over n sub-steps of dt/n: a body falls g·dt²·(n + 1)/(2n) in the first step
    # (pybullet's numSubSteps is the count: 1 and 0 both mean one whole step, so substeps: 2 must pass 2)
    from stiffrl.config import PhysicsConfig

    settings = physics_settings(PhysicsConfig(substeps=substeps))
    c = world.connect(settings)
    try:
        s = settings.units.length
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=0.01 * s, physicsClientId=c)
        body = p.createMultiBody(1.0, shape, -1, [0.0, 0.0, 1.0 * s], physicsClientId=c)
        p.changeDynamics(body, -1, linearDamping=0.0, physicsClientId=c)
        p.stepSimulation(physicsClientId=c)
        drop = 1.0 - p.getBasePositionAndOrientation(body, physicsClientId=c)[0][2] / s
        dt = settings.time_step_s
        assert drop == pytest.approx(9.81 * dt * dt * (substeps + 1) / (2 * substeps), rel=1e-6)
    finally:
        world.disconnect(c)


def test_contact_wrench_reads_the_whole_force_with_sub_steps():
    # pybullet reports the last sub-step's impulse over the whole step: 1/N of the force
    from stiffrl.config import PhysicsConfig
    from stiffrl.sim.contact import contact_wrench

    settings = physics_settings(PhysicsConfig(substeps=3))
    c = world.connect(settings)
    try:
        s = settings.units.length
        floor = p.createMultiBody(
            0,
            p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.1 * s, 0.1 * s, 0.01 * s], physicsClientId=c),
            -1,
            [0, 0, -0.01 * s],
            physicsClientId=c,
        )
        box = p.createMultiBody(
            0.5,
            p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.01 * s] * 3, physicsClientId=c),
            -1,
            [0, 0, 0.01 * s],
            physicsClientId=c,
        )
        for _ in range(300):
            p.stepSimulation(physicsClientId=c)
        w, n, _ = contact_wrench(c, box, floor, (0.0, 0.0, 0.0), settings.units, settings.num_sub_steps)
        assert n > 0
        assert w[2] == pytest.approx(0.5 * 9.81, rel=1e-3)
        raw, _, _ = contact_wrench(c, box, floor, (0.0, 0.0, 0.0), settings.units)
        assert raw[2] == pytest.approx(0.5 * 9.81 / 3, rel=1e-3)
    finally:
        world.disconnect(c)
