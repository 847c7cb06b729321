"""Scene builders for the gear cell: a grasped spur gear with a bore, a fixed shaft, two fixed gears.

The paper's second task (Oikawa et al. 2020, Sec. IV): a fixed peg (the shaft) goes into a hole on
the grasped part (the gear's bore), and the gear's teeth must mesh with two pre-fixed gears whose
angles the agent does not know.

Geometry (DESIGN §3, seventh round — what worked in the prototype):

* **Teeth** are one convex hull each, of the involute profile sampled from just inside the root
  circle to the tip circle; a gear is one compound body of all tooth hulls plus (moving gear) flat
  bore segments or (fixed gear) a root disk. All pieces are ``o`` groups of one OBJ, which pybullet
  loads as a compound of convex hulls — never one concave mesh.
* **Backlash**: every tooth is thinned by ``backlash/2`` of arc at the pitch circle, so a pair of
  equal gears has ``backlash`` of circumferential play at the pitch circle.
* **Chamfer**: the tooth ends that meet first (the moving gear's bottom, the fixed gears' top) are
  chamfered: the outline shrinks by ``c`` radially at the tip and by ``c`` of arc on each flank over
  the last ``c`` of the face width.
* **Bore**: ``bore_segments`` flat prisms whose inner faces form a regular polygon with *inscribed*
  radius = bore radius (as the peg cell's hole).
* **Shaft**: a cylinder (exact round section) with a 45° convex-hull frustum tip, standing on a collar
  whose top is the seat: the gear's bottom face rests on it when the gear is at full depth, level with
  the fixed gears' bottom faces.

Frames: the moving gear's *part frame* has its origin at the centre of the bottom face (the tip, where
forces are expressed), z up along the gear axis toward the grasp; its pybullet frame is its centre of
mass, half the face width above. Angles about z: tooth k of a gear at yaw ψ is centred on ψ + 2πk/Z.
Every argument is SI; the builders convert with the world's :class:`~stiffrl.sim.units.Units`.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stiffrl.config import GearGeometry
from stiffrl.sim._bullet import p
from stiffrl.sim.bodies import build_free_part, frustum_obj, set_margin, write_unique
from stiffrl.sim.units import Units

#: Pressure angle of the involute (rad): the standard 20°.
PRESSURE_ANGLE_RAD = math.radians(20.0)

#: Points along each involute flank (base or root circle to tip).
FLANK_POINTS = 6

#: The tooth hulls reach this far inside the root circle (m), so they overlap the root disk / bore
#: segments and leave no crack at the tooth root.
ROOT_OVERLAP_M = 0.5e-3

#: The bore segments and the fixed gears' root disk reach this far beyond the root circle (m).
ROOT_DISK_EXTRA_M = 0.2e-3

#: Facets of the fixed gears' root disk hull.
ROOT_DISK_SIDES = 48

#: Vertices per ring of the shaft's tip frustum.
SHAFT_FRUSTUM_VERTICES = 96


@dataclass(frozen=True)
class SpurGear:
    """A standard involute spur gear, lengths in metres.

    Attributes:
        module_m: module (m): pitch diameter / teeth.
        teeth: number of teeth Z.
        width_m: face width (m).
        backlash_m: circumferential play per mesh at the pitch circle (m); each tooth is thinned by half.
        chamfer_m: tooth-end chamfer (m).
    """

    module_m: float
    teeth: int
    width_m: float
    backlash_m: float = 0.0
    chamfer_m: float = 0.0

    @property
    def pitch_radius_m(self) -> float:
        """r = m·Z/2 (m)."""
        return self.module_m * self.teeth / 2.0

    @property
    def base_radius_m(self) -> float:
        """r_b = r·cos α (m)."""
        return self.pitch_radius_m * math.cos(PRESSURE_ANGLE_RAD)

    @property
    def tip_radius_m(self) -> float:
        """Addendum circle r + m (m)."""
        return self.pitch_radius_m + self.module_m

    @property
    def root_radius_m(self) -> float:
        """Dedendum circle r − 1.25 m (m)."""
        return self.pitch_radius_m - 1.25 * self.module_m

    @property
    def pitch_angle_rad(self) -> float:
        """Angle between neighbouring teeth, 2π/Z."""
        return 2.0 * math.pi / self.teeth

    def half_thickness_rad(self, radius_m: float) -> float:
        """Half the tooth's angular thickness at ``radius_m`` (rad): the involute law, thinned by the
        backlash; below the base circle the flank is radial (the base circle's value)."""
        r = self.pitch_radius_m

        def inv(a: float) -> float:
            return math.tan(a) - a

        psi_pitch = math.pi / (2 * self.teeth) - self.backlash_m / (4.0 * r)
        a_r = math.acos(self.base_radius_m / max(radius_m, self.base_radius_m))
        return psi_pitch + inv(PRESSURE_ANGLE_RAD) - inv(a_r)

    def tooth_outline(self, centre_rad: float, shrink_m: float = 0.0) -> list[tuple[float, float]]:
        """Closed counter-clockwise outline (x, y) of the tooth centred at ``centre_rad`` (m), shrunk
        by ``shrink_m`` at the tip and on both flanks (the chamfered end)."""
        rb, ra, rf = self.base_radius_m, self.tip_radius_m, self.root_radius_m
        radii = [rf - ROOT_OVERLAP_M, *np.linspace(max(rb, rf), ra, FLANK_POINTS)]
        floor = 0.02 * self.half_thickness_rad(self.pitch_radius_m)
        right, left = [], []
        for rr in radii:
            rr_c = min(rr, ra - shrink_m)
            s = max(self.half_thickness_rad(rr) - shrink_m / rr, floor)
            right.append((rr_c * math.cos(centre_rad - s), rr_c * math.sin(centre_rad - s)))
            left.append((rr_c * math.cos(centre_rad + s), rr_c * math.sin(centre_rad + s)))
        return right + left[::-1]

    def inertia_moving(self, mass_kg: float, bore_radius_m: float) -> tuple[float, float, float]:
        """Principal inertia about the COM (kg·m²) of the gear as a uniform annulus from the bore to the
        pitch circle (the teeth's mass sits about the pitch circle)."""
        r, a, w = self.pitch_radius_m, bore_radius_m, self.width_m
        i_axial = mass_kg * (r * r + a * a) / 2.0
        i_trans = mass_kg * (3.0 * (r * r + a * a) + w * w) / 12.0
        return i_trans, i_trans, i_axial


class _Obj:
    """OBJ text of convex prisms, one ``o`` group each (pybullet: a compound of hulls)."""

    def __init__(self, scale: float) -> None:
        self.lines: list[str] = []
        self.next_vertex = 1
        self.scale = scale

    def prism(self, name: str, layers: Sequence[tuple[float, Sequence[tuple[float, float]]]]) -> None:
        s = self.scale
        self.lines.append(f"o {name}")
        for z, poly in layers:
            self.lines += [f"v {x * s:.10g} {y * s:.10g} {z * s:.10g}" for x, y in poly]
        n, v0 = len(layers[0][1]), self.next_vertex
        top = v0 + n * (len(layers) - 1)
        for i in range(1, n - 1):
            self.lines.append(f"f {v0} {v0 + i + 1} {v0 + i}")
            self.lines.append(f"f {top} {top + i} {top + i + 1}")
        for layer in range(len(layers) - 1):
            b = v0 + n * layer
            for i in range(n):
                j = (i + 1) % n
                self.lines.append(f"f {b + i} {b + j} {b + n + j} {b + n + i}")
        self.next_vertex += n * len(layers)

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


def gear_obj(gear: SpurGear, scale: float, bore_radius_m: float | None, bore_segments: int = 16) -> str:
    """OBJ text of a gear, z from 0 to the face width.

    ``bore_radius_m`` given: the moving gear — teeth chamfered at the bottom (z = 0), plus
    ``bore_segments`` flat bore prisms (inscribed radius ``bore_radius_m``) out to just beyond the root.
    ``None``: a fixed gear — teeth chamfered at the top, plus a solid root disk.
    """
    obj = _Obj(scale)
    w, c = gear.width_m, gear.chamfer_m
    for k in range(gear.teeth):
        centre = gear.pitch_angle_rad * k
        full = gear.tooth_outline(centre)
        if c <= 0.0:
            layers = [(0.0, full), (w, full)]
        elif bore_radius_m is not None:
            layers = [(0.0, gear.tooth_outline(centre, c)), (c, full), (w, full)]
        else:
            layers = [(0.0, full), (w - c, full), (w, gear.tooth_outline(centre, c))]
        obj.prism(f"tooth{k}", layers)
    r_out = gear.root_radius_m + ROOT_DISK_EXTRA_M
    if bore_radius_m is not None:
        half = math.pi / bore_segments
        r_in = bore_radius_m / math.cos(half)
        for i in range(bore_segments):
            th = 2.0 * half * i
            poly = [
                (r_in * math.cos(th - half), r_in * math.sin(th - half)),
                (r_out * math.cos(th - half), r_out * math.sin(th - half)),
                (r_out * math.cos(th + half), r_out * math.sin(th + half)),
                (r_in * math.cos(th + half), r_in * math.sin(th + half)),
            ]
            obj.prism(f"bore{i}", [(0.0, poly), (w, poly)])
    else:
        angles = 2.0 * math.pi * np.arange(ROOT_DISK_SIDES) / ROOT_DISK_SIDES
        disk = [(r_out * math.cos(a), r_out * math.sin(a)) for a in angles]
        obj.prism("root", [(0.0, disk), (w, disk)])
    return obj.text()


def _quat_z(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)]


