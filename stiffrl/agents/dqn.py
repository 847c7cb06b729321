"""Deep Q-learning (Mnih et al. 2015): an MLP, replay, a target network, ε-greedy — the paper's
method — with the two options the shipped tasks turn on: Double DQN targets and n-step returns.

Generic over any Gymnasium env with a ``Discrete`` action space and a flat ``Box`` observation.
The pieces, in the order a reader meets them in :func:`stiffrl.experiments.train.train`:

* :class:`QNetwork` — obs_dim → hidden… → n_actions, ReLU (DESIGN §5: 8 → 64 → 64 → M).
* :class:`ReplayBuffer` — preallocated numpy arrays; uniform sampling with replacement;
  :class:`PrioritizedReplayBuffer` (``dqn.prioritized``, not the paper's) draws by TD error.
* :class:`DQNAgent` — online + target networks, Adam, Huber loss, gradient-norm clipping, target
  sync every ``target_sync_steps`` gradient steps, ε ← β·ε per *episode* (the paper's rule, floored
  at ``epsilon_min``), ``gradient_steps`` gradient steps (1) every ``train_every_steps`` env steps
  once more than ``learning_starts`` env steps were taken; ``double`` (Double DQN, van Hasselt et
  al. 2016) and ``n_step`` returns from the task's ``dqn`` section (``tasks/peg.yaml`` runs Double
  DQN with 5-step returns; the defaults, ``double: false`` and ``n_step: 1``, are the paper's plain
  DQN).
* The *policy file* (:func:`save_policy`, :func:`load_policy`; :func:`save_ensemble` for several
  networks acting on their mean Q, :class:`QEnsemble`): the greedy network's tensors plus
  plain metadata, read with ``torch.load(weights_only=True)`` because a policy file is untrusted
  input.

Determinism: every random number comes from the agent's own generators — a numpy ``Generator`` for
ε-greedy and replay sampling, a ``torch.Generator`` for the weight initialisation — both derived
from ``seed`` through one ``numpy.random.SeedSequence``. The global numpy and torch RNGs are never
read or advanced, so the same seed gives bit-identical results on the CPU whatever else the
process does. (CUDA kernels are not guaranteed deterministic.)
"""

from __future__ import annotations

import collections
import copy
import io
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from stiffrl import __version__
from stiffrl.atomic import atomic_target
from stiffrl.config import DQNConfig, PrioritizedConfig

POLICY_FORMAT = "stiffrl-policy"
POLICY_VERSION = 1
MAX_ENSEMBLE = 64  # networks in one ensemble file at most (a file is untrusted input)
MAX_WIDTH, MAX_LAYERS = 4096, 16  # a policy file's layer widths and hidden layers at most (likewise)
ENSEMBLE_VERSION = 2  # a policy file of several networks (mean Q); single networks stay version 1
AGENT_STATE_FORMAT = "stiffrl-dqn-state"
AGENT_STATE_VERSION = 1
_MASK_STREAM = 0xB0075  # entropy of dqn.bootstrap's mask stream (apart from the agent's own generators)
_HEAD_STREAM = 0x4EAD5  # entropy of the per-episode head draws


class PolicyFileError(ValueError):
    """A policy file that cannot be used; ``str()`` is the one line shown to the user."""


# --------------------------------------------------------------------------------------------------
# network
# --------------------------------------------------------------------------------------------------
class QNetwork(nn.Module):
    """MLP Q-function: obs_dim → hidden[0] → … → n_actions, ReLU between layers, linear output.

    :param obs_dim: length of the (flat) observation.
    :param n_actions: number of discrete actions (outputs).
    :param hidden: widths of the hidden layers.
    :param generator: initialise the weights from this generator (PyTorch's default ``nn.Linear``
        scheme: Kaiming-uniform weights, uniform ±1/√fan_in biases); ``None`` leaves them
        uninitialised (the caller loads a state dict).
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        hidden: Sequence[int] = (64, 64),
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        self.obs_dim = int(obs_dim)
        self.n_actions = int(n_actions)
        self.hidden = [int(h) for h in hidden]
        layers: list[nn.Module] = []
        width = self.obs_dim
        for h in [*self.hidden, self.n_actions]:
            # skip_init: build without touching the global torch RNG; we initialise below.
            layers.append(torch.nn.utils.skip_init(nn.Linear, width, h))
            layers.append(nn.ReLU())
            width = h
        self.net = nn.Sequential(*layers[:-1])  # no ReLU after the output layer
        if generator is not None:
            self.reset_parameters(generator)
        else:
            for p in self.parameters():  # defined values, never uninitialised memory
                nn.init.zeros_(p)

    def reset_parameters(self, generator: torch.Generator) -> None:
        """Re-initialise every layer from ``generator`` (same scheme as ``nn.Linear``)."""
        with torch.no_grad():
            for m in self.net:
                if isinstance(m, nn.Linear):
                    nn.init.kaiming_uniform_(m.weight, a=math.sqrt(5), generator=generator)
                    bound = 1.0 / math.sqrt(m.in_features)
                    nn.init.uniform_(m.bias, -bound, bound, generator=generator)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q-values, shape ``(..., n_actions)``."""
        return self.net(obs)


class QEnsemble(nn.Module):
    """The mean of several Q-networks of one architecture: argmax of it is the ensemble's action.

    :param members: the networks (same ``obs_dim``, ``n_actions`` and ``hidden``), at least one.

    Raises:
        ValueError: no members, or members of different shapes.
    """

    def __init__(self, members: Sequence[QNetwork]) -> None:
        super().__init__()
        if not members:
            raise ValueError("an ensemble needs at least one network")
        first = members[0]
        for i, m in enumerate(members):
            if (m.obs_dim, m.n_actions, m.hidden) != (first.obs_dim, first.n_actions, first.hidden):
                raise ValueError(
                    f"member {i} is {m.obs_dim} → {m.hidden} → {m.n_actions}, member 0 is "
                    f"{first.obs_dim} → {first.hidden} → {first.n_actions}"
                )
        self.members = nn.ModuleList(members)
        self.obs_dim, self.n_actions, self.hidden = first.obs_dim, first.n_actions, list(first.hidden)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The members' mean Q-values, shape ``(..., n_actions)``."""
        return torch.stack([m(obs) for m in self.members]).mean(dim=0)


