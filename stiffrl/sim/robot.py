"""The xArm6 in pybullet: a torque-controlled six-joint arm with a wrist tool link and a TCP frame.

The arm is loaded from pybullet_data's ``xarm/xarm6_robot.urdf``, rewritten to a temporary file
(DESIGN §3, second and fifth rounds):

* inertia tensors replaced by their diagonals: the shipped ones are not positive definite, and
  pybullet silently zeroes links 2–3 and its IK / mass-matrix functions fail;
* a fixed ``tool`` link after ``link6`` (the wrist F/T sensor between flange and gripper), whose
  inertial origin is at its joint, because pybullet expresses constraint frames and external-force
  points relative to a link's centre of mass; then a fixed ``tcp`` frame at the tool offset;
* every length (and the visual mesh scale) multiplied by ``units.length``, every inertia and joint
  effort limit by ``units.inertia`` / ``units.torque``; masses unchanged; URDF joint damping and
  friction removed; collision shapes dropped (only the held part touches the scene), visuals
  optional with absolute mesh paths.

All public methods take and return SI (m, rad, N, Nm, kg·m²); only this module sees simulator units.
The kinematic model (:attr:`XArm6.chain`) is parsed from the same rewritten URDF, in SI.
"""

from __future__ import annotations

import math
import os
import tempfile
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffrl.control.kinematics import (
    IKError,
    SerialChain,
    ik_solve,
    rot_x,
    rpy_to_matrix,
)
from stiffrl.kernels import KERNELS
from stiffrl.sim._bullet import p as pb
from stiffrl.sim._bullet import pybullet_data
from stiffrl.sim.units import SI, Units

__all__ = ["HOME_Q", "ToolSpec", "XArm6", "chain_from_urdf", "xarm6_urdf"]

FloatArray = NDArray[np.float64]

#: A home configuration, rad: elbow up, tool pointing down, TCP at ≈ (0.35, 0, 0.20) m with the default
#: tool, 0.1 m above the task's hole at (0.35, 0, 0.10) m. The start of
#: :meth:`XArm6.start_configuration`'s IK.
HOME_Q: tuple[float, ...] = (0.0, -0.19, -0.49, 0.0, 0.67, 0.0)

_URDF = os.path.join("xarm", "xarm6_robot.urdf")
_ARM_JOINTS = ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
_FLANGE_LINK = "link6"
TOOL_LINK = "tool"
TCP_LINK = "tcp"


@dataclass(frozen=True)
class ToolSpec:
    """What is bolted to the flange: the wrist F/T sensor and gripper as one rigid ``tool`` link.

    The tool link's frame is the flange frame (the sensor's measuring frame), and its centre of mass
    is placed there too (pybullet measures constraint and force points from the COM).

    Attributes:
        mass: tool mass, kg (assumption: sensor + gripper as one small lump).
        inertia: principal moments about the tool frame's axes, kg·m².
        tcp_xyz: tool centre point in the tool (flange) frame, m — where the held part's tip is.
        tcp_rpy: TCP frame orientation in the tool frame, URDF roll-pitch-yaw, rad.
    """

    mass: float = 0.05
    inertia: tuple[float, float, float] = (1e-5, 1e-5, 1e-5)
    tcp_xyz: tuple[float, float, float] = (0.0, 0.0, 0.04)
    tcp_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.mass <= 0 or min(self.inertia) <= 0:
            raise ValueError("ToolSpec: mass and inertia must be positive")


# ---------------------------------------------------------------------------------------------------
# URDF rewriting and parsing
# ---------------------------------------------------------------------------------------------------


def _floats(text: str | None, n: int = 3) -> list[float]:
    vals = [float(v) for v in (text or " ".join(["0"] * n)).split()]
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return vals


def _fmt(vals: Sequence[float]) -> str:
    return " ".join(repr(float(v)) for v in vals)  # repr: the shortest exact decimal of each float