def build_moving_gear(
    client: int,
    units: Units,
    gear: SpurGear,
    bore_radius_m: float,
    bore_segments: int,
    mass_kg: float,
    friction: float,
    tip_position_m: Sequence[float],
    orientation_xyzw: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
    collision_margin_m: float | None = None,
) -> int:
    """The grasped gear as a free base body; its pybullet frame is the COM (mid-plane centre).

    Args:
        client: pybullet client id.
        units: the world's units.
        gear: the gear's teeth.
        bore_radius_m: bore radius (m), the inscribed radius of the bore polygon.
        bore_segments: flat segments of the bore.
        mass_kg: mass (kg); inertia from :meth:`SpurGear.inertia_moving`.
        friction: friction coefficient of this body (Bullet multiplies the pair's coefficients).
        tip_position_m: world position of the part frame origin, the bottom-face centre (m).
        orientation_xyzw: world orientation of the part frame.
        collision_margin_m: collision margin (m); ``None`` keeps Bullet's default.

    Returns:
        The pybullet body id.
    """
    scale = units.length
    half = gear.width_m / 2.0
    with tempfile.TemporaryDirectory(prefix="stiffrl_gear_") as tmp:
        mesh = write_unique(Path(tmp), "gear", ".obj", gear_obj(gear, scale, bore_radius_m, bore_segments))
        shape = p.createCollisionShape(
            p.GEOM_MESH,
            fileName=str(mesh),
            flags=p.URDF_INITIALIZE_SAT_FEATURES,
            collisionFramePosition=[0.0, 0.0, -half * scale],
            physicsClientId=client,
        )
    return build_free_part(
        client,
        units,
        shape,
        mass_kg,
        gear.inertia_moving(mass_kg, bore_radius_m),
        friction,
        tip_position_m,
        orientation_xyzw,
        half,
        collision_margin_m,
    )


