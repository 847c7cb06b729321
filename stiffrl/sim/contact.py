"""Contact wrench between two bodies, and the peg–hole overlap computed from poses alone.

Friction sign. ``getContactPoints(A, B)`` in pybullet 3.2.7 swaps the normal (and the two points) to
the order asked for, but reports the lateral friction terms as Bullet stored them: as the force on the
manifold's first body, whichever of A and B that is (Bullet orders a pair by broadphase proxy id, i.e.
by creation order, and a proxy is re-created by e.g. ``setCollisionFilterGroupMask``). A fixed
negation is therefore only right for one creation order. The multibody solver builds the friction
directions with ``btPlaneSpace1`` from the manifold normal, so that ``(d1 × d2) · n = +1`` in the
manifold's own order; the reported normal is flipped when the query swapped the pair, which makes
``sign((d1 × d2) · n_reported)`` the per-point sign that turns the raw friction into the force on A.
This holds for multibody contacts (pybullet's default, ``useMaximalCoordinates=False``, which every
builder in :mod:`stiffrl.sim.scene` uses); ``tests/sim/test_contact_physics.py`` checks it against a
sliding block in both creation and query orders.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from stiffrl.kernels import KERNELS
from stiffrl.sim._bullet import p
from stiffrl.sim.scene import HoleGeometry, PegGeometry
from stiffrl.sim.units import Units

# Tuple indices of one getContactPoints entry.
_POS_ON_B, _NORMAL_ON_B, _DISTANCE, _NORMAL_FORCE = 6, 7, 8, 9
_FRICTION_1, _DIR_1, _FRICTION_2, _DIR_2 = 10, 11, 12, 13


def contact_wrench(
    client: int,
    body_a: int,
    body_b: int,
    point_m: Sequence[float],
    units: Units,
    sub_steps: int = 0,
) -> tuple[np.ndarray, int, float]:
    """Total wrench that ``body_b`` exerts on ``body_a`` through contact, about ``point_m``.

    Sums, over the contact points of the last ``stepSimulation``, the normal force along
    ``contactNormalOnB`` (which points from B to A) and the two friction forces with the per-point
    sign described in the module docstring, applied at the point on B. Plain float loops: for the
    4–20 points of a peg in a hole they cost less than building numpy arrays (``docs/physics.md``).

    Args:
        client: pybullet client id.
        body_a: the body the wrench acts on (the peg).
        body_b: the environment body (the hole block).
        point_m: reference point of the moment, world frame (m), e.g. the peg tip.
        units: the world's units.
        sub_steps: the world's Bullet sub-steps per step (``PhysicsSettings.num_sub_steps``). pybullet
            reports the last sub-step's impulses divided by the whole step, i.e. 1/N of the force
            with N sub-steps (a box resting with 3 read a third of its weight); this undoes that.

    Returns:
        ``(wrench, n_points, max_penetration_m)``: wrench = (f_x, f_y, f_z, τ_x, τ_y, τ_z) in N and N·m,
        world frame, about ``point_m``; the number of contact points; the deepest reported penetration
        ``max(0, −contactDistance)`` in m (0 without contact).
    """
    points = p.getContactPoints(body_a, body_b, -2, -2, client)  # -2: all links (pybullet's default)
    if not points:
        return np.zeros(6), 0, 0.0
    scale = units.length
    px, py, pz = float(point_m[0]) * scale, float(point_m[1]) * scale, float(point_m[2]) * scale
    sum_points = _sum_points_py if KERNELS is None else KERNELS.contact_sum
    fx, fy, fz, tx, ty, tz, min_distance = sum_points(points, px, py, pz)
    force_scale = 1.0 / units.force
    torque_scale = 1.0 / units.torque
    if sub_steps > 1:
        force_scale *= sub_steps
        torque_scale *= sub_steps
    wrench = np.array(
        [
            fx * force_scale,
            fy * force_scale,
            fz * force_scale,
            tx * torque_scale,
            ty * torque_scale,
            tz * torque_scale,
        ]
    )
    return wrench, len(points), max(0.0, -min_distance) / scale


def _sum_points_py(
    points: Sequence[tuple], px: float, py: float, pz: float
) -> tuple[float, float, float, float, float, float, float]:
    """Sum of getContactPoints' normal and friction forces on A and their moment about (px, py, pz),
    and the smallest contact distance (simulator units). The C kernel's specification."""
    fx = fy = fz = tx = ty = tz = 0.0
    min_distance = math.inf
    for cp in points:
        nx, ny, nz = cp[_NORMAL_ON_B]
        ax, ay, az = cp[_DIR_1]
        bx, by, bz = cp[_DIR_2]
        # +1 when the query kept Bullet's pair order, −1 when it swapped it (module docstring).
        handed = (ay * bz - az * by) * nx + (az * bx - ax * bz) * ny + (ax * by - ay * bx) * nz
        sign = 1.0 if handed >= 0.0 else -1.0
        fn, f1, f2 = cp[_NORMAL_FORCE], sign * cp[_FRICTION_1], sign * cp[_FRICTION_2]
        cx = fn * nx + f1 * ax + f2 * bx
        cy = fn * ny + f1 * ay + f2 * by
        cz = fn * nz + f1 * az + f2 * bz
        qx, qy, qz = cp[_POS_ON_B]
        rx, ry, rz = qx - px, qy - py, qz - pz
        fx += cx
        fy += cy
        fz += cz
        tx += ry * cz - rz * cy
        ty += rz * cx - rx * cz
        tz += rx * cy - ry * cx
        min_distance = min(min_distance, cp[_DISTANCE])
    return fx, fy, fz, tx, ty, tz, min_distance


