"""DQN pieces: network, replay buffer, agent update rules, exact state round trips, policy files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from stiffrl.agents.baselines import Policy
from stiffrl.agents.dqn import (
    DQNAgent,
    GreedyPolicy,
    PolicyFileError,
    PrioritizedReplayBuffer,
    QNetwork,
    ReplayBuffer,
    load_policy,
    save_policy,
)
from stiffrl.config import DQNConfig, PrioritizedConfig

torch.set_num_threads(1)

SMALL = DQNConfig(
    hidden=[16, 16],
    buffer_size=100,
    batch_size=8,
    target_sync_steps=5,
    learning_starts=10,
    train_every_steps=2,
    epsilon_decay=0.9,
    epsilon_min=0.1,
)


def _fill(agent: DQNAgent, n: int, seed: int = 0) -> list[float | None]:
    """Feed ``n`` random transitions (from a fixed stream) and return observe()'s results."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        o = rng.normal(size=agent.obs_dim).astype(np.float32)
        a = agent.act(o)
        out.append(
            agent.observe(o, a, float(rng.normal()), rng.normal(size=agent.obs_dim), bool(rng.random() < 0.2))
        )
    return out


def _states_equal(a: object, b: object) -> bool:
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_states_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_states_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


# ------------------------------------------------------------------------------------ network
def test_qnetwork_shapes_and_seeded_init() -> None:
    g1, g2, g3 = (torch.Generator().manual_seed(s) for s in (1, 1, 2))
    a, b, c = (QNetwork(8, 4, [64, 64], generator=g) for g in (g1, g2, g3))
    assert a(torch.zeros(5, 8)).shape == (5, 4)
    assert a(torch.zeros(8)).shape == (4,)
    assert [m.out_features for m in a.net if isinstance(m, torch.nn.Linear)] == [64, 64, 4]
    assert all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters(), strict=True))
    assert not torch.equal(a.net[0].weight, c.net[0].weight)
    # nn.Linear's default scheme: |w| ≤ 1/√fan_in (Kaiming-uniform with a = √5), |b| ≤ 1/√fan_in.
    assert a.net[0].weight.abs().max() <= 1 / math.sqrt(8) + 1e-7
    assert a.net[2].bias.abs().max() <= 1 / math.sqrt(64) + 1e-7
    assert a.net[0].weight.std().item() == pytest.approx(1 / math.sqrt(8) / math.sqrt(3), rel=0.15)


def test_agent_never_touches_global_rngs() -> None:
    torch_state = torch.get_rng_state()
    np_state = np.random.get_state()[1].copy()  # noqa: NPY002 - checking the legacy global RNG
    agent = DQNAgent(4, 3, SMALL, seed=5)
    _fill(agent, 40)
    assert torch.equal(torch.get_rng_state(), torch_state)
    assert np.array_equal(np.random.get_state()[1], np_state)  # noqa: NPY002


def test_same_seed_same_weights_and_actions() -> None:
    a, b, c = DQNAgent(4, 3, SMALL, 7), DQNAgent(4, 3, SMALL, 7), DQNAgent(4, 3, SMALL, 8)
    assert _states_equal(a.q.state_dict(), b.q.state_dict())
    assert not _states_equal(a.q.state_dict(), c.q.state_dict())
    la, lb = _fill(a, 60), _fill(b, 60)
    assert la == lb
    assert _states_equal(a.state_dict(), b.state_dict())


