"""Stable-Baselines3 works on the env out of the box: its checker passes and its DQN trains."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from stiffrl.envs.insertion import InsertionEnv

sb3 = pytest.importorskip("stable_baselines3", reason="the sb3 extra: pip install 'stiffrl[sb3]'")


def test_sb3_env_checker_passes_with_warnings_as_errors() -> None:
    from stable_baselines3.common.env_checker import check_env

    env = InsertionEnv("peg-smoke", diagnostics=False)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env, warn=True)
    finally:
        env.close()


@pytest.mark.slow
def test_sb3_dqn_trains_on_the_env() -> None:
    """A smoke-size SB3 DQN run: it steps the env for its budget, takes gradient steps, and its
    Q-network changes — SB3's own learning loop drives our env unmodified."""
    env = InsertionEnv("peg-smoke", diagnostics=False)
    try:
        model = sb3.DQN(
            "MlpPolicy",
            env,
            learning_starts=32,
            batch_size=16,
            buffer_size=500,
            train_freq=1,
            target_update_interval=50,
            policy_kwargs={"net_arch": [16]},
            seed=0,
            device="cpu",
        )
        before = [p.detach().clone() for p in model.q_net.parameters()]
        model.learn(total_timesteps=120)
        assert model.num_timesteps == 120
        assert model._n_updates >= 80  # one gradient step a step after learning_starts
        after = list(model.q_net.parameters())
        assert any(not np.allclose(a.detach().numpy(), b.numpy()) for a, b in zip(after, before, strict=True))
        action, _ = model.predict(env.reset(seed=1)[0], deterministic=True)
        assert env.action_space.contains(int(action))
    finally:
        env.close()
