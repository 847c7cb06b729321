"""The assembly cell: the simulator behind named accessors (dm_control's Physics, for stiffrl).

An assembly cell owns one pybullet client with the xArm6, the fixture (the hole block, or the
shaft and fixed gears) and the held part on its compliant grasp. Everything it returns is SI in the
world frame; the simulator's own units (millimetres by default) never leave ``stiffrl.sim``. The
episode loop in ``stiffrl.envs.episode`` reads and drives the cell only through these methods.

:class:`AssemblyCell` is the part that every task shares (world, robot, grasp, the 1 kHz step,
reading joints and the grasp); one subclass per part type builds its part and fixture and measures
their contact: :class:`~stiffrl.sim.cells.peg.PegCell`, :class:`~stiffrl.sim.cells.gear.GearCell`.

Each :meth:`AssemblyCell.reset` rebuilds the world from scratch (``resetSimulation``), so an
episode never inherits contact caches or solver warm starts from the one before: the same options
give the same trajectory whatever ran earlier in the process.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from stiffrl.config import PhysicsConfig, Task, TaskError
from stiffrl.control.kinematics import SerialChain, rot_x
from stiffrl.sim import world
from stiffrl.sim._bullet import p
from stiffrl.sim.grasp import CompliantGrasp, GraspParams
from stiffrl.sim.robot import HOME_Q, ToolSpec, XArm6
from stiffrl.sim.substeps import SubstepSchedule
from stiffrl.sim.units import Units

#: Rotation of the part's frame (tip origin, z toward the grasp) in the tool frame (z out of the
#: flange, toward the part): the part's axis points back at the flange.
PART_IN_TOOL = rot_x(math.pi)


def physics_settings(cfg: PhysicsConfig) -> world.PhysicsSettings:
    """The simulator settings a task's ``physics`` section asks for (unset: measured defaults)."""
    given = {
        "num_solver_iterations": cfg.solver_iterations,
        "contact_erp": cfg.contact_erp,
        "contact_slop_m": cfg.contact_slop_m,
        "contact_breaking_threshold": cfg.contact_breaking_threshold,
        "collision_margin_m": cfg.collision_margin_m,
        "enable_sat": cfg.enable_sat,
    }
    return world.PhysicsSettings(
        units=Units(1000.0 if cfg.length_unit == "mm" else 1.0),
        # pybullet's numSubSteps is the number of sub-steps (0 and 1 both mean one whole step)
        num_sub_steps=cfg.substeps if cfg.substeps > 1 else 0,
        **{k: v for k, v in given.items() if v is not None},
    )


