"""The Gymnasium env: the contract, determinism, reward, and the F/T sensor against the true contact."""

from __future__ import annotations

import math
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
from stiffrl.experiments.study import with_overrides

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


def test_force_cost_at_peak_pays_each_step_for_the_newtons_it_adds() -> None:
    end = RewardConfig(force_cost_per_N=0.1, force_soft_limit_N=10.0, step_cost=-0.005)
    peak = RewardConfig(force_cost_per_N=0.1, force_soft_limit_N=10.0, step_cost=-0.005, force_cost_at="peak")
    # the episode's peak after each of 5 steps: below the limit, over it (11), flat, higher (13.5), done
    peaks = [4.0, 11.0, 11.0, 13.5, 13.5]
    prev, paid_peak, paid_end = 0.0, [], []
    for i, p in enumerate(peaks):
        done = i == len(peaks) - 1
        s = EpisodeSummary(success=done, steps=i + 1, peak_force_N=p)
        paid_peak.append(step_reward(peak, s, done, prev))
        paid_end.append(step_reward(end, s, done, prev))
        prev = p
    assert paid_peak[0] == pytest.approx(-0.005)  # under the limit: the step cost only
    assert paid_peak[1] == pytest.approx(-0.005 - 0.1)  # 1 N over the limit, paid on this step
    assert paid_peak[2] == pytest.approx(-0.005)  # the peak did not rise
    assert paid_peak[3] == pytest.approx(-0.005 - 0.25)  # 2.5 N more
    assert paid_peak[4] == pytest.approx(1.0 - 5 / 500)  # success, nothing new to pay
    assert paid_end[:4] == pytest.approx([-0.005] * 4)
    assert paid_end[4] == pytest.approx(1.0 - 5 / 500 - 0.35)
    assert sum(paid_peak) == pytest.approx(sum(paid_end))  # the same total, paid where it is caused


def test_env_pays_the_force_cost_at_the_peak() -> None:
    """Through InsertionEnv.step: the rewards' force part sums to the cost of the final peak."""
    # the contact's first newtons already pay
    cost = {"reward.force_cost_per_N": 0.1, "reward.force_soft_limit_N": 1.0, "reward.force_cost_at": "peak"}
    task = with_overrides(load_task("peg"), cost)
    env = InsertionEnv(task)
    env.reset(seed=3)
    rewards, done, steps = [], False, 0
    while not done and steps < 40:
        _, r, done, _, _ = env.step(task.action_names.index("K4"))
        rewards.append(r)
        steps += 1
    env.close()
    peak = env.episode.summary.peak_force_N
    assert peak > 1.0  # the part reached the surface and pressed
    step_costs = task.reward.step_cost * (len(rewards) - (1 if done else 0))
    final = 0.0
    if done:
        s = env.episode.summary
        final = 1.0 - s.steps / task.reward.horizon_K if s.success else task.reward.failure
    assert sum(rewards) == pytest.approx(step_costs + final - 0.1 * (peak - 1.0))
    assert sum(1 for r in rewards if r < task.reward.step_cost - 1e-12) >= 2  # paid over several steps


