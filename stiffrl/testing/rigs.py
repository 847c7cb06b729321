"""Validation rigs: the peg and the hole of :mod:`stiffrl.sim.scene` without the robot.

Test equipment, not product: the tests and the benchmarks use these to check the simulator's
contact against closed-form answers (the geometric jam depth, the static deflection of a soft
contact, penetration under a known push); nothing in the package imports this module.

* :class:`RigidHold` holds a peg on a kinematic anchor, optionally free along one or two axes;
* :class:`ForceLimitedServo` pushes a body along an axis with a bounded force;
* :func:`build_cell` builds a world with one hole and one peg (:class:`PegInHoleCell`);
* :func:`push_insert` (force-limited) and :func:`drive_insert` (position-driven, force stop) insert
  the peg and measure it (:class:`InsertionResult`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stiffrl.sim._bullet import p
from stiffrl.sim.bodies import MAX_VELOCITY_M_S, get_tip_pose
from stiffrl.sim.contact import contact_wrench, peg_hole_overlap_m
from stiffrl.sim.scene import HoleGeometry, PegGeometry, build_hole, build_peg
from stiffrl.sim.units import Units
from stiffrl.sim.world import PhysicsSettings, connect, disconnect

#: Rotational inertia of the two-axis hold's carriage (kg·m²), 10⁶ times the peg's.
CARRIAGE_INERTIA_KG_M2 = 10.0


class RigidHold:
    """Hold a peg rigidly on a kinematic anchor, optionally free along one or two world directions.

    Pybullet user constraints with a large ``maxForce`` between the peg's base and the world:

    * no free axis: one ``JOINT_FIXED`` (all six DOF held);
    * one free axis: one ``JOINT_PRISMATIC``;
    * two free axes: a massive, collision-free *carriage* body on a world prismatic along the first
      axis, and the peg on a prismatic along the second axis on the carriage. The peg then keeps its
      orientation and one lateral coordinate exactly, slides freely in the other (a tilted peg can
      cross the bore until it touches both walls, as the geometric jam assumes), and can be pushed along
      the first axis by a known force instead of a stiff position drive.

    Moving the anchor drives the held coordinates. This is a measuring rig, not a robot: a hard
    constraint's force is whatever the solver needs, so read forces from
    :func:`stiffrl.sim.contact.contact_wrench`.

    Args:
        client: pybullet client id.
        peg: peg body id.
        com_from_tip_m: ``PegGeometry.com_from_tip_m`` of that peg (m).
        units: the world's units.
        free_axes: zero, one or two orthogonal world unit vectors left free.
        max_force_n: force limit of the constraints (N). pybullet applies the same number to the
            angular rows in simulator torque units, so it is multiplied by ``units.torque`` (≥ the
            force factor): the hold stays rigid in rotation in a millimetre world too.
        carriage_mass_kg: carriage mass (kg) for two free axes; it adds to the peg's inertia along the
            first free axis.
    """

    def __init__(
        self,
        client: int,
        peg: int,
        com_from_tip_m: float,
        units: Units,
        free_axes: Sequence[Sequence[float]] = (),
        max_force_n: float = 1e4,
        carriage_mass_kg: float = 0.01,
    ) -> None:
        if len(free_axes) > 2:
            raise ValueError(f"at most two free axes, got {len(free_axes)}")
        self.client = client
        self.peg = peg
        self.units = units
        self.com_from_tip_m = com_from_tip_m
        tip, orientation = get_tip_pose(client, peg, com_from_tip_m, units)
        self._orientation = orientation
        rotation = np.asarray(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        self._axis = rotation[:, 2]
        self._max_force = max_force_n * units.torque
        com_sim = np.asarray(p.getBasePositionAndOrientation(peg, physicsClientId=client)[0])
        axes_body = [(rotation.T @ np.asarray(a, dtype=float)).tolist() for a in free_axes]  # peg frame
        self.carriage: int | None = None
        self._constraints: list[int] = []
        if len(free_axes) == 2:
            self.carriage = p.createMultiBody(
                baseMass=carriage_mass_kg,
                baseCollisionShapeIndex=-1,
                basePosition=com_sim.tolist(),
                baseOrientation=orientation,
                physicsClientId=client,
            )
            # A huge rotational inertia: the carriage then resists the contact torques by itself instead
            # of through two constraints in series, which the iterative solver resolves slowly.
            inertia = CARRIAGE_INERTIA_KG_M2 * units.inertia
            p.changeDynamics(
                self.carriage,
                -1,
                localInertiaDiagonal=[inertia] * 3,
                linearDamping=0.0,
                angularDamping=0.0,
                maxJointVelocity=MAX_VELOCITY_M_S * units.length,
                activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=client,
            )
            # The carriage carries the anchor (world side); the peg slides on the carriage.
            self._anchored = self.carriage
            inner = p.createConstraint(
                peg,
                -1,
                self.carriage,
                -1,
                p.JOINT_PRISMATIC,
                axes_body[1],
                [0, 0, 0],
                [0, 0, 0],
                physicsClientId=client,
            )
            p.changeConstraint(inner, maxForce=self._max_force, physicsClientId=client)
            self._constraints.append(inner)
            world_joint, world_axis = p.JOINT_PRISMATIC, axes_body[0]
        elif len(free_axes) == 1:
            self._anchored = peg
            world_joint, world_axis = p.JOINT_PRISMATIC, axes_body[0]
        else:
            self._anchored = peg
            world_joint, world_axis = p.JOINT_FIXED, [0.0, 0.0, 0.0]
        # Pivot at the COM (the base frame), child = world: the anchor is the COM pose in the world.
        self.constraint = p.createConstraint(
            self._anchored,
            -1,
            -1,
            -1,
            world_joint,
            world_axis,
            [0.0, 0.0, 0.0],
            com_sim.tolist(),
            childFrameOrientation=orientation,
            physicsClientId=client,
        )
        self._constraints.append(self.constraint)
        self.anchor_tip_m = tip.copy()
        self.move_to(tip)

    def move_to(self, tip_position_m: Sequence[float]) -> None:
        """Move the anchor so that the peg's tip centre goes to ``tip_position_m`` (m) in the held DOF."""
        self.anchor_tip_m = np.asarray(tip_position_m, dtype=float)
        com = (self.anchor_tip_m + self.com_from_tip_m * self._axis) * self.units.length
        p.changeConstraint(
            self.constraint,
            jointChildPivot=com.tolist(),
            jointChildFrameOrientation=self._orientation,
            maxForce=self._max_force,
            physicsClientId=self.client,
        )

    def remove(self) -> None:
        """Remove the constraints and the carriage; the peg becomes free."""
        for constraint in self._constraints:
            p.removeConstraint(constraint, physicsClientId=self.client)
        self._constraints.clear()
        if self.carriage is not None:
            p.removeBody(self.carriage, physicsClientId=self.client)
            self.carriage = None