def contact_wrench_numpy(
    client: int,
    body_a: int,
    body_b: int,
    point_m: Sequence[float],
    units: Units,
) -> tuple[np.ndarray, int, float]:
    """Vectorised twin of :func:`contact_wrench` (same result; kept for the benchmark and the tests).

    Args:
        client: pybullet client id.
        body_a: the body the wrench acts on.
        body_b: the environment body.
        point_m: reference point of the moment, world frame (m).
        units: the world's units.

    Returns:
        Same as :func:`contact_wrench`.
    """
    points = p.getContactPoints(bodyA=body_a, bodyB=body_b, physicsClientId=client)
    if not points:
        return np.zeros(6), 0, 0.0
    rows = np.array(
        [
            (*cp[_POS_ON_B], *cp[_NORMAL_ON_B], *cp[_DIR_1], *cp[_DIR_2], cp[9], cp[10], cp[12], cp[8])
            for cp in points
        ]
    )
    position, normal, d1, d2 = rows[:, 0:3], rows[:, 3:6], rows[:, 6:9], rows[:, 9:12]
    sign = np.where(np.einsum("ij,ij->i", np.cross(d1, d2), normal) >= 0.0, 1.0, -1.0)
    force = rows[:, 12:13] * normal + (sign * rows[:, 13])[:, None] * d1 + (sign * rows[:, 14])[:, None] * d2
    arm = position - np.asarray(point_m, dtype=float) * units.length
    wrench = np.concatenate(
        [force.sum(axis=0) / units.force, np.cross(arm, force).sum(axis=0) / units.torque]
    )
    return wrench, len(points), max(0.0, -float(rows[:, 15].min())) / units.length


def jam_depth_geometric_m(hole_diameter_m: float, peg_diameter_m: float, tilt_rad: float) -> float:
    """Insertion length at which a rigidly tilted cylinder wedges in a round hole (m).

    Measured along the peg axis from the lowest tip point to the hole edge: (D − d·cosθ)/sinθ. A
    polygonal bore matches it when the tilt plane contains a face normal (across flats = D).

    Args:
        hole_diameter_m: hole diameter D (m).
        peg_diameter_m: peg diameter d (m).
        tilt_rad: tilt θ (rad), > 0.
    """
    return (hole_diameter_m - peg_diameter_m * math.cos(tilt_rad)) / math.sin(tilt_rad)