# ------------------------------------------------------------------------------ replay buffer
def test_replay_buffer_wraps_and_samples_with_the_given_rng() -> None:
    buf = ReplayBuffer(5, 2)
    for i in range(7):
        buf.add(np.full(2, i), i % 3, float(i), np.full(2, i + 0.5), i == 6)
    assert len(buf) == 5 and buf.ptr == 2
    # rows 0, 1 were overwritten by transitions 5, 6; rows 2..4 hold 2..4
    assert buf.rewards.tolist() == [5.0, 6.0, 2.0, 3.0, 4.0]
    assert buf.terminated.tolist() == [0.0, 1.0, 0.0, 0.0, 0.0]
    assert buf.obs.dtype == np.float32 and buf.next_obs[1, 0] == pytest.approx(6.5)
    b1 = buf.sample(64, np.random.default_rng(3))
    b2 = buf.sample(64, np.random.default_rng(3))
    assert np.array_equal(b1.rewards, b2.rewards)
    assert b1.obs.shape == (64, 2) and b1.actions.dtype == np.int64
    assert set(b1.rewards.tolist()) == {2.0, 3.0, 4.0, 5.0, 6.0}
    # a transition's fields stay together
    assert np.allclose(b1.next_obs[:, 0] - b1.obs[:, 0], 0.5)
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(3, 2).sample(1, np.random.default_rng())


def test_replay_buffer_state_round_trip_and_rollback() -> None:
    buf = ReplayBuffer(6, 3)
    rng = np.random.default_rng(0)
    for _ in range(4):
        buf.add(rng.normal(size=3), 1, 0.5, rng.normal(size=3), False)
    before = buf.state_dict()
    buf.mark()
    for _ in range(9):  # wraps: overwrites every row, some twice
        buf.add(rng.normal(size=3), 2, -1.0, rng.normal(size=3), True)
    assert len(buf) == 6
    buf.rollback()
    assert _states_equal(buf.state_dict(), before)
    other = ReplayBuffer(6, 3)
    other.load_state_dict(before)
    assert _states_equal(other.state_dict(), before)
    assert np.array_equal(other.obs, buf.obs[:6] * (np.arange(6) < 4)[:, None])
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(7, 3).load_state_dict(before)


# ------------------------------------------------------------------------------ update rules
def test_epsilon_decays_per_episode_with_floor() -> None:
    agent = DQNAgent(2, 2, SMALL, 0)
    eps = []
    for _ in range(30):
        eps.append(agent.epsilon)
        agent.end_episode()
    expected = [max(0.1, 0.9**k) for k in range(30)]
    assert eps == pytest.approx(expected, abs=1e-12)
    assert eps[-1] == 0.1 and agent.episodes == 30
    _fill(agent, 5)  # steps do not decay ε
    assert agent.epsilon == 0.1


def test_learning_starts_and_train_every() -> None:
    agent = DQNAgent(3, 2, SMALL, 0)
    losses = _fill(agent, 30)
    took = [i + 1 for i, loss in enumerate(losses) if loss is not None]
    # env steps 1..30; learn when steps > learning_starts (10) and steps % train_every (2) == 0
    assert took == list(range(12, 31, 2))
    assert agent.grad_steps == len(took) == 10
    assert agent.env_steps == 30
    assert all(isinstance(loss, float) and loss >= 0 for loss in losses if loss is not None)


def test_target_network_syncs_every_target_sync_steps() -> None:
    cfg = SMALL.model_copy(update={"learning_starts": 0, "train_every_steps": 1, "batch_size": 4})
    agent = DQNAgent(3, 2, cfg, 1)
    _fill(agent, 7)  # a step at env steps 4..7 (once the buffer holds a batch): 4 gradient steps
    assert agent.grad_steps == 4
    assert not torch.equal(agent.q.net[0].weight, agent.q_target.net[0].weight)
    _fill(agent, 1, seed=9)  # the 5th step syncs
    assert agent.grad_steps == 5
    assert _states_equal(agent.q.state_dict(), agent.q_target.state_dict())


def test_loss_is_huber_on_the_td_target() -> None:
    cfg = SMALL.model_copy(update={"gamma": 0.9, "batch_size": 4, "learning_starts": 0, "buffer_size": 4})
    agent = DQNAgent(2, 3, cfg, 3)
    s, s2 = np.array([0.3, -0.2], np.float32), np.array([1.0, 0.5], np.float32)
    with torch.no_grad():
        q_sa = agent.q(torch.from_numpy(s))[1]
        q_next = agent.q_target(torch.from_numpy(s2)).max()
    for term, r in ((False, 2.0), (True, -1.0)):
        agent.buffer = ReplayBuffer(4, 2)
        for _ in range(4):
            agent.buffer.add(s, 1, r, s2, term)
        agent.q.load_state_dict(agent.q_target.state_dict())
        target = r + (0.0 if term else 0.9 * q_next.item())
        expected = F.smooth_l1_loss(q_sa, torch.tensor(target)).item()
        assert agent.learn() == pytest.approx(expected, rel=1e-6)