def _xarm6_si_tree(tool: ToolSpec) -> ET.Element:
    """The cleaned xArm6 URDF in SI, with the tool and TCP links, as an XML tree."""
    data = pybullet_data.getDataPath()
    root = ET.parse(os.path.join(data, _URDF)).getroot()
    for tag in ("gazebo", "transmission"):  # ROS-only blocks
        for el in root.findall(tag):
            root.remove(el)
    for link in root.findall("link"):
        for col in link.findall("collision"):
            link.remove(col)
        for mesh in link.iter("mesh"):
            mesh.set(
                "filename", mesh.get("filename", "").replace("package://", data + os.sep + "xarm" + os.sep)
            )
        inertia = link.find("inertial/inertia")
        if inertia is not None:
            # The shipped tensors are not positive definite: keep the (positive) diagonal only.
            for off in ("ixy", "ixz", "iyz"):
                inertia.set(off, "0")
    for joint in root.findall("joint"):
        for dyn in joint.findall("dynamics"):  # damping 1, friction 1: the loop models neither
            joint.remove(dyn)

    ixx, iyy, izz = tool.inertia
    tool_xml = f"""
    <joint name="ft_sensor_joint" type="fixed">
      <parent link="{_FLANGE_LINK}"/><child link="{TOOL_LINK}"/><origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>
    <link name="{TOOL_LINK}">
      <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{tool.mass!r}"/>
        <inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/></inertial>
    </link>
    <joint name="tcp_joint" type="fixed">
      <parent link="{TOOL_LINK}"/><child link="{TCP_LINK}"/>
      <origin xyz="{_fmt(tool.tcp_xyz)}" rpy="{_fmt(tool.tcp_rpy)}"/>
    </joint>
    <link name="{TCP_LINK}">
      <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    </link>"""
    for el in ET.fromstring(f"<robot>{tool_xml}</robot>"):
        root.append(el)
    return root


def _scale_tree(root: ET.Element, units: Units, visuals: bool) -> ET.Element:
    """A copy of an SI URDF tree in simulator units (lengths, inertias, effort limits)."""
    root = ET.fromstring(ET.tostring(root))
    s = units.length
    for origin in root.iter("origin"):
        origin.set("xyz", _fmt([v * s for v in _floats(origin.get("xyz"))]))
    for link in root.findall("link"):
        for vis in link.findall("visual"):
            if not visuals:
                link.remove(vis)
                continue
            for mesh in vis.iter("mesh"):
                mesh.set("scale", _fmt([v * s for v in _floats(mesh.get("scale", "1 1 1"))]))
        inertia = link.find("inertial/inertia")
        if inertia is not None:
            for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                inertia.set(key, repr(float(inertia.get(key, "0")) * units.inertia))
    for limit in root.iter("limit"):
        # pybullet takes the URDF effort as the joint's force limit: it is a torque in sim units.
        if "effort" in limit.attrib:
            limit.set("effort", repr(float(limit.get("effort", "0")) * units.torque))
    return root


def xarm6_urdf(units: Units = SI, tool: ToolSpec | None = None, visuals: bool = False) -> str:
    """The rewritten xArm6 URDF text (see the module docstring) in the given units."""
    return ET.tostring(_scale_tree(_xarm6_si_tree(tool or ToolSpec()), units, visuals), encoding="unicode")


def _transform(xyz: Sequence[float], rpy: Sequence[float]) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = xyz
    return T


