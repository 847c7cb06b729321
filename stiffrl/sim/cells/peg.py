"""The peg cell: the xArm6 holds a cylindrical peg over a fixed block with a polygonal bore."""

from __future__ import annotations

import numpy as np

from stiffrl.config import PegInHoleGeometry, Task
from stiffrl.control.kinematics import matrix_to_quat
from stiffrl.sim import contact as contact_mod
from stiffrl.sim import scene
from stiffrl.sim._bullet import p
from stiffrl.sim.bodies import get_tip_pose
from stiffrl.sim.cells.base import AssemblyCell
from stiffrl.sim.substeps import SubstepSchedule


class PegCell(AssemblyCell):
    """The xArm6, the hole block and the grasped peg, for one peg-in-hole task.

    :attr:`fixture` is the hole block; :attr:`hole_top` is the centre of its top face, and depths
    are of the peg's tip below it.
    """

    def __init__(self, task: Task) -> None:
        self.geometry = _peg_geometry(task)
        super().__init__(task)

    def _init_part(self) -> None:
        """The part's and the fixture's sizes (the peg and the hole)."""
        geo = self.geometry
        self.peg_geometry = scene.PegGeometry(
            geo.peg_diameter_mm * 1e-3, geo.peg_length_mm * 1e-3, geo.peg_tip_chamfer_mm * 1e-3
        )
        self.part_mass = geo.peg_mass_kg
        self.part_inertia = self.peg_geometry.inertia_diagonal_kg_m2(geo.peg_mass_kg)
        self.hole_geometry = scene.HoleGeometry(
            geo.hole_diam_m,
            geo.hole_depth_mm * 1e-3,
            geo.hole_wall_mm * 1e-3,
            geo.hole_sides,
            geo.hole_edge_chamfer_mm * 1e-3,
        )
        self.nominal_hole_top = np.asarray(geo.hole_position_m, dtype=float)
        self.depth_limit_m = geo.hole_depth_mm * 1e-3
        # the part's COM in the tool frame at rest (the tip is at the TCP)
        self.com_from_tip = self.peg_geometry.com_from_tip_m  # an integral: compute once

    def surface_radius_m(self, margin_m: float) -> float:
        """Beyond this distance of the tip from the hole axis the tip face cannot reach into the bore
        (plus ``margin_m``): where the episode may use the top-face solver settings."""
        peg = self.peg_geometry
        return self.hole_geometry.radius_m - (peg.radius_m - peg.tip_chamfer_m) + margin_m

    def substep_schedule(self) -> SubstepSchedule | None:
        """The task's ``physics.substep_zones`` for this peg and bore (``None`` when unset)."""
        cfg = self.task.physics.substep_zones
        if cfg is None:
            return None
        peg = self.peg_geometry
        return SubstepSchedule.from_config(cfg, peg.radius_m, peg.tip_chamfer_m, self.hole_geometry.radius_m)

    def part_in_place(self) -> bool:
        """Besides depth and lateral position, is the part where success needs it? (The peg: always.)"""
        return True

    def reset(self, q0: np.ndarray, hole_top: np.ndarray, mesh_error_rad: float = 0.0) -> None:
        """As :meth:`AssemblyCell.reset`; the peg has no teeth, so ``mesh_error_rad`` must be 0."""
        if mesh_error_rad:
            raise ValueError("mesh_error_rad is for a gear task")
        super().reset(q0, hole_top)

    def _build_fixture(self) -> None:
        """The fixed part of the scene: the hole block at :attr:`hole_top`."""
        c, s, geo = self.client, self.settings, self.geometry
        self.fixture = scene.build_hole(
            c,
            self.units,
            hole_diameter_m=geo.hole_diam_m,
            depth_m=geo.hole_depth_mm * 1e-3,
            wall_m=geo.hole_wall_mm * 1e-3,
            n_sides=geo.hole_sides,
            position_m=self.hole_top,
            friction=geo.friction,
            edge_chamfer_m=geo.hole_edge_chamfer_mm * 1e-3,
            collision_margin_m=s.collision_margin_m,
        )
        phys = self.task.physics
        if phys.contact_stiffness_N_per_m is not None:
            assert phys.contact_damping_Ns_per_m is not None
            scene.set_contact_compliance(
                c, self.fixture, self.units, phys.contact_stiffness_N_per_m, phys.contact_damping_Ns_per_m
            )

    def _build_part(self, tip_m: np.ndarray, part_rot: np.ndarray) -> None:
        """The held part (the peg), tip at ``tip_m`` (m), part frame ``part_rot``."""
        c, s, geo = self.client, self.settings, self.geometry
        self.part = scene.build_peg(
            c,
            self.units,
            diameter_m=self.peg_geometry.diameter_m,
            length_m=self.peg_geometry.length_m,
            tip_chamfer_m=self.peg_geometry.tip_chamfer_m,
            mass_kg=self.part_mass,
            friction=geo.friction,
            position_m=tip_m,
            orientation_xyzw=matrix_to_quat(part_rot).tolist(),
            collision_margin_m=s.collision_margin_m,
            collision=geo.peg_collision,
            hull_vertices=geo.peg_hull_vertices,
            chamfer_vertices=geo.peg_chamfer_vertices,
        )
        # Bullet multiplies the two bodies' friction coefficients: the hole carries μ, the peg 1.
        p.changeDynamics(self.part, -1, lateralFriction=1.0, physicsClientId=c)

    def contact_wrench(self, about: np.ndarray) -> tuple[np.ndarray, int, float]:
        """True contact wrench of the hole block on the peg about ``about`` (N, Nm), the number of
        contact points and the deepest reported penetration (m)."""
        sub = self.stepped_substeps
        return contact_mod.contact_wrench(
            self.client, self.part, self.fixture, about, self.units, sub if sub > 1 else 0
        )

    def geometric_overlap(self, n_samples: int = 240) -> float:
        """Interpenetration of peg and hole from their poses alone (m): the ground truth for a
        reported contact depth (:func:`stiffrl.sim.contact.peg_hole_overlap_m`; ≈3.5 ms a call)."""
        tip, quat = get_tip_pose(self.client, self.part, self.com_from_tip, self.units)
        axis = np.asarray(p.getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]
        return contact_mod.peg_hole_overlap_m(
            self.peg_geometry, tip, axis, self.hole_geometry, self.hole_top, n_samples=n_samples
        )


def _peg_geometry(task: Task) -> PegInHoleGeometry:
    geo = task.geometry
    if not isinstance(geo, PegInHoleGeometry):
        raise TypeError(f"the peg cell needs a peg_in_hole geometry, got {geo.kind!r}")
    return geo
