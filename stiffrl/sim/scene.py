"""Scene builders for the peg-in-hole cell: the peg and the hole block.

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
  :func:`stiffrl.sim.bodies.get_tip_pose` / :func:`~stiffrl.sim.bodies.reset_tip_pose` convert.

The rigs that validate these builders against closed-form answers (a rigid hold, a force-limited
push) are test equipment, in :mod:`stiffrl.testing.rigs`.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.polynomial import Polynomial

from stiffrl.sim._bullet import p
from stiffrl.sim.bodies import build_free_part, frustum_obj, rings_obj, set_margin, write_unique
from stiffrl.sim.units import Units

# Bullet keeps at most this many child shapes in createCollisionShapeArray; the hole needs more, which
# is why it is written as a URDF.
_MAX_SHAPE_ARRAY = 16

#: Vertices per ring of the peg's chamfer frustum: fewer facets show as a polygonal tip whose
#: across-flats width differs from the cylinder's by r(1 − cos(π/n)).
FRUSTUM_VERTICES_PER_RING = 96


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


def hull_circumradius(radius: float, n: int) -> float:
    """Corner radius of the regular ``n``-gon with the area of a circle of ``radius``: the corners stand
    out by r(√(2π / (n sin(2π/n))) − 1), the flats sit in by about half as much (+0.45 / −0.22 µm for a
    5 mm radius and n = 192)."""
    return radius * math.sqrt(2.0 * math.pi / (n * math.sin(2.0 * math.pi / n)))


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
    chamfer_vertices: int = FRUSTUM_VERTICES_PER_RING,
) -> int:
    """Create the peg as a free base body (a base, so that its collision margin can be set).

    The collision shape is a ``GEOM_CYLINDER`` (exact round section; a 64-gon hull is 12 µm narrower
    across flats than across corners), plus, with a chamfer, a convex-hull frustum with
    ``chamfer_vertices`` (default :data:`FRUSTUM_VERTICES_PER_RING`) vertices per ring and SAT
    features (without SAT, frustum contacts were missed). The body's pybullet frame is its centre of
    mass; the peg frame (tip, see the module docstring) is ``PegGeometry(...).com_from_tip_m`` below
    it along the axis.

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
        chamfer_vertices: vertices per ring of the ``"compound"`` peg's chamfer hull.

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
            obj = rings_obj([(z * scale, rho) for z, rho in rings], hull_vertices)
            mesh = write_unique(Path(tmp), "peg_hull", ".obj", obj)
            shape = p.createCollisionShape(
                p.GEOM_MESH,
                fileName=str(mesh),
                flags=p.URDF_INITIALIZE_SAT_FEATURES,
                physicsClientId=client,
            )
        elif c > 0.0:
            obj = frustum_obj(
                (r - c) * scale, r * scale, -s_com * scale, (c - s_com) * scale, chamfer_vertices
            )
            mesh = write_unique(Path(tmp), "frustum", ".obj", obj)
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
        mesh = write_unique(directory, "wall_segment", ".obj", _chamfered_wall_obj(hole, scale))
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
        urdf = write_unique(Path(tmp), "hole", ".urdf", _hole_urdf(hole, scale, Path(tmp)))
        body = p.loadURDF(
            str(urdf),
            basePosition=[x * scale for x in position_m],
            useFixedBase=True,
            flags=p.URDF_INITIALIZE_SAT_FEATURES,
            physicsClientId=client,
        )
    p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    set_margin(client, body, units, collision_margin_m)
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
