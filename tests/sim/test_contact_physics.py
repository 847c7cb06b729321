"""Contact physics of the 20 µm peg-in-hole world (docs/physics.md): the checks behind the defaults.

The four physics checks run the default :class:`PhysicsSettings` with an unchamfered peg
(10.05 mm) in a 16-gon bore of 10.07 mm, 20 mm deep, μ = 0.3; the rest pin down the API pieces
(friction sign, wrench sums, geometry) against closed-form answers.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from stiffrl.sim.bodies import get_tip_pose, reset_tip_pose
from stiffrl.sim.contact import (
    contact_wrench,
    contact_wrench_numpy,
    jam_depth_geometric_m,
    peg_hole_overlap_m,
)
from stiffrl.sim.scene import HoleGeometry, PegGeometry, build_hole, build_peg, hull_circumradius
from stiffrl.sim.world import PhysicsSettings, connect, disconnect
from stiffrl.testing.rigs import ForceLimitedServo, RigidHold, build_cell, drive_insert, push_insert

MM = 1e-3
UM = 1e-6
G = 9.81


@pytest.fixture
def cells():
    """Collects cells and closes them at teardown, whatever the test's outcome."""
    opened = []

    def make(settings: PhysicsSettings | None = None, **kwargs):
        cell = build_cell(settings or PhysicsSettings(), **kwargs)
        opened.append(cell)
        return cell

    yield make
    for cell in opened:
        cell.close()


@pytest.fixture
def world():
    """A default world without bodies."""
    settings = PhysicsSettings()
    client = connect(settings)
    yield client, settings
    disconnect(client)


# ----------------------------------------------------------------------------- the physics checks
def test_vertical_peg_enters_20um_clearance_to_full_depth(cells):
    cell = cells()
    result = push_insert(cell, max_force_n=10.0, speed_m_s=10e-3, geometry_every=100)
    assert result.depth_m == pytest.approx(cell.hole.depth_m, abs=2 * UM)
    assert result.max_reported_penetration_m < 1 * UM
    assert result.max_geometric_penetration_m < 1 * UM


def test_interference_peg_stays_out_and_reads_the_push(cells):
    # −5 µm interference, pressed with 20 N after a 0.5 mm/s landing (the top face creates no contact
    # point before touch, so the landing speed sets the first step's penetration).
    cell = cells(peg_diameter_m=10.075 * MM, start_gap_m=5 * UM)
    result = push_insert(cell, max_force_n=20.0, speed_m_s=0.5e-3, lateral_free=False)
    assert result.settled
    assert abs(result.depth_m) < 1 * UM
    assert result.max_reported_penetration_m < 1 * UM
    assert result.final_geometric_penetration_m < 1 * UM
    # The contact carries the push (weight included): a pressed peg reads its known force.
    assert result.final_wrench[2] == pytest.approx(20.0, rel=5e-3)


@pytest.mark.parametrize("tilt_deg", [0.5, 2.0])
def test_tilted_peg_jams_at_the_geometric_depth(cells, tilt_deg):
    # Tilt toward the +x face normal (across flats = D), x free, stopped at 5 N of contact force.
    cell = cells(tilt_deg=tilt_deg)
    result = drive_insert(cell, stop_force_n=5.0)
    expected = jam_depth_geometric_m(cell.hole.diameter_m, cell.peg.diameter_m, math.radians(tilt_deg))
    assert result.settled
    assert result.depth_m == pytest.approx(expected, rel=0.10)
    assert result.max_geometric_penetration_m < 1 * UM
    assert result.final_reported_penetration_m < 1 * UM
    assert math.degrees(result.final_tilt_rad) == pytest.approx(tilt_deg, abs=0.005)  # the hold is rigid