def build_fixed_gear(
    client: int,
    units: Units,
    gear: SpurGear,
    bottom_centre_m: Sequence[float],
    yaw_rad: float,
    friction: float,
    collision_margin_m: float | None = None,
    mass_kg: float = 0.0,
) -> int:
    """A gear fixed in the world (``mass_kg`` 0), or a free one for the physics checks, with its
    bottom-face centre at ``bottom_centre_m`` and tooth 0 at ``yaw_rad`` about +z."""
    scale = units.length
    with tempfile.TemporaryDirectory(prefix="stiffrl_gear_") as tmp:
        mesh = write_unique(Path(tmp), "fixed_gear", ".obj", gear_obj(gear, scale, None))
        shape = p.createCollisionShape(
            p.GEOM_MESH, fileName=str(mesh), flags=p.URDF_INITIALIZE_SAT_FEATURES, physicsClientId=client
        )
    body = p.createMultiBody(
        baseMass=mass_kg,
        baseCollisionShapeIndex=shape,
        basePosition=[x * scale for x in bottom_centre_m],
        baseOrientation=_quat_z(yaw_rad),
        physicsClientId=client,
    )
    p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    set_margin(client, body, units, collision_margin_m)
    return body


def build_shaft(
    client: int,
    units: Units,
    radius_m: float,
    tip_chamfer_m: float,
    top_m: Sequence[float],
    seat_height_m: float,
    collar_radius_m: float,
    friction: float,
    collision_margin_m: float | None = None,
) -> int:
    """The fixed shaft: a collar up to the seat, then a cylinder with a 45° chamfered tip.

    Args:
        client: pybullet client id.
        units: the world's units.
        radius_m: shaft radius (m).
        tip_chamfer_m: 45° chamfer leg at the top (m).
        top_m: world position of the centre of the shaft's top face (m).
        seat_height_m: how far below the top the collar's top face (the seat) is (m).
        collar_radius_m: collar radius (m): larger than the bore, smaller than the gear's root.
        friction: friction coefficient.
        collision_margin_m: collision margin (m).

    Returns:
        The pybullet body id; its frame is at the top-face centre.
    """
    s = units.length
    collar_h = 2.0e-3  # the collar's own height below the seat (m); it only has to hold the gear up
    straight = seat_height_m - tip_chamfer_m
    types = [p.GEOM_CYLINDER, p.GEOM_CYLINDER]
    radii = [collar_radius_m * s, radius_m * s]
    lengths = [collar_h * s, straight * s]
    frames = [
        [0.0, 0.0, (-seat_height_m - collar_h / 2.0) * s],
        [0.0, 0.0, (-seat_height_m + straight / 2.0) * s],
    ]
    names, flags = ["", ""], [0, 0]
    with tempfile.TemporaryDirectory(prefix="stiffrl_shaft_") as tmp:
        if tip_chamfer_m > 0.0:
            text = frustum_obj(
                radius_m * s, (radius_m - tip_chamfer_m) * s, -tip_chamfer_m * s, 0.0, SHAFT_FRUSTUM_VERTICES
            )
            types.append(p.GEOM_MESH)
            radii.append(0.0)
            lengths.append(0.0)
            frames.append([0.0, 0.0, 0.0])
            names.append(str(write_unique(Path(tmp), "shaft_tip", ".obj", text)))
            flags.append(p.URDF_INITIALIZE_SAT_FEATURES)
        shape = p.createCollisionShapeArray(
            shapeTypes=types,
            radii=radii,
            lengths=lengths,
            fileNames=names,
            meshScales=[[1.0, 1.0, 1.0]] * len(types),
            collisionFramePositions=frames,
            flags=flags,
            physicsClientId=client,
        )
    body = p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=shape,
        basePosition=[x * s for x in top_m],
        physicsClientId=client,
    )
    p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    set_margin(client, body, units, collision_margin_m)
    return body


