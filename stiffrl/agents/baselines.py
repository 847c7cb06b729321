"""Baseline policies: the privileged oracle, a fixed action, uniform random choice, spiral search.

A policy maps (observation, info) to an action index; ``reset(rng)`` starts an episode. Only the
oracle reads the privileged ``info["part_tip_rel_hole_m"]`` (the true tip relative to the true hole),
which no real robot has: it is the upper bound a learned policy is judged against. The spiral
search is industrial practice: a script on what the robot measures (joint angles, F/T), driving
the reference itself through :class:`~stiffrl.envs.episode.ReferenceCommand`.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from stiffrl.config import Task
from stiffrl.control import stiffness as stf
from stiffrl.envs.episode import ReferenceCommand


class Policy(Protocol):
    """What rollouts and evaluations drive."""

    name: str

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode (``rng``: this episode's random stream)."""

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int | ReferenceCommand:
        """The action index for this step (a scripted controller may return a command)."""


def _index(task: Task, name: str) -> int:
    names = task.action_names
    if name not in names:
        raise ValueError(f"task {task.name!r} has no action {name!r} (actions: {', '.join(names)})")
    return names.index(name)


#: A matrix slides the tip when its lateral deflection under +1 N f_z is at least this fraction of
#: its whole deflection (K4 = diag(300, 300, 800) has none).
_SLIDE_FRACTION = 1e-3


def lateral_directions(task: Task) -> list[np.ndarray | None]:
    """Per action, the unit x-y direction it moves the tip, or None for one that does not slide.

    Stiffness actions: the x-y part of the deflection K⁻¹·(0, 0, +1 N, 0, 0, 0) — the contact force
    of the surface pushing the peg up while the descending reference presses it down (the nominal
    K of a time-varying one); ``stiffrl design-stiffness`` prints the same deflection. ``position``
    actions: their ``directions`` (a hold, (0, 0), does not slide).
    """
    if task.method == "position":
        assert task.position is not None
        moves = [np.asarray(v, dtype=float) for v in task.position.directions.values()]
        return [m / float(np.hypot(*m)) if np.hypot(*m) > 0.0 else None for m in moves]
    out: list[np.ndarray | None] = []
    wrench = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    for _, k in stf.action_set(task.stiffness):
        dx = np.linalg.solve(stf.nominal_stiffness(k), wrench)
        lateral = float(np.hypot(dx[0], dx[1]))
        out.append(dx[:2] / lateral if lateral > _SLIDE_FRACTION * float(np.linalg.norm(dx[:3])) else None)
    return out


class OraclePolicy:
    """K from the true hole position (``task.oracle``; DESIGN §3's prototype oracle).

    ``oracle.mode: roles`` (the default): K4 when within the capture radius on both axes or already
    below the hole top (``inserted_depth_mm``; null: the capture radius alone); K2 (slide +x) when
    aligned in y; K3 (slide −y) when aligned in x; K1 (slide +x and −y) otherwise. Which action
    plays each role is ``task.oracle.roles`` (for the conventional method: hold, +x, −y, +x−y). It
    assumes the hole lies toward +x/−y of the tip.

    ``oracle.mode: direction`` (any action set): ``roles.captured`` when captured as above;
    otherwise the direction to the true hole, each axis within ``align_mm`` set to zero, and the
    sliding action (:func:`lateral_directions`) whose direction has the largest cosine with it
    (the first in action order on a tie); ``roles.captured`` if both axes are aligned.

    With ``oracle.alignment_action`` (gear tasks), that matrix once ``alignment_depth_mm`` below the
    top.
    """

    name = "oracle"

    def __init__(self, task: Task) -> None:
        o = task.oracle
        self.align = o.align_mm * 1e-3
        self.capture = o.capture_radius_mm * 1e-3
        self.inserted = None if o.inserted_depth_mm is None else o.inserted_depth_mm * 1e-3
        self.mode = o.mode
        roles = o.roles
        self.k4 = _index(task, roles.captured)
        if self.mode == "roles":
            self.k1, self.k2, self.k3 = (
                _index(task, n) for n in (roles.both_off, roles.y_aligned, roles.x_aligned)
            )
        # gear tasks: the alignment matrix (K5) once the bore is on the shaft
        self.k_align = None if o.alignment_action is None else _index(task, o.alignment_action)
        self.align_depth = o.alignment_depth_mm * 1e-3
        skip = {self.k4, self.k_align}
        dirs = lateral_directions(task) if self.mode == "direction" else []
        self.slide_index = [i for i, d in enumerate(dirs) if d is not None and i not in skip]
        self.slide_dirs = np.array([dirs[i] for i in self.slide_index]).reshape(-1, 2)
        if self.mode == "direction" and not self.slide_index:
            raise ValueError(
                f"task {task.name!r}: oracle.mode direction needs an action that slides the tip "
                "sideways (none of its actions does)"
            )

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        ex, ey, ez = info["part_tip_rel_hole_m"]
        if self.k_align is not None and ez < -self.align_depth:
            return self.k_align
        if (self.inserted is not None and ez < -self.inserted) or (
            abs(ex) < self.capture and abs(ey) < self.capture
        ):
            return self.k4
        if self.mode == "direction":
            return self._toward(-ex, -ey)
        if abs(ey) < self.align:
            return self.k2
        if abs(ex) < self.align:
            return self.k3
        return self.k1

    def _toward(self, dx: float, dy: float) -> int:
        """The sliding action closest to the direction (dx, dy) to the hole (m)."""
        want = np.array([0.0 if abs(dx) < self.align else dx, 0.0 if abs(dy) < self.align else dy])
        norm = float(np.hypot(*want))
        if norm == 0.0:
            return self.k4
        return self.slide_index[int(np.argmax(self.slide_dirs @ (want / norm)))]