# ---------------------------------------------------------------------------------- force sensing
def _sliding_block(first: str, mu: float = 0.5):
    """A 1 kg box sliding at (0.3, 0.2) m/s on a plate; ``first`` names the body created first."""
    settings = PhysicsSettings()
    units = settings.units
    client = connect(settings)
    s = units.length

    def plate() -> int:
        shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[0.2 * s, 0.2 * s, 0.01 * s], physicsClientId=client
        )
        body = p.createMultiBody(0, shape, basePosition=[0, 0, -0.01 * s], physicsClientId=client)
        p.changeDynamics(body, -1, lateralFriction=mu, physicsClientId=client)
        return body

    def block() -> int:
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.02 * s] * 3, physicsClientId=client)
        body = p.createMultiBody(1.0, shape, basePosition=[0, 0, 0.02 * s], physicsClientId=client)
        # Bullet clamps each velocity coordinate to 100 sim units/s (0.1 m/s in mm), and pybullet's
        # default damping 0.04 has a quadratic term in sim units (0.04·|v|·v: 2.7 m/s² at 0.26 m/s in mm).
        p.changeDynamics(
            body,
            -1,
            lateralFriction=1.0,
            maxJointVelocity=100.0 * s,
            linearDamping=0.0,
            angularDamping=0.0,
            physicsClientId=client,
        )
        return body

    if first == "plate":
        plate_id, block_id = plate(), block()
    else:
        block_id, plate_id = block(), plate()
    for _ in range(100):
        p.stepSimulation(physicsClientId=client)
    p.resetBaseVelocity(block_id, [0.3 * s, 0.2 * s, 0], [0, 0, 0], physicsClientId=client)
    for _ in range(10):
        p.stepSimulation(physicsClientId=client)
    return client, settings, block_id, plate_id


@pytest.mark.parametrize("first", ["plate", "block"])
def test_friction_opposes_sliding_in_any_creation_and_query_order(first):
    mu = 0.5
    client, settings, block_id, plate_id = _sliding_block(first, mu)
    try:
        units = settings.units
        velocity = np.asarray(p.getBaseVelocity(block_id, physicsClientId=client)[0]) / units.length
        assert np.linalg.norm(velocity[:2]) > 0.1  # still sliding
        centre = (
            np.asarray(p.getBasePositionAndOrientation(block_id, physicsClientId=client)[0]) / units.length
        )
        on_block, n_points, _ = contact_wrench(client, block_id, plate_id, centre, units)
        on_plate, _, _ = contact_wrench(client, plate_id, block_id, centre, units)
        assert n_points >= 3
        weight = 1.0 * G
        assert on_block[2] == pytest.approx(weight, rel=2e-3)
        friction = on_block[:2]
        # Kinetic friction: against the velocity, |F| = μ N (Bullet multiplies the coefficients: 0.5 × 1).
        direction = velocity[:2] / np.linalg.norm(velocity[:2])
        assert friction @ direction == pytest.approx(-mu * on_block[2], rel=1e-2)
        assert abs(friction @ np.array([-direction[1], direction[0]])) < 1e-3 * weight
        # Newton's third law holds for the reversed query (the sign is fixed per point, not per order).
        np.testing.assert_allclose(on_plate[:3], -on_block[:3], atol=1e-9)
    finally:
        disconnect(client)


def test_friction_decelerates_the_block_at_mu_g():
    mu = 0.5
    client, settings, block_id, _ = _sliding_block("plate", mu)
    try:
        units = settings.units
        v0 = np.asarray(p.getBaseVelocity(block_id, physicsClientId=client)[0]) / units.length
        for _ in range(30):  # it stops after ≈ 50 ms
            p.stepSimulation(physicsClientId=client)
        v1 = np.asarray(p.getBaseVelocity(block_id, physicsClientId=client)[0]) / units.length
        deceleration = (np.linalg.norm(v0[:2]) - np.linalg.norm(v1[:2])) / (30 * settings.time_step_s)
        assert deceleration == pytest.approx(mu * G, rel=1e-2)
    finally:
        disconnect(client)


