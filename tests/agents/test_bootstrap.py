"""Bootstrapped DQN (``dqn.bootstrap``): heads that are separate networks, masks that decide what each
head learns from, exact state round trips, and policy files of the heads' mean Q."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from test_dqn import _states_equal

from stiffrl.agents.dqn import (
    BootstrappedQ,
    DQNAgent,
    PolicyFileError,
    QEnsemble,
    QNetwork,
    bootstrap_head,
    clip_grad_norm_per_head,
    load_policy,
    policy_bytes,
    save_policy,
)
from stiffrl.config import BootstrapConfig, DQNConfig

torch.set_num_threads(1)

BOOT = DQNConfig(
    hidden=[16, 16],
    buffer_size=100,
    batch_size=8,
    target_sync_steps=5,
    learning_starts=10,
    double=True,
    n_step=3,
    actors=2,
    bootstrap=BootstrapConfig(heads=3, mask_probability=0.5),
)


def _feed(agent: DQNAgent, n: int, seed: int = 0) -> list[float | None]:
    """``n`` transitions with random actions (a bootstrapped agent acts through its actors' heads)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        o = rng.normal(size=agent.obs_dim).astype(np.float32)
        a = int(rng.integers(agent.n_actions))
        out.append(
            agent.observe(o, a, float(rng.normal()), rng.normal(size=agent.obs_dim), bool(rng.random() < 0.2))
        )
    return out


def _head(net: BootstrappedQ, k: int) -> list[torch.Tensor]:
    return [p[k].detach().clone() for p in net.parameters()]


def test_the_heads_are_separate_networks_evaluated_together() -> None:
    heads = BootstrappedQ(8, 4, [32, 16], 3, torch.Generator().manual_seed(5))
    gen = torch.Generator().manual_seed(5)
    nets = [QNetwork(8, 4, [32, 16], gen) for _ in range(3)]  # drawn one after another
    x = torch.randn(20, 8)
    # a batched matmul and nn.Linear may round differently in the last bit; the weights are the same
    assert torch.allclose(heads(x), torch.stack([n(x) for n in nets]), atol=1e-6)
    assert heads(x[0]).shape == (3, 4)
    for m, n in zip(heads.members(), nets, strict=True):
        assert all(torch.equal(a, b) for a, b in zip(m.parameters(), n.parameters(), strict=True))
    again = BootstrappedQ(8, 4, [32, 16], 3)
    again.load_members(nets)
    assert torch.equal(again(x), heads(x))
    with pytest.raises(ValueError, match="2 networks for 3 heads"):
        again.load_members(nets[:2])


def test_each_heads_gradient_is_clipped_by_itself() -> None:
    heads = BootstrappedQ(4, 2, [8], 3, torch.Generator().manual_seed(1))
    nets = heads.members()
    x = torch.randn(16, 4)
    scale = torch.tensor([0.01, 1.0, 100.0]).view(3, 1, 1)  # one head under the bound, two above
    (heads(x) * scale).pow(2).sum().backward()
    clip_grad_norm_per_head(list(heads.parameters()), 1.0)
    for k, net in enumerate(nets):
        (net(x) * scale[k]).pow(2).sum().backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        lin = [m for m in net.net if isinstance(m, torch.nn.Linear)]
        for layer, m in enumerate(lin):
            assert torch.allclose(heads.weight[layer].grad[k], m.weight.grad.T, rtol=1e-5, atol=1e-7)
            assert torch.allclose(heads.bias[layer].grad[k, 0], m.bias.grad, rtol=1e-5, atol=1e-7)
    norms = [torch.cat([p.grad[k].flatten() for p in heads.parameters()]).norm().item() for k in range(3)]
    assert (
        norms[0] < 0.5
        and norms[1] == pytest.approx(1.0, rel=1e-4)
        and norms[2] == pytest.approx(1.0, rel=1e-4)
    )


def test_a_head_learns_only_from_the_transitions_its_mask_gives_it() -> None:
    agent = DQNAgent(3, 2, BOOT.model_copy(update={"learning_starts": 10_000}), 4)
    _feed(agent, 100)
    masks = agent.buffer.masks
    assert masks is not None and masks.shape == (100, 3)
    assert set(np.unique(masks)) == {0.0, 1.0} and 0.35 < masks.mean() < 0.65  # p = 0.5
    masks[:, 0] = 0.0  # head 0 sees nothing
    q = agent.q
    assert isinstance(q, BootstrappedQ)
    before = [_head(q, k) for k in range(3)]
    for _ in range(10):
        agent.learn()
    after = [_head(q, k) for k in range(3)]
    assert all(torch.equal(a, b) for a, b in zip(before[0], after[0], strict=True))
    for k in (1, 2):
        assert not all(torch.equal(a, b) for a, b in zip(before[k], after[k], strict=True))


def test_the_heads_td_targets_are_their_own() -> None:
    """The loss is Σ_k mean_b m_bk Huber(Q_k(s, a) − y_k), y_k from head k's networks (Double DQN)."""
    cfg = BOOT.model_copy(
        update={
            "n_step": 1,
            "learning_starts": 10_000,
            "bootstrap": BootstrapConfig(heads=3, mask_probability=1.0),
        }
    )
    agent = DQNAgent(3, 2, cfg, 7)
    _feed(agent, 60)
    with torch.no_grad():  # targets apart from the online heads
        for p in agent.q_target.parameters():
            p.add_(0.1 * torch.randn(p.shape, generator=torch.Generator().manual_seed(1)))
    state = agent.rng.bit_generator.state
    b = agent.buffer.sample(cfg.batch_size, agent.rng)
    agent.rng.bit_generator.state = state  # learn() draws the same minibatch
    online, target = agent.q.members(), agent.q_target.members()
    obs, nxt = torch.from_numpy(b.obs), torch.from_numpy(b.next_obs)
    act = torch.from_numpy(b.actions).unsqueeze(1)
    want = 0.0
    for k in range(3):
        best = online[k](nxt).argmax(1, keepdim=True)
        y = torch.from_numpy(b.rewards) + cfg.gamma * (1 - torch.from_numpy(b.terminated)) * target[k](
            nxt
        ).gather(1, best).squeeze(1)
        want += torch.nn.functional.smooth_l1_loss(online[k](obs).gather(1, act).squeeze(1), y).item()
    assert agent.learn() == pytest.approx(want / 3, rel=1e-5)


def test_a_bootstrapped_agent_resumes_bit_identically_from_a_file(tmp_path: Path) -> None:
    a = DQNAgent(4, 3, BOOT, 11)
    _feed(a, 150)  # wraps the 100-row buffer, learns, syncs
    a.end_episode()
    torch.save(a.state_dict(), tmp_path / "agent.pt")
    b = DQNAgent(4, 3, BOOT, 999)
    b.load_state_dict(torch.load(tmp_path / "agent.pt", weights_only=True))
    assert _states_equal(a.state_dict(), b.state_dict())
    assert _feed(a, 40, seed=4) == _feed(b, 40, seed=4)
    assert _states_equal(a.state_dict(), b.state_dict())
    assert np.array_equal(a.buffer.masks, b.buffer.masks)
    with pytest.raises(ValueError, match="configuration"):
        DQNAgent(4, 3, BOOT.model_copy(update={"bootstrap": None}), 0).load_state_dict(a.state_dict())


def test_a_snapshot_restores_the_masks_and_their_stream() -> None:
    agent = DQNAgent(3, 2, BOOT, 2)
    _feed(agent, 80)
    agent.end_episode()
    before, masks = agent.state_dict(), agent.buffer.masks.copy()
    agent.snapshot()
    _feed(agent, 70, seed=1)  # wraps: rows (and their masks) overwritten
    agent.end_episode()
    assert not np.array_equal(agent.buffer.masks, masks)
    agent.restore_snapshot()
    assert _states_equal(agent.state_dict(), before)  # the buffer's rows, masks included
    n = agent.buffer.size  # rows past the size are free space (as for every column)
    assert np.array_equal(agent.buffer.masks[:n], masks[:n])


def test_the_greedy_policy_is_the_heads_mean_q_and_actors_get_the_online_heads(tmp_path: Path) -> None:
    agent = DQNAgent(4, 3, BOOT.model_copy(update={"average_tau": 0.1}), 3)
    _feed(agent, 60)
    obs = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    assert isinstance(agent.q_avg, BootstrappedQ)
    mean_avg = agent.q_avg(torch.from_numpy(obs)).mean(0).detach().numpy()
    assert np.allclose(agent.q_values(obs), mean_avg, atol=1e-6)
    save_policy(tmp_path / "best.pt", agent, {"task_name": "t"})
    raw = torch.load(tmp_path / "best.pt", weights_only=True)
    assert raw["version"] == 2 and len(raw["members"]) == 3 and raw["combine"] == "mean_q"
    policy = load_policy(tmp_path / "best.pt", expect_obs_dim=4, expect_n_actions=3)
    assert isinstance(policy.net, QEnsemble)
    assert np.array_equal(policy.q_values(obs), agent.q_values(obs))
    assert [policy.act(o) for o in obs] == [agent.act(o, greedy=True) for o in obs]
    online = load_policy("online.pt", content=policy_bytes(agent, online=True))
    assert isinstance(online.net, QEnsemble)
    assert np.array_equal(
        online.member(1).q_values(obs), online.net.members[1](torch.from_numpy(obs)).numpy()
    )
    with pytest.raises(ValueError, match="no member 3"):
        online.member(3)
    heads = agent.q(torch.from_numpy(obs)).detach()
    for k, member in enumerate(online.net.members):
        assert torch.allclose(member(torch.from_numpy(obs)), heads[k], atol=1e-6)
    with pytest.raises(RuntimeError, match="one head each"):
        agent.epsilon = 0.0
        agent.act(obs[0])


def test_a_bootstrapped_checkpoint_serves_as_the_online_heads_ensemble(tmp_path: Path) -> None:
    agent = DQNAgent(4, 3, BOOT, 3)
    _feed(agent, 30)
    ck = {"agent": agent.state_dict(include_buffer=False), "task_name": "t", "episodes_done": 7}
    torch.save(ck, tmp_path / "latest.pt")
    policy = load_policy(tmp_path / "latest.pt")
    obs = np.ones((2, 4), np.float32)
    assert isinstance(policy.net, QEnsemble) and len(policy.net.members) == 3
    want = agent.q(torch.from_numpy(obs)).mean(0).detach().numpy()
    assert np.allclose(policy.q_values(obs), want, atol=1e-6)
    ck["agent"]["config"]["bootstrap"]["heads"] = 10_000  # sized before anything is allocated
    torch.save(ck, tmp_path / "huge.pt")
    with pytest.raises(PolicyFileError, match="inconsistent bootstrap heads"):
        load_policy(tmp_path / "huge.pt")


def test_heads_are_drawn_per_episode_uniformly_and_reproducibly() -> None:
    draws = [bootstrap_head(3, i, 5) for i in range(2000)]
    assert draws == [bootstrap_head(3, i, 5) for i in range(2000)]
    assert draws != [bootstrap_head(4, i, 5) for i in range(2000)]
    counts = np.bincount(draws, minlength=5)
    assert counts.min() > 330 and counts.max() < 470  # 400 each expected


def test_without_bootstrap_the_buffer_has_no_masks() -> None:
    agent = DQNAgent(3, 2, BOOT.model_copy(update={"bootstrap": None}), 0)
    assert agent.buffer.masks is None and isinstance(agent.q, QNetwork) and agent.mask_rng is None
    with pytest.raises(ValueError, match="exactly when the buffer has heads"):
        agent.buffer.add(np.zeros(3), 0, 0.0, np.zeros(3), False, np.ones(3, np.float32))
