"""The compliant grasp: the held part hangs on the tool through a 6-DOF spring-damper.

A rigid weld made impacts unphysical (DESIGN §3, fourth round: 235–633 N single-step spikes); a real
gripper's fingers and pads are compliant. The part is a free body; every physics step the spring-damper
wrench between the part's centre of mass and its rest point on the tool is applied to the part and,
equal and opposite, to the tool link. The wrist F/T sensor between flange and gripper measures exactly
this wrench (the gripper itself is massless here), so it is also the sensor's raw signal.

The spring is explicit (computed from the state before the step), so the torsion stiffness is limited
by the part's small axial inertia: √(k/I)·dt must stay well below 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stiffrl.control.kinematics import matrix_to_quat
from stiffrl.kernels import KERNELS
from stiffrl.sim._bullet import p
from stiffrl.sim.units import Units


@dataclass(frozen=True)
class GraspParams:
    """Spring-damper constants of the grasp, SI.

    :param k_trans: translational stiffness (N/m), isotropic.
    :param zeta_trans: translational damping ratio (with the part's mass).
    :param k_tilt: stiffness about the part's x and y axes (Nm/rad).
    :param zeta_tilt: damping ratio about x and y (with the part's transverse inertia).
    :param k_torsion: stiffness about the part's axis (Nm/rad).
    :param zeta_torsion: damping ratio about the axis.
    """

    k_trans: float
    zeta_trans: float
    k_tilt: float
    zeta_tilt: float
    k_torsion: float
    zeta_torsion: float


class CompliantGrasp:
    """Spring-damper between a tool link of the arm and a free part body.

    The rest pose of the part in the tool frame is (``rest_pos_tool``, ``rest_rot_tool``), for its
    centre of mass. All public quantities are SI, world frame.
    """

    def __init__(
        self,
        client: int,
        units: Units,
        arm: int,
        tool_link: int,
        part: int,
        params: GraspParams,
        mass_kg: float,
        inertia_diag_kg_m2: tuple[float, float, float],
        rest_pos_tool: np.ndarray,
        rest_rot_tool: np.ndarray,
    ) -> None:
        self.client, self.units, self.arm, self.tool_link, self.part = client, units, arm, tool_link, part
        self.params = params
        self.rest_pos_tool = np.asarray(rest_pos_tool, dtype=float)
        self.rest_rot_tool = np.asarray(rest_rot_tool, dtype=float)
        self.k_t = params.k_trans
        self.c_t = 2.0 * params.zeta_trans * math.sqrt(params.k_trans * mass_kg)
        ix, iy, iz = inertia_diag_kg_m2
        self.k_r = np.array([params.k_tilt, params.k_tilt, params.k_torsion])
        self.c_r = 2.0 * np.array(
            [
                params.zeta_tilt * math.sqrt(params.k_tilt * ix),
                params.zeta_tilt * math.sqrt(params.k_tilt * iy),
                params.zeta_torsion * math.sqrt(params.k_torsion * iz),
            ]
        )
        dt_limit = [2.0 * math.sqrt(i / k) for i, k in zip((ix, iy, iz), self.k_r, strict=True)]
        self.stability_dt_limit_s = min(dt_limit)
        #: The last wrench applied to the part: force (3,) N and torque (3,) Nm about its COM.
        self.wrench = np.zeros(6)
        #: The point (world, m) at which :attr:`wrench` acts: the part's COM at the last step.
        self.point = np.zeros(3)
        self._fl = units.force
        self._tl = units.torque
        self._ll = units.length
        self._rest_pos = tuple(float(v) for v in self.rest_pos_tool)
        self._rest_quat = tuple(float(v) for v in matrix_to_quat(self.rest_rot_tool))
        self._kr = tuple(float(v) for v in self.k_r)
        self._cr = tuple(float(v) for v in self.c_r)
        #: the compiled step's constants (stiffrl.kernels), in the order stiffrl/_kernels.c reads them
        self._kparams = (
            1.0 / self._ll, *self._rest_pos, *self._rest_quat, self.k_t, self.c_t, *self._kr, *self._cr,
            self._fl, self._tl,
        )  # fmt: skip

    def part_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Part COM position (m), rotation (3×3), linear (m/s) and angular (rad/s) velocity."""
        c = self.client
        pos, quat = p.getBasePositionAndOrientation(self.part, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.part, physicsClientId=c)
        rot = np.array(p.getMatrixFromQuaternion(quat), dtype=float).reshape(3, 3)
        inv = 1.0 / self._ll
        return np.array(pos) * inv, rot, np.array(lin) * inv, np.array(ang)

    def apply(self) -> np.ndarray:
        """Compute the spring-damper wrench from the current state, apply it, return it (SI).

        Call once before every ``stepSimulation`` (external forces are cleared after each step).
        This runs 1000 times per simulated second: plain float arithmetic on pybullet's tuples
        (quaternions for the orientation error), no small numpy arrays.
        """
        c = self.client
        # positional arguments (computeLinkVelocity=1, computeForwardKinematics=1, physicsClientId):
        # pybullet parses them ≈0.5 µs faster than keywords, and these calls run every tick
        ls = p.getLinkState(self.arm, self.tool_link, 1, 1, c)
        pos, qp = p.getBasePositionAndOrientation(self.part, c)
        lin, ang = p.getBaseVelocity(self.part, c)
        spring_damper = spring_damper_py if KERNELS is None else KERNELS.grasp
        fs, ts = spring_damper(
            ls[0], ls[1], ls[6], ls[7], pos, qp, lin, ang, self._kparams, self.wrench, self.point
        )
        self._push(fs, ts, pos)
        return self.wrench

    def _push(self, fs: tuple[float, ...], ts: tuple[float, ...], pos: tuple[float, ...]) -> None:
        """Apply force ``fs`` at ``pos`` and torque ``ts`` (simulator units, world) to the part and
        their opposites to the tool link."""
        c, world, arm, tool = self.client, p.WORLD_FRAME, self.arm, self.tool_link
        p.applyExternalForce(self.part, -1, fs, pos, world, c)
        p.applyExternalTorque(self.part, -1, ts, world, c)
        p.applyExternalForce(arm, tool, (-fs[0], -fs[1], -fs[2]), pos, world, c)
        p.applyExternalTorque(arm, tool, (-ts[0], -ts[1], -ts[2]), world, c)


def spring_damper_py(
    tool_pos: Sequence[float],
    tool_quat: Sequence[float],
    tool_lin: Sequence[float],
    tool_ang: Sequence[float],
    pos: Sequence[float],
    qp: Sequence[float],
    lin: Sequence[float],
    ang: Sequence[float],
    params: Sequence[float],
    wrench_out: np.ndarray,
    point_out: np.ndarray,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The grasp's spring-damper from pybullet's raw state (simulator units), in plain floats.

    The tool link's COM pose and velocity (``getLinkState`` 0, 1, 6, 7; its COM is its frame origin)
    and the part's base pose and velocity; ``params`` as :attr:`CompliantGrasp._kparams`. Writes the
    wrench on the part (SI, torque about its COM) and the COM (m) to the outputs; returns the force and
    torque in simulator units. The specification of the C kernel ``stiffrl._kernels.grasp``.
    """
    inv = params[0]
    rx, ry, rz = params[1:4]
    rest_quat = params[4:8]
    k, cd = params[8], params[9]
    k0, k1, k2 = params[10:13]
    c0, c1, c2 = params[13:16]
    fl, tl = params[16], params[17]
    # tool: COM (= frame origin for the tool link) position, orientation, velocities
    tx, ty, tz = tool_pos[0] * inv, tool_pos[1] * inv, tool_pos[2] * inv
    qt = tool_quat
    vtx, vty, vtz = tool_lin[0] * inv, tool_lin[1] * inv, tool_lin[2] * inv
    wtx, wty, wtz = tool_ang
    rt = _quat_to_rot(qt)
    # rest point of the part's COM on the tool, and its velocity
    ax = tx + rt[0] * rx + rt[1] * ry + rt[2] * rz
    ay = ty + rt[3] * rx + rt[4] * ry + rt[5] * rz
    az = tz + rt[6] * rx + rt[7] * ry + rt[8] * rz
    dx, dy, dz = ax - tx, ay - ty, az - tz
    vax = vtx + wty * dz - wtz * dy
    vay = vty + wtz * dx - wtx * dz
    vaz = vtz + wtx * dy - wty * dx
    px, py, pz = pos[0] * inv, pos[1] * inv, pos[2] * inv
    fx = -k * (px - ax) - cd * (lin[0] * inv - vax)
    fy = -k * (py - ay) - cd * (lin[1] * inv - vay)
    fz = -k * (pz - az) - cd * (lin[2] * inv - vaz)
    # orientation error of the part against its rest orientation q_ref = q_tool ⊗ q_rest
    q_ref = _quat_mul(qt, rest_quat)
    ex, ey, ez = _rotvec_of_quat(_quat_mul(qp, _quat_conj(q_ref)))  # world frame
    rp = _quat_to_rot(qp)
    # to the part's frame: e_local = R_pᵀ e, ω_rel,local = R_pᵀ (ω_p − ω_t)
    ox, oy, oz = ang[0] - wtx, ang[1] - wty, ang[2] - wtz
    el0 = rp[0] * ex + rp[3] * ey + rp[6] * ez
    el1 = rp[1] * ex + rp[4] * ey + rp[7] * ez
    el2 = rp[2] * ex + rp[5] * ey + rp[8] * ez
    wl0 = rp[0] * ox + rp[3] * oy + rp[6] * oz
    wl1 = rp[1] * ox + rp[4] * oy + rp[7] * oz
    wl2 = rp[2] * ox + rp[5] * oy + rp[8] * oz
    m0 = -k0 * el0 - c0 * wl0
    m1 = -k1 * el1 - c1 * wl1
    m2 = -k2 * el2 - c2 * wl2
    mx = rp[0] * m0 + rp[1] * m1 + rp[2] * m2
    my = rp[3] * m0 + rp[4] * m1 + rp[5] * m2
    mz = rp[6] * m0 + rp[7] * m1 + rp[8] * m2
    wrench_out[:] = (fx, fy, fz, mx, my, mz)
    point_out[:] = (px, py, pz)
    return (fx * fl, fy * fl, fz * fl), (mx * tl, my * tl, mz * tl)


def _quat_to_rot(q: tuple[float, ...]) -> tuple[float, ...]:
    """Row-major rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return (
        1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
        2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
        2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy),
    )  # fmt: skip


def _quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """Hamilton product a ⊗ b of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _quat_conj(q: tuple[float, ...]) -> tuple[float, float, float, float]:
    return (-q[0], -q[1], -q[2], q[3])


def _rotvec_of_quat(q: tuple[float, ...]) -> tuple[float, float, float]:
    """Rotation vector (axis × angle, angle in [0, π]) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    if w < 0.0:  # the same rotation, the short way round
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)