class ForceLimitedServo:
    """Drive a body along a world axis at constant speed with a bounded push, applied at its COM.

    The net push along the axis (applied force plus the body's weight component) is a PD on the
    distance travelled, with the reference advancing at ``speed_m_s``, clipped to ``max_force_n``;
    the reference is held within ``max_force_n / k`` of the body so that the spring never stores more
    than the limit (anti-windup). In free motion the body follows the reference; against an obstacle
    the push saturates at exactly ``max_force_n``, weight included, so a contact is probed with a
    known force rather than with a stiff position drive that a rigid contact cannot resist.

    Args:
        client: pybullet client id.
        body: driven body id (its base).
        units: the world's units.
        axis: world unit vector of the drive direction (e.g. (0, 0, −1): down).
        speed_m_s: reference speed along ``axis`` (m/s).
        max_force_n: limit of the net push along ``axis`` (N).
        moving_mass_kg: mass that moves with the body (body plus a carriage, kg); its weight is part of
            the push.
        time_step_s: physics step (s).
        gravity_m_s2: world gravity (m/s²).
        time_constant_s: closed-loop time constant of the PD (s); ω·dt = 0.5 at 2 ms and 1 kHz.
    """

    def __init__(
        self,
        client: int,
        body: int,
        units: Units,
        axis: Sequence[float],
        speed_m_s: float,
        max_force_n: float,
        moving_mass_kg: float,
        time_step_s: float,
        gravity_m_s2: Sequence[float] = (0.0, 0.0, -9.81),
        time_constant_s: float = 0.002,
    ) -> None:
        self.client = client
        self.body = body
        self.units = units
        self.axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        self.speed_m_s = speed_m_s
        self.max_force_n = max_force_n
        self.time_step_s = time_step_s
        omega = 1.0 / time_constant_s  # critically damped
        self.k_n_m = moving_mass_kg * omega**2
        self.d_n_s_m = 2.0 * moving_mass_kg * omega
        self._weight_along_n = moving_mass_kg * float(np.dot(gravity_m_s2, self.axis))
        self.travel_ref_m = self._travel_m()
        self.saturated = False

    def _travel_m(self) -> float:
        com_sim = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0]
        return float(np.dot(com_sim, self.axis)) / self.units.length

    def apply(self) -> float:
        """Apply this step's force (call once before each ``stepSimulation``).

        Returns:
            The net push along ``axis`` (N), weight included.
        """
        travel = self._travel_m()
        velocity_sim = p.getBaseVelocity(self.body, physicsClientId=self.client)[0]
        speed = float(np.dot(velocity_sim, self.axis)) / self.units.length
        self.travel_ref_m = min(
            self.travel_ref_m + self.speed_m_s * self.time_step_s, travel + self.max_force_n / self.k_n_m
        )
        push = self.k_n_m * (self.travel_ref_m - travel) + self.d_n_s_m * (self.speed_m_s - speed)
        self.saturated = push >= self.max_force_n
        push = float(np.clip(push, -self.max_force_n, self.max_force_n))
        applied = push - self._weight_along_n
        com_sim = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0]
        p.applyExternalForce(
            self.body,
            -1,
            (self.axis * applied * self.units.force).tolist(),
            com_sim,
            p.WORLD_FRAME,  # LINK_FRAME would turn the force with the body (a tilted peg drifts sideways)
            physicsClientId=self.client,
        )
        return push