def test_shaping_changes_the_discounted_return_by_a_constant_of_the_start() -> None:
    """``reward.shaping_per_mm``: the same actions in a shaped and an unshaped env give the same
    trajectory, and the discounted returns differ by exactly −Φ(s₀) = scale × the start's lateral
    distance from the true hole axis — policy-invariant (Ng et al. 1999); the per-step terms are the
    potential's differences, so a step toward the hole earns and one away pays."""
    base = with_overrides(load_task("peg"), {"termination.max_steps": 40})
    shaped = with_overrides(base, {"reward.shaping_per_mm": 0.05})
    gamma = shaped.dqn.gamma
    envs = [InsertionEnv(base, diagnostics=False), InsertionEnv(shaped, diagnostics=False)]
    returns, dist0, dists = [0.0, 0.0], 0.0, []
    for i, e in enumerate(envs):
        _, info = e.reset(seed=11, options={"hole_error_mm": (2.0, -1.5)})
        rel = info["part_tip_rel_hole_m"]
        dist0 = math.hypot(rel[0], rel[1]) * 1e3
        done, k, rewards = False, 0, []
        while not done:
            _, r, done, _, info = e.step(shaped.action_names.index("K1") if k < 25 else 0)
            returns[i] += gamma**k * r
            rewards.append(r)
            if i == 0:
                rel = info["part_tip_rel_hole_m"]
                dists.append(math.hypot(rel[0], rel[1]) * 1e3)
            k += 1
        e.close()
        if i == 0:
            plain = rewards
    assert envs[0].episode.summary == envs[1].episode.summary  # shaping never touches the physics
    assert returns[1] - returns[0] == pytest.approx(0.05 * dist0, abs=1e-9)
    assert 0.05 * dist0 > 0.1  # the start is mm from the hole: the constant is not negligible
    # the step terms: γΦ(s') − Φ(s) with Φ = −0.05 d, and Φ = 0 after the last step
    prev = dist0
    for k, r in enumerate(rewards[:-1]):
        assert r - plain[k] == pytest.approx(-0.05 * (gamma * dists[k] - prev), abs=1e-9)
        prev = dists[k]
    assert rewards[-1] - plain[-1] == pytest.approx(0.05 * prev, abs=1e-9)
    with pytest.raises(ValueError):
        RewardConfig(shaping_per_mm=-0.01)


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


@pytest.mark.parametrize("guard_N", [None, 3.0])
def test_force_guard_holds_the_reference_at_the_bound(guard_N: float | None) -> None:
    """Pressing with K4 (z 800 N/m) on the block's top face: without the guard the static force
    follows the reference down (K_z·depth); with ``trajectory.force_guard_N`` the reference's clock
    stops at the bound, so the force settles there while the episode's clock runs on."""
    task = with_overrides(load_task(TASKS / "peg-paper-kr50.yaml"), {"trajectory.force_guard_N": guard_N})
    env = InsertionEnv(task, record=True)
    try:
        env.reset(seed=0, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0)})
        for _ in range(100):  # 2 s: the reference 8.5 mm below the surface without the guard
            env.step(task.action_names.index("K4"))
        ep = env.episode
        tr = ep.trace.arrays()
        late = tr["t"] >= 1.8
        fz = float(np.mean(np.abs(tr["contact_wrench"][late, 2])))
        depth_ref = float(-np.mean(tr["x_traj"][late, 2]))  # the reference below the surface (m)
        if guard_N is None:
            assert ep.traj_tick == ep.tick
            # closed form: F = K_z·(depth − F/k_grasp) + D_z·v, the reference moving at v = 5 mm/s
            k_z, k_grasp, v = 800.0, task.grasp.translational_stiffness_N_per_m, 5e-3
            d_z = 2.0 * task.admittance.damping_ratio * math.sqrt(task.admittance.mass[2] * k_z)
            assert fz == pytest.approx((k_z * depth_ref + d_z * v) / (1.0 + k_z / k_grasp), rel=0.02)
            assert fz > 5.0
        else:
            assert fz == pytest.approx(guard_N, abs=0.15)  # held at the bound (one tick's lag)
            assert ep.traj_tick < ep.tick - 500  # the reference waited for more than 0.5 s
            # at rest: F = K_z·(depth − F/k_grasp)
            k_grasp = task.grasp.translational_stiffness_N_per_m
            assert 800.0 * depth_ref / (1.0 + 800.0 / k_grasp) == pytest.approx(guard_N, rel=0.03)
            assert not ep.summary.peak_force_N > guard_N + 0.5
    finally:
        env.close()


def test_force_guard_is_refused_where_a_policy_plans_on_the_unguarded_schedule(tmp_path: Path) -> None:
    from stiffrl.agents.baselines import SpiralPolicy
    from stiffrl.config import TaskError

    guarded = with_overrides(load_task(TASKS / "peg.yaml"), {"trajectory.force_guard_N": 5.0})
    with pytest.raises(ValueError, match="force_guard_N"):
        SpiralPolicy(guarded)
    path = tmp_path / "guarded-conventional.yaml"
    path.write_text(f"extends: {TASKS / 'peg-conventional.yaml'}\ntrajectory:\n  force_guard_N: 5.0\n")
    with pytest.raises(TaskError, match=r"trajectory\.force_guard_N"):
        load_task(path)
