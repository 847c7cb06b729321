"""Gymnasium environments: choose a stiffness every 20 ms, the 1 kHz admittance loop does the rest."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from stiffrl.config import GearGeometry, Task, load_task
from stiffrl.envs.episode import Episode, EpisodeOptions, EpisodeSummary, ReferenceCommand
from stiffrl.envs.rewards import step_reward
from stiffrl.sim.camera import CameraSpec, render_rgb


class InsertionEnv(gym.Env[np.ndarray, np.int64]):
    """Peg-in-hole with an RL-chosen non-diagonal stiffness (Oikawa et al. 2020).

    A six-DOF arm (the xArm6) holds a peg through a compliant grasp above a hole whose position is
    only known to within a few millimetres. Each step the agent picks one matrix of the task's
    stiffness action set; for the next 20 ms (``agent.period_ms``) the 1 kHz loop runs the
    admittance model M ẍ + D ẋ + K x = F on the wrist F/T reading, adds its deviation to a reference
    descending at constant speed, and tracks the result with joint PD + DOB.

    **Action space**: ``Discrete(M)``; action i is ``task.action_names[i]``. With the paper's method
    (``method: stiffness``, the default) it selects that stiffness matrix. With the conventional
    method (``method: position``) it moves the lateral reference ``position.step_mm`` in direction
    i over the next period, under the one fixed stiffness ``position.stiffness``. Scripted baselines
    may also pass a :class:`~stiffrl.envs.episode.ReferenceCommand` (an action index plus a
    reference velocity of their own); it is not part of the action space.

    **Observation space**: ``Box(-b, b, (8,), float32)``, the paper's normalised state, each number
    clipped to ``b = state.bound`` (default 10 — 50 mm, 200/400 N, 10 Nm at the default scales, past
    every termination limit, so only a sample beyond a failure is ever clipped):

    ====  ==========================================  ========================================
    idx   quantity                                     normalisation (task ``state`` section)
    ====  ==========================================  ========================================
    0     p_x: tip x − nominal hole x (FK, m)         / ``xy_scale_m``
    1     p_y: tip y − nominal hole y (m)             / ``xy_scale_m``
    2     p_z: tip z − nominal hole top (m)           (p_z − p_z^i)/(p_z^i − p_z^g), p_z^g = −goal depth
    3–5   f_x, f_y, f_z (N)                            / ``force_scale_N``
    6–7   τ_x, τ_y (Nm) about the tip                  / ``torque_scale_Nm``
    ====  ==========================================  ========================================

    The tip position is computed from the joint angles (what the robot knows), relative to the
    *nominal* hole; the true hole is offset by the unknown position error. F and τ are the wrist
    sensor's estimate of the wrench the environment exerts on the peg, at the tip, world frame
    (a supporting surface gives +f_z), tared after settling.

    **Reward** (``reward`` section): ``1 − t/K`` on success (t = steps taken), ``failure`` (−1) on any
    failure, ``step_cost`` (default 0) otherwise; with ``reward.shaping_per_mm`` each step adds
    γ·Φ(s') − Φ(s), Φ = −scale × the tip's lateral distance from the true hole axis (0 at the end).

    **Termination**: success — the true tip ``success_depth_mm`` below the true hole top and within
    ``success_lateral_mm`` of its axis (inside the hole); failure — the 10 ms-mean F/T force or
    moment above ``force_limit_N`` / ``torque_limit_Nm``, the tip beyond ``lateral_limit_mm`` of the
    nominal hole or below the hole's depth (outside the block), an unreachable start, a non-finite
    state, or ``max_steps`` steps. The step limit is part of the task (the reward depends on t), so it
    *terminates* with the failure reward; ``truncated`` is always False.

    **Info**: ``t`` (simulated s), ``k_index``, ``contact`` (bool), ``t_contact``, ``t_search_end``,
    ``t_insert_end``, ``peak_force_N``, ``peak_torque_Nm`` (10 ms means of the F/T reading),
    ``peak_contact_force_N`` (raw true contact), ``max_penetration_m`` (deepest reported contact
    point), ``max_penetration_geometric_m`` (the poses' overlap where the reported depth peaked, or
    at every tick with the task's ``diagnostics.penetration_check: every_tick``; these
    three need ``diagnostics``, on unless training), ``failure_reason``,
    ``success``, ``tilt_deg`` (the episode's initial tilt), and the privileged ground truth
    ``part_tip_rel_hole_m`` (3,) and ``hole_error_m`` (2,) for oracles and analysis — not part of the
    observation. Gear tasks add ``t_align_end``
    (seated and meshed), ``execution_time_s`` and ``mesh_error_deg`` (the drawn phase, privileged):
    their phases are search → insertion (the bore over the shaft down to the tooth face,
    ``t_insert_end``) → alignment (teeth meshed, gear seated).

    **Reset options**: ``offset_mm`` (x, y) start relative to the nominal hole, ``hole_error_mm``
    (x, y), ``tilt_deg``, and for gear tasks ``mesh_error_deg`` (how far the gear must turn to mesh:
    the fixed gears' unknown angle, drawn uniformly within ``geometry.fixed_gear_phase_range_deg``);
    each overrides the task's distribution for that episode. Randomness comes
    from ``self.np_random`` only, so the same seed gives the identical trajectory.

    **Rendering**: ``render_mode="rgb_array"`` makes :meth:`render` return an H×W×3 uint8 picture of
    the cell (pybullet's headless TinyRenderer, looking at the believed hole; ``camera`` sets the
    view); ``render_fps`` is one frame per agent step. Rendering never changes the episode.

    Versions: this is ``stiffrl/PegInHole-v0``; what changed in it, and when, is in ``CHANGELOG.md``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012 - gymnasium's contract

    def __init__(
        self,
        task: Task | str | Path,
        record: bool = False,
        diagnostics: bool = True,
        render_mode: str | None = None,
        camera: CameraSpec | None = None,
    ) -> None:
        """
        Args:
            task: a validated task, a task file, or the name of a shipped task (``"peg"``).
            record: keep the 1 kHz traces of each episode (``env.episode.trace``).
            diagnostics: contact diagnostics (penetration, peak contact force); off for training.
            render_mode: ``None`` or ``"rgb_array"``.
            camera: the view :meth:`render` uses (default: :class:`~stiffrl.sim.camera.CameraSpec`).
        """
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        self.task = task if isinstance(task, Task) else load_task(task)
        self.episode = Episode(self.task, record=record, diagnostics=diagnostics)
        self.action_space = spaces.Discrete(self.task.n_actions)
        bound = self.task.state.bound
        self.observation_space = spaces.Box(-bound, bound, shape=(8,), dtype=np.float32)
        self.render_mode = render_mode
        self.camera = camera or CameraSpec()
        self.metadata = {**self.metadata, "render_fps": 1000.0 / self.task.agent.period_ms}
        self._obs = np.zeros(8, dtype=np.float32)
        self._phi = 0.0  # reward.shaping_per_mm: the potential of the present state

    # -------------------------------------------------------------------------------- gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.episode.begin(self.draw_options(options or {}))
        self._phi = self._potential()
        return self._observation(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = action if isinstance(action, ReferenceCommand) else int(action)
        if not self.action_space.contains(a.action if isinstance(a, ReferenceCommand) else a):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        prev_peak = self.episode.summary.peak_force_N
        summary = self.episode.run(a)
        done = self.episode.done
        reward = step_reward(self.task.reward, summary, done, prev_peak)
        if self.task.reward.shaping_per_mm:
            phi = self._potential()
            reward += self.task.dqn.gamma * phi - self._phi
            self._phi = phi
        return self._observation(), reward, done, False, self._info()

    def render(self) -> np.ndarray | None:
        """The cell as an H×W×3 uint8 frame (``render_mode="rgb_array"``); None without a render mode."""
        if self.render_mode is None:
            return None
        cell = self.episode.cell
        part = cell.part if cell.part >= 0 else None
        target = np.asarray(cell.nominal_hole_top, dtype=float)  # the believed hole's top
        return render_rgb(cell.client, cell.units, target, self.camera, part_body=part)

    def close(self) -> None:
        self.episode.close()

    # ------------------------------------------------------------------------------- helpers
    def _potential(self) -> float:
        """``reward.shaping_per_mm``'s Φ: −scale × the tip's lateral distance (mm) from the true hole
        axis; 0 without shaping, once the episode has ended, or without a part (unreachable start)."""
        scale = self.task.reward.shaping_per_mm
        ep = self.episode
        if not scale or ep.done or not ep.part_placed:
            return 0.0
        rel = ep.privileged()["part_tip_rel_hole"]
        return -scale * 1e3 * math.hypot(float(rel[0]), float(rel[1]))

    def _observation(self) -> np.ndarray:
        bound = self.task.state.bound
        return np.clip(self.episode.observation(self._obs), -bound, bound).astype(np.float32, copy=False)

    def draw_options(self, options: dict[str, Any]) -> EpisodeOptions:
        """This episode's start offset, hole error and tilt: from ``options`` or the task."""
        unknown = set(options) - {"offset_mm", "hole_error_mm", "tilt_deg", "mesh_error_deg"}
        if unknown:
            raise ValueError(f"unknown reset option(s): {', '.join(sorted(unknown))}")
        init = self.task.initial
        rng = self.np_random
        dist = init.offset
        if "offset_mm" in options:
            off = np.asarray(options["offset_mm"], dtype=float)
        elif dist.kind == "uniform":
            off = np.asarray(dist.center_mm) + rng.uniform(-1.0, 1.0, 2) * np.asarray(dist.half_width_mm)
        else:
            off = np.asarray(dist.center_mm, dtype=float)
        if "hole_error_mm" in options:
            err = np.asarray(options["hole_error_mm"], dtype=float)
        else:
            err = init.hole_error.draw(rng)
        noise_seed = int(rng.integers(2**31))
        mesh_error = 0.0
        geo = self.task.geometry
        if isinstance(geo, GearGeometry):  # drawn last: the peg tasks' streams stay as they were
            span = geo.fixed_gear_phase_range_deg
            mesh_error = (
                float(options["mesh_error_deg"]) if "mesh_error_deg" in options else rng.uniform(-span, span)
            )
        elif "mesh_error_deg" in options:
            raise ValueError("reset option mesh_error_deg is for gear tasks")
        # a tilt range is drawn last, so a fixed tilt leaves every earlier draw as it was
        tilt = float(options["tilt_deg"]) if "tilt_deg" in options else init.draw_tilt(rng)
        return EpisodeOptions(
            offset_m=(float(off[0]) * 1e-3, float(off[1]) * 1e-3),
            hole_error_m=(float(err[0]) * 1e-3, float(err[1]) * 1e-3),
            tilt_rad=math.radians(tilt),
            noise_seed=noise_seed,
            mesh_error_rad=math.radians(mesh_error),
        )

    def _info(self) -> dict[str, Any]:
        ep = self.episode
        s: EpisodeSummary = ep.summary
        info: dict[str, Any] = {
            "t": ep.t if hasattr(ep, "t") else 0.0,
            "k_index": ep.k_index,
            "contact": s.t_contact is not None,
            "t_contact": s.t_contact,
            "t_search_end": s.t_search_end,
            "t_insert_end": s.t_insert_end,
            "peak_force_N": s.peak_force_N,
            "peak_torque_Nm": s.peak_torque_Nm,
            "peak_contact_force_N": s.peak_contact_force_N,
            "max_penetration_m": s.max_penetration_m,
            "max_penetration_geometric_m": s.max_penetration_geometric_m,
            "failure_reason": s.failure_reason,
            "success": s.success,
            "steps": ep.steps if hasattr(ep, "steps") else 0,
        }
        if hasattr(ep, "options"):  # the episode's initial tilt (drawn, or the reset option)
            info["tilt_deg"] = math.degrees(ep.options.tilt_rad)
        if ep.insert_depth_m is not None:  # gear tasks: the alignment phase
            info["t_align_end"] = s.t_align_end
            info["execution_time_s"] = s.execution_time_s
            info["mesh_error_deg"] = s.mesh_error_deg
        if (
            ep.cell.grasp is not None
            and hasattr(ep, "true_hole")
            and not (ep.done and s.failure_reason == "unreachable")
        ):
            priv = ep.privileged()
            info["part_tip_rel_hole_m"] = priv["part_tip_rel_hole"]
            info["hole_error_m"] = priv["hole_error"][:2]
        return info


def make_env(
    task: Task | str | Path, record: bool = False, diagnostics: bool = True, render_mode: str | None = None
) -> InsertionEnv:
    """The env for a task file, a shipped task's name or a validated task (see :class:`InsertionEnv`)."""
    return InsertionEnv(task, record=record, diagnostics=diagnostics, render_mode=render_mode)