def chain_from_urdf(
    urdf: str | ET.Element,
    tip_link: str,
    base_pos: ArrayLike = (0.0, 0.0, 0.0),
    base_rot: ArrayLike | None = None,
    length_scale: float = 1.0,
) -> SerialChain:
    """The :class:`SerialChain` from a URDF's root link to ``tip_link``, in SI.

    Fixed joints before the first revolute joint go into the base pose, those after the last one
    into the tool offset. Every revolute joint must turn about its local z axis.

    Args:
        urdf: URDF text or parsed root element.
        tip_link: the link whose frame is the chain's TCP.
        base_pos: world position of the URDF's root link, m.
        base_rot: world rotation of the root link (3×3; identity if None).
        length_scale: the URDF's length units per metre (its lengths are divided by it).

    Returns:
        The chain, SI.

    Raises:
        ValueError: the tip is not found, a joint is not revolute about z, or a fixed joint sits
            between two revolute joints.
    """
    root = ET.fromstring(urdf) if isinstance(urdf, str) else urdf
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}  # type: ignore[union-attr]
    path: list[ET.Element] = []
    link = tip_link
    while link in by_child:
        path.append(by_child[link])
        link = by_child[link].find("parent").get("link")  # type: ignore[union-attr]
    if not path:
        raise ValueError(f"link {tip_link!r} is not the child of any joint in the URDF")
    path.reverse()

    base = _transform(np.asarray(base_pos, dtype=float), (0, 0, 0))
    if base_rot is not None:
        base[:3, :3] = np.asarray(base_rot, dtype=float)
    tool = np.eye(4)
    after_last = False  # a fixed joint came after a revolute one
    xyzs, rpys, lower, upper, names = [], [], [], [], []
    for joint in path:
        origin = joint.find("origin")
        xyz = [v / length_scale for v in _floats(origin.get("xyz") if origin is not None else None)]
        rpy = _floats(origin.get("rpy") if origin is not None else None)
        kind = joint.get("type")
        if kind in ("revolute", "continuous"):
            if after_last:
                raise ValueError(f"fixed joint before {joint.get('name')!r}: not supported between joints")
            axis = _floats(joint.find("axis").get("xyz") if joint.find("axis") is not None else "1 0 0")
            if axis != [0.0, 0.0, 1.0]:
                raise ValueError(f"joint {joint.get('name')!r} turns about {axis}, not its local z axis")
            xyzs.append(xyz)
            rpys.append(rpy)
            names.append(joint.get("name", ""))
            lim = joint.find("limit")
            lo = float(lim.get("lower", "-inf")) if lim is not None and kind == "revolute" else -math.inf
            hi = float(lim.get("upper", "inf")) if lim is not None and kind == "revolute" else math.inf
            lower.append(lo)
            upper.append(hi)
        elif kind == "fixed":
            if xyzs:
                tool = tool @ _transform(xyz, rpy)
                after_last = True
            else:
                base = base @ _transform(xyz, rpy)
        else:
            raise ValueError(f"joint {joint.get('name')!r} of type {kind!r} is not supported")
    return SerialChain(
        joint_xyz=tuple(tuple(v) for v in xyzs),  # type: ignore[arg-type]
        joint_rpy=tuple(tuple(v) for v in rpys),  # type: ignore[arg-type]
        base_pos=tuple(base[:3, 3]),  # type: ignore[arg-type]
        base_rot=base[:3, :3],  # type: ignore[arg-type]
        tool_pos=tuple(tool[:3, 3]),  # type: ignore[arg-type]
        tool_rot=tool[:3, :3],  # type: ignore[arg-type]
        lower=tuple(lower),
        upper=tuple(upper),
        joint_names=tuple(names),
    )


def _load_arm(tree: ET.Element, base_position_sim: FloatArray, client: int) -> int:
    """Load a rewritten arm URDF and set it up for torque control; returns the body id."""
    with tempfile.TemporaryDirectory(prefix="stiffrl_xarm6_") as tmp:
        path = os.path.join(tmp, "xarm6.urdf")
        ET.ElementTree(tree).write(path, encoding="unicode")
        # pybullet reads the whole file in loadURDF, so the directory may go right after.
        body = pb.loadURDF(
            path,
            base_position_sim.tolist(),
            useFixedBase=True,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
    for link in range(-1, pb.getNumJoints(body, physicsClientId=client)):
        pb.changeDynamics(
            body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=client
        )
        # No arm link touches anything: only the held part is in contact with the scene.
        pb.setCollisionFilterGroupMask(body, link, 0, 0, physicsClientId=client)
    pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=client)
    # The default velocity motors would hold every joint still: switch them off for torque control.
    joints = [
        j
        for j in range(pb.getNumJoints(body, physicsClientId=client))
        if pb.getJointInfo(body, j, physicsClientId=client)[2] == pb.JOINT_REVOLUTE
    ]
    pb.setJointMotorControlArray(
        body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * len(joints), physicsClientId=client
    )
    return body


