"""Pose-scheduled sub-steps: how many Bullet sub-steps the next 1 ms step takes, from the part's pose.

At the default 1 ms step the part overlaps the hole by tens of µm in one-step events at the bore's
mouth (docs/physics.md, "Sub-steps where the step matters"): the tip face's edge passing the rim, the
chamfer hopping on the rim (each step ends up to ≈0.1 mm inside the edge, where Bullet had no contact
point at the step's start), the chamfer's end crossing the top face (the part, released from its
preload, swings into the wall), and by a few µm at the landing on the top face. :class:`SubstepSchedule` names
those zones in terms of the part's true pose relative to the true hole; the episode asks it every
tick and the cell switches Bullet's ``numSubSteps`` when the answer changes. Plain arithmetic on
floats, no simulator: the schedule is tested on poses alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stiffrl.config import MouthZone, SubstepZonesConfig


@dataclass(frozen=True)
class SubstepSchedule:
    """The zones of one peg-in-hole geometry and their sub-step counts (lengths in m).

    Attributes:
        peg_radius_m: the peg's radius r.
        tip_chamfer_m: the axial length c of its tip chamfer (45°: also its radial size).
        rim_radius_m: the tip centre's distance from the hole axis at which the tip face's edge meets
            the bore's rim: bore radius (across flats / 2) − (r − c).
        mouth: ``(substeps, band_m, above_m, below_m)`` or ``None`` (:class:`~stiffrl.config.MouthZone`).
        chamfer_end: ``(substeps, above_m, below_m)`` or ``None`` (:class:`~stiffrl.config.ChamferEndZone`).
        touchdown: ``(substeps, height_m)`` or ``None`` (:class:`~stiffrl.config.TouchdownZone`).
        approach: a second mouth zone, like ``mouth`` (``SubstepZonesConfig.approach``).
        bore: ``(substeps, depth_m, min_axis_z)`` or ``None`` (:class:`~stiffrl.config.BoreZone`;
            ``min_axis_z`` is cos of its minimum tilt: the zone holds while axis_z ≤ it).
    """

    peg_radius_m: float
    tip_chamfer_m: float
    rim_radius_m: float
    mouth: tuple[int, float, float, float] | None
    chamfer_end: tuple[int, float, float] | None
    touchdown: tuple[int, float] | None = None
    approach: tuple[int, float, float, float] | None = None
    bore: tuple[int, float, float] | None = None

    @classmethod
    def from_config(
        cls, cfg: SubstepZonesConfig, peg_radius_m: float, tip_chamfer_m: float, hole_radius_m: float
    ) -> SubstepSchedule:
        """The schedule of a task's ``physics.substep_zones`` for a peg (radius, chamfer) and a bore
        (inscribed radius), all in m."""
        ce, m, td, ap, bz = cfg.chamfer_end, cfg.mouth, cfg.touchdown, cfg.approach, cfg.bore

        def mouth(z: MouthZone | None) -> tuple[int, float, float, float] | None:
            return None if z is None else (z.substeps, z.band_mm * 1e-3, z.above_mm * 1e-3, z.below_mm * 1e-3)

        return cls(
            peg_radius_m=peg_radius_m,
            tip_chamfer_m=tip_chamfer_m,
            rim_radius_m=hole_radius_m - (peg_radius_m - tip_chamfer_m),
            mouth=mouth(m),
            chamfer_end=None if ce is None else (ce.substeps, ce.above_mm * 1e-3, ce.below_mm * 1e-3),
            touchdown=None if td is None else (td.substeps, td.height_mm * 1e-3),
            approach=mouth(ap),
            bore=None
            if bz is None
            else (bz.substeps, bz.depth_mm * 1e-3, math.cos(math.radians(bz.min_tilt_deg))),
        )

    def substeps(self, rx: float, ry: float, rz: float, axis_z: float) -> int:
        """Sub-steps for the next step (1: the plain step) with the part's tip centre at (rx, ry, rz)
        (m, from the centre of the hole's top face, z up) and its axis' world z component ``axis_z``
        (cos of the tilt)."""
        n = 1
        # the circle where the chamfer ends: centre c along the axis, radius r, tilted by the axis;
        # its highest and lowest points relative to the top face
        end_z = rz + self.tip_chamfer_m * axis_z
        half = self.peg_radius_m * math.sqrt(max(0.0, 1.0 - axis_z * axis_z))
        # the tip face's lowest point: its edge, r − c from the centre, lowered by the tilt
        lowest = rz - (self.peg_radius_m - self.tip_chamfer_m) * (half / self.peg_radius_m)
        lateral = math.hypot(rx, ry)
        for m in (self.mouth, self.approach):
            if (
                m is not None
                and lowest < m[2]
                and end_z + half > -m[3]
                and lateral <= self.rim_radius_m + m[1]
            ):
                n = max(n, m[0])
        ce = self.chamfer_end
        if ce is not None and end_z + half > -ce[2] and end_z - half < ce[1]:
            n = max(n, ce[0])
        td = self.touchdown
        if td is not None and 0.0 < lowest < td[1]:
            n = max(n, td[0])
        bz = self.bore
        if bz is not None and -bz[1] <= rz < 0.0 and lateral < self.rim_radius_m and axis_z <= bz[2]:
            n = max(n, bz[0])
        return n
