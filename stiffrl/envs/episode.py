"""One insertion episode: the 1 kHz loop that every env, rollout and benchmark runs.

Per controller tick (1 ms), in this order::

    q, q̇ ← joints                          tip, R, J ← FK(q)            (what the robot knows)
    F ← wrist F/T reading at the tip (world frame; environment on part; tared)
    x_traj(t) ← planner                     every T_a: x_a ← admittance(F held, K_i)
    x_cmd = x_traj + x_a  →  q_cmd = q + J⁻¹·e(x_cmd, FK(q))   (one Newton step from the measured q)
    τ ← joint PD (acceleration reference) + DOB
    grasp spring-damper applied → one physics step → true contact wrench, metrics, termination

The stiffness index i changes only when :meth:`Episode.run` is called with a new action (every
20 ms from the env). The admittance state is continuous across switches (the paper's method); the
task option ``admittance.reanchor_on_switch`` re-anchors the lateral reference on a switch instead.

The reference is x_traj + o, where the offset o moves at the velocity of the current action
(always zero for the paper's method; the conventional method's direction × step / period; any
velocity a scripted search such as the spiral commands through :class:`ReferenceCommand`).

Nothing here imports pybullet: the simulator is behind the cell (:func:`stiffrl.sim.cells.make_cell`),
imported when an episode is built, so that importing this module (for :class:`ReferenceCommand`, say)
loads no simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stiffrl.config import Task
from stiffrl.control.admittance import AdmittanceModel
from stiffrl.control.dob import JointPDDOB, PDDOBParams
from stiffrl.control.kinematics import (
    IKError,
    fk_views,
    ik_solve,
    ik_step,
    rot_x,
    rotvec_times_floats,
    rotvec_to_matrix,
)
from stiffrl.control.stiffness import action_set, resolve_stiffness_set
from stiffrl.control.trajectory import LinearDescent
from stiffrl.sim.sensor import WristSensor

#: Failure reasons an episode can end with (``None`` while running or on success).
FAILURE_REASONS = ("force", "torque", "lateral", "timeout", "unreachable", "unstable", "error")

#: The part's tip is "on the top face" (the cell's surface solver setting) while its centre is less
#: than this far below the hole's top face (m) and its tip face cannot reach into the bore: farther
#: from the hole axis than the bore radius minus the tip-face radius plus ``SURFACE_MARGIN_M``.
#: Everything else (the chamfer on the rim, the part in the bore) runs the full solver count.
SURFACE_DEPTH_M = 50e-6
SURFACE_MARGIN_M = 0.1e-3

#: A reported contact depth beyond this (m) that also sets a new episode maximum is checked against
#: the geometry of the poses (``max_penetration_geometric_m``).
CHECK_PENETRATION_M = 1e-6


@dataclass(frozen=True)
class ReferenceCommand:
    """A scripted controller's step: action ``action`` (its stiffness) and the reference-offset
    velocity ``velocity_m_s`` (x, y, z, world, m/s) for the next agent period, instead of the
    action's own. Not part of any RL action space: for scripted baselines (the spiral search)."""

    action: int
    velocity_m_s: tuple[float, float, float]


@dataclass
class EpisodeOptions:
    """What varies between episodes (drawn by the env from the task's distributions).

    :param offset_m: start position of the tip relative to the *nominal* hole, x and y (m).
    :param hole_error_m: true hole position minus nominal, x and y (m) — unknown to the agent.
    :param tilt_rad: initial tilt of the part, toward the hole centre (rad).
    :param noise_seed: seed of the sensor noise stream.
    :param mesh_error_rad: gear tasks: how far the gear must turn about its axis to mesh with the
        fixed gears (rad) — their unknown angle.
    """

    offset_m: tuple[float, float]
    hole_error_m: tuple[float, float] = (0.0, 0.0)
    tilt_rad: float = 0.0
    noise_seed: int = 0
    mesh_error_rad: float = 0.0