def test_double_dqn_values_the_online_networks_choice_with_the_target_network() -> None:
    cfg = SMALL.model_copy(update={"gamma": 0.9, "batch_size": 4, "learning_starts": 0, "buffer_size": 4})
    s, s2 = np.array([0.3, -0.2], np.float32), np.array([1.0, 0.5], np.float32)
    losses = {}
    for double in (False, True):
        agent = DQNAgent(2, 3, cfg.model_copy(update={"double": double}), 3)
        # make the online and target networks disagree on the best next action
        with torch.no_grad():
            for prm in agent.q_target.parameters():
                prm.mul_(-1.0)
            q_sa = agent.q(torch.from_numpy(s))[1]
            online_next = agent.q(torch.from_numpy(s2))
            target_next = agent.q_target(torch.from_numpy(s2))
        assert int(online_next.argmax()) != int(target_next.argmax())
        for _ in range(4):
            agent.buffer.add(s, 1, 2.0, s2, False)
        next_value = target_next[int(online_next.argmax())] if double else target_next.max()
        expected = F.smooth_l1_loss(q_sa, torch.tensor(2.0 + 0.9 * next_value.item())).item()
        losses[double] = agent.learn()
        assert losses[double] == pytest.approx(expected, rel=1e-6)
    assert losses[True] != pytest.approx(losses[False])


def test_a_training_checkpoint_serves_as_a_greedy_policy(tmp_path: Path) -> None:
    agent = DQNAgent(8, 4, SMALL, 5)
    _fill(agent, 30)
    path = tmp_path / "latest.pt"
    torch.save({"format": "stiffrl-train-checkpoint", "agent": agent.state_dict(), "episodes_done": 7}, path)
    policy = load_policy(path, expect_obs_dim=8, expect_n_actions=4)
    obs = np.linspace(-1, 1, 8).astype(np.float32)
    assert np.allclose(policy.q_values(obs), agent.q_values(obs))
    assert policy.meta["checkpoint_episodes"] == 7
    with pytest.raises(PolicyFileError, match="policy expects 8 observations and 4 actions"):
        load_policy(path, expect_obs_dim=8, expect_n_actions=5)


def test_n_step_transitions_carry_discounted_sums_and_the_state_n_steps_on() -> None:
    cfg = SMALL.model_copy(update={"gamma": 0.5, "n_step": 2, "learning_starts": 10_000})
    agent = DQNAgent(1, 2, cfg, 0)
    obs = [np.array([float(i)], np.float32) for i in range(5)]
    rewards = [1.0, 2.0, 4.0, 8.0]
    for i in range(4):
        agent.observe(obs[i], i % 2, rewards[i], obs[i + 1], terminated=i == 3)
    b = agent.buffer
    assert b.size == 4
    got = [
        (float(b.obs[i, 0]), float(b.rewards[i]), float(b.next_obs[i, 0]), bool(b.terminated[i]))
        for i in range(4)
    ]
    assert got == [
        (0.0, 1.0 + 0.5 * 2.0, 2.0, False),  # bootstraps from s_2 with γ² (learn)
        (1.0, 2.0 + 0.5 * 4.0, 3.0, False),
        (2.0, 4.0 + 0.5 * 8.0, 4.0, True),  # tails at the terminal: no bootstrap
        (3.0, 8.0, 4.0, True),
    ]
    assert agent._gamma_n == 0.25