def test_resting_peg_reads_its_weight_about_the_tip(world):
    client, settings = world
    units = settings.units
    s = units.length
    plate_shape = p.createCollisionShape(
        p.GEOM_BOX, halfExtents=[0.05 * s, 0.05 * s, 0.01 * s], physicsClientId=client
    )
    plate = p.createMultiBody(0, plate_shape, basePosition=[0, 0, -0.01 * s], physicsClientId=client)
    geometry = PegGeometry(10.05 * MM, 40 * MM, 0.5 * MM)
    mass = 0.1
    peg = build_peg(
        client,
        units,
        geometry.diameter_m,
        geometry.length_m,
        geometry.tip_chamfer_m,
        mass,
        1.0,
        (0.0, 0.0, 0.2 * UM),
        collision_margin_m=settings.collision_margin_m,
    )
    for _ in range(300):
        p.stepSimulation(physicsClientId=client)
    tip, _ = get_tip_pose(client, peg, geometry.com_from_tip_m, units)
    wrench, n_points, penetration = contact_wrench(client, peg, plate, tip, units)
    assert n_points >= 3
    np.testing.assert_allclose(wrench[:3], [0.0, 0.0, mass * G], rtol=5e-3, atol=5e-3 * mass * G)
    assert np.linalg.norm(wrench[3:]) < 1e-5  # N·m: the support is centred under the tip
    assert penetration < 1 * UM
    # A known push at the COM adds exactly to the reading.
    for _ in range(200):
        com = p.getBasePositionAndOrientation(peg, physicsClientId=client)[0]
        p.applyExternalForce(peg, -1, [0, 0, -5.0 * units.force], com, p.WORLD_FRAME, physicsClientId=client)
        p.stepSimulation(physicsClientId=client)
    wrench, _, _ = contact_wrench(
        client, peg, plate, get_tip_pose(client, peg, geometry.com_from_tip_m, units)[0], units
    )
    assert wrench[2] == pytest.approx(5.0 + mass * G, rel=5e-3)


def test_numpy_wrench_matches_the_float_loop(cells):
    cell = cells(tilt_deg=2.0)
    drive_insert(cell, stop_force_n=5.0, hold_steps=5)
    RigidHold(cell.client, cell.peg_id, cell.peg.com_from_tip_m, cell.settings.units)
    p.stepSimulation(physicsClientId=cell.client)
    tip, _ = cell.tip()
    loop = contact_wrench(cell.client, cell.peg_id, cell.hole_id, tip, cell.settings.units)
    vectorised = contact_wrench_numpy(cell.client, cell.peg_id, cell.hole_id, tip, cell.settings.units)
    assert loop[1] == vectorised[1] >= 2
    np.testing.assert_allclose(loop[0], vectorised[0], rtol=1e-9, atol=1e-12)
    assert loop[2] == pytest.approx(vectorised[2])


# ------------------------------------------------------------------------------ world and geometry
def test_connect_applies_settings_in_simulator_units(world):
    client, settings = world
    params = p.getPhysicsEngineParameters(physicsClientId=client)
    assert params["fixedTimeStep"] == settings.time_step_s
    assert params["numSolverIterations"] == settings.num_solver_iterations
    assert params["gravityAccelerationZ"] == pytest.approx(-9.81 * settings.units.length)


def test_peg_velocity_clamp_is_raised_in_a_scaled_world(world):
    # Bullet's default clamp (100 sim units/s) would cap a 0.1 kg peg in a mm world at 0.1 m/s.
    client, settings = world
    units = settings.units
    p.setGravity(0, 0, 0, physicsClientId=client)
    peg = build_peg(client, units, 10 * MM, 40 * MM, 0.0, 0.1, 1.0, (0, 0, 0))
    com = p.getBasePositionAndOrientation(peg, physicsClientId=client)[0]
    p.applyExternalForce(peg, -1, [0, 0, -40.0 * units.force], com, p.WORLD_FRAME, physicsClientId=client)
    p.stepSimulation(physicsClientId=client)
    vz = p.getBaseVelocity(peg, physicsClientId=client)[0][2] / units.length
    assert vz == pytest.approx(-40.0 / 0.1 * settings.time_step_s, rel=1e-9)