class AssemblyCell(ABC):
    """The xArm6, a fixture and a grasped part, for one task (the base of every part type).

    A subclass sets, in :meth:`_init_part`, the part's mass and inertia (:attr:`part_mass`,
    :attr:`part_inertia`), :attr:`com_from_tip`, :attr:`nominal_hole_top` and :attr:`depth_limit_m`,
    and builds its bodies in :meth:`_build_fixture` and :meth:`_build_part` (setting :attr:`part`
    and :attr:`fixture`, the pybullet body ids).

    Args:
        task: the validated task (only its geometry, physics, robot and grasp sections are used).

    Raises:
        TaskError: for a geometry this cell cannot build.
    """

    #: The depth (m, below the hole top) that ends the insertion phase, where it differs from the
    #: success depth (the gear: its tooth face); ``None`` for a part with one phase in the bore.
    insert_depth_m: float | None = None
    # set by the part type's _init_part:
    part_mass: float  #: the held part's mass (kg)
    part_inertia: tuple[float, float, float]  #: its principal inertia about the COM (kg·m², z: axis)
    com_from_tip: float  #: its COM's distance from the tip along its axis (m)
    nominal_hole_top: np.ndarray  #: where the task puts the hole top (m, world)
    depth_limit_m: float  #: below this depth of the tip the part is "outside" (m)

    def __init__(self, task: Task) -> None:
        self.task = task
        self.settings = physics_settings(task.physics)
        self.units = self.settings.units
        self._init_part()
        self.tool = ToolSpec(tcp_xyz=(0.0, 0.0, task.robot.tool_offset_mm * 1e-3))
        self.home_q = np.asarray(HOME_Q, dtype=float)
        self.client = world.connect(self.settings)
        surface = task.physics.surface
        full = (self.settings.num_solver_iterations, self.settings.enable_sat)
        #: (solver iterations, SAT) in the bore and on the top face (see :meth:`set_surface_contact`)
        self.solver_modes = (
            full,
            full if surface is None else (surface.solver_iterations, surface.enable_sat),
        )
        self._surface = False
        #: Bullet sub-steps the next step takes (:meth:`set_substeps`) and the last step took
        self._substeps = self._stepped_substeps = max(1, self.settings.num_sub_steps)
        self._build_robot()
        self.chain: SerialChain = self.robot.chain
        self._q = np.zeros(6)
        self._qd = np.zeros(6)
        self.hole_top = self.nominal_hole_top.copy()
        self.grasp: CompliantGrasp | None = None
        #: pybullet body ids of the held part and of the fixture (-1 before the first reset)
        self.part = -1
        self.fixture = -1
        com_in_part = np.array([0.0, 0.0, self.com_from_tip])
        self.com_in_tool = np.asarray(self.tool.tcp_xyz) + PART_IN_TOOL @ com_in_part

    # ----------------------------------------------------------------- what a part type provides
    @abstractmethod
    def _init_part(self) -> None:
        """The part's and the fixture's sizes, mass (kg), inertia (kg·m²) and reference points (m)."""

    @abstractmethod
    def _build_fixture(self) -> None:
        """The fixed part of the scene, at :attr:`hole_top`."""

    @abstractmethod
    def _build_part(self, tip_m: np.ndarray, part_rot: np.ndarray) -> None:
        """The held part, tip at ``tip_m`` (m), part frame ``part_rot``."""

    @abstractmethod
    def contact_wrench(self, about: np.ndarray) -> tuple[np.ndarray, int, float]:
        """True contact wrench of the environment on the part about ``about`` (N, Nm), the number
        of contact points and the deepest reported penetration (m)."""

    @abstractmethod
    def geometric_overlap(self, n_samples: int = 240) -> float:
        """Interpenetration of part and fixture from their poses alone (m): the ground truth for a
        reported contact depth."""

    @abstractmethod
    def surface_radius_m(self, margin_m: float) -> float:
        """Beyond this distance of the tip from the hole axis the part may use the top-face solver
        settings (plus ``margin_m``)."""

    @abstractmethod
    def part_in_place(self) -> bool:
        """Besides depth and lateral position, is the part where success needs it?"""

    def _build_robot(self) -> None:
        self.robot = XArm6(self.client, self.units, self.tool, self.task.robot.base_position_m)

    # ------------------------------------------------------------------------------------- reset
    def reset(self, q0: np.ndarray, hole_top: np.ndarray, mesh_error_rad: float = 0.0) -> None:
        """Rebuild the world: arm at ``q0`` (rad), hole top centre at ``hole_top`` (m), part at rest.

        The part starts in its grasp, displaced by its static sag m·g/k so the grasp starts near
        equilibrium. ``mesh_error_rad`` is the gear cell's (a part without teeth must get 0).
        """
        del mesh_error_rad  # a part type with teeth takes it in its own reset
        c = self.client
        p.resetSimulation(physicsClientId=c)
        world.apply_settings(c, self.settings)
        self._surface = False
        self._substeps = self._stepped_substeps = max(1, self.settings.num_sub_steps)
        self.robot.reload()
        self.hole_top = np.asarray(hole_top, dtype=float)
        self._build_fixture()
        self.robot.reset_joints(q0)
        tip, rot, _ = self.chain.forward_jacobian(q0)
        part_rot = rot @ PART_IN_TOOL
        grasp = self.task.grasp
        sag = np.array([0.0, 0.0, -self.part_mass * 9.81 / grasp.translational_stiffness_N_per_m])
        self._build_part(tip + sag, part_rot)
        self.grasp = CompliantGrasp(
            c,
            self.units,
            self.robot.body_id,
            self.robot.tool_link_index,
            self.part,
            GraspParams(
                grasp.translational_stiffness_N_per_m,
                grasp.translational_damping_ratio,
                grasp.tilt_stiffness_Nm_per_rad,
                grasp.tilt_damping_ratio,
                grasp.torsion_stiffness_Nm_per_rad,
                grasp.torsion_damping_ratio,
            ),
            self.part_mass,
            self.part_inertia,
            self.com_in_tool,
            PART_IN_TOOL,
        )
        if self.grasp.stability_dt_limit_s <= 1.5 * self.task.dt:
            raise TaskError(
                f"grasp: the explicit grasp spring is unstable at {self.task.dt * 1e3:g} ms "
                f"(limit {self.grasp.stability_dt_limit_s * 1e3:.2f} ms): lower its stiffness"
            )

    # -------------------------------------------------------------------------------------- I/O
    def read_joints(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (rad) and velocities (rad/s); arrays the cell owns and overwrites."""
        self.robot.read_joints(self._q, self._qd)
        return self._q, self._qd

    def step(self, tau: np.ndarray) -> None:
        """Apply joint torques (Nm) and the grasp wrench, advance one controller period."""
        self.robot.apply_torques(tau)
        assert self.grasp is not None
        self.grasp.apply()
        self.step_physics()

    def step_physics(self) -> None:
        """Advance the simulator by one controller period with nothing applied (the bare step that
        :meth:`step` ends with; ``stiffrl bench`` times this method of one cell)."""
        p.stepSimulation(self.client)
        self._stepped_substeps = self._substeps

    @property
    def surface_mode(self) -> bool:
        """Whether the next step runs the top-face solver settings (:meth:`set_surface_contact`)."""
        return self._surface

    @property
    def substeps(self) -> int:
        """Bullet sub-steps the next step takes (:meth:`set_substeps`)."""
        return self._substeps

    @property
    def stepped_substeps(self) -> int:
        """Bullet sub-steps the last step took (1: one whole step)."""
        return self._stepped_substeps

    def set_substeps(self, n: int) -> None:
        """Take ``n`` Bullet sub-steps (of the controller period / ``n``) per step from the next step
        on (1: one whole step). The pose-scheduled mode (``physics.substep_zones``) calls it every
        tick; ``setPhysicsEngineParameter`` runs only on a change. Forces applied before a step (the
        grasp spring, the joint torques) are held over its sub-steps, as over a whole step."""
        if n == self._substeps:
            return
        self._substeps = n
        p.setPhysicsEngineParameter(numSubSteps=n if n > 1 else 0, physicsClientId=self.client)

    def substep_schedule(self) -> SubstepSchedule | None:
        """The task's ``physics.substep_zones`` for this cell's geometry (``None`` when unset)."""
        if self.task.physics.substep_zones is not None:
            raise TaskError(f"physics.substep_zones: not defined for a {type(self).__name__}")
        return None

    def part_tip_axis_z(self) -> tuple[float, float, float, float]:
        """:meth:`part_tip_xyz` and the z component of the part's axis (cos of its tilt)."""
        (px, py, pz), (x, y, z, w) = p.getBasePositionAndOrientation(self.part, self.client)
        inv, c = 1.0 / self.units.length, self.com_from_tip
        ax, ay, az = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
        return px * inv - c * ax, py * inv - c * ay, pz * inv - c * az, az

    def part_velocity_xyz(self) -> tuple[float, float, float]:
        """The part's linear velocity (its centre of mass, world frame) [m/s]."""
        (vx, vy, vz), _ = p.getBaseVelocity(self.part, physicsClientId=self.client)
        inv = 1.0 / self.units.length
        return vx * inv, vy * inv, vz * inv

    def strip_to_arm(self) -> None:
        """Remove the part and the fixture, leaving the arm (``stiffrl bench``'s bare step); the
        next :meth:`reset` rebuilds them."""
        for body in (self.part, self.fixture):
            p.removeBody(body, physicsClientId=self.client)

    def set_surface_contact(self, surface: bool) -> None:
        """Use the top-face solver settings (the task's ``physics.surface``) or the full ones from
        the next step on.

        The part's tip resting on the block's top face is a many-point, sticking contact that never
        meets the solver's residual threshold, so every step runs all iterations, and SAT against the
        chamfer hull costs as much again; the accuracy that needs them (jams, µm wall penetration)
        is at the rim and in the bore. The episode decides from the true part pose. A no-op when
        nothing changes.
        """
        if surface == self._surface:
            return
        self._surface = surface
        iterations, sat = self.solver_modes[1 if surface else 0]
        p.setPhysicsEngineParameter(
            numSolverIterations=iterations, enableSAT=int(sat), physicsClientId=self.client
        )

    @property
    def grasp_wrench(self) -> np.ndarray:
        """The grasp's wrench on the part at the last step (N, Nm about :attr:`grasp_point`)."""
        assert self.grasp is not None
        return self.grasp.wrench

    @property
    def grasp_point(self) -> np.ndarray:
        """Where :attr:`grasp_wrench` acts (m, world)."""
        assert self.grasp is not None
        return self.grasp.point

    def part_tip(self) -> np.ndarray:
        """True position of the part's tip (m, world), from the part body itself."""
        return np.array(self.part_tip_xyz())

    def part_tip_xyz(self) -> tuple[float, float, float]:
        """:meth:`part_tip` as three floats: ``bodies.get_tip_pose(...)[0]`` in plain arithmetic (the
        part's z axis is the third column of its rotation matrix); this runs every tick."""
        (px, py, pz), (x, y, z, w) = p.getBasePositionAndOrientation(self.part, self.client)
        inv, c = 1.0 / self.units.length, self.com_from_tip
        ax, ay, az = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
        return px * inv - c * ax, py * inv - c * ay, pz * inv - c * az

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space mass matrix of the arm (kg·m²)."""
        return self.robot.mass_matrix(q)

    def holding_torques(self, q: np.ndarray) -> np.ndarray:
        """Joint torques (Nm) that hold the arm and the grasped part at rest at ``q``."""
        tau = self.robot.gravity_torques(q)
        _, tool_rot, jac = self.robot.tool_chain.forward_jacobian(q)
        lever = tool_rot @ self.com_in_tool  # tool origin → part COM
        weight = np.array([0.0, 0.0, -self.part_mass * 9.81])
        wrench = np.concatenate([weight, np.cross(lever, weight)])
        return tau - jac.T @ wrench

    def close(self) -> None:
        """Disconnect the simulator (and the robot's private dynamics client)."""
        self.robot.close()
        world.disconnect(self.client)