@dataclass
class EpisodeSummary:
    """Outcome and metrics of one episode; times in simulated seconds from the episode start."""

    success: bool = False
    failure_reason: str | None = None
    steps: int = 0
    t_end: float = 0.0
    t_contact: float | None = None
    t_search_end: float | None = None
    t_insert_end: float | None = None
    t_align_end: float | None = None
    mesh_error_deg: float | None = None
    peak_force_N: float = 0.0
    peak_torque_Nm: float = 0.0
    peak_contact_force_N: float = 0.0
    peak_force_raw_N: float = 0.0
    max_penetration_m: float = 0.0
    max_penetration_geometric_m: float | None = None
    switches: int = 0
    detail: str = ""
    #: ticks whose physics step ran sub-stepped by the task's ``physics.substep_zones`` (``None``:
    #: the task has no zones; left out of :meth:`as_dict` then)
    substep_ticks: int | None = None

    @property
    def search_time_s(self) -> float | None:
        """Contact to the end of the search phase."""
        if self.t_contact is None or self.t_search_end is None:
            return None
        return self.t_search_end - self.t_contact

    @property
    def insert_time_s(self) -> float | None:
        """End of search to success depth."""
        if self.t_search_end is None or self.t_insert_end is None:
            return None
        return self.t_insert_end - self.t_search_end

    @property
    def align_time_s(self) -> float | None:
        """Gear tasks: from the tooth face (end of insertion) to seated and meshed."""
        if self.t_insert_end is None or self.t_align_end is None:
            return None
        return self.t_align_end - self.t_insert_end

    @property
    def execution_time_s(self) -> float | None:
        """Search + insertion (+ alignment) (from contact to success), DESIGN §4."""
        end = self.t_insert_end if self.t_align_end is None else self.t_align_end
        if not self.success or self.t_contact is None or end is None:
            return None
        return end - self.t_contact

    def as_dict(self) -> dict[str, object]:
        """Plain dict (JSON-friendly) including the derived phase times."""
        d = {k: v for k, v in self.__dict__.items() if not (k == "substep_ticks" and v is None)}
        d["search_time_s"] = self.search_time_s
        d["insert_time_s"] = self.insert_time_s
        d["align_time_s"] = self.align_time_s
        d["execution_time_s"] = self.execution_time_s
        return d


TRACE_FIELDS: dict[str, int] = {
    "t": 1,
    "tip_pos": 3,  # tip from joint angles (FK), m, relative to the nominal hole
    "part_tip_pos": 3,  # true part tip, m, relative to the true hole
    "x_traj": 3,  # reference, m, relative to the nominal hole
    "x_adm": 6,  # admittance deviation, m and rad
    "wrench": 6,  # F/T reading, N and Nm, at the tip, world
    "contact_wrench": 6,  # true contact wrench on the part at its tip, world
    "q": 6,
    "tau": 6,
    "k_index": 1,
}
"""1 kHz trace channels and their widths (see the README's results-file layout)."""


@dataclass
class Trace:
    """Preallocated 1 kHz traces of one episode (``n`` rows filled)."""

    capacity: int
    n: int = 0
    data: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, width in TRACE_FIELDS.items():
            shape = (self.capacity,) if width == 1 else (self.capacity, width)
            self.data[name] = np.zeros(shape, dtype=np.int16 if name == "k_index" else np.float64)

    def arrays(self) -> dict[str, np.ndarray]:
        """The filled part of every channel."""
        return {k: v[: self.n] for k, v in self.data.items()}


