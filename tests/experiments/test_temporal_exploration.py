"""``dqn.temporal_exploration``: εz-greedy actors (Dabney, Ostrovski & Barreto 2021) — an exploring
step holds its random action for n ~ zeta(mu) steps (at most ``max_steps``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from test_actors import PIPE3, _train_both_ways
from test_train import TOY, Corridor

from stiffrl.config import TemporalExplorationConfig
from stiffrl.experiments.actors import ActorJob, _Greedy, actor_rng, hold_steps, run_actor_episode
from stiffrl.experiments.train import train
from stiffrl.io.trainlog import read_trainlog

TEMPORAL3 = PIPE3.model_copy(update={"temporal_exploration": TemporalExplorationConfig(mu=2.0)})


class Loop(gym.Env[np.ndarray, np.int64]):
    """``n_actions`` actions that change nothing, a constant observation, ``length`` steps."""

    def __init__(self, length: int = 4000, n_actions: int = 16) -> None:
        self.length, self.t = length, 0
        self.action_space = spaces.Discrete(n_actions)
        self.observation_space = spaces.Box(0.0, 1.0, (3,), np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        self.t = 0
        return np.full(3, 0.5, np.float32), {}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self.t += 1
        return np.full(3, 0.5, np.float32), 0.0, False, self.t >= self.length, {"success": False}


def _runs(actions: np.ndarray) -> np.ndarray:
    """Lengths of the maximal runs of equal consecutive actions."""
    cuts = np.flatnonzero(np.diff(actions)) + 1
    return np.diff(np.concatenate([[0], cuts, [len(actions)]]))


def _weights() -> bytes:
    from stiffrl.agents.dqn import DQNAgent, policy_bytes

    return policy_bytes(DQNAgent(3, 16, TEMPORAL3, seed=0), online=True)


def test_the_hold_is_zeta_distributed_and_capped() -> None:
    rng = np.random.default_rng(3)
    n = np.array([hold_steps(rng, 2.0, 10_000) for _ in range(40_000)])
    zeta2 = np.pi**2 / 6
    for k, want in [(1, 1 / zeta2), (2, 0.25 / zeta2)]:  # P(n = k) = k^-2 / ζ(2)
        assert np.mean(n == k) == pytest.approx(want, abs=0.01)
    tail = sum(j**-2.0 for j in range(10, 200_000)) / zeta2  # P(n ≥ 10) ≈ 0.064
    assert np.mean(n >= 10) == pytest.approx(tail, abs=0.006)
    capped = np.array([hold_steps(rng, 1.5, 7) for _ in range(5_000)])
    assert capped.max() == 7 and capped.min() == 1 and np.mean(capped == 7) > 0.2


def test_exploring_actors_hold_their_random_action() -> None:
    """ε = 1 on 16 do-nothing actions: plain ε-greedy changes action at nearly every step (a run of
    equal actions ≥ 5 long has probability 16^-4); εz-greedy holds runs of tens of steps, as many as
    the zeta tail says, and never longer than the cap allows."""
    weights, env = _weights(), Loop()
    plain = run_actor_episode(env, _Greedy(), ActorJob(1, 0, 5, 1.0, weights))
    held = run_actor_episode(env, _Greedy(), ActorJob(1, 0, 5, 1.0, weights, repeat=(2.0, 10_000)))
    capped = run_actor_episode(env, _Greedy(), ActorJob(1, 0, 5, 1.0, weights, repeat=(2.0, 3)))
    assert _runs(plain.actions).max() < 5
    runs = _runs(held.actions)
    # ≈ 4000 / E[n] ≈ 730 holds, P(n ≥ 30) ≈ 0.02 each: about 15 runs of 30 steps or more
    assert 5 <= np.sum(runs >= 30) <= 30
    assert _runs(capped.actions).max() < 3 * 3  # a longer run needs three same-action draws in a row
    # the steps are the env's: every observation after reset, and the episode is the env's length
    assert len(held.actions) == len(plain.actions) == 4000


def test_with_epsilon_0_the_hold_changes_nothing() -> None:
    """Greedy actors draw nothing: εz-greedy at ε = 0 is the greedy episode, step for step."""
    weights, env = _weights(), Loop(length=50)
    a = run_actor_episode(env, _Greedy(), ActorJob(1, 0, 5, 0.0, weights))
    b = run_actor_episode(env, _Greedy(), ActorJob(1, 0, 5, 0.0, weights, repeat=(2.0, 10_000)))
    assert np.array_equal(a.actions, b.actions) and np.array_equal(a.obs, b.obs)


def test_the_hold_draws_from_the_episodes_own_stream() -> None:
    """The draws are the episode's actor stream: the same job gives the same episode; another index
    another one."""
    weights, env = _weights(), Loop(length=300)
    jobs = [ActorJob(1, i, 5, 0.7, weights, repeat=(2.0, 10_000)) for i in (0, 0, 1)]
    a, b, c = (run_actor_episode(env, _Greedy(), j).actions for j in jobs)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert actor_rng(1, 0).random() == actor_rng(1, 0).random()


def test_a_temporally_exploring_run_is_the_same_whoever_collects(tmp_path: Path) -> None:
    _train_both_ways(TEMPORAL3, 5, tmp_path)
    # and it is another run than ε-greedy's (the same seeds, the held actions)
    train(Corridor, "corridor", PIPE3, 11, 5, tmp_path / "c")
    ea, ec = (read_trainlog(tmp_path / d / "train.h5").episodes() for d in "ac")
    assert not (np.array_equal(ea["return"], ec["return"]) and np.array_equal(ea["steps"], ec["steps"]))


def test_temporally_exploring_actors_learn_the_corridor(tmp_path: Path) -> None:
    cfg = TOY.model_copy(
        update={"actors": 4, "pipeline": True, "temporal_exploration": TemporalExplorationConfig()}
    )
    res = train(Corridor, "corridor", cfg, 150, 3, tmp_path)
    ev = read_trainlog(tmp_path / "train.h5").evals()
    assert ev["success_rate"][0] <= 0.2
    # held random actions (a long "left" or "stay") make some evaluations dip; the last two thirds
    # average ≥ 0.8 (ε-greedy's: 0.99 on this seed; εz-greedy's 0.9)
    assert ev["success_rate"][len(ev["success_rate"]) // 3 :].mean() >= 0.8
    assert res.best_eval is not None and res.best_eval.success_rate == 1.0