@functools.lru_cache(maxsize=8)
def _circle(n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """cos φ and sin φ at ``n_samples`` equal steps round the circle (cached, read-only)."""
    phi = 2.0 * math.pi * np.arange(n_samples) / n_samples
    out = np.cos(phi), np.sin(phi)
    for a in out:
        a.flags.writeable = False
    return out


@functools.lru_cache(maxsize=8)
def _bore_edge_points(hole: HoleGeometry, n_samples: int) -> np.ndarray:
    """The bore's top edges (the polygon at z = 0, hole frame), ``n_samples`` points per edge."""
    corners_angle = (2.0 * np.arange(hole.n_sides) + 1.0) * math.pi / hole.n_sides
    r_corner = hole.radius_m / math.cos(math.pi / hole.n_sides)
    corners = np.stack([r_corner * np.cos(corners_angle), r_corner * np.sin(corners_angle)], axis=1)
    t = np.linspace(0.0, 1.0, n_samples)[:, None]
    edges = [corners[i - 1] + t * (corners[i] - corners[i - 1]) for i in range(hole.n_sides)]
    pts = np.concatenate([np.hstack([e, np.zeros((n_samples, 1))]) for e in edges])
    pts.flags.writeable = False
    return pts


def peg_hole_overlap_m(
    peg: PegGeometry,
    tip_position_m: Sequence[float],
    peg_axis: Sequence[float],
    hole: HoleGeometry,
    hole_position_m: Sequence[float],
    n_samples: int = 720,
) -> float:
    """Geometric interpenetration of a peg and a polygonal hole, from the poses alone (m).

    The ground truth that ``contactDistance`` is compared with. Two kinds of overlap are measured:

    * peg surface points inside the wall material (below the top face and beyond a bore face): their
      depth is the smaller of the distance below the top face and the distance beyond the face;
    * the bore's top edges (the polygon at z = 0) inside the peg: the distance of the edge point to
      the peg's surface (cylinder side, chamfer cone, tip face).

    The hole is not rotated (hole frame = world axes shifted to ``hole_position_m``). The edge-chamfer
    of the hole and the hole's floor are ignored. Sampling is dense enough for sub-0.1 µm resolution on
    a 10 mm peg at tilts ≤ a few degrees.

    Args:
        peg: peg geometry.
        tip_position_m: world position of the tip centre (m).
        peg_axis: world unit vector of the peg axis, from the tip toward the grasp.
        hole: hole geometry.
        hole_position_m: world position of the hole frame origin (centre of the top surface) (m).
        n_samples: samples around the circumference and along each edge.

    Returns:
        The deepest overlap (m), 0 when the bodies are apart.
    """
    axis = np.asarray(peg_axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    tip = np.asarray(tip_position_m, dtype=float) - np.asarray(hole_position_m, dtype=float)
    e1 = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    r, c, length = peg.radius_m, peg.tip_chamfer_m, peg.length_m
    normals = hole.face_normals()
    r_hole = hole.radius_m

    # --- peg surface points in the wall material
    cos_phi, sin_phi = _circle(n_samples)
    radial = np.outer(cos_phi, e1) + np.outer(sin_phi, e2)  # (n, 3)
    s_grid = np.concatenate([np.linspace(0.0, c, 8) if c > 0 else [0.0], np.linspace(c, length, 200)])
    rho = np.where(s_grid < c, r - c + s_grid, r)
    # Only rings that can reach below the top face can overlap the wall: a ring's lowest point is at
    # least rho·√(1 − a_z²) below its centre. Dropping the others (with a margin far above rounding)
    # leaves the maximum unchanged and skips most of the ≈50 000 samples of a peg still above the hole.
    lean = math.sqrt(max(0.0, 1.0 - axis[2] * axis[2]))  # |radial_z| ≤ this for every φ
    lowest = tip[2] + s_grid * axis[2] - rho * lean
    keep = lowest < 1e-9
    s_grid, rho = s_grid[keep], rho[keep]
    surface = tip + s_grid[:, None, None] * axis + rho[:, None, None] * radial[None, :, :]  # (s, phi, 3)
    # the tip face (a disc of radius r − c), sampled in rings
    rings = np.linspace(0.0, r - c, 40)
    rings = rings[tip[2] - rings * lean < 1e-9]  # as above
    disc = tip + rings[:, None, None] * radial[None, :, :]
    pts = np.concatenate([surface.reshape(-1, 3), disc.reshape(-1, 3)])
    below = -pts[:, 2]  # depth below the top face
    inside = (below > 0.0) & (below < hole.depth_m)
    # A point nearer the axis than the bore's inscribed radius is beyond no face (n·p ≤ |p_xy| for the
    # unit horizontal face normals): its wall depth is negative and cannot raise the clipped maximum.
    reach = r_hole - 1e-9
    inside &= pts[:, 0] * pts[:, 0] + pts[:, 1] * pts[:, 1] > reach * reach
    beyond = (pts[inside] @ normals.T).max(axis=1) - r_hole  # beyond the nearest-exceeded face
    wall_depth = np.minimum(below[inside], beyond)
    overlap = float(wall_depth.max()) if wall_depth.size else 0.0

    # --- top edges of the bore inside the peg
    rel = _bore_edge_points(hole, n_samples) - tip
    s = rel @ axis
    dist_axis = np.linalg.norm(rel - np.outer(s, axis), axis=1)
    in_range = (s > 0.0) & (s < length)
    side = np.where(s < c, r - c + s, r) - dist_axis  # radial depth inside the side/cone
    side = np.where(s < c, side / math.sqrt(2.0), side)  # the cone's normal is at 45° to the radius
    depth_in_peg = np.minimum(np.minimum(side, s), length - s)
    depth_in_peg = depth_in_peg[in_range]
    if depth_in_peg.size:
        overlap = max(overlap, float(depth_in_peg.max()))
    return max(0.0, overlap)
