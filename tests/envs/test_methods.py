"""The conventional method (``method: position``) and scripted reference commands in the 1 kHz loop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from stiffrl.config import load_task
from stiffrl.envs.episode import ReferenceCommand
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.experiments.rollout import make_jobs, run_episodes

TASKS = Path(__file__).resolve().parents[2] / "tasks"


@pytest.fixture(scope="module")
def conv_env():
    e = InsertionEnv(TASKS / "peg-conventional.yaml", record=True)
    yield e
    e.close()


def test_position_method_env_passes_the_checker(conv_env: InsertionEnv) -> None:
    check_env(conv_env, skip_render_check=True)
    assert conv_env.action_space.n == 4
    assert conv_env.task.action_names == ["+x-y", "+x", "-y", "hold"]


def test_a_position_action_ramps_the_reference_one_step_per_period(conv_env: InsertionEnv) -> None:
    task = conv_env.task
    names = task.action_names
    plan = [names.index("+x")] * 5 + [names.index("hold")] * 5 + [names.index("+x-y")] * 3
    conv_env.reset(seed=3, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0)})
    for a in plan:
        _, _, term, _, _ = conv_env.step(a)
        assert not term
    tr = conv_env.episode.trace.arrays()
    n = task.ticks_per_action
    step = task.position.step_mm * 1e-3
    ref = tr["x_traj"]
    assert ref.shape[0] == len(plan) * n
    k = np.arange(ref.shape[0])  # row i: the reference of tick i, the trajectory at t = i·1 ms
    dx = ref[:, 0] + 3e-3
    dy = ref[:, 1] - 3e-3
    # 5 steps +x: a ramp of one step per 20 ms; then held; then diagonal steps of the same length
    np.testing.assert_allclose(dx[: 5 * n], step * k[: 5 * n] / n, atol=1e-12)
    np.testing.assert_allclose(dx[5 * n : 10 * n], 5 * step, atol=1e-12)
    diag = step / np.sqrt(2.0) * (k[10 * n :] - 10 * n) / n
    np.testing.assert_allclose(dx[10 * n :], 5 * step + diag, atol=1e-12)
    np.testing.assert_allclose(dy[: 10 * n], 0.0, atol=1e-12)
    np.testing.assert_allclose(dy[10 * n :], -diag, atol=1e-12)
    # the descent is the trajectory's own
    t = tr["t"]
    z0 = task.trajectory.start_height_mm * 1e-3
    dt = task.dt
    np.testing.assert_allclose(t, (k + 1) * dt, atol=1e-12)  # the time stamp is after the physics step
    np.testing.assert_allclose(ref[:, 2], z0 - task.trajectory.descent_speed_mm_s * 1e-3 * k * dt, atol=1e-12)
    # one fixed stiffness throughout: no switches, and the tip (no contact yet) follows the reference
    assert conv_env.episode.summary.switches == 0
    assert conv_env.episode.summary.t_contact is None
    err = np.abs(tr["tip_pos"][:, :2] - ref[:, :2]).max(axis=1)
    # the joint PD (Kp 500/s², Kd 50/s: a ≈ 70 ms slow pole) lags a 10 mm/s ramp by ≈ 150 µm and
    # overshoots by ≈ 100 µm when it stops, then settles
    assert err.max() < 0.2e-3
    held = err[5 * n : 10 * n]
    assert held[-1] < 0.8 * held.max()


def test_scripted_command_overrides_the_actions_velocity(conv_env: InsertionEnv) -> None:
    conv_env.reset(seed=3, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0)})
    plus_x = conv_env.task.action_names.index("+x")
    conv_env.step(ReferenceCommand(plus_x, (0.0, 0.01, 0.005)))
    conv_env.step(ReferenceCommand(plus_x, (0.0, 0.0, 0.0)))
    ref = conv_env.episode.trace.arrays()["x_traj"]
    n = conv_env.task.ticks_per_action
    # the first step moved the reference 0.2 mm in y (not the action's +x); the second held it
    np.testing.assert_allclose(ref[n:, :2] - [-3e-3, 3e-3], [[0.0, 0.01 * 0.02]] * n, atol=1e-12)
    z0 = conv_env.task.trajectory.start_height_mm * 1e-3
    np.testing.assert_allclose(ref[:n, 2], z0, atol=1e-12)  # the +5 mm/s cancelled the descent
    with pytest.raises(ValueError, match="not in Discrete"):
        conv_env.step(ReferenceCommand(9, (0.0, 0.0, 0.0)))


def test_conventional_oracle_and_spiral_insert() -> None:
    """One episode each of the two baselines end to end (the conventional oracle on its own task)."""
    conv = load_task(TASKS / "peg-conventional.yaml")
    (oracle,) = run_episodes(conv, "oracle", make_jobs(5, 1))
    assert oracle.summary["success"], oracle.summary
    assert oracle.summary["switches"] == 0
    assert set(oracle.actions.tolist()) <= {0, 1, 2, 3} and 3 in oracle.actions.tolist()
    peg = load_task(TASKS / "peg-paper-kr50.yaml")
    # a hole 0.7 mm off the nominal: landing on the nominal misses it, the spiral finds it
    (spiral,) = run_episodes(peg, "spiral", [make_jobs(5, 1, {"hole_error_mm": (-0.7, 0.0)})[0]])
    s = spiral.summary
    assert s["success"], s
    assert s["search_time_s"] > 0.5  # it had to search
    assert s["peak_force_N"] < 2 * peg.spiral.press_force_N
    assert set(spiral.actions.tolist()) == {peg.action_names.index("K4")}