@pytest.mark.parametrize("chamfer_m", [0.0, 0.5 * MM])
def test_peg_mass_properties(chamfer_m):
    geometry = PegGeometry(10 * MM, 40 * MM, chamfer_m)
    r, length, m = 5 * MM, 40 * MM, 0.1
    if chamfer_m == 0.0:
        assert geometry.com_from_tip_m == pytest.approx(length / 2)
        assert geometry.inertia_diagonal_kg_m2(m) == pytest.approx(
            (m * (3 * r**2 + length**2) / 12, m * (3 * r**2 + length**2) / 12, m * r**2 / 2)
        )
    else:
        # Cylinder minus the chamfer ring, by a fine numerical integration of discs.
        s = np.linspace(0.0, length, 400_001)
        rho = np.where(s < chamfer_m, r - chamfer_m + s, r)
        area = math.pi * rho**2
        volume = np.trapezoid(area, s)
        com = np.trapezoid(area * s, s) / volume
        i_zz = m / volume * np.trapezoid(0.5 * math.pi * rho**4, s)
        i_xx = m / volume * np.trapezoid(math.pi * rho**4 / 4 + area * (s - com) ** 2, s)
        assert geometry.volume_m3 == pytest.approx(volume, rel=1e-8)
        assert geometry.com_from_tip_m == pytest.approx(com, rel=1e-8)
        assert geometry.inertia_diagonal_kg_m2(m) == pytest.approx((i_xx, i_xx, i_zz), rel=1e-7)


@pytest.mark.parametrize("n", [32, 96])
def test_chamfer_vertices_set_the_tip_polygon(world, n):
    """``build_peg(chamfer_vertices=n)``: a probe beside the tip face's edge, level with it, is farther
    from the chamfer hull across a flat (angle π/n) than at a vertex (angle 0) by the polygon's
    sagitta r_tip (1 − cos(π/n)) seen along the 45° flank's normal (× cos 45°)."""
    client, settings = world
    units = settings.units
    r_tip = 5 * MM - 0.5 * MM
    peg = build_peg(client, units, 10 * MM, 40 * MM, 0.5 * MM, 0.1, 1.0, (0, 0, 0), chamfer_vertices=n)
    probe_shape = p.createCollisionShape(
        p.GEOM_SPHERE, radius=0.01 * MM * units.length, physicsClientId=client
    )
    probe = p.createMultiBody(0.0, probe_shape, physicsClientId=client)
    dist = []
    for angle in (0.0, math.pi / n):
        d = r_tip + 0.1 * MM
        pos = [d * math.cos(angle) * units.length, d * math.sin(angle) * units.length, 0.0]
        p.resetBasePositionAndOrientation(probe, pos, [0, 0, 0, 1], physicsClientId=client)
        pts = p.getClosestPoints(peg, probe, 1.0 * units.length, physicsClientId=client)
        dist.append(min(pt[8] for pt in pts) / units.length)
    sagitta = r_tip * (1 - math.cos(math.pi / n))
    assert dist[1] - dist[0] == pytest.approx(sagitta * math.cos(math.pi / 4), rel=0.1, abs=0.2 * UM)


