"""The Gymnasium env: the contract, determinism, reward, and the F/T sensor against the true contact."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from stiffrl.config import RewardConfig, load_task
from stiffrl.envs.episode import EpisodeSummary
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.envs.rewards import step_reward

TASKS = Path(__file__).resolve().parents[2] / "tasks"


@pytest.fixture(scope="module")
def env():
    e = InsertionEnv(TASKS / "peg.yaml")
    yield e
    e.close()


def test_check_env_passes_with_warnings_as_errors() -> None:
    """Gymnasium's checker, render check included, with every warning it raises an error (its
    warnings are how it reports infinite bounds, dtype mismatches, non-determinism, missing spec)."""
    import stiffrl.envs  # noqa: F401 - registers

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e = gym.make("stiffrl/PegInHole-v0", render_mode="rgb_array")
        try:
            check_env(e.unwrapped)
        finally:
            e.close()


def test_observation_bounds_are_finite_and_the_task_sets_them(env: InsertionEnv) -> None:
    space = env.observation_space
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    assert (
        space.high.tolist() == [env.task.state.bound] * 8
        and space.low.tolist() == [-env.task.state.bound] * 8
    )


def test_registered_id_makes_the_env() -> None:
    import stiffrl.envs  # noqa: F401 - registers

    e = gym.make("stiffrl/PegInHole-v0")
    try:
        assert e.action_space == gym.spaces.Discrete(4)
        assert e.observation_space.shape == (8,)
    finally:
        e.close()


def _trajectory(env: InsertionEnv, seed: int, actions: list[int]) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, _, term, trunc, _ = env.step(a)
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


def test_same_seed_gives_the_identical_trajectory(env: InsertionEnv) -> None:
    actions = [0] * 12 + [3] * 8
    a = _trajectory(env, 123, actions)
    _trajectory(env, 7, [1, 2, 1])  # whatever ran in between
    b = _trajectory(env, 123, actions)
    assert np.array_equal(a, b)
    c = _trajectory(env, 124, actions)
    assert not np.array_equal(a, c)  # a different seed draws a different hole error


def test_observation_is_normalised_as_the_task_says(env: InsertionEnv) -> None:
    obs, info = env.reset(seed=0, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0)})
    # start (-3, +3) mm from the nominal hole, scaled by 5 mm; p_z term 0 at the start; no force
    np.testing.assert_allclose(obs[:3], [-0.6, 0.6, 0.0], atol=2e-3)
    np.testing.assert_allclose(obs[3:], 0.0, atol=1e-3)
    assert info["hole_error_m"] == pytest.approx([0.0, 0.0])


def test_reward_function() -> None:
    cfg = RewardConfig(horizon_K=500, failure=-1.0, step_cost=0.0)
    assert step_reward(cfg, EpisodeSummary(success=True, steps=100), True) == pytest.approx(0.8)
    assert step_reward(cfg, EpisodeSummary(success=False, steps=100, failure_reason="force"), True) == -1.0
    assert step_reward(cfg, EpisodeSummary(steps=3), False) == 0.0
    cost = RewardConfig(step_cost=-0.01)
    assert step_reward(cost, EpisodeSummary(steps=3), False) == -0.01
    # the force cost: the last reward pays 0.1 per N of the peak above 10 N, whatever the outcome
    force = RewardConfig(force_cost_per_N=0.1, force_soft_limit_N=10.0)
    ok = EpisodeSummary(success=True, steps=100, peak_force_N=9.0)
    assert step_reward(force, ok, True) == pytest.approx(0.8)
    ok.peak_force_N = 13.0
    assert step_reward(force, ok, True) == pytest.approx(0.5)
    assert step_reward(force, EpisodeSummary(steps=100, peak_force_N=12.0), True) == pytest.approx(-1.2)
    assert step_reward(force, EpisodeSummary(steps=3, peak_force_N=30.0), False) == 0.0
    with pytest.raises(ValueError):
        RewardConfig(force_cost_per_N=-0.1)


def test_bad_reset_option_and_action_are_refused(env: InsertionEnv) -> None:
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"offsett_mm": (0, 0)})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in Discrete"):
        env.step(9)


@pytest.mark.slow
def test_ft_sensor_equals_the_true_contact_wrench_in_steady_contact() -> None:
    """Under the full loop, pressing with K4 on the hole block's top face (steady) and sliding with
    K1 (friction), the tared wrist reading equals the contact sum within 2 %."""
    task = load_task(TASKS / "peg.yaml")
    env = InsertionEnv(task, record=True)
    try:
        for action, window in ((3, (0.9, 1.2)), (0, (0.9, 1.2))):
            env.reset(seed=0, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0)})
            for _ in range(60):
                env.step(action)
            tr = env.episode.trace.arrays()
            sel = (tr["t"] >= window[0]) & (tr["t"] <= window[1])
            ft = tr["wrench"][sel, :3].mean(axis=0)
            true = tr["contact_wrench"][sel, :3].mean(axis=0)
            assert true[2] > 1.0  # really pressing
            np.testing.assert_allclose(ft, true, rtol=0.02, atol=0.02 * abs(true[2]))
            if action == 0:
                # sliding: friction opposes the motion, and both readings agree on its sign
                lateral = np.linalg.norm(true[:2])
                assert lateral > 0.05
    finally:
        env.close()