class Episode:
    """The controller + simulator loop for one task (reusable across episodes: call :meth:`begin`).

    Args:
        task: the validated task.
        record: keep the 1 kHz traces (for rollouts/evaluation; training does not need them).
        diagnostics: sum the true contact wrench every tick (peak contact force, reported and
            geometric penetration, the ``contact_wrench`` trace). It does not change the dynamics;
            training turns it off (≈60 µs a tick) and leaves those fields at 0 / ``None``.
    """

    def __init__(self, task: Task, record: bool = False, diagnostics: bool = True) -> None:
        self.task = task
        self.record = record
        self.diagnostics = diagnostics or record
        from stiffrl.sim.cells import make_cell  # the simulator, loaded when a cell is needed

        self.cell = make_cell(task)
        self.dt = task.dt
        self.ticks_per_action = task.ticks_per_action
        # per action index: (cache key, stiffness, reference-offset velocity m/s)
        if task.method == "position":
            assert task.position is not None
            fixed = task.position.stiffness
            k_fixed = resolve_stiffness_set(task.stiffness)[fixed]
            self.actions = [
                (fixed, k_fixed, v) for v in task.position.velocities(task.agent.period_ms * 1e-3)
            ]
        else:
            self.actions = [(name, k, (0.0, 0.0, 0.0)) for name, k in action_set(task.stiffness)]
        term = task.termination
        self.max_ticks = term.max_steps * self.ticks_per_action
        self.settle_ticks = round(task.trajectory.settle_s / self.dt)
        self.tare_ticks = max(1, min(self.settle_ticks, round(task.sensor.tare_s / self.dt)))
        self.filter_len = max(1, round(term.limit_filter_ms * 1e-3 / self.dt))
        self.nominal_hole = np.asarray(self.cell.nominal_hole_top, dtype=float)
        self._nominal_xyz = tuple(self.nominal_hole.tolist())
        # thresholds of the loop, as the expressions they replace evaluate them
        self._search_z = -term.search_depth_mm * 1e-3
        self._success_z = -term.success_depth_mm * 1e-3
        self._success_lateral = term.success_lateral_mm * 1e-3
        self._lateral_limit = term.lateral_limit_mm * 1e-3
        self._surface_radius = self.cell.surface_radius_m(SURFACE_MARGIN_M)
        #: pose-scheduled sub-steps (``physics.substep_zones``), ``None`` without zones
        self._substeps = self.cell.substep_schedule()
        zones = task.physics.substep_zones
        self._lookahead_s = 0.0 if zones is None else zones.lookahead_ticks * self.dt
        #: gear tasks: the depth that ends the insertion (the tooth face); the alignment follows
        self.insert_depth_m: float | None = self.cell.insert_depth_m
        self._tv_from_selection = task.stiffness.time_varying_clock == "selection"
        self._pen_every_tick = task.diagnostics.penetration_check == "every_tick"
        self._contact_on_mean = task.termination.contact_signal == "mean"
        #: trajectory.force_guard_N: the reference's clock stops after a 10 ms-mean |F| at or above it
        self._force_guard = task.trajectory.force_guard_N
        self._k_t0 = 0.0
        self.trace: Trace | None = None
        self.summary = EpisodeSummary()
        self.done = True
        #: the part is in the scene for this episode (False before the first one and after an
        #: unreachable start pose)
        self.part_placed = False

    # ------------------------------------------------------------------ episode start
    def begin(self, options: EpisodeOptions) -> None:
        """Build the scene for these options, settle, tare; the episode clock then starts at 0.

        On an unreachable start pose the episode ends at once with ``failure_reason="unreachable"``.
        """
        task = self.task
        self.options = options
        self.summary = EpisodeSummary()
        if self._substeps is not None:
            self.summary.substep_ticks = 0
        self.done = False
        self.part_placed = False
        self.t = 0.0
        self.tick = 0
        self.traj_tick = 0  # the reference's clock (ticks): the episode's unless the force guard holds it
        self.steps = 0
        self.k_index = -1
        self.trace = Trace(self.max_ticks) if self.record else None

        # start pose: the tool points down; a positive tilt leans the part's top away from the hole, so the
        # tip face's lowest edge is the one away from the hole (the prototype's sense; the paper gives none)
        offset = np.array([options.offset_m[0], options.offset_m[1], task.trajectory.start_height_mm * 1e-3])
        self.start = self.nominal_hole + offset
        r0 = rot_x(math.pi)
        if options.tilt_rad:
            toward = -np.array([options.offset_m[0], options.offset_m[1], 0.0])
            norm = float(np.linalg.norm(toward))
            toward = toward / norm if norm > 0 else np.array([1.0, 0.0, 0.0])
            axis = np.cross([0.0, 0.0, 1.0], toward)
            r0 = rotvec_to_matrix(-axis * options.tilt_rad) @ r0
        self.r0 = r0
        hole = self.nominal_hole.copy()
        hole[:2] += options.hole_error_m
        self.true_hole = hole
        self._hole_xyz = tuple(hole.tolist())
        # what the observation shows if the episode cannot start
        self.tip, self.rot, self.wrench = self.start.copy(), r0, np.zeros(6)
        self.pz_initial = float(self.start[2] - self.nominal_hole[2])
        try:
            q0 = ik_solve(self.cell.chain, self.cell.home_q, self.start, r0)
        except IKError as exc:
            self._finish("unreachable", detail=f"start pose: {exc}")
            return
        self.cell.reset(q0, hole_top=hole, mesh_error_rad=options.mesh_error_rad)
        self.part_placed = True
        if self.insert_depth_m is not None:
            self.summary.mesh_error_deg = math.degrees(options.mesh_error_rad)

        ctrl = task.controller
        if ctrl.nominal_inertia == "mass_matrix_diagonal":
            jn = np.diag(self.cell.mass_matrix(q0)).copy()
        else:
            jn = np.asarray(ctrl.nominal_inertia, dtype=float)
        self.pd = JointPDDOB(
            PDDOBParams(
                kp=np.asarray(ctrl.kp),
                kd=np.asarray(ctrl.kd),
                jn=jn,
                dob_cutoff_rad_s=ctrl.dob_cutoff_rad_s,
                deriv_cutoff_hz=ctrl.deriv_filter_hz,
                command_velocity=ctrl.command_velocity,
                dt=self.dt,
                torque_limit=np.asarray(task.robot.torque_limit_Nm),
                velocity_source=ctrl.velocity_source,
                dob_enabled=ctrl.dob_enabled,
            )
        )
        self.pd.reset(q0, self.cell.holding_torques(q0))
        adm = task.admittance
        self.adm = AdmittanceModel(adm.mass_matrix, adm.period_ms * 1e-3, adm.discretisation, self.dt)
        self.adm_ticks = self.adm.ticks_per_update
        self._damping = None if adm.damping is None else np.asarray(adm.damping, dtype=float)
        self.traj = LinearDescent(
            start=self.start,
            speed_m_s=task.trajectory.descent_speed_mm_s * 1e-3,
            travel_limit_m=(task.trajectory.start_height_mm + task.trajectory.travel_below_surface_mm) * 1e-3,
        )
        sensor = task.sensor
        self.sensor = WristSensor(
            self.dt,
            sensor.force_noise_N,
            sensor.torque_noise_Nm,
            np.array([*sensor.force_bias_N, *sensor.torque_bias_Nm]),
            sensor.lowpass_hz,
            np.random.default_rng(options.noise_seed),
        )
        self.q_cmd = q0.copy()
        self.x_cmd = self.start.copy()
        self.x_ref = self.start.copy()
        self.ref_offset = [0.0, 0.0, 0.0]
        self.ref_velocity = (0.0, 0.0, 0.0)
        self.f_held = np.zeros(6)
        self.fbuf = [[0.0] * 6 for _ in range(self.filter_len)]
        self.fbuf_sum = [0.0] * 6
        self.r0_flat = tuple(float(v) for v in self.r0.reshape(-1))
        self._zero6 = np.zeros(6)
        self._pen_checked = 0.0
        self._fk_buf = np.empty(6 * self.cell.chain.num_joints + 12)
        self._fk_views = fk_views(self._fk_buf, self.cell.chain.num_joints)
        self._settle(q0)
        self.pz_initial = float(self.tip[2] - self.nominal_hole[2])

    def _settle(self, q0: np.ndarray) -> None:
        """Hold the start pose while the grasp settles; tare the sensor over the last ``tare_s``."""
        cell, pd = self.cell, self.pd
        q_cmd = q0.copy()
        for k in range(self.settle_ticks):
            q, qd = cell.read_joints()
            tau = pd.step(q_cmd, q, qd)
            cell.step(tau)
            if k >= self.settle_ticks - self.tare_ticks:
                self.sensor.accumulate_tare(cell.grasp_wrench)
        self.sensor.finish_tare()
        q, qd = cell.read_joints()
        self._q, self._qd = q, qd
        self._sense(q)

    def _sense(self, q: np.ndarray) -> None:
        # tip, rot and jac are views of one buffer the episode owns, refilled every tick
        self.cell.chain.forward_jacobian_into(q, self._fk_buf)
        self.tip, self.rot, self.jac = self._fk_views
        self.wrench = self.sensor.read(self.cell.grasp_wrench, self.cell.grasp_point, self.tip)

    # ------------------------------------------------------------------ the loop
    def set_action(self, index: int) -> None:
        """Select action ``index`` (its stiffness and reference velocity) from the next tick on."""
        key, k, velocity = self.actions[index]
        self.ref_velocity = velocity
        if index == self.k_index:
            return
        previous = self.actions[self.k_index][0] if self.k_index >= 0 else None
        self.k_index = index
        if key == previous:  # the position method: another direction, the same stiffness
            return
        adm = self.task.admittance
        if self._damping is not None:
            self.adm.set_stiffness(k, self._damping, key=key)
        else:
            assert adm.damping_ratio is not None
            self.adm.set_stiffness_ratio(k, adm.damping_ratio, key=key)
        if self._tv_from_selection:
            self._k_t0 = self.t  # a time-varying K's clock starts when it is selected
        if previous is not None:
            self.summary.switches += 1
            if adm.reanchor_on_switch:
                # Option: keep x_cmd but move the lateral reference to the current deviation.
                x, v = self.adm.x.copy(), self.adm.v.copy()
                self.ref_offset[0] += float(x[0])
                self.ref_offset[1] += float(x[1])
                x[:2] = 0.0
                v[:2] = 0.0
                self.adm.reset(x, v)

    def run(self, action: int | ReferenceCommand, ticks: int | None = None) -> EpisodeSummary:
        """Apply ``action`` and advance ``ticks`` controller ticks (default: one agent step).

        ``action`` is an action index, or a :class:`ReferenceCommand` (an action index with a
        reference velocity of the caller's choosing). Stops early when the episode ends; check
        :attr:`done`.
        """
        if self.done:
            return self.summary
        if isinstance(action, ReferenceCommand):
            self.set_action(action.action)
            self.ref_velocity = tuple(float(v) for v in action.velocity_m_s)  # type: ignore[assignment]
        else:
            self.set_action(action)
        self.steps += 1
        n = self.ticks_per_action if ticks is None else ticks
        for _ in range(n):
            self._tick()
            if self.done:
                break
        else:
            if self.steps >= self.task.termination.max_steps:
                self._finish("timeout")
        self.summary.steps = self.steps
        return self.summary

    def _tick(self) -> None:
        # Plain floats throughout (the hot path): every expression is the one the arrays computed, so
        # the results are bit-identical to the array form (tests/test_kernels.py runs whole episodes).
        cell, term = self.cell, self.task.termination
        t = self.t
        # --- reference and admittance (ZOH: update every adm_ticks, hold between)
        xt0, xt1, xt2 = self.traj.position_floats(self.traj_tick * self.dt)
        if self.tick % self.adm_ticks == 0:
            self.f_held[:] = self.wrench
            self.adm.update(self.f_held, t - self._k_t0)
        xa0, xa1, xa2, xa3, xa4, xa5 = self.adm.x.tolist()
        # reference = trajectory + offset; the offset moves at the action's velocity from this tick on
        off, vel, dt = self.ref_offset, self.ref_velocity, self.dt
        r0, r1, r2 = xt0 + off[0], xt1 + off[1], xt2 + off[2]
        x_ref = self.x_ref
        x_ref[0], x_ref[1], x_ref[2] = r0, r1, r2
        off[0] += vel[0] * dt
        off[1] += vel[1] * dt
        off[2] += vel[2] * dt
        x_cmd = self.x_cmd
        x_cmd[0], x_cmd[1], x_cmd[2] = r0 + xa0, r1 + xa1, r2 + xa2
        r_cmd = rotvec_times_floats(xa3, xa4, xa5, self.r0_flat)
        # --- one Newton step from the measured q with the Jacobian already at hand
        q, qd = self._q, self._qd
        try:
            self.q_cmd = ik_step(cell.chain, q, x_cmd, r_cmd, fk=(self.tip, self.rot, self.jac))
        except IKError:
            self._finish("unreachable", detail="singular Jacobian")
            return
        tau = self.pd.step(self.q_cmd, q, qd)
        if not math.isfinite(math.fsum(tau.tolist())):
            self._finish("unstable", detail="non-finite joint torque")
            return
        cell.step(tau)
        self.tick += 1
        self.t = t = self.tick * self.dt
        # --- measure
        q, qd = cell.read_joints()
        self._q, self._qd = q, qd
        self._sense(q)
        w0, w1, w2, w3, w4, w5 = wl = self.wrench.tolist()
        if not math.isfinite(w0 + w1 + w2 + w3 + w4 + w5 + math.fsum(q.tolist())):
            self._finish("unstable", detail="non-finite state")
            return
        # 10 ms running mean of the reading (ring buffer of plain floats)
        slot = self.tick % self.filter_len
        old, acc = self.fbuf[slot], self.fbuf_sum
        a0 = acc[0] = acc[0] + (w0 - old[0])
        a1 = acc[1] = acc[1] + (w1 - old[1])
        a2 = acc[2] = acc[2] + (w2 - old[2])
        a3 = acc[3] = acc[3] + (w3 - old[3])
        a4 = acc[4] = acc[4] + (w4 - old[4])
        a5 = acc[5] = acc[5] + (w5 - old[5])
        self.fbuf[slot] = wl
        inv_n = 1.0 / self.filter_len
        f_mean = inv_n * math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        m_mean = inv_n * math.sqrt(a3 * a3 + a4 * a4 + a5 * a5)
        f_raw = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if self._force_guard is None or f_mean < self._force_guard:
            self.traj_tick += 1
        s = self.summary
        if f_mean > s.peak_force_N:
            s.peak_force_N = f_mean
        if m_mean > s.peak_torque_Nm:
            s.peak_torque_Nm = m_mean
        if f_raw > s.peak_force_raw_N:
            s.peak_force_raw_N = f_raw
        hx, hy, hz = self._hole_xyz
        schedule = self._substeps
        if schedule is None:
            part_tip = cell.part_tip_xyz()
            rx, ry, rz = part_tip[0] - hx, part_tip[1] - hy, part_tip[2] - hz
        else:
            if cell.stepped_substeps > 1:
                s.substep_ticks += 1  # type: ignore[operator]
            tx, ty, tz, axis_z = cell.part_tip_axis_z()
            part_tip = (tx, ty, tz)
            rx, ry, rz = tx - hx, ty - hy, tz - hz
            n_sub = schedule.substeps(rx, ry, rz, axis_z)
            if self._lookahead_s:
                # also where the part will be if it keeps its velocity: entering a zone within a step
                vx, vy, vz = cell.part_velocity_xyz()
                h = self._lookahead_s
                n_sub = max(n_sub, schedule.substeps(rx + vx * h, ry + vy * h, rz + vz * h, axis_z))
            cell.set_substeps(n_sub)
        lateral_true = math.hypot(rx, ry)
        cell.set_surface_contact(rz > -SURFACE_DEPTH_M and lateral_true > self._surface_radius)
        contact = self._zero6
        if self.diagnostics:
            contact = self._contact_diagnostics(part_tip)
        if s.t_contact is None and (f_mean if self._contact_on_mean else f_raw) > term.contact_threshold_N:
            s.t_contact = t
        if s.t_search_end is None and rz < self._search_z:
            s.t_search_end = t
        if self.insert_depth_m is not None and s.t_insert_end is None and rz < -self.insert_depth_m:
            s.t_insert_end = t
        if self.trace is not None:
            self._record(t, np.array((rx, ry, rz)), contact)
        # --- termination
        if f_mean > term.force_limit_N:
            self._finish("force", detail=f"10 ms-mean |F| {f_mean:.1f} N")
        elif m_mean > term.torque_limit_Nm:
            self._finish("torque", detail=f"10 ms-mean |τ| {m_mean:.2f} Nm")
        elif rz < self._success_z and lateral_true < self._success_lateral and cell.part_in_place():
            if s.t_search_end is None:
                s.t_search_end = t
            if self.insert_depth_m is None:
                s.t_insert_end = t
            else:
                if s.t_insert_end is None:
                    s.t_insert_end = t
                s.t_align_end = t
            self._finish(None)
        else:
            tx, ty, _ = self.tip.tolist()
            nx, ny, _ = self._nominal_xyz
            if math.hypot(tx - nx, ty - ny) > self._lateral_limit:
                self._finish("lateral", detail="tip beyond the lateral limit")
            elif rz < -cell.depth_limit_m:
                self._finish("lateral", detail="part below the hole's depth (outside the hole)")

    def _contact_diagnostics(self, part_tip: np.ndarray) -> np.ndarray:
        """True contact wrench at the part tip; peak contact force and penetration (reported, and
        geometric wherever the reported depth sets a new maximum beyond ``CHECK_PENETRATION_M``)."""
        s = self.summary
        contact, n_contacts, pen = self.cell.contact_wrench(part_tip)
        if n_contacts:
            fc = math.sqrt(contact[0] ** 2 + contact[1] ** 2 + contact[2] ** 2)
            if fc > s.peak_contact_force_N:
                s.peak_contact_force_N = fc
            if s.max_penetration_geometric_m is None:
                s.max_penetration_geometric_m = 0.0
            if pen > s.max_penetration_m:
                s.max_penetration_m = pen
            if not self._pen_every_tick and (
                pen > CHECK_PENETRATION_M and pen > self._pen_checked + 0.5 * CHECK_PENETRATION_M
            ):
                self._pen_checked = pen
                geo = self.cell.geometric_overlap()
                if not geo <= s.max_penetration_geometric_m:  # NaN: the cell cannot check it
                    s.max_penetration_geometric_m = geo
        if self._pen_every_tick:
            # every tick, with or without contact points: a step can end with the part deep in the
            # hole's material and no point yet (Bullet detects at the start of a step)
            geo = self.cell.geometric_overlap()
            if s.max_penetration_geometric_m is None:
                s.max_penetration_geometric_m = 0.0
            if not geo <= s.max_penetration_geometric_m:
                s.max_penetration_geometric_m = geo
        return contact

    def _record(self, t: float, rel: np.ndarray, contact: np.ndarray) -> None:
        tr = self.trace
        assert tr is not None
        i = tr.n
        if i >= tr.capacity:
            return
        d = tr.data
        d["t"][i] = t
        d["tip_pos"][i] = self.tip - self.nominal_hole
        d["part_tip_pos"][i] = rel
        d["x_traj"][i] = self.x_ref - self.nominal_hole
        d["x_adm"][i] = self.adm.x
        d["wrench"][i] = self.wrench
        d["contact_wrench"][i] = contact
        d["q"][i] = self._q
        d["tau"][i] = self.pd._tau
        d["k_index"][i] = self.k_index
        tr.n = i + 1

    def _finish(self, reason: str | None, detail: str = "") -> None:
        s = self.summary
        s.success = reason is None
        s.failure_reason = reason
        s.detail = detail
        s.t_end = getattr(self, "t", 0.0)
        s.steps = getattr(self, "steps", 0)
        self.done = True

    # ------------------------------------------------------------------ observation
    def observation(self, out: np.ndarray | None = None) -> np.ndarray:
        """The agent's 8-number state, normalised as the task says (float32)."""
        st = self.task.state
        out = np.empty(8, dtype=np.float32) if out is None else out
        rel = self.tip - self.nominal_hole
        w = self.wrench
        out[0] = rel[0] / st.xy_scale_m
        out[1] = rel[1] / st.xy_scale_m
        out[2] = st.depth_obs(rel[2], self.pz_initial)
        out[3] = w[0] / st.force_scale_N[0]
        out[4] = w[1] / st.force_scale_N[1]
        out[5] = w[2] / st.force_scale_N[2]
        out[6] = w[3] / st.torque_scale_Nm[0]
        out[7] = w[4] / st.torque_scale_Nm[1]
        return out

    def privileged(self) -> dict[str, np.ndarray]:
        """Ground truth the agent does not see (for the oracle and analysis): SI, world frame."""
        part_tip = self.cell.part_tip()
        return {
            "part_tip_rel_hole": part_tip - self.true_hole,
            "hole_error": self.true_hole - self.nominal_hole,
        }

    def close(self) -> None:
        """Release the simulator."""
        self.cell.close()