class FixedPolicy:
    """Always the same stiffness."""

    def __init__(self, task: Task, name: str) -> None:
        self.index = _index(task, name)
        self.name = f"fixed:{name}"

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        return self.index


class RandomPolicy:
    """Uniform random switching among all actions, every step."""

    name = "random"

    def __init__(self, task: Task) -> None:
        self.n = task.n_actions
        self.rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        return int(self.rng.integers(self.n))


class SpiralPolicy:
    """Spiral search under fixed compliance (``task.spiral``; industrial practice, not the paper's).

    Reads only what the robot measures: the tip from the joint angles (observation 0–2) and the
    F/T reading's f_z (observation 5), un-normalised with the task's ``state`` scales. Phases:

    1. *approach* — move the reference over the nominal hole at ``approach_speed_mm_s`` while the
       trajectory descends (``center: start``: no approach, the spiral is about the start);
    2. *press* — once over it, keep descending until f_z ≥ ``press_force_N``; then hold that height
       (cancel the trajectory's descent);
    3. *spiral* — Archimedean spiral about the centre, r = pitch·θ/2π, at ``speed_mm_s``
       along the path, height held;
    4. *insert* — when the tip is ``drop_mm`` below where the spiral started, stop moving
       laterally and descend at the trajectory's speed to the trajectory's final depth
       (``travel_below_surface_mm``), which the held height would otherwise have cut short.

    The reference is tracked from the commands sent (it starts at the first observation's tip) and
    the trajectory's known schedule (start height, speed, travel).
    """

    name = "spiral"

    def __init__(self, task: Task) -> None:
        cfg = task.spiral
        if task.trajectory.force_guard_N is not None:
            raise ValueError(
                f"task {task.name!r}: the spiral search tracks the reference on the unguarded schedule; "
                "trajectory.force_guard_N must be unset"
            )
        self.task = task
        self.period = task.agent.period_ms * 1e-3
        self.descent = task.trajectory.descent_speed_mm_s * 1e-3
        self.approach = cfg.approach_speed_mm_s * 1e-3
        self.press = cfg.press_force_N
        self.pitch = cfg.pitch_mm * 1e-3
        self.speed = cfg.speed_mm_s * 1e-3
        self.drop = cfg.drop_mm * 1e-3
        # p_z^i, which the observation's height is normalised with: the start height (the settling
        # sag, a few µm, only scales the height by < 0.1 %; the script uses heights relatively)
        self._pz_initial = task.trajectory.start_height_mm * 1e-3
        traj = task.trajectory
        self.travel = (traj.start_height_mm + traj.travel_below_surface_mm) * 1e-3
        self.floor = -traj.travel_below_surface_mm * 1e-3
        if task.method == "position":
            assert task.position is not None
            if task.position.stiffness != cfg.stiffness:
                raise ValueError(
                    f"task {task.name!r}: spiral.stiffness {cfg.stiffness!r} differs from the position "
                    f"method's fixed stiffness {task.position.stiffness!r}"
                )
            # any action carries the fixed stiffness; record a hold (a zero direction) if there is one
            dirs = list(task.position.directions.values())
            self.action = next((i for i, d in enumerate(dirs) if d[0] == d[1] == 0.0), 0)
        else:
            self.action = _index(task, cfg.stiffness)
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        del rng
        self.phase = "approach"
        self.ref: np.ndarray | None = None
        self.center = np.zeros(2)
        self.theta = 0.0
        self.z_spiral = 0.0
        self.z_hold = 0.0
        self.steps = 0
        self.offset_z = 0.0

    def _planned_z(self, t: float) -> float:
        """The trajectory's height at ``t`` (relative to the hole top, m)."""
        return self._pz_initial - min(self.descent * t, self.travel)

    def _measured(self, obs: np.ndarray) -> tuple[float, float, float, float]:
        st = self.task.state
        x, y = float(obs[0]) * st.xy_scale_m, float(obs[1]) * st.xy_scale_m
        z = st.depth_of(float(obs[2]), self._pz_initial)
        return x, y, z, float(obs[5]) * st.force_scale_N[2]

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> ReferenceCommand:
        if self.ref is None:
            self.ref = np.array(self._measured(obs)[:2])
            self.center = np.zeros(2) if self.task.spiral.center == "nominal" else self.ref.copy()
        _, _, z, fz = self._measured(obs)
        target = self.ref.copy()
        if self.phase == "approach":
            to_go = self.center - self.ref
            dist = float(np.hypot(*to_go))
            step = min(dist, self.approach * self.period)
            if dist > 0.0:
                target = self.ref + to_go / dist * step
            if dist - step <= 1e-9:
                self.phase = "press"
        t0, t1 = self.steps * self.period, (self.steps + 1) * self.period
        self.steps += 1
        z_ref = self._planned_z(t0) + self.offset_z
        z_next = self._planned_z(t1) + self.offset_z  # follow the trajectory
        if self.phase == "press" and fz >= self.press:
            self.phase = "spiral"
            self.z_spiral = z
            self.z_hold = z_ref
        if self.phase == "spiral":
            if z < self.z_spiral - self.drop:
                self.phase = "insert"
            else:
                z_next = self.z_hold  # hold the height: cancel the trajectory's descent
                r = self.pitch * self.theta / (2.0 * math.pi)
                ds = self.speed * self.period
                # dθ for an arc length ds: ds² = (r dθ)² + (dr)², dr = pitch dθ / 2π
                self.theta += ds / math.hypot(r, self.pitch / (2.0 * math.pi))
                r = self.pitch * self.theta / (2.0 * math.pi)
                target = self.center + np.array([r * math.cos(self.theta), r * math.sin(self.theta)])
        if self.phase == "insert":
            z_next = max(z_ref - self.descent * self.period, min(z_ref, self.floor))
        vz = (z_next - self._planned_z(t1) - self.offset_z) / self.period
        self.offset_z += vz * self.period
        velocity = (target - self.ref) / self.period
        self.ref = target
        return ReferenceCommand(self.action, (float(velocity[0]), float(velocity[1]), vz))


def make_baseline(task: Task, spec: str) -> Policy:
    """``oracle``, ``random``, ``spiral`` or ``fixed:NAME``.

    Raises:
        ValueError: an unknown spec or stiffness name (the message says which).
    """
    if spec == "oracle":
        return OraclePolicy(task)
    if spec == "random":
        return RandomPolicy(task)
    if spec == "spiral":
        return SpiralPolicy(task)
    if spec.startswith("fixed:"):
        return FixedPolicy(task, spec.removeprefix("fixed:"))
    raise ValueError(f"unknown policy {spec!r}: use oracle, random, spiral, fixed:NAME or a policy file")