def test_gradient_norm_is_clipped() -> None:
    def grad_norm(clip: float | None) -> float:
        cfg = SMALL.model_copy(update={"grad_clip": clip, "learning_starts": 0, "buffer_size": 8})
        agent = DQNAgent(2, 2, cfg, 0)
        for _ in range(8):
            agent.buffer.add(np.ones(2), 0, 1e4, np.ones(2), True)  # TD error in Huber's linear part
        agent.learn()
        return torch.sqrt(sum((p.grad**2).sum() for p in agent.q.parameters())).item()

    assert grad_norm(None) > 1.0  # Huber bounds |∂L/∂Q| by 1, so the raw norm is O(1) here
    assert grad_norm(0.1) == pytest.approx(0.1, rel=1e-4)


@pytest.mark.parametrize(
    "prioritized", [None, PrioritizedConfig(beta_steps=500)], ids=["uniform", "prioritized"]
)
def test_learns_a_contextual_bandit(prioritized: PrioritizedConfig | None) -> None:
    """One-step episodes: reward 1 for the action matching the sign of obs[0], else 0 → Q → (0, 1)."""
    cfg = DQNConfig(
        hidden=[16],
        learning_rate=1e-2,
        batch_size=32,
        buffer_size=500,
        learning_starts=32,
        target_sync_steps=20,
        prioritized=prioritized,
    )
    agent = DQNAgent(1, 2, cfg, 0)
    rng = np.random.default_rng(0)
    for _ in range(600):
        o = np.array([rng.choice([-1.0, 1.0])], np.float32)
        a = agent.act(o)
        agent.observe(o, a, float(a == (o[0] > 0)), o, True)
    q = agent.q_values(np.array([[-1.0], [1.0]], np.float32))
    assert q.shape == (2, 2)
    assert q[0] == pytest.approx([1.0, 0.0], abs=0.1)
    assert q[1] == pytest.approx([0.0, 1.0], abs=0.1)
    assert agent.act(np.array([1.0], np.float32), greedy=True) == 1


def test_greedy_act_draws_no_random_numbers() -> None:
    agent = DQNAgent(3, 4, SMALL, 0)
    state = agent.rng.bit_generator.state
    for _ in range(10):
        agent.act(np.zeros(3, np.float32), greedy=True)
    assert agent.rng.bit_generator.state == state
    q = agent.q_values(np.zeros(3, np.float32))
    assert agent.act(np.zeros(3, np.float32), greedy=True) == int(np.argmax(q))


# ------------------------------------------------------------------------------ persistence
def test_state_dict_round_trip_through_a_weights_only_file(tmp_path: Path) -> None:
    a = DQNAgent(4, 3, SMALL, 11)
    _fill(a, 50)
    a.end_episode()
    path = tmp_path / "agent.pt"
    torch.save(a.state_dict(), path)
    b = DQNAgent(4, 3, SMALL, 999)  # another seed: everything must come from the file
    b.load_state_dict(torch.load(path, weights_only=True))
    assert _states_equal(a.state_dict(), b.state_dict())
    la, lb = _fill(a, 40, seed=4), _fill(b, 40, seed=4)
    assert la == lb and any(x is not None for x in la)
    assert _states_equal(a.state_dict(), b.state_dict())
    with pytest.raises(ValueError, match="configuration"):
        DQNAgent(4, 3, SMALL.model_copy(update={"gamma": 0.5}), 0).load_state_dict(a.state_dict())
    with pytest.raises(ValueError, match="observations"):
        DQNAgent(5, 3, SMALL, 0).load_state_dict(a.state_dict())


def test_snapshot_restores_everything_after_a_wrap() -> None:
    agent = DQNAgent(3, 2, SMALL, 2)
    _fill(agent, 80)
    before = agent.state_dict()
    agent.snapshot()
    _fill(agent, 70, seed=1)  # wraps the 100-row buffer, trains, syncs
    agent.end_episode()
    assert not _states_equal(agent.state_dict(), before)
    agent.restore_snapshot()
    assert _states_equal(agent.state_dict(), before)


