"""Free bodies and mesh files shared by every part type (the peg, the gear).

A held part is a free pybullet *base* body whose pybullet frame is its centre of mass; stiffrl
speaks of its *part frame* (its tip: the centre of the end that enters first, z toward the grasp),
``com_from_tip_m`` below the COM along the part's axis. :func:`get_tip_pose` and
:func:`reset_tip_pose` convert. Every argument is SI; the builders convert with the world's
:class:`~stiffrl.sim.units.Units`.

Convex pieces are written as OBJ text (:func:`rings_obj`, :func:`frustum_obj`) under
content-hashed names (:func:`write_unique`).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from stiffrl.sim._bullet import p
from stiffrl.sim.units import Units

#: Velocity clamp set on every body built here (m/s); Bullet's default is 100 simulator units/s.
MAX_VELOCITY_M_S = 100.0


def rings_obj(rings: Sequence[tuple[float, float]], n: int) -> str:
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


def frustum_obj(bottom_radius: float, top_radius: float, z0: float, z1: float, n: int) -> str:
    """OBJ text of a closed convex frustum about z (any length unit), ``n`` vertices per ring."""
    return rings_obj(((z0, bottom_radius), (z1, top_radius)), n)


def write_unique(directory: Path, stem: str, suffix: str, text: str) -> Path:
    """Write ``text`` under a content-hashed name.

    pybullet caches loaded files by path (``enableFileCaching``), so a reused path with new content
    would silently load the old geometry; a hash of the content makes a path mean one geometry.
    """
    digest = hashlib.sha1(text.encode()).hexdigest()[:16]
    path = directory / f"{stem}_{digest}{suffix}"
    path.write_text(text)
    return path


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
    com_position, com_orientation = tip_to_com(position_m, orientation_xyzw, com_from_tip_m)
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
    set_margin(client, body, units, collision_margin_m)
    return body


def tip_to_com(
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
    com, orientation = tip_to_com(position_m, orientation_xyzw, com_from_tip_m)
    p.resetBasePositionAndOrientation(
        body, (com * units.length).tolist(), orientation, physicsClientId=client
    )
    p.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=client)


def set_margin(client: int, body: int, units: Units, collision_margin_m: float | None) -> None:
    # Applies to every child of a compound base too (checked: box edges round by the new margin).
    if collision_margin_m is not None:
        p.changeDynamics(body, -1, collisionMargin=collision_margin_m * units.length, physicsClientId=client)
