"""The gear cell: the xArm6 holds a spur gear whose bore goes onto a fixed shaft between two fixed gears.

The same :class:`~stiffrl.sim.cells.base.AssemblyCell` interface as the peg cell, so the episode loop,
the env, the rollouts and the CLI run it unchanged. What differs:

* the *hole* is the shaft: :attr:`hole_top` is the centre of the shaft's top face, and depths are of
  the gear's bottom face (its tip) below it;
* the fixed gears are placed per episode so that the gear meshes after turning by ``mesh_error_rad``
  about its axis (drawn by the env, unknown to the agent);
* the contact wrench sums the shaft and both fixed gears;
* phases: :attr:`insert_depth_m` (the gear's bottom face at the fixed gears' top face: the bore is over
  the shaft to the tooth face) ends the insertion; the seat (:attr:`seat_depth_m`) ends the alignment.
"""

from __future__ import annotations

import math

import numpy as np

from stiffrl.config import GearGeometry, Task, TaskError
from stiffrl.control.kinematics import matrix_to_quat
from stiffrl.sim import contact as contact_mod
from stiffrl.sim import gear as gear_mod
from stiffrl.sim._bullet import p
from stiffrl.sim.cells.base import AssemblyCell

#: The gear may go this far below its seat (m) before the episode calls it "outside" (it cannot: the
#: collar holds it; a margin for the solver).
_BELOW_SEAT_M = 1e-3

#: Meshed means within this of a meshing yaw (rad): 1°, several times the ±0.14° the 0.1 mm backlash
#: allows at the 20 mm pitch radius, far below the 9° of half a tooth.
MESH_TOLERANCE_RAD = math.radians(1.0)


class GearCell(AssemblyCell):
    """The xArm6, the shaft, two fixed gears and the grasped gear, for one gear task.

    Raises:
        TaskError: a success depth the seated gear cannot reach.
    """

    def __init__(self, task: Task) -> None:
        if not isinstance(task.geometry, GearGeometry):
            raise TypeError(f"the gear cell needs a gear geometry, got {task.geometry.kind!r}")
        self.geometry: GearGeometry = task.geometry
        super().__init__(task)
        depth = task.termination.success_depth_mm * 1e-3
        if depth > self.seat_depth_m:
            raise TaskError(
                f"task {task.name!r}: termination.success_depth_mm {depth * 1e3:g} is below the gear's "
                f"seat ({self.seat_depth_m * 1e3:g} mm below the shaft top): it can never succeed"
            )
        self.fixed_bodies: list[int] = []
        self.mesh_yaw_rad = 0.0

    def _init_part(self) -> None:
        geo = self.geometry
        self.gear = gear_mod.from_task(geo)
        self.part_mass = geo.gear_mass_kg
        self.part_inertia = self.gear.moving.inertia_moving(geo.gear_mass_kg, self.gear.bore_radius_m)
        self.nominal_hole_top = np.asarray(geo.shaft_position_m, dtype=float)
        self.seat_depth_m = self.gear.seat_depth_m
        self.insert_depth_m = self.gear.shaft_above_gears_m
        self.depth_limit_m = self.seat_depth_m + _BELOW_SEAT_M
        self.com_from_tip = self.gear.moving.width_m / 2.0

    def surface_radius_m(self, margin_m: float) -> float:
        """Never on the "top face": the gear cell runs one solver setting throughout."""
        del margin_m
        return math.inf

    def reset(self, q0: np.ndarray, hole_top: np.ndarray, mesh_error_rad: float = 0.0) -> None:
        """As the peg cell's; the fixed gears mesh with the gear once it has turned by
        ``mesh_error_rad`` (rad) about its axis from its start yaw."""
        self._mesh_error = float(mesh_error_rad)
        super().reset(q0, hole_top)

    def _build_fixture(self) -> None:
        # the fixed gears depend on the part's start yaw: built with the part
        pass

    def _build_part(self, tip_m: np.ndarray, part_rot: np.ndarray) -> None:
        c, s, geo = self.client, self.settings, self.geometry
        # the gear's start yaw about the world z (its axis points up)
        yaw0 = math.atan2(part_rot[1, 0], part_rot[0, 0])
        self.mesh_yaw_rad = yaw0 + self._mesh_error
        self.fixed_bodies = gear_mod.build_fixed_parts(
            c, self.units, self.gear, self.hole_top, self.mesh_yaw_rad, geo.friction, s.collision_margin_m
        )
        self.fixture = self.fixed_bodies[0]  # the shaft
        self.part = gear_mod.build_moving_gear(
            c,
            self.units,
            self.gear.moving,
            self.gear.bore_radius_m,
            self.gear.bore_segments,
            self.part_mass,
            1.0,  # Bullet multiplies the pair's coefficients: the fixed parts carry μ
            tip_m,
            matrix_to_quat(part_rot).tolist(),
            s.collision_margin_m,
        )

    def contact_wrench(self, about: np.ndarray) -> tuple[np.ndarray, int, float]:
        """True contact wrench of the shaft and the fixed gears on the gear about ``about``."""
        total, n, pen = np.zeros(6), 0, 0.0
        for body in self.fixed_bodies:
            w, k, d = contact_mod.contact_wrench(
                self.client, self.part, body, about, self.units, self.settings.num_sub_steps
            )
            if k:
                total += w
                n += k
                pen = max(pen, d)
        return total, n, pen

    def geometric_overlap(self, n_samples: int = 240) -> float:
        """Interpenetration of the gear with the shaft and fixed gears at the current poses (m).

        There is no closed form for tooth hulls (the peg cell's :func:`peg_hole_overlap_m`), so this is
        a *fresh* narrow-phase query, ``getClosestPoints`` (GJK/EPA per pair of convex pieces at the
        bodies' present poses). It shares Bullet's geometry but not the contact manifold's persistent
        points, whose reported depth can be stale (docs/physics.md, "phantom contact point").
        """
        del n_samples
        deepest = 0.0
        for body in self.fixed_bodies:
            for cp in p.getClosestPoints(self.part, body, 0.0, physicsClientId=self.client):
                deepest = max(deepest, -cp[8] / self.units.length)
        return deepest

    def gear_yaw(self) -> float:
        """The gear's yaw about the world z (rad)."""
        _, quat = self._part_pose()
        x, y, z, w = quat
        return math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))

    def mesh_error(self) -> float:
        """Rotation (rad) the gear still needs to mesh, in (−pitch/2, pitch/2]."""
        return gear_mod.phase_error_rad(self.gear_yaw(), self.mesh_yaw_rad, self.gear.moving.teeth)

    def part_in_place(self) -> bool:
        """Meshed: the gear's yaw within :data:`MESH_TOLERANCE_RAD` of a meshing yaw (a gear at full
        depth with its teeth through the fixed gears' teeth would be a solver failure, not a success)."""
        return abs(self.mesh_error()) < MESH_TOLERANCE_RAD

    def _part_pose(self) -> tuple[np.ndarray, tuple[float, ...]]:
        pos, quat = p.getBasePositionAndOrientation(self.part, physicsClientId=self.client)
        return np.asarray(pos) / self.units.length, quat