# ------------------------------------------------------------------------------ policy files
def test_policy_file_round_trip(tmp_path: Path) -> None:
    agent = DQNAgent(8, 4, DQNConfig(), 0)
    path = tmp_path / "best.pt"
    meta = {"task_name": "peg", "normalisation": "p/0.005 m, f/20 N", "episode": 120, "eval": {"x": [1, 2.5]}}
    save_policy(path, agent, meta)
    assert [p.name for p in tmp_path.iterdir()] == ["best.pt"]  # no temp files left
    raw = torch.load(path, weights_only=True)
    assert raw["format"] == "stiffrl-policy" and raw["hidden"] == [64, 64] and raw["obs_dim"] == 8
    policy = load_policy(path, expect_obs_dim=8, expect_n_actions=4)
    assert isinstance(policy, GreedyPolicy)
    as_policy: Policy = policy  # the baselines' protocol (structural; not runtime-checkable)
    assert callable(as_policy.reset) and callable(as_policy.act)
    assert policy.name == "dqn:best.pt"
    assert policy.meta["task_name"] == "peg" and policy.meta["episode"] == 120
    assert policy.meta["normalisation"].startswith("p/0.005")
    obs = np.random.default_rng(0).normal(size=(50, 8)).astype(np.float32)
    np.testing.assert_array_equal(policy.q_values(obs), agent.q_values(obs))
    policy.reset(np.random.default_rng(1))
    assert [policy.act(o, {}) for o in obs] == [agent.act(o, greedy=True) for o in obs]
    with pytest.raises(TypeError, match="ndarray"):
        save_policy(tmp_path / "x.pt", agent, {"bad": np.zeros(2)})


def test_policy_size_mismatch_is_one_clear_line(tmp_path: Path) -> None:
    path = tmp_path / "p.pt"
    save_policy(path, DQNAgent(8, 4, DQNConfig(), 0), {"task_name": "peg"})
    with pytest.raises(PolicyFileError) as exc:
        load_policy(path, expect_obs_dim=8, expect_n_actions=5)
    assert str(exc.value) == f"{path}: policy expects 8 observations and 4 actions, task has 8 and 5"
    assert load_policy(path).n_actions == 4  # nothing expected: nothing checked