def _disconnect(client: int) -> None:
    if pb.isConnected(client):
        pb.disconnect(client)


# ---------------------------------------------------------------------------------------------------
# The robot
# ---------------------------------------------------------------------------------------------------


class XArm6:
    """The xArm6 in a pybullet world, torque-controlled, SI at every method.

    Loaded with a fixed base, inertias from the file, zero damping, sleeping disabled and the default
    velocity motors off (a ``VELOCITY_CONTROL`` motor with force 0), so the joints move only under
    :meth:`apply_torques`, gravity and external forces. Arm links have no collision shapes.

    pybullet clears joint torques and external forces after every ``stepSimulation``: call
    :meth:`apply_torques` and :meth:`apply_tool_wrench` before every step.

    Args:
        client: pybullet physics client id of the world (its gravity must be set in sim units).
        units: the world's units (``Units(1000)``: millimetres).
        tool: the tool link and TCP offset.
        base_position: world position of the robot base, m.
        visuals: keep the visual meshes (for a GUI); dynamics never need them.
    """

    num_joints = 6

    def __init__(
        self,
        client: int,
        units: Units = SI,
        tool: ToolSpec | None = None,
        base_position: ArrayLike = (0.0, 0.0, 0.0),
        visuals: bool = False,
    ) -> None:
        self.client = client
        self.units = units
        self.tool = tool or ToolSpec()
        base = np.asarray(base_position, dtype=float)
        si_tree = _xarm6_si_tree(self.tool)
        self._chain = chain_from_urdf(si_tree, TCP_LINK, base_pos=base)
        self._tool_chain = chain_from_urdf(si_tree, TOOL_LINK, base_pos=base)
        self._sim_tree = _scale_tree(si_tree, units, visuals)
        self._base_sim = base * units.length
        self.body_id = _load_arm(self._sim_tree, self._base_sim, client)

        index = {}
        for j in range(pb.getNumJoints(self.body_id, physicsClientId=client)):
            info = pb.getJointInfo(self.body_id, j, physicsClientId=client)
            index[info[1].decode()] = j  # joint name → joint index = its child link's index
            index[info[12].decode()] = j
        self.joint_indices: tuple[int, ...] = tuple(index[name] for name in _ARM_JOINTS)
        self.flange_link_index: int = index[_FLANGE_LINK]
        self.tool_link_index: int = index[TOOL_LINK]
        self.tcp_link_index: int = index[TCP_LINK]
        self._joint_list = list(self.joint_indices)
        self._s = float(units.length)
        self._s2 = float(units.torque)
        self._zeros = [0.0] * 6

        # pybullet's mass matrix and inverse dynamics reject the scaled arm: its inverse-dynamics tree
        # checks inertia symmetry with an absolute tolerance that kg·mm² tensors (≈1e4) exceed after
        # one rotation ("invalid inertia tensor for body 3", DESIGN §3). In a scaled world they run on
        # a private metres client holding the same arm, whose results are SI already.
        if units.length == 1.0:
            self._dyn_client, self._dyn_body = client, self.body_id
            self._finalizer: weakref.finalize | None = None
        else:
            self._dyn_client = pb.connect(pb.DIRECT)
            self._dyn_body = _load_arm(_scale_tree(si_tree, SI, False), base, self._dyn_client)
            self._finalizer = weakref.finalize(self, _disconnect, self._dyn_client)
        self._dyn_gravity: tuple[float, float, float] | None = None

    def reload(self) -> None:
        """Load the arm again into its world after ``resetSimulation`` emptied it.

        Keeps the parsed chains and the private dynamics client; the body and link indices come out
        the same as on the first load (the arm is the first body of a fresh world).
        """
        body = _load_arm(self._sim_tree, self._base_sim, self.client)
        if body != self.body_id:
            raise RuntimeError(f"reloaded arm got body id {body}, expected {self.body_id}: load it first")

    # -- kinematics --------------------------------------------------------------------------------

    @property
    def chain(self) -> SerialChain:
        """Kinematics from the world to the TCP frame, SI (parsed from the loaded URDF)."""
        return self._chain

    @property
    def tool_chain(self) -> SerialChain:
        """Kinematics from the world to the tool link's frame (the flange / F/T sensor frame), SI."""
        return self._tool_chain

    def start_configuration(
        self, pos: ArrayLike, R: ArrayLike | None = None, q_home: ArrayLike = HOME_Q
    ) -> FloatArray:
        """Joint angles that put the TCP at a pose, by IK from a home configuration.

        Args:
            pos: (3,) TCP position in the world, m.
            R: (3, 3) TCP orientation; default rot_x(π), the tool pointing down.
            q_home: IK start, rad; :data:`HOME_Q` is elbow up, wrist down, in front of the base.

        Returns:
            (6,) joint angles, rad.

        Raises:
            IKError: the pose is unreachable from that branch or violates a joint limit.
        """
        R_des = rot_x(math.pi) if R is None else np.asarray(R, dtype=float)
        try:
            return ik_solve(self._chain, q_home, pos, R_des)
        except IKError as err:
            raise IKError(f"start pose {np.asarray(pos).tolist()} m: {err}") from err

    # -- state -------------------------------------------------------------------------------------

    def reset_joints(self, q: ArrayLike, qd: ArrayLike | None = None) -> None:
        """Teleport the joints to q (rad) with velocities qd (rad/s, default 0); no dynamics."""
        qs = np.asarray(q, dtype=float).tolist()
        qds = self._zeros if qd is None else np.asarray(qd, dtype=float).tolist()
        for j, qi, qdi in zip(self.joint_indices, qs, qds, strict=True):
            pb.resetJointState(self.body_id, j, qi, qdi, physicsClientId=self.client)

    def read_joints(self, out_q: FloatArray, out_qd: FloatArray) -> None:
        """Write joint angles (rad) and velocities (rad/s) into the given (6,) arrays.

        Angles and angular velocities carry no length, so no conversion is needed.
        """
        states = pb.getJointStates(self.body_id, self._joint_list, self.client)
        if KERNELS is not None:
            try:
                KERNELS.joint_states(states, out_q, out_qd)
                return
            except (TypeError, ValueError):  # not two writable float64 buffers of the right size
                pass
        out_q[...] = [st[0] for st in states]
        out_qd[...] = [st[1] for st in states]

    def tool_state(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Pose and velocity of the tool link frame (the flange / F/T sensor frame), SI.

        The tool's COM is at its frame origin, so pybullet's COM pose and velocity are the frame's.

        Returns:
            (position (3,) m, quaternion (4,) x y z w, linear velocity (3,) m/s,
            angular velocity (3,) rad/s), world frame.
        """
        ls = pb.getLinkState(
            self.body_id,
            self.tool_link_index,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=self.client,
        )
        s = self._s
        # The COM outputs (0, 1) are double precision; the "link frame" ones (4, 5) are not.
        (x, y, z), (vx, vy, vz) = ls[0], ls[6]
        return (
            np.array((x / s, y / s, z / s)),
            np.array(ls[1]),
            np.array((vx / s, vy / s, vz / s)),
            np.array(ls[7]),
        )

    def link_com_pose(self, link: int) -> tuple[FloatArray, FloatArray]:
        """World pose of a link's centre-of-mass frame from pybullet: (position (3,) m, quaternion).

        For the tool and TCP links the COM frame is the link frame. Use this rather than pybullet's
        "link frame" outputs: those are rounded to single precision (≈1e-8 m, 1e-7 rad).
        """
        ls = pb.getLinkState(self.body_id, link, computeForwardKinematics=1, physicsClientId=self.client)
        return np.array(ls[0]) / self._s, np.array(ls[1])

    # -- actuation ---------------------------------------------------------------------------------

    def apply_torques(self, tau: ArrayLike) -> None:
        """Command joint torques (Nm) for the next ``stepSimulation`` (pybullet clears them after it)."""
        s2 = self._s2
        forces = [t * s2 for t in np.asarray(tau, dtype=float).tolist()]
        pb.setJointMotorControlArray(
            self.body_id, self._joint_list, pb.TORQUE_CONTROL, forces=forces, physicsClientId=self.client
        )

    def apply_tool_wrench(
        self, force: ArrayLike, torque: ArrayLike | None = None, point: ArrayLike | None = None
    ) -> None:
        """Apply an external wrench to the tool link for the next ``stepSimulation`` only.

        Args:
            force: (3,) force in the world frame, N.
            torque: (3,) torque in the world frame, Nm (None: none).
            point: (3,) world point the force acts at, m (None: the tool link's origin).
        """
        s = self._s
        f = [v * s for v in np.asarray(force, dtype=float).tolist()]
        if point is None:
            at = list(pb.getLinkState(self.body_id, self.tool_link_index, physicsClientId=self.client)[0])
        else:
            at = [v * s for v in np.asarray(point, dtype=float).tolist()]
        pb.applyExternalForce(
            self.body_id, self.tool_link_index, f, at, pb.WORLD_FRAME, physicsClientId=self.client
        )
        if torque is not None:
            t = [v * self._s2 for v in np.asarray(torque, dtype=float).tolist()]
            pb.applyExternalTorque(
                self.body_id, self.tool_link_index, t, pb.WORLD_FRAME, physicsClientId=self.client
            )

    # -- dynamics ----------------------------------------------------------------------------------

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space mass matrix M(q), kg·m² (6, 6), symmetric positive definite."""
        qs = np.asarray(q, dtype=float).tolist()
        return np.array(pb.calculateMassMatrix(self._dyn_body, qs, physicsClientId=self._dyn_client))

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> FloatArray:
        """Joint torques τ = M(q) q̈ + C(q, q̇) q̇ + g(q), Nm, under the world's current gravity."""
        self._sync_gravity()
        tau = pb.calculateInverseDynamics(
            self._dyn_body,
            np.asarray(q, dtype=float).tolist(),
            np.asarray(qd, dtype=float).tolist(),
            np.asarray(qdd, dtype=float).tolist(),
            physicsClientId=self._dyn_client,
        )
        return np.array(tau)

    def gravity_torques(self, q: ArrayLike) -> FloatArray:
        """Joint torques that hold the arm still at q against the world's gravity, Nm."""
        return self.inverse_dynamics(q, self._zeros, self._zeros)

    def _sync_gravity(self) -> None:
        # The private SI client must see the world's gravity, which the world may set or change
        # after the robot is built; reading it costs ≈2.5 µs.
        if self._dyn_client == self.client:
            return
        prm = pb.getPhysicsEngineParameters(physicsClientId=self.client)
        g = (prm["gravityAccelerationX"], prm["gravityAccelerationY"], prm["gravityAccelerationZ"])
        if g != self._dyn_gravity:
            pb.setGravity(*(v / self._s for v in g), physicsClientId=self._dyn_client)
            self._dyn_gravity = g

    def close(self) -> None:
        """Disconnect the private dynamics client (if any); the world's client is left alone."""
        if self._finalizer is not None:
            self._finalizer()