class BootstrappedQ(nn.Module):
    """``heads`` Q-networks of one shape evaluated together (``dqn.bootstrap``): layer l holds the
    heads' weights as one ``(heads, in, out)`` tensor, so a forward pass is one batched matmul per
    layer. Head k is initialised as the k-th of ``heads`` :class:`QNetwork` drawn one after another
    from ``generator``; :meth:`members` gives them back as :class:`QNetwork` s (policy files).

    :param obs_dim: length of the observation.
    :param n_actions: number of actions.
    :param hidden: widths of the hidden layers.
    :param heads: number of heads (≥ 1).
    :param generator: initialise from this generator; None: zeros (the caller loads a state dict).
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        hidden: Sequence[int],
        heads: int,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        if heads < 1:
            raise ValueError("heads must be ≥ 1")
        self.obs_dim, self.n_actions, self.heads = int(obs_dim), int(n_actions), int(heads)
        self.hidden = [int(h) for h in hidden]
        widths = [self.obs_dim, *self.hidden, self.n_actions]
        self.weight = nn.ParameterList(
            [nn.Parameter(torch.zeros(self.heads, a, b)) for a, b in itertools.pairwise(widths)]
        )
        self.bias = nn.ParameterList([nn.Parameter(torch.zeros(self.heads, 1, b)) for b in widths[1:]])
        if generator is not None:
            self.load_members(
                [QNetwork(self.obs_dim, self.n_actions, self.hidden, generator) for _ in range(self.heads)]
            )

    def _linears(self, net: QNetwork) -> list[nn.Linear]:
        return [m for m in net.net if isinstance(m, nn.Linear)]

    def load_members(self, members: Sequence[QNetwork]) -> None:
        """Set head k to ``members[k]``'s weights."""
        if len(members) != self.heads:
            raise ValueError(f"{len(members)} networks for {self.heads} heads")
        with torch.no_grad():
            for k, m in enumerate(members):
                for layer, lin in enumerate(self._linears(m)):
                    self.weight[layer][k].copy_(lin.weight.T)
                    self.bias[layer][k, 0].copy_(lin.bias)

    def members(self) -> list[QNetwork]:
        """The heads as separate networks (copies), in order."""
        out = []
        for weights in head_weights(self.state_dict()):
            m = QNetwork(self.obs_dim, self.n_actions, self.hidden)
            m.load_state_dict(weights, strict=True)
            out.append(m)
        return out

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Every head's Q-values: ``(heads, n_actions)`` for one observation, ``(heads, B, n_actions)``
        for a batch of B."""
        single = obs.dim() == 1
        x = obs.reshape(1, -1, self.obs_dim).expand(self.heads, -1, -1)
        last = len(self.weight) - 1
        for layer, (w, b) in enumerate(zip(self.weight, self.bias, strict=True)):
            x = torch.baddbmm(b, x, w)
            if layer < last:
                x = torch.relu(x)
        return x[:, 0] if single else x


def head_weights(state: Mapping[str, torch.Tensor]) -> list[dict[str, torch.Tensor]]:
    """A :class:`BootstrappedQ` state dict (``weight.l`` ``(heads, in, out)``, ``bias.l``
    ``(heads, 1, out)``) as one :class:`QNetwork` state dict per head (``net.2l.weight`` ``(out, in)``,
    ``net.2l.bias``), copies. Shapes are not checked here: loading them into a QNetwork does that.

    Raises:
        KeyError: a layer's weight without its bias.
    """
    layers = sorted(int(k.split(".")[1]) for k in state if k.startswith("weight."))
    heads = int(state["weight.0"].shape[0]) if layers else 0
    return [
        {
            name: t
            for layer in layers
            for name, t in (
                (f"net.{2 * layer}.weight", state[f"weight.{layer}"][k].T.clone()),
                (f"net.{2 * layer}.bias", state[f"bias.{layer}"][k, 0].clone()),
            )
        }
        for k in range(heads)
    ]


def clip_grad_norm_per_head(params: Sequence[torch.Tensor], max_norm: float) -> None:
    """:func:`torch.nn.utils.clip_grad_norm_` for every head of a :class:`BootstrappedQ` apart: head
    k's gradients (slice k of every parameter) scaled by min(1, max_norm / (‖g_k‖ + 1e-6))."""
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    sq = torch.stack([g.pow(2).flatten(1).sum(1) for g in grads]).sum(0)
    coef = torch.clamp(max_norm / (sq.sqrt() + 1e-6), max=1.0)
    for g in grads:
        g.mul_(coef.view(-1, *([1] * (g.dim() - 1))))


def bootstrap_head(seed: int, index: int, heads: int) -> int:
    """The head that acts training episode ``index`` of a run seeded ``seed`` (``dqn.bootstrap``):
    uniform over ``heads``, from its own stream (never the agent's or the actors')."""
    return int(np.random.default_rng(np.random.SeedSequence([_HEAD_STREAM, seed, index])).integers(heads))