# ----------------------------------------------------------------------- the validation cell and rig
@dataclass
class PegInHoleCell:
    """A world with one hole (top-surface centre at the world origin) and one peg above it.

    Built by :func:`build_cell`; it owns its client (call :meth:`close`).

    Attributes:
        client: pybullet client id.
        settings: the world's physics settings.
        hole_id: hole body id.
        hole: hole geometry.
        peg_id: peg body id.
        peg: peg geometry.
        peg_mass_kg: peg mass (kg).
    """

    client: int
    settings: PhysicsSettings
    hole_id: int
    hole: HoleGeometry
    peg_id: int
    peg: PegGeometry
    peg_mass_kg: float

    def tip(self) -> tuple[np.ndarray, np.ndarray]:
        """Tip centre (m) and peg axis (world unit vector, tip → grasp)."""
        tip, orientation = get_tip_pose(
            self.client, self.peg_id, self.peg.com_from_tip_m, self.settings.units
        )
        return tip, np.asarray(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)[:, 2]

    def leading_depth_m(self) -> float:
        """Insertion length of the peg's lowest tip point below the hole's top surface, along the axis (m).

        This is the length the jam formula (D − d·cosθ)/sinθ predicts; negative above the surface.
        """
        tip, axis = self.tip()
        sin_tilt = math.sqrt(max(0.0, 1.0 - axis[2] ** 2))
        lowest_z = tip[2] - self.peg.radius_m * sin_tilt
        return -lowest_z / axis[2]

    def close(self) -> None:
        """Disconnect the cell's client."""
        disconnect(self.client)