def fixed_gear_yaw(fixed: SpurGear, moving_teeth: int, centre_angle_rad: float, mesh_yaw_rad: float) -> float:
    """Yaw of a fixed gear whose centre lies at ``centre_angle_rad`` (about the shaft, from +x) such that
    the moving gear meshes with it at yaw ``mesh_yaw_rad``.

    Meshing at a contact line through the centres: a moving tooth on the line of centres faces a
    fixed-gear gap on it. Rolling the moving gear by δ rolls the fixed one by −δ·Z_m/Z_f.
    """
    # The fixed gear's direction toward the shaft is centre_angle + π; a gap (half a pitch off a
    # tooth) must face it when a moving tooth faces centre_angle.
    p_m = 2.0 * math.pi / moving_teeth
    k = round((centre_angle_rad - mesh_yaw_rad) / p_m)
    delta = centre_angle_rad - (mesh_yaw_rad + k * p_m)  # how far the nearest moving tooth is off the line
    return centre_angle_rad + math.pi + fixed.pitch_angle_rad / 2.0 + delta * moving_teeth / fixed.teeth


def phase_error_rad(yaw_rad: float, mesh_yaw_rad: float, teeth: int) -> float:
    """Signed rotation (rad) from ``yaw_rad`` to the nearest meshing yaw, in (−pitch/2, pitch/2]."""
    pitch = 2.0 * math.pi / teeth
    e = (mesh_yaw_rad - yaw_rad) % pitch
    return e - pitch if e > pitch / 2.0 else e


