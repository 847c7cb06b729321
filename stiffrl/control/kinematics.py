"""Forward kinematics, geometric Jacobian and Newton inverse kinematics of a serial revolute arm.

Pure Python/numpy (no pybullet): the chain is a frozen parameter object built once, in SI, and every
function takes the joint angles explicitly. The 1 kHz control loop calls :meth:`SerialChain.forward`
and :meth:`SerialChain.forward_jacobian` every tick, so both run in plain float arithmetic over
precomposed constants: numpy's per-call overhead on 3-vectors (≈1 µs per ``@`` or ``np.cross``) is
what made the prototype's numpy FK cost 68 µs. numpy is used only for the results and the one 6×6
linear solve of an IK step.

Conventions:
    * Lengths in metres, angles in radians, all vectors and matrices in the world frame unless named.
    * Every joint turns about the local z axis of its joint frame (URDF ``<axis xyz="0 0 1"/>``).
    * Jacobian rows are (vx, vy, vz, wx, wy, wz) of the tool centre point (TCP); ``v = J[:3] q̇`` is
      the velocity of the TCP point itself, so a wrench (force F at the TCP, torque T) maps to joint
      torques as ``τ = J[:3]ᵀ F + J[3:]ᵀ T``.
    * Quaternions are (x, y, z, w), pybullet's order; URDF ``rpy`` means R = Rz(yaw) Ry(pitch) Rx(roll).
    * Orientation error of R against a target R_des is the rotation vector of R_des Rᵀ (world frame).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffrl.kernels import KERNELS

__all__ = [
    "IKError",
    "SerialChain",
    "ik_solve",
    "ik_step",
    "matrix_to_quat",
    "matrix_to_rotvec",
    "orientation_error",
    "pose_error",
    "quat_to_matrix",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotvec_times_floats",
    "rotvec_to_matrix",
    "rpy_to_matrix",
]

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
FloatArray = NDArray[np.float64]

try:
    # numpy's LAPACK gufunc without np.linalg.solve's wrapper (errstate, type checks): 2.5 µs instead of
    # 12 µs on a 6×6 system, a tenth of the IK step. Private, so there is a public fallback in _solve.
    from numpy.linalg._umath_linalg import solve1 as _lapack_solve1
except ImportError:  # pragma: no cover - depends on numpy's internals
    _lapack_solve1 = None

_IDENTITY: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
# Kinds of fixed rotation in the FK loop, chosen from the exact zeros of the precomputed matrix.
_IDENTITY_ROT, _ROT_X, _GENERAL = 0, 1, 2
_ZERO3: Vec3 = (0.0, 0.0, 0.0)


class IKError(RuntimeError):
    """Inverse kinematics found no joint solution (unreachable target, no convergence, joint limits)."""


# ---------------------------------------------------------------------------------------------------
# Rotation helpers (float cores first, numpy wrappers below)
# ---------------------------------------------------------------------------------------------------


def _rpy_flat(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """Row-major R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return (
        cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
        sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
        -sp, cp * sr, cp * cr,
    )  # fmt: skip


def _matmul_flat(a: Sequence[float], b: Sequence[float]) -> tuple[float, ...]:
    """Row-major 3×3 product a·b (construction time only)."""
    return tuple(sum(a[3 * i + k] * b[3 * k + j] for k in range(3)) for i in range(3) for j in range(3))