@pytest.mark.parametrize("n_sides", [16, 32])
def test_bore_faces_sit_at_the_inscribed_radius(n_sides):
    # Default (millimetre) world. In metres with margin 0 the same query reads 21–22 µm for 15 µm:
    # GJK's tolerances are absolute, in the world's length unit.
    settings = PhysicsSettings()
    units = settings.units
    client = connect(settings)
    try:
        hole_id = build_hole(
            client,
            units,
            10.07 * MM,
            20 * MM,
            5 * MM,
            n_sides,
            (0, 0, 0),
            0.3,
            collision_margin_m=settings.collision_margin_m,
        )
        geometry = PegGeometry(10.0 * MM, 40 * MM)
        peg = build_peg(
            client,
            units,
            10.0 * MM,
            40 * MM,
            0.0,
            0.1,
            1.0,
            (0, 0, -10 * MM),
            collision_margin_m=settings.collision_margin_m,
        )
        for face in (0, 1, n_sides // 2):
            angle = 2 * math.pi * face / n_sides
            offset = 20 * UM  # toward the face: gap = 35 µm − 20 µm
            tip = (offset * math.cos(angle), offset * math.sin(angle), -10 * MM)
            reset_tip_pose(client, peg, geometry.com_from_tip_m, units, tip)
            points = p.getClosestPoints(peg, hole_id, 1 * MM * units.length, physicsClientId=client)
            gap = min(cp[8] for cp in points) / units.length
            assert gap == pytest.approx(10.07 * MM / 2 - 5 * MM - offset, abs=0.05 * UM)
    finally:
        disconnect(client)


def test_overlap_from_poses_matches_closed_form():
    hole = HoleGeometry(10.07 * MM, 20 * MM, 5 * MM, 16)
    peg = PegGeometry(10.05 * MM, 40 * MM)
    up = (0.0, 0.0, 1.0)
    # Centred: 10 µm clearance, no overlap.
    assert peg_hole_overlap_m(peg, (0, 0, -5 * MM), up, hole, (0, 0, 0)) == 0.0
    # 14 µm toward face 0: 4 µm into the wall.
    assert peg_hole_overlap_m(peg, (14 * UM, 0, -5 * MM), up, hole, (0, 0, 0)) == pytest.approx(
        4 * UM, abs=0.05 * UM
    )
    # Sitting 3 µm deep on the top face beside the bore (peg wider than the hole).
    wide = PegGeometry(10.2 * MM, 40 * MM)
    assert peg_hole_overlap_m(wide, (0, 0, -3 * UM), up, hole, (0, 0, 0)) == pytest.approx(
        3 * UM, abs=0.05 * UM
    )


def test_countersunk_hole_registers_contact_where_the_cone_is():
    # A sharp-edged peg 0.3 mm off-centre lands on a 0.5 mm × 45° countersink built of convex wedges:
    # first contact where the rim meets the cone, the cone pushes it to the centre, and it enters.
    settings = PhysicsSettings()
    units = settings.units
    client = connect(settings)
    try:
        c, offset = 0.5 * MM, 0.3 * MM
        hole = build_hole(
            client,
            units,
            10.07 * MM,
            20 * MM,
            5 * MM,
            16,
            (0, 0, 0),
            0.3,
            edge_chamfer_m=c,
            collision_margin_m=settings.collision_margin_m,
        )
        geometry = PegGeometry(10.05 * MM, 40 * MM)
        peg = build_peg(
            client,
            units,
            geometry.diameter_m,
            geometry.length_m,
            0.0,
            0.1,
            1.0,
            (-offset, 0, 20 * UM),
            collision_margin_m=settings.collision_margin_m,
        )
        RigidHold(client, peg, geometry.com_from_tip_m, units, free_axes=[[0, 0, 1], [1, 0, 0]])
        servo = ForceLimitedServo(client, peg, units, (0, 0, -1), 2e-3, 5.0, 0.11, settings.time_step_s)
        first_contact_z = None
        for _ in range(1200):
            servo.apply()
            p.stepSimulation(physicsClientId=client)
            tip, _ = get_tip_pose(client, peg, geometry.com_from_tip_m, units)
            wrench, _, penetration = contact_wrench(client, peg, hole, tip, units)
            assert penetration < 1 * UM
            if first_contact_z is None and np.linalg.norm(wrench[:3]) > 0.01:
                first_contact_z = tip[2]
                # The cone's normal is at 45° toward the axis; friction tilts the force a little further.
                assert wrench[0] > 0.0 and wrench[2] > 0.0
        expected_z = offset + geometry.radius_m - 10.07 * MM / 2 - c
        assert first_contact_z == pytest.approx(expected_z, abs=2 * UM)
        assert tip[2] < -1.5 * MM  # entered the bore
        assert abs(tip[0]) < 10 * UM
    finally:
        disconnect(client)


def _chamfer_slides_down_the_wall(settings: PhysicsSettings, step_m: float) -> tuple[float, float]:
    """Kinematic path: a 0.5 mm-chamfered peg slides over the bore edge, then 0.5 mm down the wall.

    The cone and then the cylinder stay 0.5 µm deep in the −x edge/wall; each pose is set with
    ``resetBasePositionAndOrientation`` and followed by ``performCollisionDetection``, so persistent
    contact points are refreshed exactly as in a step. Returns (max reported −contactDistance, max
    geometric overlap) in m.
    """
    units = settings.units
    client = connect(settings)
    try:
        hole = HoleGeometry(10.07 * MM, 20 * MM, 5 * MM, 16)
        hole_id = build_hole(
            client,
            units,
            hole.diameter_m,
            hole.depth_m,
            hole.wall_m,
            16,
            (0, 0, 0),
            0.3,
            collision_margin_m=settings.collision_margin_m,
        )
        peg = PegGeometry(10.05 * MM, 40 * MM, 0.5 * MM)
        peg_id = build_peg(
            client,
            units,
            peg.diameter_m,
            peg.length_m,
            peg.tip_chamfer_m,
            0.1,
            1.0,
            (0, 0, 0.01),
            collision_margin_m=settings.collision_margin_m,
        )
        r, c, radius, overlap = peg.radius_m, peg.tip_chamfer_m, hole.radius_m, 0.5 * UM
        # Cone on the −x edge: x − (r − c + s) = −R − overlap·√2 with s = −z, moving along the cone.
        k = r - c - radius - overlap * math.sqrt(2.0)
        x_wall = -(radius - r) - overlap
        path = [(x, k - x) for x in np.arange(-0.45 * MM, x_wall, step_m / math.sqrt(2.0))]
        path += [(x_wall, z) for z in np.arange(k - x_wall, -1.0 * MM, -step_m)]
        reported = geometric = 0.0
        for x, z in path:
            reset_tip_pose(client, peg_id, peg.com_from_tip_m, units, (x, 0.0, z))
            p.performCollisionDetection(physicsClientId=client)
            points = p.getContactPoints(peg_id, hole_id, physicsClientId=client)
            reported = max(reported, -min((cp[8] for cp in points), default=0.0) / units.length)
            geometric = max(
                geometric, peg_hole_overlap_m(peg, (x, 0.0, z), (0, 0, 1), hole, (0, 0, 0), n_samples=360)
            )
        return reported, geometric
    finally:
        disconnect(client)


@pytest.mark.parametrize("step_um", [5.0, 10.0])
def test_chamfer_contact_depth_is_real_in_the_default_world(step_um):
    reported, geometric = _chamfer_slides_down_the_wall(PhysicsSettings(), step_um * UM)
    assert geometric == pytest.approx(0.5 * UM, abs=0.05 * UM)
    assert reported == pytest.approx(geometric, abs=0.3 * UM)


def test_prototype_world_reports_phantom_chamfer_penetration():
    # The prototype's metre world (margin 0, contactBreakingThreshold 1e-4, no global SAT). A contact
    # point made when the frustum's rim crosses the bore edge carries the top face's normal (+z); as
    # the peg slides down the wall it moves along that normal, so the point is never dropped (Bullet
    # drops points on separation or on drift *across* the normal) and reads the descent as
    # penetration. Whether it forms depends on the poses the path passes through.
    import dataclasses

    from stiffrl.sim.units import SI

    prototype = dataclasses.replace(
        PhysicsSettings(), units=SI, collision_margin_m=0.0, contact_breaking_threshold=1e-4, enable_sat=False
    )
    results = [_chamfer_slides_down_the_wall(prototype, step) for step in (5 * UM, 10 * UM)]
    assert all(geometric < 0.6 * UM for _, geometric in results)
    assert max(reported for reported, _ in results) > 400 * UM


def test_jam_formula_reference_values():
    assert jam_depth_geometric_m(10.07 * MM, 10.05 * MM, math.radians(2.0)) == pytest.approx(
        0.7485 * MM, abs=1e-7
    )
    assert jam_depth_geometric_m(10.07 * MM, 10.05 * MM, math.radians(0.5)) == pytest.approx(
        2.3357 * MM, abs=1e-7
    )


# ----------------------------------------------------------------------------- soft contact
def _pressed_on_the_block(client, settings, body: int, push_n: float, steps: int) -> None:
    units = settings.units
    for _ in range(steps):
        com = p.getBasePositionAndOrientation(body, physicsClientId=client)[0]
        p.applyExternalForce(
            body, -1, [0, 0, -push_n * units.force], com, p.WORLD_FRAME, physicsClientId=client
        )
        p.stepSimulation(physicsClientId=client)


@pytest.mark.parametrize("length_scale", [1000.0, 1.0])
def test_soft_contact_deflects_by_force_over_stiffness(length_scale):
    """One contact point (a ball on the block's top face): static depth = (push + weight) / k."""
    from stiffrl.sim.scene import set_contact_compliance
    from stiffrl.sim.units import Units

    settings = PhysicsSettings(units=Units(length_scale))
    units, s = settings.units, settings.units.length
    client = connect(settings)
    try:
        hole = build_hole(client, units, 10.07 * MM, 20 * MM, 12 * MM, 16, (0, 0, 0), 0.3)
        k, c, mass, push, r = 1e5, 60.0, 0.1, 5.0, 3 * MM
        set_contact_compliance(client, hole, units, k, c)
        info = p.getDynamicsInfo(hole, -1, physicsClientId=client)
        assert (info[9], info[8]) == pytest.approx((k, c))  # contact stiffness, damping as set (N/m, N·s/m)
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=r * s, physicsClientId=client)
        ball = p.createMultiBody(mass, shape, basePosition=[11 * MM * s, 0, r * s], physicsClientId=client)
        _pressed_on_the_block(client, settings, ball, push, 400)
        depth = r - p.getBasePositionAndOrientation(ball, physicsClientId=client)[0][2] / s
        assert depth == pytest.approx((push + mass * G) / k, rel=0.01)  # 59.8 µm
    finally:
        disconnect(client)