def build_cell(
    settings: PhysicsSettings,
    *,
    peg_diameter_m: float = 10.05e-3,
    hole_diameter_m: float = 10.07e-3,
    hole_depth_m: float = 20e-3,
    wall_m: float = 5e-3,
    n_sides: int = 16,
    peg_length_m: float = 40e-3,
    tip_chamfer_m: float = 0.0,
    peg_mass_kg: float = 0.1,
    friction: float = 0.3,
    tilt_deg: float = 0.0,
    tip_xy_m: Sequence[float] = (0.0, 0.0),
    start_gap_m: float = 20e-6,
) -> PegInHoleCell:
    """Connect a world and build the validation cell: a hole at the origin and a peg above it.

    The peg is tilted by ``tilt_deg`` about world y, i.e. toward the +x face normal of the bore (its
    top leans to +x, its lowest tip point is on the +x side); its lowest tip point starts
    ``start_gap_m`` above the hole's top surface. Bullet multiplies the two bodies' friction
    coefficients, so the hole carries ``friction`` and the peg 1.

    Args:
        settings: physics settings.
        peg_diameter_m: peg diameter (m).
        hole_diameter_m: across-flats bore diameter (m).
        hole_depth_m: bore depth (m).
        wall_m: wall thickness (m).
        n_sides: bore polygon sides.
        peg_length_m: peg length (m).
        tip_chamfer_m: 45° tip chamfer (m).
        peg_mass_kg: peg mass (kg).
        friction: pair friction coefficient μ.
        tilt_deg: tilt about world y (degrees).
        tip_xy_m: horizontal position of the tip centre (m).
        start_gap_m: height of the lowest tip point above the hole's top surface (m).

    Returns:
        The cell.
    """
    client = connect(settings)
    units = settings.units
    margin = settings.collision_margin_m
    hole = HoleGeometry(hole_diameter_m, hole_depth_m, wall_m, n_sides)
    hole_id = build_hole(
        client,
        units,
        hole_diameter_m,
        hole_depth_m,
        wall_m,
        n_sides,
        (0.0, 0.0, 0.0),
        friction,
        collision_margin_m=margin,
    )
    tilt = math.radians(tilt_deg)
    orientation = p.getQuaternionFromEuler([0.0, tilt, 0.0])
    peg = PegGeometry(peg_diameter_m, peg_length_m, tip_chamfer_m)
    tip = (tip_xy_m[0], tip_xy_m[1], peg.radius_m * math.sin(tilt) + start_gap_m)
    peg_id = build_peg(
        client,
        units,
        peg_diameter_m,
        peg_length_m,
        tip_chamfer_m,
        peg_mass_kg,
        1.0,
        tip,
        orientation,
        collision_margin_m=margin,
    )
    return PegInHoleCell(client, settings, hole_id, hole, peg_id, peg, peg_mass_kg)


@dataclass(frozen=True)
class InsertionResult:
    """Outcome of :func:`push_insert`; lengths in m, forces in N, wrench on the peg about its tip.

    Attributes:
        depth_m: final :meth:`PegInHoleCell.leading_depth_m`.
        max_reported_penetration_m: deepest ``−contactDistance`` seen while in contact.
        max_geometric_penetration_m: deepest overlap computed from the poses (sampled).
        final_reported_penetration_m: ``−contactDistance`` at the end.
        final_geometric_penetration_m: overlap from the poses at the end.
        final_wrench: contact wrench on the peg at the end (N, N·m).
        steps: physics steps taken.
        contact_steps: steps with at least one contact point.
        us_per_contact_step: mean wall time of ``stepSimulation`` over the contact steps (µs).
        final_tilt_rad: peg tilt at the end (rad).
        settled: whether the peg came to rest against the full push (not a step-limit stop).
    """

    depth_m: float
    max_reported_penetration_m: float
    max_geometric_penetration_m: float
    final_reported_penetration_m: float
    final_geometric_penetration_m: float
    final_wrench: np.ndarray
    steps: int
    contact_steps: int
    us_per_contact_step: float
    final_tilt_rad: float
    settled: bool