# --------------------------------------------------------------------------------------------------
# replay buffer
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Batch:
    """A sampled minibatch (numpy arrays, first axis = batch).

    ``indices`` and ``weights`` (the rows drawn and their importance-sampling weights) are set by a
    :class:`PrioritizedReplayBuffer` only; ``masks`` ``(batch, heads)`` by a buffer with ``heads``
    (``dqn.bootstrap``).
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    indices: np.ndarray | None = None
    weights: np.ndarray | None = None
    masks: np.ndarray | None = None


class ReplayBuffer:
    """Fixed-capacity ring buffer of transitions in preallocated numpy arrays.

    ``terminated`` is stored, never ``truncated``: a time-limit truncation still bootstraps from the
    next state (the episode ended, the MDP did not).

    :meth:`mark` / :meth:`rollback` undo the transitions added since the mark, including rows that
    overwrote old ones after the ring wrapped (those are journalled). Training uses them to save,
    on Ctrl-C, the buffer as it stood at the end of the last complete episode.

    :param capacity: number of transitions kept; the oldest is overwritten first.
    :param obs_dim: length of the observation.
    :param heads: > 0: every row also keeps a bootstrap mask of this many 0/1 entries
        (``dqn.bootstrap``); 0: none.
    """

    def __init__(self, capacity: int, obs_dim: int, heads: int = 0) -> None:
        if capacity < 1:
            raise ValueError("capacity must be ≥ 1")
        self.masks = np.zeros((capacity, int(heads)), dtype=np.float32) if heads else None
        self.capacity = int(capacity)
        self.obs_dim = int(obs_dim)
        self.obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.actions = np.zeros(self.capacity, dtype=np.int64)
        self.rewards = np.zeros(self.capacity, dtype=np.float32)
        self.terminated = np.zeros(self.capacity, dtype=np.float32)
        self.ptr = 0
        self.size = 0
        self._mark: tuple[int, int] | None = None
        self._journal: list[tuple[int, tuple[Any, ...]]] = []

    def __len__(self) -> int:
        return self.size

    def _row(self, i: int) -> tuple[Any, ...]:
        return (
            self.obs[i].copy(),
            self.next_obs[i].copy(),
            self.actions[i],
            self.rewards[i],
            self.terminated[i],
            None if self.masks is None else self.masks[i].copy(),
        )

    def add(
        self,
        obs: np.ndarray,
        action: int,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        mask: np.ndarray | None = None,
    ) -> None:
        """Store one transition (observations are cast to float32); ``mask``: its bootstrap mask,
        ``heads`` entries, required exactly when the buffer has heads."""
        if (mask is None) != (self.masks is None):
            raise ValueError("a bootstrap mask is needed exactly when the buffer has heads")
        i = self.ptr
        if self._mark is not None and self.size == self.capacity:
            self._journal.append((i, self._row(i)))
        self.obs[i] = obs
        self.next_obs[i] = next_obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.terminated[i] = float(terminated)
        if self.masks is not None:
            self.masks[i] = mask
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement using ``rng``.

        Raises:
            ValueError: the buffer is empty.
        """
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(
            self.obs[idx],
            self.actions[idx],
            self.rewards[idx],
            self.next_obs[idx],
            self.terminated[idx],
            masks=None if self.masks is None else self.masks[idx],
        )

    # -------------------------------------------------------------------------------- undo
    def mark(self) -> None:
        """Start a new undo point (forgets the previous one)."""
        self._mark = (self.ptr, self.size)
        self._journal = []

    def rollback(self) -> None:
        """Undo every :meth:`add` since the last :meth:`mark` (no-op without a mark)."""
        if self._mark is None:
            return
        for i, (o, no, a, r, t, m) in reversed(self._journal):
            self.obs[i], self.next_obs[i], self.actions[i], self.rewards[i], self.terminated[i] = (
                o,
                no,
                a,
                r,
                t,
            )
            if self.masks is not None:
                self.masks[i] = m
        self.ptr, self.size = self._mark
        self._journal = []

    # ---------------------------------------------------------------------------- persistence
    def state_dict(self) -> dict[str, Any]:
        """A copy of the stored transitions and the ring position (tensors and ints only)."""
        n = self.size

        def t(a: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(a[:n].copy())

        return {
            "capacity": self.capacity,
            "obs_dim": self.obs_dim,
            "ptr": self.ptr,
            "size": n,
            "obs": t(self.obs),
            "next_obs": t(self.next_obs),
            "actions": t(self.actions),
            "rewards": t(self.rewards),
            "terminated": t(self.terminated),
            **({"masks": t(self.masks)} if self.masks is not None else {}),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output (same capacity and obs_dim).

        Raises:
            ValueError: the capacity or observation size differs.
        """
        if int(state["capacity"]) != self.capacity or int(state["obs_dim"]) != self.obs_dim:
            raise ValueError(
                f"replay buffer of capacity {state['capacity']} × {state['obs_dim']} cannot be loaded "
                f"into one of {self.capacity} × {self.obs_dim}"
            )
        if ("masks" in state) != (self.masks is not None):
            raise ValueError("replay buffer state and buffer disagree on bootstrap masks (dqn.bootstrap)")
        n = int(state["size"])
        for name in (
            "obs",
            "next_obs",
            "actions",
            "rewards",
            "terminated",
            *(("masks",) if self.masks is not None else ()),
        ):
            arr = getattr(self, name)
            arr[:] = 0
            arr[:n] = state[name].numpy()
        self.ptr = int(state["ptr"])
        self.size = n
        self._mark = None
        self._journal = []


class PrioritizedReplayBuffer(ReplayBuffer):
    """A :class:`ReplayBuffer` drawn in proportion to priorities (Schaul et al. 2016, proportional).

    A sum tree over the rows (float64, every node the sum of its two children, recomputed along
    the path at each change, so a tree rebuilt from its leaves is the same bit for bit) gives
    stratified draws in O(log N): the minibatch's k-th row is drawn uniformly within the k-th of
    ``batch_size`` equal slices of the total priority. A new row gets the largest priority given so
    far (1 at first), so it is drawn at least once soon. Priorities are the α-th power of
    |TD error| + ε (:meth:`update_priorities`).

    :meth:`mark` also keeps a copy of the priorities, so :meth:`rollback` undoes their updates too.

    :param capacity: number of transitions kept.
    :param obs_dim: length of the observation.
    :param cfg: α, β's schedule and ε.
    """

    def __init__(self, capacity: int, obs_dim: int, cfg: PrioritizedConfig) -> None:
        super().__init__(capacity, obs_dim)
        self.cfg = cfg
        self._leaf0 = 1 << max(0, (self.capacity - 1).bit_length())  # leaves at [leaf0, leaf0 + capacity)
        self.tree = np.zeros(2 * self._leaf0, dtype=np.float64)
        self.max_priority = 1.0
        self._prio_mark: tuple[np.ndarray, float] | None = None

    # ------------------------------------------------------------------------------ tree
    def _set(self, idx: np.ndarray, values: np.ndarray) -> None:
        """Set leaves ``idx`` (row numbers) to ``values`` and recompute their ancestors.

        A row given twice takes its last value (numpy leaves repeated fancy assignment unordered).
        """
        idx = np.asarray(idx, dtype=np.int64)
        values = np.asarray(values, dtype=np.float64)
        if idx.size > 1:
            _, last = np.unique(idx[::-1], return_index=True)
            keep = idx.size - 1 - last
            idx, values = idx[keep], values[keep]
        nodes = idx + self._leaf0
        self.tree[nodes] = values
        # a parent listed twice gets the same sum twice, so the levels above need no deduplication
        for _ in range(self._leaf0.bit_length() - 1):
            nodes >>= 1
            self.tree[nodes] = self.tree[2 * nodes] + self.tree[2 * nodes + 1]

    def _rebuild(self) -> None:
        """Every inner node from the leaves (after a rollback or a load)."""
        width = self._leaf0
        while width > 1:
            width >>= 1
            nodes = np.arange(width, 2 * width)
            self.tree[nodes] = self.tree[2 * nodes] + self.tree[2 * nodes + 1]

    @property
    def priorities(self) -> np.ndarray:
        """The rows' priorities p^α (a view of the tree's leaves)."""
        return self.tree[self._leaf0 : self._leaf0 + self.capacity]

    def add(
        self,
        obs: np.ndarray,
        action: int,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        mask: np.ndarray | None = None,
    ) -> None:
        """Store one transition at the largest priority so far (no heads: ``mask`` must be None)."""
        i = self.ptr
        super().add(obs, action, reward, next_obs, terminated, mask)
        tree, node = self.tree, i + self._leaf0  # one leaf: a scalar walk up is ≈ 10× the array one
        tree[node] = self.max_priority
        node >>= 1
        while node >= 1:
            tree[node] = tree[2 * node] + tree[2 * node + 1]
            node >>= 1

    def beta(self, grad_steps: int) -> float:
        """β after ``grad_steps`` gradient steps: ``beta_start`` rising linearly to 1."""
        frac = min(1.0, grad_steps / self.cfg.beta_steps)
        return self.cfg.beta_start + (1.0 - self.cfg.beta_start) * frac

    def sample(self, batch_size: int, rng: np.random.Generator, beta: float = 1.0) -> Batch:
        """``batch_size`` rows drawn in proportion to priority, with weights (N P(i))^−β / max.

        Raises:
            ValueError: the buffer is empty.
        """
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        total = self.tree[1]
        u = (np.arange(batch_size) + rng.random(batch_size)) * (total / batch_size)
        nodes = np.ones(batch_size, dtype=np.int64)
        while nodes[0] < self._leaf0:  # every path has the same length
            left = 2 * nodes
            go_right = u >= self.tree[left]
            u = np.where(go_right, u - self.tree[left], u)
            nodes = left + go_right
        idx = np.minimum(nodes - self._leaf0, self.size - 1)  # rounding at the very end of the sum
        p = self.tree[idx + self._leaf0] / total
        w = (self.size * p) ** (-beta)
        w = (w / w.max()).astype(np.float32)
        return Batch(
            self.obs[idx],
            self.actions[idx],
            self.rewards[idx],
            self.next_obs[idx],
            self.terminated[idx],
            indices=idx,
            weights=w,
        )

    def update_priorities(self, idx: np.ndarray, td_errors: np.ndarray) -> None:
        """Priorities of rows ``idx`` ← (|TD error| + ε)^α (a row drawn twice keeps its last)."""
        p = (np.abs(np.asarray(td_errors, dtype=np.float64)) + self.cfg.epsilon) ** self.cfg.alpha
        self.max_priority = max(self.max_priority, float(p.max()))
        self._set(idx, p)

    # -------------------------------------------------------------------------------- undo
    def mark(self) -> None:
        """Start a new undo point, priorities included."""
        super().mark()
        self._prio_mark = (self.priorities.copy(), self.max_priority)

    def rollback(self) -> None:
        """Undo every :meth:`add` and priority update since the last :meth:`mark`."""
        if self._mark is None:
            return
        super().rollback()
        if self._prio_mark is not None:
            self.priorities[:] = self._prio_mark[0]
            self.max_priority = self._prio_mark[1]
            self._rebuild()

    # ---------------------------------------------------------------------------- persistence
    def state_dict(self) -> dict[str, Any]:
        """:meth:`ReplayBuffer.state_dict` plus the rows' priorities and the largest so far."""
        state = super().state_dict()
        state["priorities"] = torch.from_numpy(self.priorities[: self.size].copy())
        state["max_priority"] = self.max_priority
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output, priorities included.

        Raises:
            ValueError: the capacity or observation size differs, or the state has no priorities.
        """
        if "priorities" not in state:
            raise ValueError("replay buffer state has no priorities (saved without dqn.prioritized)")
        super().load_state_dict(state)
        self.tree[:] = 0.0
        self.priorities[: self.size] = state["priorities"].numpy()
        self.max_priority = float(state["max_priority"])
        self._rebuild()
        self._prio_mark = None


# --------------------------------------------------------------------------------------------------
# agent
# --------------------------------------------------------------------------------------------------
class DQNAgent:
    """DQN with a target network and ε-greedy exploration decayed per episode.

    The TD target over n = ``cfg.n_step`` steps is Σ_{k<n} γᵏ r_k + γⁿ (1 − terminated) V(s_n), with
    V(s′) = maxₐ′ Q_target(s′, a′) (plain DQN, the paper's; ``n_step: 1``) or, with ``cfg.double``,
    Q_target(s′, argmaxₐ′ Q(s′, a′)) (Double DQN). ``tasks/peg.yaml`` uses Double DQN with 5-step
    returns. The loss is the Huber (smooth-L1, δ = 1) loss, the optimiser Adam.

    :param obs_dim: length of the flat observation.
    :param n_actions: size of the ``Discrete`` action space.
    :param cfg: hyperparameters (DESIGN §5 defaults).
    :param seed: seeds the agent's numpy generator (ε-greedy, replay sampling) and its torch generator
        (weight initialisation) through one ``SeedSequence``; must be ≥ 0.
    :param device: torch device of the networks ("cpu"; a GPU run is not bit-reproducible).
    """

    def __init__(
        self, obs_dim: int, n_actions: int, cfg: DQNConfig, seed: int, device: str | torch.device = "cpu"
    ) -> None:
        if seed < 0:
            raise ValueError(f"seed must be ≥ 0, got {seed}")
        self.obs_dim = int(obs_dim)
        self.n_actions = int(n_actions)
        self.cfg = cfg
        self.seed = int(seed)
        self.device = torch.device(device)
        np_ss, torch_ss = np.random.SeedSequence(self.seed).spawn(2)
        self.rng = np.random.default_rng(np_ss)
        self.torch_gen = torch.Generator().manual_seed(int(torch_ss.generate_state(1, np.uint64)[0]))
        boot = cfg.bootstrap
        self.heads = boot.heads if boot is not None else 0

        def network(generator: torch.Generator | None = None) -> QNetwork | BootstrappedQ:
            if boot is not None:
                return BootstrappedQ(self.obs_dim, self.n_actions, cfg.hidden, boot.heads, generator)
            return QNetwork(self.obs_dim, self.n_actions, cfg.hidden, generator=generator)

        self.q = network(self.torch_gen).to(self.device)
        self.q_target = network().to(self.device)
        self.q_target.load_state_dict(self.q.state_dict())
        self.q_target.requires_grad_(False)
        # dqn.average_tau: the Polyak-averaged copy that acts greedily (evaluations, policy files)
        self.q_avg: QNetwork | BootstrappedQ | None = None
        if cfg.average_tau is not None:
            self.q_avg = network().to(self.device)
            self.q_avg.load_state_dict(self.q.state_dict())
            self.q_avg.requires_grad_(False)
        # dqn.bootstrap: the masks' own stream (the agent's generators draw what they always drew),
        # and the greedy ensemble of the heads, rebuilt after the weights change
        self.mask_rng = (
            np.random.default_rng(np.random.SeedSequence([_MASK_STREAM, self.seed]))
            if boot is not None
            else None
        )
        self._mask_p = boot.mask_probability if boot is not None else 1.0
        self._greedy_ensemble: QEnsemble | None = None
        # (average, online) parameter lists for the per-step lerp: the tensors stay the same objects
        # (load_state_dict copies into them), so the lists are built once
        self._avg_pairs = (
            (list(self.q_avg.parameters()), list(self.q.parameters())) if self.q_avg is not None else None
        )
        # foreach: one fused kernel per op over all parameters (≈10 % faster per step on the CPU here).
        self.optimizer = torch.optim.Adam(self.q.parameters(), lr=cfg.learning_rate, foreach=True)
        self.buffer: ReplayBuffer = (
            PrioritizedReplayBuffer(cfg.buffer_size, self.obs_dim, cfg.prioritized)
            if cfg.prioritized is not None
            else ReplayBuffer(cfg.buffer_size, self.obs_dim, heads=self.heads)
        )
        self.epsilon = float(cfg.epsilon_start)
        self.env_steps = 0
        self.grad_steps = 0
        self.episodes = 0
        self._snapshot: dict[str, Any] | None = None
        # n-step returns: this episode's transitions not yet in the buffer (empty between episodes,
        # which is where checkpoints and snapshots are taken)
        self._pending: collections.deque[tuple[np.ndarray, int, float]] = collections.deque()
        self._gamma_n = float(cfg.gamma) ** cfg.n_step

    # ------------------------------------------------------------------------------ acting
    @property
    def greedy_net(self) -> QNetwork | QEnsemble:
        """The network of the greedy policy: the Polyak average (``dqn.average_tau``) or the online
        one; with ``dqn.bootstrap`` the mean-Q ensemble of its heads (as a policy file holds them)."""
        net = self.q_avg if self.q_avg is not None else self.q
        if isinstance(net, BootstrappedQ):
            if self._greedy_ensemble is None:
                self._greedy_ensemble = QEnsemble(net.members()).to(self.device)
            return self._greedy_ensemble
        return net

    @property
    def online_net(self) -> QNetwork | QEnsemble:
        """The network the training actors explore with: the online one (with ``dqn.bootstrap``
        its heads as an ensemble, of which each actor episode takes one member)."""
        return QEnsemble(self.q.members()) if isinstance(self.q, BootstrappedQ) else self.q

    def _obs_tensor(self, obs: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q(s, ·) of :attr:`greedy_net`: ``(n_actions,)`` for one observation, ``(n, n_actions)`` for n."""
        with torch.no_grad():
            return self.greedy_net(self._obs_tensor(obs)).cpu().numpy()

    def act(self, obs: np.ndarray, greedy: bool = False) -> int:
        """An action for ``obs``: argmax Q, or (unless ``greedy``) uniform random with probability ε.

        The greedy path draws no random numbers, so evaluations never perturb the training stream.
        It acts with :attr:`greedy_net`; the ε-greedy path with the online network.
        """
        if not greedy and self.rng.random() < self.epsilon:
            return int(self.rng.integers(self.n_actions))
        if not greedy and self.heads:
            raise RuntimeError("a bootstrapped agent explores through actor episodes, one head each")
        net = self.greedy_net if greedy else self.q
        with torch.no_grad():
            return int(torch.argmax(net(self._obs_tensor(obs))).item())

    # ----------------------------------------------------------------------------- learning
    def observe(
        self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, terminated: bool
    ) -> float | None:
        """Store a transition and, when due, take ``cfg.gradient_steps`` gradient steps (1 by default).

        Args:
            obs: observation the action was chosen on.
            action: the action taken.
            reward: the reward received.
            next_obs: the observation after the step (the real final one at episode end).
            terminated: the MDP ended (no bootstrapping); pass False on a time-limit truncation.

        Returns:
            The Huber loss of the gradient step (the mean over ``cfg.gradient_steps`` steps), or
            None when no step was taken.
        """
        cfg = self.cfg
        if cfg.n_step == 1:
            self.buffer.add(obs, action, reward, next_obs, terminated, self._draw_mask())
        else:
            self._pending.append((np.array(obs, dtype=np.float32), int(action), float(reward)))
            if terminated:
                while self._pending:
                    self._push_n_step(next_obs, terminated=True)
            elif len(self._pending) == cfg.n_step:
                self._push_n_step(next_obs, terminated=False)
        self.env_steps += 1
        if (
            self.env_steps > cfg.learning_starts
            and self.env_steps % cfg.train_every_steps == 0
            and self.buffer.size >= min(cfg.batch_size, self.buffer.capacity)
        ):
            # one step: 0 + x and x / 1 are x exactly, so the paper's DQN returns its loss unchanged
            return sum(self.learn() for _ in range(cfg.gradient_steps)) / cfg.gradient_steps
        return None

    def _push_n_step(self, next_obs: np.ndarray, terminated: bool) -> None:
        """Store the oldest pending transition with the discounted sum of the pending rewards."""
        gamma = self.cfg.gamma
        ret = 0.0
        for k, (_, _, r) in enumerate(self._pending):
            ret += gamma**k * r
        obs, action, _ = self._pending.popleft()
        self.buffer.add(obs, action, ret, next_obs, terminated, self._draw_mask())

    def _draw_mask(self) -> np.ndarray | None:
        """A stored transition's bootstrap mask: head k learns from it with probability
        ``mask_probability`` (``dqn.bootstrap``); None without heads."""
        if self.mask_rng is None:
            return None
        return (self.mask_rng.random(self.heads) < self._mask_p).astype(np.float32)

    def learn(self) -> float:
        """One gradient step on a replay minibatch; syncs the target every ``target_sync_steps``."""
        cfg = self.cfg
        if self.heads:
            return self._learn_heads()
        per = self.buffer if isinstance(self.buffer, PrioritizedReplayBuffer) else None
        if per is not None:
            b = per.sample(cfg.batch_size, self.rng, beta=per.beta(self.grad_steps))
        else:
            b = self.buffer.sample(cfg.batch_size, self.rng)
        dev = self.device
        obs, next_obs, actions, rewards, term = self._tensors(b)
        with torch.no_grad():
            if cfg.double:
                best_next = self.q(next_obs).argmax(dim=1, keepdim=True)
                next_value = self.q_target(next_obs).gather(1, best_next).squeeze(1)
            else:
                next_value = self.q_target(next_obs).max(dim=1).values
            target = rewards + self._gamma_n * (1.0 - term) * next_value
        q = self.q(obs).gather(1, actions.unsqueeze(1)).squeeze(1)
        if per is None:
            loss = F.smooth_l1_loss(q, target)
        else:
            assert b.weights is not None and b.indices is not None  # a prioritised draw has both
            weights = torch.from_numpy(b.weights).to(dev)
            loss = (weights * F.smooth_l1_loss(q, target, reduction="none")).mean()
            per.update_priorities(b.indices, (target - q).detach().cpu().numpy())
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if cfg.grad_clip is not None:
            nn.utils.clip_grad_norm_(self.q.parameters(), cfg.grad_clip)
        self.optimizer.step()
        self._after_step()
        return float(loss.item())

    def _tensors(self, b: Batch) -> tuple[torch.Tensor, ...]:
        """A minibatch's observations, next observations, actions, rewards and terminal flags on the
        agent's device."""
        arrays = (b.obs, b.next_obs, b.actions, b.rewards, b.terminated)
        return tuple(torch.from_numpy(a).to(self.device) for a in arrays)

    def _after_step(self) -> None:
        """What follows every optimiser step: the average's lerp, the count, the target sync."""
        cfg = self.cfg
        if self._avg_pairs is not None:
            with torch.no_grad():
                torch._foreach_lerp_(*self._avg_pairs, float(cfg.average_tau))
        self._greedy_ensemble = None
        self.grad_steps += 1
        if self.grad_steps % cfg.target_sync_steps == 0:
            self.q_target.load_state_dict(self.q.state_dict())

    def _learn_heads(self) -> float:
        """:meth:`learn` for ``dqn.bootstrap``: every head's TD loss on the shared minibatch, each
        transition weighted by its mask entry for the head (the loss is Σ_k mean_b m_bk ℓ_bk, so head
        k's gradient is its own masked mean), each head's gradient clipped by itself. Returns the
        loss per head (the mean over heads)."""
        cfg = self.cfg
        b = self.buffer.sample(cfg.batch_size, self.rng)
        assert b.masks is not None  # a buffer with heads
        obs, next_obs, actions, rewards, term = self._tensors(b)
        masks = torch.from_numpy(np.ascontiguousarray(b.masks.T)).to(self.device)  # (heads, batch)
        heads, batch = masks.shape
        with torch.no_grad():
            if cfg.double:
                best_next = self.q(next_obs).argmax(dim=2, keepdim=True)
                next_value = self.q_target(next_obs).gather(2, best_next).squeeze(2)
            else:
                next_value = self.q_target(next_obs).max(dim=2).values
            target = rewards + self._gamma_n * (1.0 - term) * next_value  # (heads, batch)
        index = actions.view(1, batch, 1).expand(heads, batch, 1)
        q = self.q(obs).gather(2, index).squeeze(2)
        loss = (masks * F.smooth_l1_loss(q, target, reduction="none")).sum() / batch
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if cfg.grad_clip is not None:
            clip_grad_norm_per_head(list(self.q.parameters()), cfg.grad_clip)
        self.optimizer.step()
        self._after_step()
        return float(loss.item()) / heads

    def end_episode(self) -> None:
        """Count the episode and decay ε ← max(ε_min, β·ε) (the paper decays per episode)."""
        self.episodes += 1
        self.epsilon = max(self.cfg.epsilon_min, self.cfg.epsilon_decay * self.epsilon)
        # a tail shorter than n left by a truncated (not terminated) episode has no n-step target
        self._pending.clear()

    # ------------------------------------------------------------------------- persistence
    def state_dict(self, include_buffer: bool = True) -> dict[str, Any]:
        """Everything an exact resume needs, as copies: tensors, ints, floats, strings, lists.

        Loadable with ``torch.load(weights_only=True)``. The numpy generator's state is a JSON
        string (PCG64's 128-bit integers are not plain tensors).
        """
        return {
            "format": AGENT_STATE_FORMAT,
            "version": AGENT_STATE_VERSION,
            "obs_dim": self.obs_dim,
            "n_actions": self.n_actions,
            "seed": self.seed,
            "config": self.cfg.model_dump(mode="json"),
            "q": {k: v.detach().cpu().clone() for k, v in self.q.state_dict().items()},
            "q_target": {k: v.detach().cpu().clone() for k, v in self.q_target.state_dict().items()},
            "q_avg": _weights(self.q_avg) if self.q_avg is not None else None,
            "optimizer": _cpu_copy(self.optimizer.state_dict()),
            "buffer": self.buffer.state_dict() if include_buffer else None,
            "epsilon": self.epsilon,
            "env_steps": self.env_steps,
            "grad_steps": self.grad_steps,
            "episodes": self.episodes,
            "np_rng": json.dumps(self.rng.bit_generator.state),
            "torch_rng": self.torch_gen.get_state(),
            **(
                {"mask_rng": json.dumps(self.mask_rng.bit_generator.state)}
                if self.mask_rng is not None
                else {}
            ),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output; the agent then continues bit-identically.

        Raises:
            ValueError: the state is of another format, observation/action size or configuration.
        """
        if state.get("format") != AGENT_STATE_FORMAT or state.get("version") != AGENT_STATE_VERSION:
            raise ValueError("not a stiffrl DQN agent state (or of another version)")
        if int(state["obs_dim"]) != self.obs_dim or int(state["n_actions"]) != self.n_actions:
            raise ValueError(
                f"agent state has {state['obs_dim']} observations and {state['n_actions']} actions, "
                f"this agent {self.obs_dim} and {self.n_actions}"
            )
        diff = config_diff(state["config"], self.cfg.model_dump(mode="json"))
        if diff:
            raise ValueError(f"agent state was trained with another DQN configuration ({diff})")
        self.q.load_state_dict(state["q"])
        self.q_target.load_state_dict(state["q_target"])
        if self.q_avg is not None:
            if state.get("q_avg") is None:
                raise ValueError("agent state has no averaged network (dqn.average_tau)")
            self.q_avg.load_state_dict(state["q_avg"])
        self.optimizer.load_state_dict(copy.deepcopy(state["optimizer"]))
        if state["buffer"] is not None:
            self.buffer.load_state_dict(state["buffer"])
        self.seed = int(state["seed"])
        self.epsilon = float(state["epsilon"])
        self.env_steps = int(state["env_steps"])
        self.grad_steps = int(state["grad_steps"])
        self.episodes = int(state["episodes"])
        self.rng.bit_generator.state = json.loads(state["np_rng"])
        self.torch_gen.set_state(state["torch_rng"])
        if self.mask_rng is not None:
            self.mask_rng.bit_generator.state = json.loads(state["mask_rng"])
        self._greedy_ensemble = None

    def snapshot(self) -> None:
        """Remember the current state in memory (cheap: no buffer copy, the buffer journals instead)."""
        self._snapshot = self.state_dict(include_buffer=False)
        self.buffer.mark()

    def restore_snapshot(self) -> None:
        """Return to the last :meth:`snapshot` (networks, optimiser, ε, counters, RNGs, buffer)."""
        if self._snapshot is None:
            raise RuntimeError("no snapshot to restore")
        self.buffer.rollback()
        self._pending.clear()
        self.load_state_dict(self._snapshot)
        self.buffer.mark()


def _cpu_copy(obj: Any) -> Any:
    """A deep copy of a (nested) optimiser state with every tensor on the CPU."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu().clone()
    if isinstance(obj, dict):
        return {k: _cpu_copy(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_cpu_copy(v) for v in obj]
    if isinstance(obj, tuple):
        return tuple(_cpu_copy(v) for v in obj)
    return copy.deepcopy(obj)


def config_diff(a: Mapping[str, Any], b: Mapping[str, Any]) -> str:
    """``"key: a → b, …"`` for the keys where two DQN config dumps differ ("" when equal).

    A key missing from one dump (written before the setting existed) counts as its default, so a
    checkpoint of an older stiffrl resumes when the new setting keeps the old behaviour.
    """
    defaults = DQNConfig().model_dump(mode="json")
    a = {**{k: defaults[k] for k in set(b) - set(a) if k in defaults}, **a}
    b = {**{k: defaults[k] for k in set(a) - set(b) if k in defaults}, **b}
    keys = sorted(set(a) | set(b))
    return ", ".join(f"{k}: {a.get(k)!r} → {b.get(k)!r}" for k in keys if a.get(k) != b.get(k))


# --------------------------------------------------------------------------------------------------
# atomic torch files
# --------------------------------------------------------------------------------------------------
def atomic_torch_save(obj: Any, path: str | Path) -> None:
    """``torch.save`` to a temporary file in the target's folder, then rename over the target.

    A reader never sees a half-written file, and an interrupted write leaves the previous version.
    """
    with atomic_target(path) as tmp:
        torch.save(obj, tmp)


def safe_torch_load(path: str | Path, data: bytes | None = None) -> Any:
    """``torch.load(weights_only=True)`` on the CPU: tensors and plain values only, never code.

    Args:
        path: the file; with ``data``, only its name in messages.
        data: the file's bytes, read elsewhere (e.g. shipped to a worker on another machine).

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file is corrupt or holds anything but tensors and plain containers.
    """
    path = Path(path)
    if data is None and not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        source = path if data is None else io.BytesIO(data)
        return torch.load(source, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types here (pickle, zip, EOF…); all mean "unreadable"
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"{path}: unreadable or unsafe torch file ({first[:120]})") from None


# --------------------------------------------------------------------------------------------------
# policy files
# --------------------------------------------------------------------------------------------------
_PLAIN = (str, int, float, bool, type(None))


def _check_plain(value: Any, where: str) -> Any:
    """Reject anything a weights-only reader could not load back (or that would need pickle)."""
    if isinstance(value, _PLAIN):
        return value
    if isinstance(value, list | tuple):
        return [_check_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        return {str(k): _check_plain(v, f"{where}.{k}") for k, v in value.items()}
    raise TypeError(
        f"policy metadata {where} is a {type(value).__name__}; use str, int, float, bool, list or dict"
    )


def save_policy(path: str | Path, agent: DQNAgent, meta: Mapping[str, Any] | None = None) -> None:
    """Write the greedy policy (:attr:`DQNAgent.greedy_net`) to ``path`` atomically.

    The file is a dict of tensors and plain values: ``format`` ("stiffrl-policy"), ``version`` (1),
    ``obs_dim``, ``n_actions``, ``hidden`` (list), ``activation`` ("relu"), ``weights`` (name →
    tensor), ``task_name``, ``normalisation`` (a description of the observation scaling),
    ``stiffrl_version`` and ``meta`` (everything else of ``meta``: str/int/float/bool/list/dict).

    Args:
        path: the target file (``.pt`` by convention).
        agent: the agent whose greedy network is saved (the online one unless ``dqn.average_tau``).
        meta: plain metadata; ``task_name`` and ``normalisation`` are lifted to the top level.

    Raises:
        TypeError: a metadata value that is not plain.
    """
    atomic_torch_save(_policy_data(agent, meta), path)


def policy_bytes(agent: DQNAgent, meta: Mapping[str, Any] | None = None, *, online: bool = False) -> bytes:
    """The bytes :func:`save_policy` would write (for shipping a policy to workers without a file);
    ``online``: of the online network instead (the weights that training actors explore with)."""
    buf = io.BytesIO()
    torch.save(_policy_data(agent, meta, agent.online_net if online else agent.greedy_net), buf)
    return buf.getvalue()


def _policy_data(
    agent: DQNAgent, meta: Mapping[str, Any] | None, net: QNetwork | QEnsemble | None = None
) -> dict[str, Any]:
    net = agent.greedy_net if net is None else net
    if isinstance(net, QEnsemble):  # dqn.bootstrap's heads
        return _ensemble_data(net, meta)
    return {
        "format": POLICY_FORMAT,
        "version": POLICY_VERSION,
        **_network_fields(net),
        "weights": _weights(net),
        **_meta_fields(meta),
    }


def _ensemble_data(ens: QEnsemble, meta: Mapping[str, Any] | None) -> dict[str, Any]:
    return {
        "format": POLICY_FORMAT,
        "version": ENSEMBLE_VERSION,
        **_network_fields(ens),
        "members": [_weights(m) for m in ens.members],
        "combine": "mean_q",
        **_meta_fields(meta),
    }


def _network_fields(net: QNetwork | QEnsemble) -> dict[str, Any]:
    return {
        "obs_dim": net.obs_dim,
        "n_actions": net.n_actions,
        "hidden": list(net.hidden),
        "activation": "relu",
    }


def _weights(net: nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().cpu().clone() for k, v in net.state_dict().items()}


def _meta_fields(meta: Mapping[str, Any] | None) -> dict[str, Any]:
    meta = dict(meta or {})
    extra = _check_plain({k: v for k, v in meta.items() if k not in ("task_name", "normalisation")}, "meta")
    return {
        "task_name": str(meta.get("task_name", "")),
        "normalisation": str(meta.get("normalisation", "")),
        "stiffrl_version": __version__,
        "meta": extra,
    }


def save_ensemble(
    path: str | Path, members: Sequence[QNetwork], meta: Mapping[str, Any] | None = None
) -> None:
    """Write a policy file of several networks whose greedy action is argmax of their mean Q.

    The layout of :func:`save_policy` with ``version`` 2 and ``members`` (a list of weight dicts, one
    per network) in place of ``weights``; the networks share ``obs_dim``, ``n_actions`` and
    ``hidden``. :func:`load_policy` reads both versions; a stiffrl that reads version 1 only refuses
    an ensemble with one line instead of misreading it.

    Raises:
        ValueError: no members, or members of different shapes.
        TypeError: a metadata value that is not plain.
    """
    atomic_torch_save(_ensemble_data(QEnsemble(list(members)), meta), path)


class GreedyPolicy:
    """argmax Q of a loaded network; the :class:`stiffrl.agents.baselines.Policy` protocol.

    :param net: the Q-network, or an ensemble of them (moved to the CPU, evaluation only).
    :param name: the policy's display name.
    :param meta: the policy file's metadata (``task_name``, ``normalisation``, ``stiffrl_version``…).
    """

    def __init__(
        self, net: QNetwork | QEnsemble, name: str = "dqn", meta: Mapping[str, Any] | None = None
    ) -> None:
        self.net = net.cpu().eval()
        self.net.requires_grad_(False)
        self.name = name
        self.meta = dict(meta or {})
        self.obs_dim = net.obs_dim
        self.n_actions = net.n_actions

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode (the greedy policy is deterministic: ``rng`` is unused)."""
        del rng

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q(s, ·) for one observation ``(n_actions,)`` or a batch ``(n, n_actions)``."""
        with torch.no_grad():
            return self.net(torch.as_tensor(np.asarray(obs, dtype=np.float32))).numpy()

    def member(self, k: int) -> GreedyPolicy:
        """Member ``k`` of an ensemble policy alone (``dqn.bootstrap``'s actors act with one head).

        Raises:
            ValueError: this policy has no member ``k``.
        """
        members = self.net.members if isinstance(self.net, QEnsemble) else None
        if members is None or not 0 <= k < len(members):
            raise ValueError(f"policy {self.name} has no member {k}")
        return GreedyPolicy(members[k], name=f"{self.name}[{k}]", meta=self.meta)

    def act(self, obs: np.ndarray, info: dict[str, Any] | None = None) -> int:
        """argmax Q(obs, ·) (first index on ties); ``info`` is unused."""
        del info
        with torch.no_grad():
            return int(torch.argmax(self.net(torch.as_tensor(np.asarray(obs, dtype=np.float32)))).item())


def load_policy(
    path: str | Path,
    expect_obs_dim: int | None = None,
    expect_n_actions: int | None = None,
    content: bytes | None = None,
) -> GreedyPolicy:
    """Read a policy file written by :func:`save_policy` (tensors and plain values only).

    Args:
        path: the policy file (with ``content``: its name, for the policy's name and messages).
        content: the file's bytes, read elsewhere (a worker on another machine gets the bytes).
        expect_obs_dim: the task's observation length (None: not checked).
        expect_n_actions: the task's number of actions (None: not checked).

    Raises:
        PolicyFileError: a missing, corrupt or unsafe file, another format or version, weights that
            do not fit the declared layer sizes, or observation/action sizes other than expected;
            the message is one line naming the file.
    """
    path = Path(path)
    try:
        data = safe_torch_load(path, content)
    except FileNotFoundError:
        raise PolicyFileError(f"{path}: no such policy file") from None
    except ValueError:
        raise PolicyFileError(
            f"{path}: not a readable policy file (corrupt, or holds objects other than tensors)"
        ) from None
    if isinstance(data, dict) and isinstance(data.get("agent"), dict):
        data = _policy_of_checkpoint(path, data)
    if not isinstance(data, dict) or data.get("format") != POLICY_FORMAT:
        raise PolicyFileError(f"{path}: not a stiffrl policy file (no format {POLICY_FORMAT!r})")
    if data.get("version") not in (POLICY_VERSION, ENSEMBLE_VERSION):
        raise PolicyFileError(
            f"{path}: policy file version {data.get('version')}, this stiffrl reads versions "
            f"{POLICY_VERSION} and {ENSEMBLE_VERSION}"
        )
    try:
        obs_dim, n_actions = int(data["obs_dim"]), int(data["n_actions"])
        hidden = [int(h) for h in data["hidden"]]
        if len(hidden) > MAX_LAYERS or not all(1 <= w <= MAX_WIDTH for w in [obs_dim, n_actions, *hidden]):
            raise ValueError(
                f"sizes {obs_dim} → {hidden} → {n_actions}: at most {MAX_LAYERS} hidden layers of "
                f"1 to {MAX_WIDTH} units"
            )
        if data.get("activation", "relu") != "relu":
            raise ValueError(f"activation {data['activation']!r}")
        net: QNetwork | QEnsemble
        if data["version"] == ENSEMBLE_VERSION:
            if data.get("combine") != "mean_q":
                raise ValueError(f"combine {data.get('combine')!r}")
            members = data["members"]
            if not isinstance(members, list) or not 1 <= len(members) <= MAX_ENSEMBLE:
                raise ValueError(f"members: a list of 1 to {MAX_ENSEMBLE} networks")
            nets = []
            for weights in members:
                m = QNetwork(obs_dim, n_actions, hidden)
                m.load_state_dict(weights, strict=True)
                nets.append(m)
            net = QEnsemble(nets)
        else:
            net = QNetwork(obs_dim, n_actions, hidden)
            net.load_state_dict(data["weights"], strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        reason = str(exc).strip().splitlines()[0][:120] if str(exc).strip() else type(exc).__name__
        raise PolicyFileError(f"{path}: policy file is inconsistent ({reason})") from None
    if (expect_obs_dim is not None and expect_obs_dim != obs_dim) or (
        expect_n_actions is not None and expect_n_actions != n_actions
    ):
        raise PolicyFileError(
            f"{path}: policy expects {obs_dim} observations and {n_actions} actions, "
            f"task has {expect_obs_dim if expect_obs_dim is not None else obs_dim} and "
            f"{expect_n_actions if expect_n_actions is not None else n_actions}"
        )
    meta = {
        "task_name": data.get("task_name", ""),
        "normalisation": data.get("normalisation", ""),
        "stiffrl_version": data.get("stiffrl_version", ""),
        **(data.get("meta") or {}),
    }
    return GreedyPolicy(net, name=f"dqn:{path.name}", meta=meta)


def _policy_of_checkpoint(path: Path, ck: Mapping[str, Any]) -> dict[str, Any]:
    """The greedy policy inside a training checkpoint (``latest.pt``), in the policy-file layout."""
    agent = ck["agent"]
    if agent.get("format") != AGENT_STATE_FORMAT:
        raise PolicyFileError(f"{path}: not a stiffrl policy file or training checkpoint")
    try:
        hidden = list(agent["config"]["hidden"])
        boot = agent["config"].get("bootstrap")
    except (KeyError, TypeError, AttributeError):
        raise PolicyFileError(f"{path}: training checkpoint without a network configuration") from None
    common = {
        "format": POLICY_FORMAT,
        "obs_dim": agent.get("obs_dim"),
        "n_actions": agent.get("n_actions"),
        "hidden": hidden,
        "task_name": ck.get("task_name", ""),
        "meta": {"checkpoint_episodes": ck.get("episodes_done")},
    }
    if boot is None:
        return {**common, "version": POLICY_VERSION, "weights": agent.get("q")}
    # dqn.bootstrap: the online heads in the ensemble layout, which load_policy then checks (sizes,
    # member count, shapes) like any ensemble file
    try:
        members = head_weights(agent["q"])
        if len(members) != int(boot["heads"]):
            raise ValueError("heads")
    except (KeyError, TypeError, ValueError, AttributeError, IndexError):
        raise PolicyFileError(f"{path}: training checkpoint with inconsistent bootstrap heads") from None
    return {**common, "version": ENSEMBLE_VERSION, "members": members, "combine": "mean_q"}