def test_soft_contact_stiffness_is_per_contact_point():
    """A flat peg face on the block: every contact point carries k × its own depth, so the face (n
    points in parallel) is n times stiffer than one point and deflects by about F / (n k)."""
    from stiffrl.sim.scene import set_contact_compliance

    settings = PhysicsSettings()
    units = settings.units
    client = connect(settings)
    try:
        hole = build_hole(
            client, units, 10.07 * MM, 20 * MM, 12 * MM, 16, (0, 0, 0), 0.3,
            collision_margin_m=settings.collision_margin_m,
        )  # fmt: skip
        k, c, mass, push = 1e5, 200.0, 0.1, 5.0
        set_contact_compliance(client, hole, units, k, c)
        geometry = PegGeometry(10.05 * MM, 40 * MM, 0.0)
        peg = build_peg(
            client, units, geometry.diameter_m, geometry.length_m, 0.0, mass, 1.0, (11 * MM, 0, 0),
            collision_margin_m=settings.collision_margin_m,
        )  # fmt: skip
        _pressed_on_the_block(client, settings, peg, push, 1000)
        points = p.getContactPoints(peg, hole, physicsClientId=client)
        normal = np.array([cp[9] for cp in points]) / units.force
        depth = -np.array([cp[8] for cp in points]) / units.length
        loaded = normal > 1e-3
        assert loaded.sum() >= 8
        np.testing.assert_allclose(normal[loaded], k * depth[loaded], rtol=0.03)
        assert normal.sum() == pytest.approx(push + mass * G, rel=5e-3)
        tip, _ = get_tip_pose(client, peg, geometry.com_from_tip_m, units)
        assert -tip[2] < 0.1 * (push + mass * G) / k  # far less than one point's F/k (59.8 µm)
        assert -tip[2] == pytest.approx(depth[loaded].mean(), rel=0.3)
    finally:
        disconnect(client)


