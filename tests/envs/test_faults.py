"""Faults end an episode (or the command) with a clear reason: never a hang or a traceback."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stiffrl.config import TaskError, load_task, task_from_yaml_text
from stiffrl.envs.insertion import InsertionEnv

TASKS = Path(__file__).resolve().parents[2] / "tasks"

_INDEFINITE_K1 = """
stiffness:
  rotational_default: [50.0, 50.0, 50.0]
  matrices:
    K1:
      translational: [[300.0, 0.0, 0.0], [0.0, 300.0, 900.0], [0.0, 900.0, 300.0]]
    K4:
      translational: [300.0, 300.0, 800.0]
"""


def _variant(tmp_path: Path, body: str) -> Path:
    f = tmp_path / "variant.yaml"
    f.write_text(f"extends: {TASKS / 'peg.yaml'}\n{body}")
    return f


def test_an_indefinite_stiffness_with_a_damping_ratio_is_refused_with_the_matrix_named(
    tmp_path: Path,
) -> None:
    with pytest.raises(TaskError) as err:
        load_task(_variant(tmp_path, _INDEFINITE_K1))
    line = str(err.value)
    assert "\n" not in line
    assert "stiffness.matrices.K1: not positive definite" in line
    assert "-600" in line  # the smallest eigenvalue of [[300, 900], [900, 300]]


def test_an_indefinite_stiffness_with_explicit_damping_ends_the_episode_with_a_reason(tmp_path: Path) -> None:
    damping = np.diag([100.0, 100.0, 100.0, 1.0, 1.0, 1.0]).tolist()
    task = load_task(
        _variant(tmp_path, _INDEFINITE_K1 + f"admittance:\n  damping_ratio: null\n  damping: {damping}\n")
    )
    env = InsertionEnv(task)
    try:
        env.reset(seed=0)
        done, steps = False, 0
        while not done:
            _, reward, done, _, info = env.step(0)
            steps += 1
        assert reward == task.reward.failure
        # the unstable admittance runs away: it must be stopped by a limit, long before the step limit
        assert info["failure_reason"] in {"lateral", "force", "torque", "unstable", "unreachable"}
        assert steps < task.termination.max_steps
    finally:
        env.close()


def test_a_non_finite_state_ends_the_episode_as_unstable() -> None:
    env = InsertionEnv(TASKS / "peg.yaml")
    try:
        env.reset(seed=0)
        env.step(0)
        cell = env.episode.cell
        real = cell.read_joints

        def poisoned() -> tuple[np.ndarray, np.ndarray]:
            q, qd = real()
            q[2] = np.nan  # e.g. a blow-up in the physics
            return q, qd

        cell.read_joints = poisoned  # type: ignore[method-assign]
        _, reward, done, _, info = env.step(0)
        assert done
        assert info["failure_reason"] == "unstable"
        assert env.episode.summary.detail == "non-finite state"
        assert reward == -1.0
    finally:
        env.close()


def test_task_text_errors_name_the_field() -> None:
    with pytest.raises(TaskError, match=r"^<text>: stiffness\.matrices\.K4: not positive definite"):
        task_from_yaml_text(
            (TASKS / "peg.yaml").read_text().replace("[300.0, 300.0, 800.0]", "[300.0, -300.0, 800.0]"),
            "<text>",
        )
