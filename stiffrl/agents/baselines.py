"""Baseline policies: the privileged oracle, a fixed stiffness, uniform random switching.

A policy maps (observation, info) to an action index; ``reset(rng)`` starts an episode. Only the
oracle reads the privileged ``info["part_tip_rel_hole_m"]`` (the true tip relative to the true hole),
which no real robot has: it is the upper bound a learned policy is judged against.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from stiffrl.config import Task


class Policy(Protocol):
    """What rollouts and evaluations drive."""

    name: str

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode (``rng``: this episode's random stream)."""

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        """The action index for this step."""


def _index(task: Task, name: str) -> int:
    names = task.stiffness.action_names
    if name not in names:
        raise ValueError(f"task {task.name!r} has no stiffness {name!r} (actions: {', '.join(names)})")
    return names.index(name)


class OraclePolicy:
    """K from the true hole position (``task.oracle`` thresholds; DESIGN §3's prototype oracle).

    K4 when within the capture radius on both axes or already below the hole top; K2 (slide +x) when
    aligned in y; K3 (slide −y) when aligned in x; K1 (slide +x and −y) otherwise. With
    ``oracle.alignment_action`` (gear tasks), that matrix once ``alignment_depth_mm`` below the top.
    """

    name = "oracle"

    def __init__(self, task: Task) -> None:
        o = task.oracle
        self.align = o.align_mm * 1e-3
        self.capture = o.capture_radius_mm * 1e-3
        self.inserted = o.inserted_depth_mm * 1e-3
        self.k1, self.k2, self.k3, self.k4 = (_index(task, n) for n in ("K1", "K2", "K3", "K4"))
        # gear tasks: the alignment matrix (K5) once the bore is on the shaft
        self.k_align = None if o.alignment_action is None else _index(task, o.alignment_action)
        self.align_depth = o.alignment_depth_mm * 1e-3

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        ex, ey, ez = info["part_tip_rel_hole_m"]
        if self.k_align is not None and ez < -self.align_depth:
            return self.k_align
        if ez < -self.inserted or (abs(ex) < self.capture and abs(ey) < self.capture):
            return self.k4
        if abs(ey) < self.align:
            return self.k2
        if abs(ex) < self.align:
            return self.k3
        return self.k1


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


def make_baseline(task: Task, spec: str) -> Policy:
    """``oracle``, ``random`` or ``fixed:NAME``.

    Raises:
        ValueError: an unknown spec or stiffness name (the message says which).
    """
    if spec == "oracle":
        return OraclePolicy(task)
    if spec == "random":
        return RandomPolicy(task)
    if spec.startswith("fixed:"):
        return FixedPolicy(task, spec.removeprefix("fixed:"))
    raise ValueError(f"unknown policy {spec!r}: use oracle, random, fixed:NAME or a policy file")
