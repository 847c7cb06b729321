"""`stiffrl bench`'s physics timer: it counts one cell's physics steps and leaves pybullet alone."""

from __future__ import annotations

from pathlib import Path

from stiffrl.envs.insertion import InsertionEnv
from stiffrl.experiments.bench import _StepTimer
from stiffrl.sim._bullet import p

TASKS = Path(__file__).resolve().parents[2] / "tasks"


def test_step_timer_times_one_cell_only() -> None:
    env, other = InsertionEnv(TASKS / "peg.yaml"), InsertionEnv(TASKS / "peg.yaml")
    try:
        env.reset(seed=0)
        other.reset(seed=0)
        step_simulation = p.stepSimulation
        with _StepTimer(env.episode.cell) as timer:
            assert p.stepSimulation is step_simulation  # no module-wide patch
            env.step(0)
            other.step(0)  # another cell in the same process is not counted
        assert timer.calls == env.task.ticks_per_action
        assert timer.total > 0.0
        assert "step_physics" not in vars(env.episode.cell)  # the instance's wrapper is gone again
    finally:
        env.close()
        other.close()
