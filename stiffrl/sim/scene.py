"""Scene builders for the peg-in-hole cell: the hole block, the peg, and a rigid hold for the peg.

Frames and units:

* Every argument is SI; the builders convert with the world's :class:`~stiffrl.sim.units.Units`.
* **Hole frame**: origin at the centre of the hole's top surface, +z up along the hole axis (the
  world's +z; the hole is not rotated). The bore runs from z = 0 down to z = −depth; the walls are
  ``n_sides`` boxes whose inner faces form a regular polygon with *inscribed* radius = hole radius, one
  face normal along +x (face ``i`` has its outward normal at the angle 2πi/N about z).
* **Peg frame**: origin at the centre of the peg's tip face, +z along the peg axis from the tip
  toward the grasp. The identity orientation is therefore a peg standing upright, tip down, as when
  it is about to be inserted into the hole. Forces are expressed at this origin (DESIGN §4).
  pybullet itself reports a body's centre of mass: :class:`PegGeometry` carries the offset, and
  :func:`get_tip_pose` / :func:`reset_tip_pose` convert.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
from numpy.polynomial import Polynomial

from stiffrl.sim.units import Units
from stiffrl.sim.world import PhysicsSettings, connect, disconnect

# Bullet keeps at most this many child shapes in createCollisionShapeArray; the hole needs more, which
# is why it is written as a URDF.
_MAX_SHAPE_ARRAY = 16

#: Vertices per ring of the peg's chamfer frustum: fewer facets show as a polygonal tip whose
#: across-flats width differs from the cylinder's by r(1 − cos(π/n)).
FRUSTUM_VERTICES_PER_RING = 96


#: Velocity clamp set on every body built here (m/s); Bullet's default is 100 simulator units/s.
MAX_VELOCITY_M_S = 100.0


# --------------------------------------------------------------------------------------------- peg
@dataclass(frozen=True)
class PegGeometry:
    """A cylindrical peg with an optional 45° tip chamfer, lengths in metres.

    Attributes:
        diameter_m: peg diameter (m).
        length_m: overall length from tip face to top face (m).
        tip_chamfer_m: 45° chamfer leg at the tip (m); the tip face then has radius r − c.
    """

    diameter_m: float
    length_m: float
    tip_chamfer_m: float = 0.0

    def __post_init__(self) -> None:
        if self.diameter_m <= 0.0 or self.length_m <= 0.0:
            raise ValueError("peg diameter and length must be positive")
        if not 0.0 <= self.tip_chamfer_m < min(self.diameter_m / 2.0, self.length_m):
            raise ValueError(f"tip_chamfer_m must be in [0, min(radius, length)), got {self.tip_chamfer_m}")

    @property
    def radius_m(self) -> float:
        """Peg radius (m)."""
        return self.diameter_m / 2.0

    def _segments(self) -> list[tuple[float, float, Polynomial]]:
        """Axial segments (s0, s1, radius polynomial in s), s measured from the tip (m)."""
        r, c, length = self.radius_m, self.tip_chamfer_m, self.length_m
        segments = []
        if c > 0.0:
            segments.append((0.0, c, Polynomial([r - c, 1.0])))  # 45°: the radius grows 1:1 with s
        segments.append((c, length, Polynomial([r])))
        return segments

    @property
    def volume_m3(self) -> float:
        """Solid volume (m³)."""
        return sum(
            math.pi * (rho**2).integ()(s1) - math.pi * (rho**2).integ()(s0)
            for s0, s1, rho in self._segments()
        )

    @property
    def com_from_tip_m(self) -> float:
        """Distance of the centre of mass from the tip face along the peg axis (m)."""
        s = Polynomial([0.0, 1.0])
        moment = sum(
            math.pi * ((rho**2) * s).integ()(s1) - math.pi * ((rho**2) * s).integ()(s0)
            for s0, s1, rho in self._segments()
        )
        return moment / self.volume_m3

    def inertia_diagonal_kg_m2(self, mass_kg: float) -> tuple[float, float, float]:
        """Principal moments of inertia about the centre of mass (kg·m²), axis z along the peg.

        Integrates thin discs of the solid of revolution exactly (piecewise polynomial radius):
        dI_zz = ½ ρ_m π r⁴ ds, dI_xx = ρ_m π (r⁴/4 + r² (s − s_com)²) ds.

        Args:
            mass_kg: peg mass (kg), uniform density.
        """
        density = mass_kg / self.volume_m3
        s_rel = Polynomial([-self.com_from_tip_m, 1.0])
        i_axial = 0.0
        i_transverse = 0.0
        for s0, s1, rho in self._segments():
            axial = (0.5 * math.pi * rho**4).integ()
            transverse = (math.pi * (rho**4 / 4.0 + rho**2 * s_rel**2)).integ()
            i_axial += axial(s1) - axial(s0)
            i_transverse += transverse(s1) - transverse(s0)
        return density * i_transverse, density * i_transverse, density * i_axial


def _frustum_obj(bottom_radius: float, top_radius: float, z0: float, z1: float, n: int) -> str:
    """OBJ text of a closed convex frustum about z (any length unit), ``n`` vertices per ring."""
    return _rings_obj(((z0, bottom_radius), (z1, top_radius)), n)


def _rings_obj(rings: Sequence[tuple[float, float]], n: int) -> str:
    """OBJ text of the closed convex solid of revolution through ``rings`` ((z, radius), ascending z),
    ``n`` vertices per ring, the end rings closed by caps."""
    angles = 2.0 * math.pi * np.arange(n) / n
    lines = []
    for z, rho in rings:
        lines += [f"v {rho * math.cos(a):.12g} {rho * math.sin(a):.12g} {z:.12g}" for a in angles]
    for k in range(len(rings) - 1):  # OBJ indices are 1-based; ring k: k n + 1 .. (k + 1) n
        o = k * n
        for i in range(n):
            j = (i + 1) % n
            lines.append(f"f {o + i + 1} {o + j + 1} {o + n + j + 1}")
            lines.append(f"f {o + i + 1} {o + n + j + 1} {o + n + i + 1}")
    top = (len(rings) - 1) * n
    for i in range(1, n - 1):  # caps as triangle fans
        lines.append(f"f 1 {i + 2} {i + 1}")
        lines.append(f"f {top + 1} {top + i + 1} {top + i + 2}")
    return "\n".join(lines) + "\n"


def hull_circumradius(radius: float, n: int) -> float:
    """Corner radius of the regular ``n``-gon with the area of a circle of ``radius``: the corners stand
    out by r(√(2π / (n sin(2π/n))) − 1), the flats sit in by about half as much (+0.45 / −0.22 µm for a
    5 mm radius and n = 192)."""
    return radius * math.sqrt(2.0 * math.pi / (n * math.sin(2.0 * math.pi / n)))


def _write_unique(directory: Path, stem: str, suffix: str, text: str) -> Path:
    """Write ``text`` under a content-hashed name.

    pybullet caches loaded files by path (``enableFileCaching``), so a reused path with new content
    would silently load the old geometry; a hash of the content makes a path mean one geometry.
    """
    digest = hashlib.sha1(text.encode()).hexdigest()[:16]
    path = directory / f"{stem}_{digest}{suffix}"
    path.write_text(text)
    return path


def build_peg(
    client: int,
    units: Units,
    diameter_m: float,
    length_m: float,
    tip_chamfer_m: float,
    mass_kg: float,
    friction: float,
    position_m: Sequence[float],
    orientation_xyzw: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
    collision_margin_m: float | None = None,
    collision: str = "compound",
    hull_vertices: int = 192,
) -> int:
    """Create the peg as a free base body (a base, so that its collision margin can be set).

    The collision shape is a ``GEOM_CYLINDER`` (exact round section; a 64-gon hull is 12 µm narrower
    across flats than across corners), plus, with a chamfer, a convex-hull frustum with
    :data:`FRUSTUM_VERTICES_PER_RING` vertices per ring and SAT features (without SAT, frustum
    contacts were missed). The body's pybullet frame is its centre of mass; the peg frame (tip, see
    the module docstring) is ``PegGeometry(...).com_from_tip_m`` below it along the axis.

    Args:
        client: pybullet client id.
        units: the world's units.
        diameter_m: peg diameter (m).
        length_m: peg length (m).
        tip_chamfer_m: 45° tip chamfer leg (m); 0 for a sharp-edged peg.
        mass_kg: mass (kg); the inertia is that of the solid with uniform density.
        friction: friction coefficient of this body. Bullet multiplies the two bodies' coefficients,
            so for a pair coefficient μ give one body μ and the other 1.
        position_m: world position of the peg frame origin, the tip centre (m).
        orientation_xyzw: world orientation of the peg frame, quaternion (x, y, z, w).
        collision_margin_m: collision margin (m); ``None`` keeps Bullet's default (0.001 sim units).
        collision: for a chamfered peg, ``"compound"`` (the cylinder primitive + the chamfer hull
            above) or ``"hull"``: one convex hull of the chamfer and the cylinder with
            ``hull_vertices`` per ring, its corner radius :func:`hull_circumradius` (the polygon has the
            circle's area). The compound's two internal caps meet where the chamfer ends; a bore rim
            reaching that circle is answered with a cap's axial normal (README "Penetration").
        hull_vertices: vertices per ring of the ``"hull"`` peg.

    Returns:
        The pybullet body id.
    """
    if collision not in ("compound", "hull"):
        raise ValueError(f"collision must be 'compound' or 'hull', got {collision!r}")
    geometry = PegGeometry(diameter_m, length_m, tip_chamfer_m)
    scale = units.length
    r, c, s_com = geometry.radius_m, tip_chamfer_m, geometry.com_from_tip_m
    cylinder_length = length_m - c
    cylinder_centre = c + cylinder_length / 2.0 - s_com  # along the axis, relative to the COM
    with tempfile.TemporaryDirectory(prefix="stiffrl_peg_") as tmp:
        if c > 0.0 and collision == "hull":
            k = hull_circumradius(1.0, hull_vertices) * scale
            rings = ((-s_com, (r - c) * k), (c - s_com, r * k), (length_m - s_com, r * k))
            obj = _rings_obj([(z * scale, rho) for z, rho in rings], hull_vertices)
            mesh = _write_unique(Path(tmp), "peg_hull", ".obj", obj)
            shape = p.createCollisionShape(
                p.GEOM_MESH,
                fileName=str(mesh),
                flags=p.URDF_INITIALIZE_SAT_FEATURES,
                physicsClientId=client,
            )
        elif c > 0.0:
            obj = _frustum_obj(
                (r - c) * scale, r * scale, -s_com * scale, (c - s_com) * scale, FRUSTUM_VERTICES_PER_RING
            )
            mesh = _write_unique(Path(tmp), "frustum", ".obj", obj)
            shape = p.createCollisionShapeArray(
                shapeTypes=[p.GEOM_CYLINDER, p.GEOM_MESH],
                radii=[r * scale, 0.0],
                lengths=[cylinder_length * scale, 0.0],
                fileNames=["", str(mesh)],
                meshScales=[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]],
                flags=[0, p.URDF_INITIALIZE_SAT_FEATURES],
                collisionFramePositions=[[0.0, 0.0, cylinder_centre * scale], [0.0, 0.0, 0.0]],
                physicsClientId=client,
            )
        else:
            shape = p.createCollisionShape(
                p.GEOM_CYLINDER,
                radius=r * scale,
                height=length_m * scale,
                collisionFramePosition=[0.0, 0.0, cylinder_centre * scale],
                physicsClientId=client,
            )
    return build_free_part(
        client,
        units,
        shape,
        mass_kg,
        geometry.inertia_diagonal_kg_m2(mass_kg),
        friction,
        position_m,
        orientation_xyzw,
        s_com,
        collision_margin_m,
    )


def build_free_part(
    client: int,
    units: Units,
    shape: int,
    mass_kg: float,
    inertia_kg_m2: Sequence[float],
    friction: float,
    position_m: Sequence[float],
    orientation_xyzw: Sequence[float],
    com_from_tip_m: float,
    collision_margin_m: float | None,
) -> int:
    """A held part (peg, gear) as a free base body whose pybullet frame is its centre of mass.

    Args:
        shape: its collision shape, built about the COM.
        inertia_kg_m2: principal inertia about the COM (SI).
        position_m, orientation_xyzw: the part frame (tip); the COM is ``com_from_tip_m`` up its axis.

    Returns:
        The pybullet body id.
    """
    scale = units.length
    com_position, com_orientation = _tip_to_com(position_m, orientation_xyzw, com_from_tip_m)
    body = p.createMultiBody(
        baseMass=mass_kg,
        baseCollisionShapeIndex=shape,
        basePosition=(com_position * scale).tolist(),
        baseOrientation=com_orientation,
        physicsClientId=client,
    )
    p.changeDynamics(
        body,
        -1,
        lateralFriction=friction,
        localInertiaDiagonal=[i * units.inertia for i in inertia_kg_m2],
        linearDamping=0.0,
        angularDamping=0.0,
        activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
        # Bullet clamps every multibody coordinate velocity to 100 sim units/s: 0.1 m/s in a millimetre
        # world, which also silently drops any net impulse beyond m·0.1 m/s per step (a 0.1 kg peg
        # pressed with more than 10 N read 10 N). Raise it to the metre world's 100 m/s.
        maxJointVelocity=MAX_VELOCITY_M_S * units.length,
        physicsClientId=client,
    )
    _set_margin(client, body, units, collision_margin_m)
    return body


def _tip_to_com(
    position_m: Sequence[float], orientation_xyzw: Sequence[float], com_from_tip_m: float
) -> tuple[np.ndarray, tuple[float, ...]]:
    """COM position (m) of a peg whose tip frame is at ``position_m`` with ``orientation_xyzw``."""
    axis = np.asarray(p.getMatrixFromQuaternion(orientation_xyzw)).reshape(3, 3)[:, 2]
    return np.asarray(position_m, dtype=float) + com_from_tip_m * axis, tuple(orientation_xyzw)


def get_tip_pose(
    client: int, body: int, com_from_tip_m: float, units: Units
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """World pose of the peg frame (tip centre, z toward the grasp).

    Args:
        client: pybullet client id.
        body: peg body id.
        com_from_tip_m: ``PegGeometry.com_from_tip_m`` of that peg (m).
        units: the world's units.

    Returns:
        (position (3,) in m, orientation quaternion (x, y, z, w)).
    """
    com_sim, orientation = p.getBasePositionAndOrientation(body, physicsClientId=client)
    axis = np.asarray(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)[:, 2]
    return np.asarray(com_sim) / units.length - com_from_tip_m * axis, orientation


def reset_tip_pose(
    client: int,
    body: int,
    com_from_tip_m: float,
    units: Units,
    position_m: Sequence[float],
    orientation_xyzw: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
) -> None:
    """Teleport the peg frame to a world pose and zero the peg's velocity.

    Args:
        client: pybullet client id.
        body: peg body id.
        com_from_tip_m: ``PegGeometry.com_from_tip_m`` of that peg (m).
        units: the world's units.
        position_m: tip centre (m).
        orientation_xyzw: peg frame orientation.
    """
    com, orientation = _tip_to_com(position_m, orientation_xyzw, com_from_tip_m)
    p.resetBasePositionAndOrientation(
        body, (com * units.length).tolist(), orientation, physicsClientId=client
    )
    p.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=client)


def _set_margin(client: int, body: int, units: Units, collision_margin_m: float | None) -> None:
    # Applies to every child of a compound base too (checked: box edges round by the new margin).
    if collision_margin_m is not None:
        p.changeDynamics(body, -1, collisionMargin=collision_margin_m * units.length, physicsClientId=client)


# -------------------------------------------------------------------------------------------- hole
@dataclass(frozen=True)
class HoleGeometry:
    """A polygonal bore in a block, lengths in metres (see the module docstring for the frame).

    Attributes:
        diameter_m: hole diameter = twice the polygon's inscribed radius (m): the bore is exactly
            this wide across flats, wider across corners by 1/cos(π/N).
        depth_m: bore depth (m).
        wall_m: radial wall thickness (m).
        n_sides: number of polygon sides (wall boxes).
        edge_chamfer_m: 45° countersink leg at the hole edge (m).
        bottom: whether the bore has a floor.
    """

    diameter_m: float
    depth_m: float
    wall_m: float
    n_sides: int
    edge_chamfer_m: float = 0.0
    bottom: bool = True

    def __post_init__(self) -> None:
        if self.n_sides < 3:
            raise ValueError(f"n_sides must be >= 3, got {self.n_sides}")
        if self.diameter_m <= 0 or self.depth_m <= 0 or self.wall_m <= 0:
            raise ValueError("hole diameter, depth and wall must be positive")
        if not 0.0 <= self.edge_chamfer_m < min(self.wall_m, self.depth_m):
            raise ValueError(f"edge_chamfer_m must be in [0, min(wall, depth)), got {self.edge_chamfer_m}")

    @property
    def radius_m(self) -> float:
        """Inscribed radius of the bore polygon (m)."""
        return self.diameter_m / 2.0

    def face_normals(self) -> np.ndarray:
        """Outward (into the wall) unit normals of the bore faces in the hole frame, shape (N, 3)."""
        angles = 2.0 * math.pi * np.arange(self.n_sides) / self.n_sides
        return np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)


def _box_xml(size: Sequence[float], xyz: Sequence[float], rpy: Sequence[float]) -> str:
    sx, sy, sz = size
    return (
        f'<collision><origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>'
        f'<geometry><box size="{sx!r} {sy!r} {sz!r}"/></geometry></collision>'
    )


def _mesh_xml(filename: Path, rpy: Sequence[float]) -> str:
    return (
        f'<collision><origin xyz="0 0 0" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>'
        f'<geometry><mesh filename="{filename}" scale="1 1 1"/></geometry></collision>'
    )


def _chamfered_wall_obj(hole: HoleGeometry, scale: float) -> str:
    """OBJ text of wall segment 0 (normal +x) with a 45° countersink, as one convex hull (sim units).

    The profile in (radius, z) is the pentagon inner-bottom, chamfer start, chamfer end, outer top,
    outer bottom; it is extruded over the segment's angular width. Tangential half-widths are
    x·tan(π/N) so that neighbouring segments meet on the radial planes between them (a convex
    wedge of the ring, not an overlapping box).
    """
    r, c, depth = hole.radius_m, hole.edge_chamfer_m, hole.depth_m
    r_out = r + hole.wall_m
    tan_a = math.tan(math.pi / hole.n_sides)
    profile = [(r, -depth), (r, -c), (r + c, 0.0), (r_out, 0.0), (r_out, -depth)]
    vertices = []
    for x, z in profile:
        for sign in (-1.0, 1.0):
            vertices.append((x * scale, sign * x * tan_a * scale, z * scale))
    lines = [f"v {x:.12g} {y:.12g} {z:.12g}" for x, y, z in vertices]
    # A point cloud is enough: Bullet builds the convex hull of the vertices; faces only keep the OBJ
    # parser happy, so give it the two pentagon caps as fans and the side quads.
    n = len(profile)
    for k in range(1, n - 1):
        lines.append(f"f 1 {2 * k + 1} {2 * k + 3}")
        lines.append(f"f 2 {2 * k + 4} {2 * k + 2}")
    for k in range(n):
        a, b = 2 * k + 1, 2 * ((k + 1) % n) + 1
        lines.append(f"f {a} {b} {b + 1}")
        lines.append(f"f {a} {b + 1} {a + 1}")
    return "\n".join(lines) + "\n"


def _hole_urdf(hole: HoleGeometry, scale: float, directory: Path) -> str:
    r, depth, wall = hole.radius_m, hole.depth_m, hole.wall_m
    r_out = r + wall
    half_angle = math.pi / hole.n_sides
    elements = []
    if hole.edge_chamfer_m > 0.0:
        mesh = _write_unique(directory, "wall_segment", ".obj", _chamfered_wall_obj(hole, scale))
        for i in range(hole.n_sides):
            elements.append(_mesh_xml(mesh, (0.0, 0.0, 2.0 * half_angle * i)))
    else:
        # Box i: inner face on the polygon edge at radius r; its tangential half-width reaches the outer
        # corner r_out·tan(π/N), so neighbours overlap behind the bore and leave no gap at the corners.
        size = (wall * scale, 2.0 * r_out * math.tan(half_angle) * scale, depth * scale)
        for i in range(hole.n_sides):
            yaw = 2.0 * half_angle * i
            rc = r + wall / 2.0
            xyz = (rc * math.cos(yaw) * scale, rc * math.sin(yaw) * scale, -depth / 2.0 * scale)
            elements.append(_box_xml(size, xyz, (0.0, 0.0, yaw)))
    if hole.bottom:
        floor = wall  # floor thickness: as thick as the wall, enough for the solver at any speed here
        side = 2.0 * r_out * scale
        elements.append(
            _box_xml((side, side, floor * scale), (0.0, 0.0, (-depth - floor / 2.0) * scale), (0, 0, 0))
        )
    body = "\n".join(elements)
    return (
        '<?xml version="1.0"?>\n<robot name="hole"><link name="block">'
        '<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>\n'
        f"{body}\n</link></robot>\n"
    )


def build_hole(
    client: int,
    units: Units,
    hole_diameter_m: float,
    depth_m: float,
    wall_m: float,
    n_sides: int,
    position_m: Sequence[float],
    friction: float,
    edge_chamfer_m: float = 0.0,
    bottom: bool = True,
    collision_margin_m: float | None = None,
) -> int:
    """Create the fixed hole block (one URDF link, one collision element per wall segment).

    A URDF rather than ``createCollisionShapeArray``, which silently keeps only the first 16 shapes.
    Loaded with ``useFixedBase`` and ``URDF_INITIALIZE_SAT_FEATURES``. A concave triangle-mesh bore is
    deliberately not offered: it gave 7–76 µm penetration and kN spurious forces in jams.

    Args:
        client: pybullet client id.
        units: the world's units.
        hole_diameter_m: across-flats diameter of the bore (m).
        depth_m: bore depth (m).
        wall_m: wall thickness (m).
        n_sides: polygon sides (16–32; more if tilt toward a corner matters).
        position_m: world position of the hole frame origin, the centre of the top surface (m).
        friction: friction coefficient of the block (Bullet multiplies it with the other body's).
        edge_chamfer_m: 45° countersink leg (m). With a chamfer each wall segment is a convex-hull
            wedge with the countersink cut into it (see ``docs/physics.md`` for what was checked).
        bottom: add a floor at z = −depth.
        collision_margin_m: collision margin (m); ``None`` keeps Bullet's default (0.001 sim units).

    Returns:
        The pybullet body id.
    """
    hole = HoleGeometry(hole_diameter_m, depth_m, wall_m, n_sides, edge_chamfer_m, bottom)
    scale = units.length
    with tempfile.TemporaryDirectory(prefix="stiffrl_hole_") as tmp:
        urdf = _write_unique(Path(tmp), "hole", ".urdf", _hole_urdf(hole, scale, Path(tmp)))
        body = p.loadURDF(
            str(urdf),
            basePosition=[x * scale for x in position_m],
            useFixedBase=True,
            flags=p.URDF_INITIALIZE_SAT_FEATURES,
            physicsClientId=client,
        )
    p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    _set_margin(client, body, units, collision_margin_m)
    return body


def set_contact_compliance(
    client: int, body: int, units: Units, stiffness_N_per_m: float, damping_Ns_per_m: float
) -> None:
    """Make every contact of ``body`` a spring-damper: normal force k·depth + c·(depth rate).

    Bullet then solves that body's contacts with ERP = h·k/(h·k + c) and CFM = 1/(h·k + c) instead of
    the global contact ERP (the ODE soft-constraint form of a spring k and damper c at step h). A
    contact pair combines the two bodies' values in series for k and in sum for c; a body never set
    keeps k = ∞ and c = 0.1 (Bullet's defaults), so with one soft body the pair has k and c + 0.1
    sim units (N·s/m: 0.1 N·s/m). Force per length is scale-free, so the numbers are the same in any
    world length unit; ``docs/physics.md`` has the static-deflection check (depth = F/k).

    Args:
        client: pybullet client id.
        body: the body (its base link).
        units: the world's units.
        stiffness_N_per_m: contact stiffness k (N/m).
        damping_Ns_per_m: contact damping c (N·s/m).
    """
    p.changeDynamics(
        body,
        -1,
        contactStiffness=stiffness_N_per_m * units.linear_stiffness,
        contactDamping=damping_Ns_per_m * units.force / units.length,
        physicsClientId=client,
    )


# ------------------------------------------------------------------------------------- rigid hold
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
    # Imported here: contact.py imports this module for the geometry classes.
    from stiffrl.sim.contact import contact_wrench, peg_hole_overlap_m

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
    max_reported = max_geometric = 0.0
    contact_steps = still = 0
    contact_time_s = 0.0
    wrench, penetration = np.zeros(6), 0.0
    last_depth = cell.leading_depth_m()
    settled = False
    step = 0
    while step < max_steps:
        step += 1
        servo.apply()
        t0 = time.perf_counter()
        p.stepSimulation(physicsClientId=cell.client)
        elapsed = time.perf_counter() - t0
        tip, axis = cell.tip()
        wrench, n_points, penetration = contact_wrench(cell.client, cell.peg_id, cell.hole_id, tip, units)
        depth = cell.leading_depth_m()
        if n_points:
            contact_steps += 1
            contact_time_s += elapsed
            max_reported = max(max_reported, penetration)
            if contact_steps % geometry_every == 0:
                overlap = peg_hole_overlap_m(cell.peg, tip, axis, cell.hole, (0.0, 0.0, 0.0), n_samples=360)
                max_geometric = max(max_geometric, overlap)
        still = still + 1 if (n_points and servo.saturated and abs(depth - last_depth) < 1e-8) else 0
        last_depth = depth
        if depth >= max_depth_m - 1e-6:
            break
        if still >= settle_steps:
            settled = True
            break
    return _finish_rig(
        cell,
        hold,
        max_reported,
        max_geometric,
        penetration,
        wrench,
        step,
        contact_steps,
        contact_time_s,
        settled,
    )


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
    from stiffrl.sim.contact import contact_wrench, peg_hole_overlap_m

    units = cell.settings.units
    max_depth_m = cell.hole.depth_m if max_depth_m is None else max_depth_m
    hold = RigidHold(cell.client, cell.peg_id, cell.peg.com_from_tip_m, units, free_axes=[[1.0, 0.0, 0.0]])
    anchor = hold.anchor_tip_m.copy()
    max_reported = max_geometric = 0.0
    contact_steps = 0
    contact_time_s = 0.0
    wrench, penetration = np.zeros(6), 0.0
    stopped_at: int | None = None
    step = 0
    max_steps = int((max_depth_m + anchor[2]) / (speed_m_s * cell.settings.time_step_s)) + hold_steps + 10
    for step in range(1, max_steps + 1):
        if stopped_at is None:
            anchor[2] -= speed_m_s * cell.settings.time_step_s
            hold.move_to(anchor)
        t0 = time.perf_counter()
        p.stepSimulation(physicsClientId=cell.client)
        elapsed = time.perf_counter() - t0
        tip, axis = cell.tip()
        wrench, n_points, penetration = contact_wrench(cell.client, cell.peg_id, cell.hole_id, tip, units)
        if n_points:
            contact_steps += 1
            contact_time_s += elapsed
            max_reported = max(max_reported, penetration)
            if contact_steps % geometry_every == 0:
                overlap = peg_hole_overlap_m(cell.peg, tip, axis, cell.hole, (0.0, 0.0, 0.0), n_samples=360)
                max_geometric = max(max_geometric, overlap)
        if stopped_at is None and float(np.linalg.norm(wrench[:3])) > stop_force_n:
            stopped_at = step
        if stopped_at is not None and step - stopped_at >= hold_steps:
            break
        if cell.leading_depth_m() >= max_depth_m - 1e-6:
            break
    return _finish_rig(
        cell,
        hold,
        max_reported,
        max_geometric,
        penetration,
        wrench,
        step,
        contact_steps,
        contact_time_s,
        stopped_at is not None,
    )


def _finish_rig(
    cell: PegInHoleCell,
    hold: RigidHold,
    max_reported: float,
    max_geometric: float,
    penetration: float,
    wrench: np.ndarray,
    step: int,
    contact_steps: int,
    contact_time_s: float,
    settled: bool,
) -> InsertionResult:
    """Release the rig and package a run of :func:`push_insert` or :func:`drive_insert`."""
    from stiffrl.sim.contact import peg_hole_overlap_m  # contact imports this module

    tip, axis = cell.tip()
    final_geometric = peg_hole_overlap_m(cell.peg, tip, axis, cell.hole, (0.0, 0.0, 0.0))
    hold.remove()
    return InsertionResult(
        depth_m=cell.leading_depth_m(),
        max_reported_penetration_m=max_reported,
        max_geometric_penetration_m=max(max_geometric, final_geometric),
        final_reported_penetration_m=penetration,
        final_geometric_penetration_m=final_geometric,
        final_wrench=wrench,
        steps=step,
        contact_steps=contact_steps,
        us_per_contact_step=1e6 * contact_time_s / max(1, contact_steps),
        final_tilt_rad=math.acos(min(1.0, float(axis[2]))),
        settled=settled,
    )