def _matvec_flat(a: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    """Row-major 3×3 matrix times a 3-vector (construction time only)."""
    return (
        a[0] * v[0] + a[1] * v[1] + a[2] * v[2],
        a[3] * v[0] + a[4] * v[1] + a[5] * v[2],
        a[6] * v[0] + a[7] * v[1] + a[8] * v[2],
    )


def _quat_of(
    m00: float, m01: float, m02: float, m10: float, m11: float, m12: float, m20: float, m21: float, m22: float
) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w ≥ 0, of a rotation matrix (Shepperd's method: no cancellation)."""
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        x, y, z, w = (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        x, y, z, w = 0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s
    elif m11 >= m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        x, y, z, w = (m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        x, y, z, w = (m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s
    if w < 0.0:  # q and −q are the same rotation: return the one with w ≥ 0
        x, y, z, w = -x, -y, -z, -w
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


def _rotvec_of(
    m00: float, m01: float, m02: float, m10: float, m11: float, m12: float, m20: float, m21: float, m22: float
) -> tuple[float, float, float]:
    """Rotation vector (axis·angle, angle in [0, π]) of a rotation matrix.

    Goes through the quaternion, so it stays accurate at small angles (no acos) and at π (no division
    by sin θ).
    """
    x, y, z, w = _quat_of(m00, m01, m02, m10, m11, m12, m20, m21, m22)
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    k = 2.0 * math.atan2(n, w) / n
    return k * x, k * y, k * z


def _rotation_kind(r: Sequence[float]) -> int:
    """Which multiplication the FK loop needs for a fixed row-major rotation (exact zeros only)."""
    if tuple(r) == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0):
        return _IDENTITY_ROT
    if r[0] == 1.0 and r[1] == r[2] == r[3] == r[6] == 0.0:
        return _ROT_X
    return _GENERAL


def _as_matrix(R: ArrayLike) -> FloatArray:
    M = np.asarray(R, dtype=float)
    if M.shape != (3, 3):
        raise ValueError(f"expected a 3×3 rotation matrix, got shape {M.shape}")
    return M


def rot_x(angle: float) -> FloatArray:
    """Rotation matrix about the x axis by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> FloatArray:
    """Rotation matrix about the y axis by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> FloatArray:
    """Rotation matrix about the z axis by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(rpy: ArrayLike) -> FloatArray:
    """Rotation matrix of URDF roll-pitch-yaw angles (rad): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=float).reshape(3))
    return np.array(_rpy_flat(r, p, y)).reshape(3, 3)


def _rotvec_flat(wx: float, wy: float, wz: float) -> tuple[float, ...]:
    """Row-major rotation matrix (9 floats) of a rotation vector, by Rodrigues' formula."""
    th2 = wx * wx + wy * wy + wz * wz
    if th2 < 1e-12:  # Taylor series; the next terms are below 1e-24
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = 2.0 * math.sin(0.5 * th) ** 2 / th2  # = (1 − cos θ)/θ², without the cancellation
    # R = I + a [w]× + b [w]×²
    return (
        1.0 - b * (wy * wy + wz * wz), b * wx * wy - a * wz, b * wx * wz + a * wy,
        b * wx * wy + a * wz, 1.0 - b * (wx * wx + wz * wz), b * wy * wz - a * wx,
        b * wx * wz - a * wy, b * wy * wz + a * wx, 1.0 - b * (wx * wx + wy * wy),
    )  # fmt: skip


def rotvec_times_floats(wx: float, wy: float, wz: float, R: Sequence[float]) -> tuple[float, ...]:
    """Row-major ``rotvec_to_matrix((wx, wy, wz)) @ R`` for a row-major 3×3 ``R`` (9 floats).

    The 1 kHz loop's command orientation, without small numpy arrays (≈3 µs instead of 12 µs).
    """
    if KERNELS is not None:
        return KERNELS.rotvec_times(wx, wy, wz, R)
    return _rotvec_times_py(wx, wy, wz, R)


def _rotvec_times_py(wx: float, wy: float, wz: float, R: Sequence[float]) -> tuple[float, ...]:
    """The pure-Python reference of :func:`rotvec_times_floats` (the C kernel's specification)."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = _rotvec_flat(wx, wy, wz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    return (
        m00 * r00 + m01 * r10 + m02 * r20,
        m00 * r01 + m01 * r11 + m02 * r21,
        m00 * r02 + m01 * r12 + m02 * r22,
        m10 * r00 + m11 * r10 + m12 * r20,
        m10 * r01 + m11 * r11 + m12 * r21,
        m10 * r02 + m11 * r12 + m12 * r22,
        m20 * r00 + m21 * r10 + m22 * r20,
        m20 * r01 + m21 * r11 + m22 * r21,
        m20 * r02 + m21 * r12 + m22 * r22,
    )


def rotvec_to_matrix(rotvec: ArrayLike) -> FloatArray:
    """Rotation matrix of a rotation vector (axis × angle, rad), by Rodrigues' formula.

    Args:
        rotvec: (3,) rotation vector, rad.

    Returns:
        (3, 3) rotation matrix.
    """
    wx, wy, wz = (float(v) for v in np.asarray(rotvec, dtype=float).reshape(3))
    return np.array(_rotvec_flat(wx, wy, wz)).reshape(3, 3)


def matrix_to_rotvec(R: ArrayLike) -> FloatArray:
    """Rotation vector (axis × angle, angle in [0, π] rad) of a rotation matrix."""
    M = _as_matrix(R)
    return np.array(_rotvec_of(*M.ravel().tolist()))


def quat_to_matrix(quat: ArrayLike) -> FloatArray:
    """Rotation matrix of a quaternion in pybullet's (x, y, z, w) order (normalised first)."""
    x, y, z, w = (float(v) for v in np.asarray(quat, dtype=float).reshape(4))
    n = x * x + y * y + z * z + w * w
    if n == 0.0:
        raise ValueError("zero quaternion")
    s = 2.0 / n
    return np.array(
        [
            [1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) with w ≥ 0 of a rotation matrix (pybullet's order)."""
    M = _as_matrix(R)
    return np.array(_quat_of(*M.ravel().tolist()))


def orientation_error(R_des: ArrayLike, R: ArrayLike) -> FloatArray:
    """Rotation vector of R_des Rᵀ (rad, world frame): the rotation that takes R onto R_des."""
    A = _as_matrix(R_des)
    B = _as_matrix(R)
    return np.array(_rotvec_of(*(A @ B.T).ravel().tolist()))


def pose_error(pos_des: ArrayLike, R_des: ArrayLike, pos: ArrayLike, R: ArrayLike) -> FloatArray:
    """6-vector (position error m, orientation error rad) of a pose against a target, world frame."""
    e = np.empty(6)
    e[:3] = np.asarray(pos_des, dtype=float) - np.asarray(pos, dtype=float)
    e[3:] = orientation_error(R_des, R)
    return e


def _as_vec3(v: ArrayLike, name: str) -> Vec3:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name}: expected 3 numbers, got shape {a.shape}")
    x, y, z = a.tolist()
    return (x, y, z)


def _as_mat3(m: ArrayLike, name: str) -> Mat3:
    a = np.asarray(m, dtype=float)
    if a.shape != (3, 3):
        raise ValueError(f"{name}: expected a 3×3 matrix, got shape {a.shape}")
    if not np.allclose(a @ a.T, np.eye(3), atol=1e-9) or np.linalg.det(a) < 0:
        raise ValueError(f"{name}: not a rotation matrix")
    r0, r1, r2 = (tuple(row) for row in a.tolist())
    return (r0, r1, r2)  # type: ignore[return-value]


# ---------------------------------------------------------------------------------------------------
# Serial chain
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SerialChain:
    """Kinematic parameters of a serial chain of revolute joints, SI.

    Joint i's frame sits at ``joint_xyz[i]``, rotated by ``joint_rpy[i]``, in the (moving) frame of
    joint i−1 (the base frame for i = 0), exactly like a URDF ``<joint><origin>``; the joint turns
    about its frame's local z axis. The tool centre point (TCP) is ``tool_pos`` / ``tool_rot`` in the
    last joint's (flange) frame.

    Attributes:
        joint_xyz: per joint, the origin translation in the parent frame, m.
        joint_rpy: per joint, the origin rotation as URDF roll-pitch-yaw, rad.
        base_pos: position of the chain's base frame in the world, m.
        base_rot: rotation of the base frame in the world (3×3, nested tuples or array).
        tool_pos: TCP position in the flange (last joint) frame, m.
        tool_rot: TCP orientation in the flange frame (3×3).
        lower: per-joint lower limits, rad (−inf: none).
        upper: per-joint upper limits, rad (+inf: none).
        joint_names: optional names, for error messages.
    """

    joint_xyz: tuple[Vec3, ...]
    joint_rpy: tuple[Vec3, ...]
    base_pos: Vec3 = _ZERO3
    base_rot: Mat3 = _IDENTITY
    tool_pos: Vec3 = _ZERO3
    tool_rot: Mat3 = _IDENTITY
    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    joint_names: tuple[str, ...] = ()
    # Precomputed constants (not part of the chain's identity).
    _first: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _links: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)
    _reach: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = len(self.joint_xyz)
        if n == 0 or len(self.joint_rpy) != n:
            raise ValueError(
                f"joint_xyz ({n}) and joint_rpy ({len(self.joint_rpy)}) must be non-empty, equal"
            )
        # Normalise every field to tuples of floats, so the object is hashable and comparable.
        put = object.__setattr__
        put(self, "joint_xyz", tuple(_as_vec3(v, f"joint_xyz[{i}]") for i, v in enumerate(self.joint_xyz)))
        put(self, "joint_rpy", tuple(_as_vec3(v, f"joint_rpy[{i}]") for i, v in enumerate(self.joint_rpy)))
        put(self, "base_pos", _as_vec3(self.base_pos, "base_pos"))
        put(self, "base_rot", _as_mat3(self.base_rot, "base_rot"))
        put(self, "tool_pos", _as_vec3(self.tool_pos, "tool_pos"))
        put(self, "tool_rot", _as_mat3(self.tool_rot, "tool_rot"))
        lower = tuple(float(v) for v in self.lower) if self.lower is not None else (-math.inf,) * n
        upper = tuple(float(v) for v in self.upper) if self.upper is not None else (math.inf,) * n
        if len(lower) != n or len(upper) != n or any(lo > hi for lo, hi in zip(lower, upper, strict=True)):
            raise ValueError("lower/upper limits: one pair per joint with lower ≤ upper")
        put(self, "lower", lower)
        put(self, "upper", upper)
        put(self, "joint_names", tuple(self.joint_names))
        if self.joint_names and len(self.joint_names) != n:
            raise ValueError(f"{len(self.joint_names)} joint names for {n} joints")

        # Precompose: joint 0's frame in the world is constant (base ∘ origin_0). After joint i turns,
        # the next fixed transform is origin_{i+1}, and after the last joint it is the tool offset, so
        # the loop in _pose applies exactly one (Rz(q_i), fixed transform) pair per joint.
        base_r = [v for row in self.base_rot for v in row]
        fixed = [(xyz, _rpy_flat(*rpy)) for xyz, rpy in zip(self.joint_xyz, self.joint_rpy, strict=True)]
        bx, by, bz = _matvec_flat(base_r, fixed[0][0])
        first_r = _matmul_flat(base_r, fixed[0][1])
        put(self, "_first", (self.base_pos[0] + bx, self.base_pos[1] + by, self.base_pos[2] + bz, *first_r))
        tool = (self.tool_pos, tuple(v for row in self.tool_rot for v in row))
        put(self, "_links", tuple((_rotation_kind(r), *xyz, *r) for xyz, r in [*fixed[1:], tool]))
        # Upper bound on the TCP's distance from joint 0's origin: the sum of the offsets after it.
        put(self, "_reach", sum(math.hypot(*xyz) for xyz in [*self.joint_xyz[1:], self.tool_pos]))

    @property
    def num_joints(self) -> int:
        """Number of revolute joints."""
        return len(self.joint_xyz)

    @property
    def reach(self) -> float:
        """Upper bound on the TCP's distance from the first joint's origin, m."""
        return self._reach

    @property
    def shoulder(self) -> FloatArray:
        """World position of the first joint's origin (fixed, whatever q), m."""
        return np.array(self._first[:3])

    def with_tool(self, pos: ArrayLike, rot: ArrayLike | None = None) -> SerialChain:
        """A copy of this chain with another tool offset (TCP in the flange frame, m)."""
        return SerialChain(
            self.joint_xyz,
            self.joint_rpy,
            self.base_pos,
            self.base_rot,
            _as_vec3(pos, "pos"),
            _IDENTITY if rot is None else _as_mat3(rot, "rot"),
            self.lower,
            self.upper,
            self.joint_names,
        )

    def _kinematics(self, q: Sequence[float], jac: list[float] | None) -> tuple[float, ...]:
        """TCP pose as 12 floats (x, y, z, row-major R); fills ``jac`` with the Jacobian, column-major.

        The hot loop: locals only, one tuple unpack per joint, R and p as scalars, and the fixed
        rotations applied by kind (identity: nothing; about x: 12 products; general: 27), which
        halves the cost on URDF arms whose joint origins are all pure roll like the xArm6's.
        """
        px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._first
        cos, sin = math.cos, math.sin
        axes = []  # (origin, z axis) of each joint, for the Jacobian
        for qi, link in zip(q, self._links, strict=True):
            kind, tx, ty, tz, f00, f01, f02, f10, f11, f12, f20, f21, f22 = link
            if jac is not None:
                axes.append((px, py, pz, r02, r12, r22))
            c, s = cos(qi), sin(qi)
            # R ← R Rz(q): only the first two columns change.
            r00, r01 = r00 * c + r01 * s, r01 * c - r00 * s
            r10, r11 = r10 * c + r11 * s, r11 * c - r10 * s
            r20, r21 = r20 * c + r21 * s, r21 * c - r20 * s
            # p ← p + R t, then R ← R F: the next joint's (or the tool's) fixed transform.
            if tx or ty or tz:
                px += r00 * tx + r01 * ty + r02 * tz
                py += r10 * tx + r11 * ty + r12 * tz
                pz += r20 * tx + r21 * ty + r22 * tz
            if kind == _ROT_X:  # F = Rx(α): f11 = f22 = cos α, f21 = −f12 = sin α
                r01, r02 = r01 * f11 + r02 * f21, r02 * f22 + r01 * f12
                r11, r12 = r11 * f11 + r12 * f21, r12 * f22 + r11 * f12
                r21, r22 = r21 * f11 + r22 * f21, r22 * f22 + r21 * f12
            elif kind == _GENERAL:
                r00, r01, r02 = (
                    r00 * f00 + r01 * f10 + r02 * f20,
                    r00 * f01 + r01 * f11 + r02 * f21,
                    r00 * f02 + r01 * f12 + r02 * f22,
                )
                r10, r11, r12 = (
                    r10 * f00 + r11 * f10 + r12 * f20,
                    r10 * f01 + r11 * f11 + r12 * f21,
                    r10 * f02 + r11 * f12 + r12 * f22,
                )
                r20, r21, r22 = (
                    r20 * f00 + r21 * f10 + r22 * f20,
                    r20 * f01 + r21 * f11 + r22 * f21,
                    r20 * f02 + r21 * f12 + r22 * f22,
                )
        if jac is not None:
            extend = jac.extend
            for ox, oy, oz, zx, zy, zz in axes:
                dx, dy, dz = px - ox, py - oy, pz - oz
                extend((zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx, zx, zy, zz))
        return px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22

    def forward(
        self, q: ArrayLike, out_pos: FloatArray | None = None, out_rot: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """TCP pose in the world frame.

        Args:
            q: (n,) joint angles, rad.
            out_pos: optional (3,) array to write the position into (avoids an allocation).
            out_rot: optional (3, 3) C-contiguous array to write the rotation into.

        Returns:
            (pos (3,) m, R (3, 3)); the ``out_*`` arrays when given.
        """
        if KERNELS is not None:
            a = np.empty(12)
            KERNELS.kinematics(self._first, self._links, q, a, False)
        else:
            a = np.array(self._kinematics(_floats(q), None))
        if out_pos is None and out_rot is None:
            return a[:3], a[3:].reshape(3, 3)  # one allocation, two views
        return _pose_arrays(a, out_pos, out_rot)

    def forward_jacobian(
        self,
        q: ArrayLike,
        out_pos: FloatArray | None = None,
        out_rot: FloatArray | None = None,
        out_jac: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """TCP pose and the geometric Jacobian at the TCP, world frame.

        Args:
            q: (n,) joint angles, rad.
            out_pos: optional (3,) output array for the position, m.
            out_rot: optional (3, 3) C-contiguous output array for the rotation.
            out_jac: optional (6, n) C-contiguous output array for the Jacobian.

        Returns:
            (pos (3,) m, R (3, 3), J (6, n)): rows (vx, vy, vz) in m/rad and (wx, wy, wz) in rad/rad.
            Without ``out_*`` arrays the three are views of one fresh buffer and J is
            Fortran-ordered.
        """
        # One allocation, three views. J is the transpose of the column-major buffer, so it is
        # Fortran-ordered; numpy treats it like any (6, n) array.
        buf = np.empty(6 * self.num_joints + 12)
        self.forward_jacobian_into(q, buf)
        pos, rot, jac = fk_views(buf, self.num_joints)
        if out_pos is not None:
            out_pos[...] = pos
            pos = out_pos
        if out_rot is not None:
            out_rot[...] = rot
            rot = out_rot
        if out_jac is not None:
            out_jac[...] = jac
            jac = out_jac
        return pos, rot, jac

    def forward_jacobian_into(self, q: ArrayLike, buf: FloatArray) -> None:
        """:meth:`forward_jacobian` into one caller-owned float64 buffer of 6n + 12: the Jacobian
        column-major, then the position and the row-major rotation (views: :func:`fk_views`).
        The 1 kHz loop's form: nothing is allocated."""
        if KERNELS is not None:
            KERNELS.kinematics(self._first, self._links, q, buf, True)
            return
        jac: list[float] = []
        jac.extend(self._kinematics(_floats(q), jac))
        buf[:] = jac


def fk_views(buf: FloatArray, n_joints: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(position (3,), rotation (3, 3), Jacobian (6, n)) views of a
    :meth:`SerialChain.forward_jacobian_into` buffer."""
    m = 6 * n_joints
    return buf[m : m + 3], buf[m + 3 :].reshape(3, 3), buf[:m].reshape(-1, 6).T


def _floats(q: ArrayLike) -> Sequence[float]:
    # Python floats: arithmetic on numpy scalars is several times slower.
    return q.tolist() if isinstance(q, np.ndarray) else q  # type: ignore[return-value]


def _pose_arrays(
    x: FloatArray, out_pos: FloatArray | None, out_rot: FloatArray | None
) -> tuple[FloatArray, FloatArray]:
    if out_pos is None:
        out_pos = np.array(x[:3])
    else:
        out_pos[...] = x[:3]
    if out_rot is None:
        out_rot = np.array(x[3:]).reshape(3, 3)
    else:
        out_rot.reshape(-1)[...] = x[3:]
    return out_pos, out_rot


# ---------------------------------------------------------------------------------------------------
# Inverse kinematics
# ---------------------------------------------------------------------------------------------------


def ik_step(
    chain: SerialChain,
    q: ArrayLike,
    pos_des: ArrayLike,
    R_des: ArrayLike,
    damping: float = 0.0,
    fk: tuple[FloatArray, FloatArray, FloatArray] | None = None,
) -> FloatArray:
    """One Newton (or damped-least-squares) step of inverse kinematics from q.

    ``q_new = q + J⁻¹ e`` (damping 0) or ``q + Jᵀ (J Jᵀ + λ² I)⁻¹ e`` (damping λ), with
    e = (pos_des − pos, rotvec(R_des Rᵀ)) and J the geometric Jacobian, both at q. Taken from the
    *measured* q with a command a few µm away, one step is accurate to the square of the step
    (≈1e-11 m for 5 µm), far better than pybullet's ``calculateInverseKinematics`` (DESIGN §3).

    Args:
        chain: the arm.
        q: (n,) joint angles to step from, rad.
        pos_des: (3,) target TCP position, m.
        R_des: (3, 3) target TCP orientation.
        damping: λ of damped least squares (0: plain Newton). Mixes units (m and rad): a λ of
            1e-3 regularises near singularities without visibly biasing µm-scale steps.
        fk: ``chain.forward_jacobian(q)`` if the caller already has it this tick (saves its cost).

    Returns:
        (n,) new joint angles, rad.

    Raises:
        IKError: the Jacobian is singular and ``damping`` is 0.
    """
    if fk is None:
        fk = chain.forward_jacobian(q)
    pos, R, J = fk
    if KERNELS is not None:
        e: Sequence[float] = KERNELS.pose_error(pos_des, _flat9(R_des), pos, R)
    else:
        x = (*pos.tolist(), *R.reshape(-1).tolist())
        e = _pose_error_floats(_floats(pos_des), np.asarray(R_des, dtype=float).reshape(-1).tolist(), x)
    if damping == 0.0:
        dq = _solve(J, e)
    else:
        A = J @ J.T
        A[np.diag_indices_from(A)] += damping * damping
        dq = J.T @ _solve(A, e)
    return np.asarray(q, dtype=float) + dq


def _flat9(R: ArrayLike) -> Sequence[float] | FloatArray:
    """A rotation as 9 row-major numbers: a flat tuple/list as given, an array made contiguous."""
    if isinstance(R, (tuple, list)) and len(R) == 9:
        return R
    return np.ascontiguousarray(R, dtype=float).reshape(9)


def _pose_error_floats(
    p: Sequence[float], d: Sequence[float], x: Sequence[float]
) -> tuple[float, float, float, float, float, float]:
    """(position error, rotvec(D Rᵀ)) from a target (p, row-major D) and a pose x (12 floats)."""
    d00, d01, d02, d10, d11, d12, d20, d21, d22 = d
    px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22 = x
    wx, wy, wz = _rotvec_of(
        d00 * r00 + d01 * r01 + d02 * r02,
        d00 * r10 + d01 * r11 + d02 * r12,
        d00 * r20 + d01 * r21 + d02 * r22,
        d10 * r00 + d11 * r01 + d12 * r02,
        d10 * r10 + d11 * r11 + d12 * r12,
        d10 * r20 + d11 * r21 + d12 * r22,
        d20 * r00 + d21 * r01 + d22 * r02,
        d20 * r10 + d21 * r11 + d22 * r12,
        d20 * r20 + d21 * r21 + d22 * r22,
    )
    return p[0] - px, p[1] - py, p[2] - pz, wx, wy, wz


def _solve(A: FloatArray, b: ArrayLike) -> FloatArray:
    """A⁻¹ b, raising IKError when A is singular."""
    if _lapack_solve1 is not None:
        try:
            x = _lapack_solve1(A, np.array(b))
        except RuntimeWarning:  # singular A while warnings are errors
            x = None
        # a singular A gives nan (and a RuntimeWarning), not an exception
        if x is not None and math.isfinite(sum(x.tolist())):
            return x
    # Slow path, and the error message: np.linalg.solve raises LinAlgError on a singular matrix.
    try:
        return np.linalg.solve(A, np.array(b))
    except np.linalg.LinAlgError as err:
        raise IKError("singular Jacobian (the arm is at a kinematic singularity)") from err


def ik_solve(
    chain: SerialChain,
    q0: ArrayLike,
    pos: ArrayLike,
    R: ArrayLike,
    tol: float = 1e-10,
    max_iter: int = 50,
    max_joint_step: float = 0.5,
) -> FloatArray:
    """Joint angles that put the TCP at a pose, by Newton iteration from q0.

    Converges to the solution in the branch (elbow, wrist) q0 lies in. Each step's largest joint
    change is clipped to ``max_joint_step`` so a far start cannot jump branches wildly.

    Args:
        chain: the arm.
        q0: (n,) starting joint angles, rad (e.g. a home configuration near the target).
        pos: (3,) target TCP position, m.
        R: (3, 3) target TCP orientation.
        tol: convergence threshold on both the position error norm (m) and the orientation error
            norm (rad).
        max_iter: Newton iterations before giving up.
        max_joint_step: largest joint change per iteration, rad.

    Returns:
        (n,) joint angles, rad, within the chain's joint limits.

    Raises:
        IKError: the target is beyond the chain's reach, the iteration did not converge (unreachable
            pose, singularity) or the solution violates a joint limit.
    """
    target = np.asarray(pos, dtype=float)
    R_des = _as_matrix(R)
    dist = float(np.linalg.norm(target - chain.shoulder))
    if dist > chain.reach:
        raise IKError(
            f"target {np.array2string(target, precision=4)} m is {dist:.4f} m from the first joint, "
            f"beyond the arm's reach of {chain.reach:.4f} m"
        )
    q = np.array(q0, dtype=float)
    if q.shape != (chain.num_joints,):
        raise ValueError(f"q0: expected {chain.num_joints} joint angles, got shape {q.shape}")
    err_p = err_o = math.inf
    for _ in range(max_iter):
        p, Rq, J = chain.forward_jacobian(q)
        e = pose_error(target, R_des, p, Rq)
        err_p, err_o = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if err_p < tol and err_o < tol:
            _check_limits(chain, q)
            return q
        dq = _solve(J, e)
        biggest = float(np.max(np.abs(dq)))
        if biggest > max_joint_step:
            dq *= max_joint_step / biggest
        q += dq
    raise IKError(
        f"no convergence in {max_iter} iterations: position error {err_p:.3e} m, "
        f"orientation error {err_o:.3e} rad (target unreachable in this branch?)"
    )


def _check_limits(chain: SerialChain, q: FloatArray) -> None:
    assert chain.lower is not None and chain.upper is not None  # set by __post_init__
    for i, (v, lo, hi) in enumerate(zip(q.tolist(), chain.lower, chain.upper, strict=True)):
        if not lo <= v <= hi:
            name = chain.joint_names[i] if chain.joint_names else f"joint {i}"
            raise IKError(f"solution violates the limits of {name}: {v:.4f} rad not in [{lo:.4f}, {hi:.4f}]")