HULL_PEG = PegGeometry(10.05 * MM, 40 * MM, 0.5 * MM)
#: the hull peg's corners stand out of the circle by this much (0.45 µm); a vertex faces every
#: axis-aligned wall of the 16-gon bore
HULL_CORNER = (hull_circumradius(1.0, 192) - 1.0) * HULL_PEG.radius_m


def _deepest_hull_contact(tips: list[tuple[float, float, float]]) -> list[tuple[float, tuple[float, ...]]]:
    """(depth m, normal on the hole) of the deepest fresh-query point, the one-hull peg (chamfer
    0.5 mm) at each tip position in the 20 µm bore (16 walls, default millimetre world)."""
    settings = PhysicsSettings()
    units = settings.units
    client = connect(settings)
    try:
        hole_id = build_hole(
            client, units, 10.07 * MM, 20 * MM, 5 * MM, 16, (0, 0, 0), 0.3,
            collision_margin_m=settings.collision_margin_m,
        )  # fmt: skip
        peg = build_peg(
            client, units, HULL_PEG.diameter_m, HULL_PEG.length_m, HULL_PEG.tip_chamfer_m, 0.1, 1.0,
            (0, 0, -10 * MM), collision_margin_m=settings.collision_margin_m, collision="hull",
        )  # fmt: skip
        out = []
        for tip in tips:
            reset_tip_pose(client, peg, HULL_PEG.com_from_tip_m, units, tip)
            cp = min(p.getClosestPoints(peg, hole_id, 0.0, physicsClientId=client), key=lambda c: c[8])
            out.append((-cp[8] / units.length, cp[7]))
        return out
    finally:
        disconnect(client)