class _Payload:
    """Unpickling this would create ``marker``: stands in for arbitrary code in a hostile file."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (str(self.marker), "w"))


@pytest.mark.parametrize(
    "kind", ["missing", "garbage", "truncated", "not_a_dict", "version", "shapes", "code"]
)
def test_bad_policy_files_raise_policy_file_error(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "p.pt"
    save_policy(path, DQNAgent(8, 4, DQNConfig(hidden=[8]), 0), {})
    marker = tmp_path / "pwned"
    if kind == "missing":
        path = tmp_path / "nope.pt"
    elif kind == "garbage":
        path.write_bytes(b"\x00not a zip" * 10)
    elif kind == "truncated":
        path.write_bytes(path.read_bytes()[:200])
    elif kind == "not_a_dict":
        torch.save([1, 2, 3], path)
    elif kind == "version":
        data = torch.load(path, weights_only=True)
        torch.save({**data, "version": 99}, path)
    elif kind == "shapes":
        data = torch.load(path, weights_only=True)
        torch.save({**data, "hidden": [9]}, path)
    elif kind == "code":
        data = torch.load(path, weights_only=True)
        torch.save({**data, "meta": {"x": _Payload(marker)}}, path)
        with open(path, "rb") as f:  # the payload is real: a plain unpickle would run it
            assert f.read(2) == b"PK"
    with pytest.raises(PolicyFileError) as exc:
        load_policy(path, 8, 4)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(str(path))
    expected = {
        "missing": "no such policy file",
        "garbage": "not a readable policy file",
        "truncated": "not a readable policy file",
        "not_a_dict": "not a stiffrl policy file",
        "version": "version 99",
        "shapes": "inconsistent",
        "code": "not a readable policy file",
    }[kind]
    assert expected in msg
    assert not marker.exists()
    if kind == "code":  # and it would have run under an unrestricted load
        torch.load(path, weights_only=False)
        assert marker.exists()


# ------------------------------------------------------------------------- Polyak averaging
AVG = SMALL.model_copy(update={"average_tau": 0.25})


def _params(net: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in net.parameters()]


def test_the_averaged_network_follows_the_online_one_by_tau_per_gradient_step() -> None:
    agent = DQNAgent(3, 4, AVG, 5)
    assert agent.q_avg is not None and agent.greedy_net is agent.q_avg
    assert all(torch.equal(a, b) for a, b in zip(_params(agent.q_avg), _params(agent.q), strict=True))
    _fill(agent, 30)
    assert agent.grad_steps > 0
    before = _params(agent.q_avg)
    agent.learn()
    online = _params(agent.q)
    for old, new, theta in zip(before, _params(agent.q_avg), online, strict=True):
        torch.testing.assert_close(new, old + 0.25 * (theta - old), rtol=0, atol=1e-7)
    assert any(not torch.equal(a, b) for a, b in zip(_params(agent.q_avg), online, strict=True))
    # the greedy policy acts on the average, exploration on the online network
    x = np.linspace(-2, 2, 3, dtype=np.float32)
    with torch.no_grad():
        qa = agent.q_avg(torch.from_numpy(x)).numpy()
    assert np.array_equal(agent.q_values(x), qa)
    assert agent.act(x, greedy=True) == int(np.argmax(qa))


def test_averaging_leaves_exploration_and_learning_unchanged() -> None:
    plain, avg = DQNAgent(4, 3, SMALL, 7), DQNAgent(4, 3, AVG, 7)
    assert _fill(plain, 60) == _fill(avg, 60)
    plain.end_episode()
    avg.end_episode()
    a, b = plain.state_dict(), avg.state_dict()
    assert a["q_avg"] is None and b["q_avg"] is not None
    for key in ("q", "q_target", "optimizer", "buffer", "np_rng", "env_steps", "grad_steps", "epsilon"):
        assert _states_equal(a[key], b[key]), key


def test_policy_files_hold_the_average_and_actors_get_the_online_weights(tmp_path: Path) -> None:
    import io

    from stiffrl.agents.dqn import policy_bytes

    agent = DQNAgent(8, 4, AVG, 1)
    _fill(agent, 40)
    save_policy(tmp_path / "best.pt", agent)
    saved = torch.load(tmp_path / "best.pt", weights_only=True)["weights"]
    assert _states_equal(saved, {k: v.clone() for k, v in agent.q_avg.state_dict().items()})
    assert not _states_equal(saved, {k: v.clone() for k, v in agent.q.state_dict().items()})
    online = torch.load(io.BytesIO(policy_bytes(agent, online=True)), weights_only=True)["weights"]
    assert _states_equal(online, {k: v.clone() for k, v in agent.q.state_dict().items()})
    x = np.linspace(-1, 1, 8, dtype=np.float32)
    assert np.array_equal(load_policy(tmp_path / "best.pt").q_values(x), agent.q_values(x))


def test_the_averaged_network_survives_a_state_round_trip(tmp_path: Path) -> None:
    a = DQNAgent(4, 3, AVG, 11)
    _fill(a, 50)
    a.end_episode()
    torch.save(a.state_dict(), tmp_path / "agent.pt")
    b = DQNAgent(4, 3, AVG, 999)
    b.load_state_dict(torch.load(tmp_path / "agent.pt", weights_only=True))
    assert _states_equal(a.state_dict(), b.state_dict())
    _fill(a, 30, seed=2)
    _fill(b, 30, seed=2)
    assert _states_equal(a.state_dict(), b.state_dict())
    state = a.state_dict()
    state["q_avg"] = None  # a state written without the average cannot resume a run that averages
    with pytest.raises(ValueError, match="averaged network"):
        DQNAgent(4, 3, AVG, 0).load_state_dict(state)


# ------------------------------------------------------------------------------ prioritised replay
PER = SMALL.model_copy(update={"prioritized": PrioritizedConfig(alpha=0.6, beta_start=0.4, beta_steps=20)})


def _buffer(priorities: list[float], capacity: int | None = None) -> PrioritizedReplayBuffer:
    """A buffer of len(priorities) rows (obs = row number) with those priorities (α = 1)."""
    buf = PrioritizedReplayBuffer(capacity or len(priorities), 1, PrioritizedConfig(alpha=1.0, epsilon=1e-9))
    for i in range(len(priorities)):
        buf.add(np.array([i]), 0, 0.0, np.array([i]), False)
    buf.update_priorities(np.arange(len(priorities)), np.array(priorities) - 1e-9)
    return buf


def _tree_is_consistent(buf: PrioritizedReplayBuffer) -> bool:
    t = buf.tree
    inner = np.arange(1, buf._leaf0)
    return bool(np.array_equal(t[inner], t[2 * inner] + t[2 * inner + 1]))


# ------------------------------------------------------------------------------ replay ratio
def test_gradient_steps_take_that_many_steps_each_on_its_own_minibatch() -> None:
    many = DQNAgent(3, 2, SMALL.model_copy(update={"gradient_steps": 3}), 4)
    one = DQNAgent(3, 2, SMALL, 4)
    rng = np.random.default_rng(0)
    for _ in range(30):
        o = rng.normal(size=3).astype(np.float32)
        a, r, o2, term = many.act(o), float(rng.normal()), rng.normal(size=3), bool(rng.random() < 0.2)
        assert one.act(o) == a
        got = many.observe(o, a, r, o2, term)
        first = one.observe(o, a, r, o2, term)
        if first is None:
            assert got is None
            continue
        losses = [first, one.learn(), one.learn()]  # three minibatches, drawn one after another
        assert got == pytest.approx(sum(losses) / 3, rel=1e-12)
    assert many.grad_steps == one.grad_steps == 30  # 10 occasions × 3
    for key in ("q", "q_target", "optimizer", "np_rng"):
        assert _states_equal(many.state_dict()[key], one.state_dict()[key]), key


# ------------------------------------------------------------------------------ the sum tree
def test_the_sum_tree_holds_every_nodes_childrens_sum_through_updates_and_repeats() -> None:
    buf = PrioritizedReplayBuffer(37, 2, PrioritizedConfig(alpha=0.5))
    rng = np.random.default_rng(3)
    for i in range(50):  # wraps the ring
        buf.add(rng.normal(size=2), 0, 0.0, rng.normal(size=2), False)
        if i % 7 == 6:
            idx = rng.integers(0, buf.size, size=9)  # repeats among them
            buf.update_priorities(idx, rng.normal(size=9))
            assert _tree_is_consistent(buf)
    assert buf.tree[1] == pytest.approx(buf.priorities.sum(), rel=1e-12)
    before = buf.tree.copy()
    buf._rebuild()
    assert np.array_equal(buf.tree, before)  # incremental = rebuilt, bit for bit


def test_a_repeated_row_keeps_its_last_priority() -> None:
    buf = _buffer([1.0, 1.0, 1.0])
    buf.update_priorities(np.array([2, 0, 2, 2]), np.array([5.0, 3.0, 7.0, 9.0]) - 1e-9)
    np.testing.assert_allclose(buf.priorities, [3.0, 1.0, 9.0])


def test_new_rows_get_the_largest_priority_so_far() -> None:
    buf = _buffer([1.0, 4.0, 2.0], capacity=5)
    assert buf.max_priority == pytest.approx(4.0)
    buf.add(np.array([9]), 0, 0.0, np.array([9]), False)
    assert buf.priorities[3] == pytest.approx(4.0)
    assert buf.priorities[4] == 0.0  # not yet stored: never drawn


def test_rows_are_drawn_in_proportion_to_priority_with_their_weights() -> None:
    prio = [1.0, 2.0, 3.0, 6.0, 0.5]
    buf = _buffer(prio, capacity=8)  # three empty leaves past the rows
    rng = np.random.default_rng(0)
    counts = np.zeros(len(prio))
    for _ in range(4000):
        b = buf.sample(10, rng, beta=0.5)
        assert b.indices is not None and b.weights is not None
        assert np.array_equal(b.obs[:, 0], b.indices)  # the rows drawn are the rows returned
        p = np.array(prio)[b.indices] / sum(prio)
        w = (len(prio) * p) ** -0.5
        np.testing.assert_allclose(b.weights, w / w.max(), rtol=1e-6)
        counts += np.bincount(b.indices, minlength=len(prio))
    freq = counts / counts.sum()
    np.testing.assert_allclose(freq, np.array(prio) / sum(prio), atol=0.005)


def test_beta_rises_linearly_to_one() -> None:
    buf = PrioritizedReplayBuffer(4, 1, PrioritizedConfig(beta_start=0.4, beta_steps=100))
    assert [buf.beta(s) for s in (0, 50, 100, 500)] == pytest.approx([0.4, 0.7, 1.0, 1.0])


# ------------------------------------------------------------------------------ the agent
def test_learning_sets_the_drawn_rows_priorities_to_their_td_errors() -> None:
    cfg = PER.model_copy(update={"learning_starts": 0, "batch_size": 4, "buffer_size": 4, "gamma": 0.9})
    agent = DQNAgent(2, 3, cfg, 3)
    s, s2 = np.array([0.3, -0.2], np.float32), np.array([1.0, 0.5], np.float32)
    for r in (0.0, 1.0, 2.0, 3.0):
        agent.buffer.add(s, 1, r, s2, True)  # terminal: the TD error is r − Q(s, 1)
    assert isinstance(agent.buffer, PrioritizedReplayBuffer)
    with torch.no_grad():
        q_sa = float(agent.q(torch.from_numpy(s))[1])
    agent.learn()
    drawn = np.unique(agent.buffer.sample(64, np.random.default_rng(0)).indices)
    assert drawn.size >= 2
    expected = (np.abs(np.array([0.0, 1.0, 2.0, 3.0]) - q_sa) + cfg.prioritized.epsilon) ** 0.6
    # every row was either drawn (its TD error) or kept its first priority (1)
    got = agent.buffer.priorities
    assert all(np.isclose(got[i], expected[i], rtol=1e-5) or got[i] == 1.0 for i in range(4))
    assert any(np.isclose(got[i], expected[i], rtol=1e-5) for i in range(4))
    assert _tree_is_consistent(agent.buffer)


def test_uniform_replay_is_unchanged_without_prioritized() -> None:
    assert type(DQNAgent(3, 2, SMALL, 0).buffer) is ReplayBuffer
    assert type(DQNAgent(3, 2, PER, 0).buffer) is PrioritizedReplayBuffer


def test_a_prioritized_agent_resumes_bit_identically_from_a_file(tmp_path: Path) -> None:
    a = DQNAgent(4, 3, PER, 11)
    _fill(a, 150)  # wraps the 100-row buffer
    a.end_episode()
    torch.save(a.state_dict(), tmp_path / "agent.pt")
    b = DQNAgent(4, 3, PER, 999)
    b.load_state_dict(torch.load(tmp_path / "agent.pt", weights_only=True))
    assert _states_equal(a.state_dict(), b.state_dict())
    assert np.array_equal(a.buffer.tree, b.buffer.tree)
    assert _fill(a, 40, seed=4) == _fill(b, 40, seed=4)
    assert _states_equal(a.state_dict(), b.state_dict())
    with pytest.raises(ValueError, match="configuration"):
        DQNAgent(4, 3, SMALL, 0).load_state_dict(a.state_dict())
    state = a.state_dict()
    del state["buffer"]["priorities"]
    with pytest.raises(ValueError, match="no priorities"):
        DQNAgent(4, 3, PER, 0).load_state_dict(state)


def test_a_snapshot_restores_the_priorities_too() -> None:
    agent = DQNAgent(3, 2, PER, 2)
    _fill(agent, 80)
    before, tree = agent.state_dict(), agent.buffer.tree.copy()
    agent.snapshot()
    _fill(agent, 70, seed=1)  # wraps, learns (priorities change), syncs
    agent.end_episode()
    assert not np.array_equal(agent.buffer.tree, tree)
    agent.restore_snapshot()
    assert _states_equal(agent.state_dict(), before)
    assert np.array_equal(agent.buffer.tree, tree)