def push_insert(
    cell: PegInHoleCell,
    *,
    max_force_n: float = 10.0,
    speed_m_s: float = 2e-3,
    lateral_free: bool = True,
    max_depth_m: float | None = None,
    max_steps: int = 20000,
    settle_steps: int = 50,
    geometry_every: int = 25,
) -> InsertionResult:
    """Push the peg down into the hole with a bounded force, tilt and y held rigidly: the jam rig.

    :class:`RigidHold` leaves world z free and, with ``lateral_free``, world x (so a tilted peg can
    slide across the bore to touch both walls, as the jam formula assumes); a
    :class:`ForceLimitedServo` drives it down at ``speed_m_s`` with at most ``max_force_n`` (the peg's
    weight acts on top). It stops when the peg is at ``max_depth_m`` (default: the bore depth, where the
    floor would stop it), or when the push has saturated and the peg has not moved for
    ``settle_steps`` steps.

    Args:
        cell: the cell; its peg is held and released again.
        max_force_n: push limit (N).
        speed_m_s: descent speed (m/s). The bore's top face creates no contact point before the
            peg touches it (``docs/physics.md``), so a landing penetrates by up to one step's travel.
        lateral_free: leave world x free.
        max_depth_m: depth that ends the run (m).
        max_steps: step limit.
        settle_steps: steps at rest, push saturated, that end the run.
        geometry_every: compute the pose-based overlap every this many contact steps (it costs ms).

    Returns:
        The measured outcome.
    """
    carriage_mass_kg = 0.01
    units = cell.settings.units
    max_depth_m = cell.hole.depth_m if max_depth_m is None else max_depth_m
    free = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]] if lateral_free else [[0.0, 0.0, 1.0]]
    hold = RigidHold(
        cell.client,
        cell.peg_id,
        cell.peg.com_from_tip_m,
        units,
        free_axes=free,
        carriage_mass_kg=carriage_mass_kg,
    )
    servo = ForceLimitedServo(
        cell.client,
        cell.peg_id,
        units,
        (0.0, 0.0, -1.0),
        speed_m_s,
        max_force_n,
        cell.peg_mass_kg + (carriage_mass_kg if lateral_free else 0.0),
        cell.settings.time_step_s,
        cell.settings.gravity_m_s2,
    )
    run = _RigRun(cell, geometry_every)
    still = 0
    last_depth = cell.leading_depth_m()
    settled = False
    while run.steps < max_steps:
        servo.apply()
        n_points = run.step()
        depth = cell.leading_depth_m()
        still = still + 1 if (n_points and servo.saturated and abs(depth - last_depth) < 1e-8) else 0
        last_depth = depth
        if depth >= max_depth_m - 1e-6:
            break
        if still >= settle_steps:
            settled = True
            break
    return run.finish(hold, settled)