@pytest.mark.parametrize("junction_below_um", [20.0, 50.0])
@pytest.mark.parametrize("overlap_um", [20.0, 40.0])
def test_hull_peg_reports_the_rim_overlap_at_the_chamfer_end(junction_below_um, overlap_um):
    """The one-hull peg (geometry.peg_collision: hull) pressed laterally over the bore's rim just past
    its chamfer: Bullet's fresh query finds the rim edge inside the peg by the overlap (plus the
    polygon's corner excess) along the wall's normal. The compound peg (cylinder primitive + chamfer
    hull) answers the same poses with √2 × the overlap (28.3 µm for 20): README "Penetration"."""
    x = (10.07 - 10.05) / 2 * MM + overlap_um * UM  # toward face 0 (normal +x)
    ((depth, normal),) = _deepest_hull_contact([(x, 0.0, -0.5 * MM - junction_below_um * UM)])
    assert depth == pytest.approx(overlap_um * UM + HULL_CORNER, abs=0.1 * UM)
    assert normal == pytest.approx((-1.0, 0.0, 0.0), abs=1e-3)  # from the wall toward the peg


def test_hull_peg_penetration_in_the_bore_is_the_round_peg_s():
    """In the bore, pressed 5 µm into a wall, the hull peg's reported depth is the overlap plus its
    corner excess. (On the axis-aligned walls; the query reads 5.01 µm on the 22.5° walls and 4.19 µm
    on the 45° ones, for both peg shapes alike relative to their axis-wall reading. Bullet's SAT path
    reports no separation distances for hull pairs, only overlaps. The compound's cylinder primitive
    reads 7.08 µm for the same 5 µm: √2 too deep.)"""
    offset = (10.07 - 10.05) / 2 * MM + 5 * UM
    angles = [2 * math.pi * face / 16 for face in (0, 4, 8, 12)]
    tips = [(offset * math.cos(a), offset * math.sin(a), -10 * MM) for a in angles]
    for a, (depth, normal) in zip(angles, _deepest_hull_contact(tips), strict=True):
        assert depth == pytest.approx(5 * UM + HULL_CORNER, abs=0.05 * UM)
        assert normal == pytest.approx((-math.cos(a), -math.sin(a), 0.0), abs=1e-3)