@dataclass(frozen=True)
class GearCellGeometry:
    """The gear cell's sizes (SI), from a task's ``geometry`` section (:func:`from_task`)."""

    moving: SpurGear
    fixed: SpurGear
    bore_radius_m: float
    bore_segments: int
    shaft_radius_m: float
    shaft_tip_chamfer_m: float
    shaft_above_gears_m: float
    fixed_offsets_m: tuple[tuple[float, float], ...]
    mass_kg: float

    @property
    def seat_depth_m(self) -> float:
        """Depth of the gear's bottom face below the shaft top when seated (m): level with the fixed
        gears' bottom faces."""
        return self.shaft_above_gears_m + self.moving.width_m

    @property
    def collar_radius_m(self) -> float:
        """The seat collar's radius (m): halfway between the bore and the root circle."""
        return 0.5 * (self.bore_radius_m + self.moving.root_radius_m)

    def fixed_yaws(self, mesh_yaw_rad: float) -> list[float]:
        """Yaws of the fixed gears that mesh with the moving gear at ``mesh_yaw_rad``."""
        return [
            fixed_gear_yaw(self.fixed, self.moving.teeth, math.atan2(dy, dx), mesh_yaw_rad)
            for dx, dy in self.fixed_offsets_m
        ]


def from_task(g: GearGeometry) -> GearCellGeometry:
    """The cell geometry of a task's ``geometry`` section (mm in the file, SI here)."""
    mm = 1e-3
    moving = SpurGear(
        g.module_mm * mm, g.teeth, g.face_width_mm * mm, g.backlash_mm * mm, g.tooth_end_chamfer_mm * mm
    )
    fixed = SpurGear(
        g.module_mm * mm,
        g.fixed_gear_teeth,
        g.face_width_mm * mm,
        g.backlash_mm * mm,
        g.tooth_end_chamfer_mm * mm,
    )
    return GearCellGeometry(
        moving=moving,
        fixed=fixed,
        bore_radius_m=g.bore_diameter_mm * mm / 2.0,
        bore_segments=g.bore_segments,
        shaft_radius_m=g.shaft_diameter_mm * mm / 2.0,
        shaft_tip_chamfer_m=g.shaft_tip_chamfer_mm * mm,
        shaft_above_gears_m=g.shaft_height_above_gears_mm * mm,
        fixed_offsets_m=tuple((dx * mm, dy * mm) for dx, dy in g.fixed_gear_offsets_mm),
        mass_kg=g.gear_mass_kg,
    )


def build_fixed_parts(
    client: int,
    units: Units,
    cell: GearCellGeometry,
    shaft_top_m: Sequence[float],
    mesh_yaw_rad: float,
    friction: float,
    collision_margin_m: float | None = None,
) -> list[int]:
    """The shaft (first) and the fixed gears, placed so that the moving gear meshes with all of them at
    yaw ``mesh_yaw_rad``. Returns their body ids."""
    top = np.asarray(shaft_top_m, dtype=float)
    bodies = [
        build_shaft(
            client,
            units,
            cell.shaft_radius_m,
            cell.shaft_tip_chamfer_m,
            top,
            cell.seat_depth_m,
            cell.collar_radius_m,
            friction,
            collision_margin_m,
        )
    ]
    z_bottom = top[2] - cell.seat_depth_m
    for (dx, dy), yaw in zip(cell.fixed_offsets_m, cell.fixed_yaws(mesh_yaw_rad), strict=True):
        bodies.append(
            build_fixed_gear(
                client,
                units,
                cell.fixed,
                (top[0] + dx, top[1] + dy, z_bottom),
                yaw,
                friction,
                collision_margin_m,
            )
        )
    return bodies