def drive_insert(
    cell: PegInHoleCell,
    *,
    stop_force_n: float = 5.0,
    speed_m_s: float = 2e-3,
    hold_steps: int = 100,
    max_depth_m: float | None = None,
    geometry_every: int = 25,
) -> InsertionResult:
    """Drive the rigidly held peg down at constant speed until the contact force exceeds a limit.

    The kinematic jam rig: :class:`RigidHold` with world x free (a tilted peg slides across the bore
    until it touches both walls), all else held by the constraint, whose anchor moves down at
    ``speed_m_s``. At the first step where the contact force exceeds ``stop_force_n`` the anchor stops
    (a robot's force stop) and is held for ``hold_steps`` steps. A position drive cannot be resisted by
    a rigid contact, so continuing into a jam only measures how the solver splits an impossible demand;
    the force stop keeps the measurement to the contact itself.

    Args:
        cell: the cell; its peg is held and released again.
        stop_force_n: contact-force magnitude that stops the descent (N).
        speed_m_s: descent speed (m/s).
        hold_steps: steps held after the stop.
        max_depth_m: depth that ends the run (m); default: the bore depth.
        geometry_every: compute the pose-based overlap every this many contact steps.

    Returns:
        The measured outcome (``settled``: the force stop was reached).
    """
    units = cell.settings.units
    max_depth_m = cell.hole.depth_m if max_depth_m is None else max_depth_m
    hold = RigidHold(cell.client, cell.peg_id, cell.peg.com_from_tip_m, units, free_axes=[[1.0, 0.0, 0.0]])
    anchor = hold.anchor_tip_m.copy()
    run = _RigRun(cell, geometry_every)
    stopped_at: int | None = None
    max_steps = int((max_depth_m + anchor[2]) / (speed_m_s * cell.settings.time_step_s)) + hold_steps + 10
    while run.steps < max_steps:
        if stopped_at is None:
            anchor[2] -= speed_m_s * cell.settings.time_step_s
            hold.move_to(anchor)
        run.step()
        if stopped_at is None and float(np.linalg.norm(run.wrench[:3])) > stop_force_n:
            stopped_at = run.steps
        if stopped_at is not None and run.steps - stopped_at >= hold_steps:
            break
        if cell.leading_depth_m() >= max_depth_m - 1e-6:
            break
    return run.finish(hold, stopped_at is not None)


class _RigRun:
    """The measurement both rigs make at every physics step: the contact wrench on the peg about
    its tip, the deepest reported and (every ``geometry_every`` contact steps) geometric
    penetration, and the wall time of the contact steps."""

    def __init__(self, cell: PegInHoleCell, geometry_every: int) -> None:
        self.cell = cell
        self.geometry_every = geometry_every
        self.steps = self.contact_steps = 0
        self.contact_time_s = 0.0
        self.max_reported = self.max_geometric = 0.0
        self.wrench, self.penetration = np.zeros(6), 0.0

    def step(self) -> int:
        """One ``stepSimulation`` and its measurement; returns the number of contact points."""
        cell = self.cell
        self.steps += 1
        t0 = time.perf_counter()
        p.stepSimulation(physicsClientId=cell.client)
        elapsed = time.perf_counter() - t0
        tip, axis = cell.tip()
        self.wrench, n_points, self.penetration = contact_wrench(
            cell.client, cell.peg_id, cell.hole_id, tip, cell.settings.units
        )
        if n_points:
            self.contact_steps += 1
            self.contact_time_s += elapsed
            self.max_reported = max(self.max_reported, self.penetration)
            if self.contact_steps % self.geometry_every == 0:
                overlap = peg_hole_overlap_m(cell.peg, tip, axis, cell.hole, (0.0, 0.0, 0.0), n_samples=360)
                self.max_geometric = max(self.max_geometric, overlap)
        return n_points

    def finish(self, hold: RigidHold, settled: bool) -> InsertionResult:
        """Release the rig and package the run of :func:`push_insert` or :func:`drive_insert`."""
        cell = self.cell
        tip, axis = cell.tip()
        final_geometric = peg_hole_overlap_m(cell.peg, tip, axis, cell.hole, (0.0, 0.0, 0.0))
        hold.remove()
        return InsertionResult(
            depth_m=cell.leading_depth_m(),
            max_reported_penetration_m=self.max_reported,
            max_geometric_penetration_m=max(self.max_geometric, final_geometric),
            final_reported_penetration_m=self.penetration,
            final_geometric_penetration_m=final_geometric,
            final_wrench=self.wrench,
            steps=self.steps,
            contact_steps=self.contact_steps,
            us_per_contact_step=1e6 * self.contact_time_s / max(1, self.contact_steps),
            final_tilt_rad=math.acos(min(1.0, float(axis[2]))),
            settled=settled,
        )
