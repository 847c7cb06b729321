"""Parallel actors: training episodes collected in rounds, with the learner's weights of the round.

With ``dqn.actors: A`` > 1, :func:`stiffrl.experiments.train.train` runs rounds of A episodes: every
episode of a round acts ε-greedily with the network as it was when the round began, then the learner
takes the round's transitions in episode order — the buffer inserts, gradient steps and target syncs
it would have taken had it seen them one by one. An actor episode depends only on the round's
weights, its reset seed :func:`~stiffrl.experiments.train.train_episode_seed` ``(seed, i)``, its ε
(the per-episode schedule at episode i) and its own exploration stream :func:`actor_rng`
``(seed, i)``; so the run depends on ``actors`` and the seed, never on how many processes collect
(``train --workers 1`` and ``2`` give the same run folder but for wall-clock fields) or on the
backend (``--backend ray`` runs the actors on a cluster).

``actors: 1`` is the classic loop (the agent acts with its latest weights at every step).

With ``dqn.pipeline: true`` the actors do not wait for the learner: round r+1 is collected while the
learner learns round r, so it acts with the weights from before round r was learnt — one round
stale, fixed by the schedule, not by timing. Rounds 0 and 1 both act with the initial weights. The
learner runs in the main process, in steps between looks at the workers, so a worker that finishes
early gets its next job at once (:meth:`~stiffrl.experiments.backends.Backend.map`'s ``meanwhile``).
A checkpoint keeps the weights the next round acts with, so an interrupted run resumes exactly.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

_ACTOR_STREAM = 0xAC7025  # entropy of the actors' exploration streams


def actor_rng(seed: int, index: int) -> np.random.Generator:
    """The ε-greedy stream of training episode ``index`` of a run seeded ``seed`` (actors > 1)."""
    return np.random.default_rng(np.random.SeedSequence([_ACTOR_STREAM, seed, index]))


def hold_steps(rng: np.random.Generator, mu: float, cap: int) -> int:
    """``dqn.temporal_exploration``: how many agent steps an exploring actor holds its random action,
    n ~ zeta(mu) (P(n) = n^−mu / ζ(mu), n ≥ 1), at most ``cap``."""
    return min(int(rng.zipf(mu)), cap)


@dataclass(frozen=True)
class ActorJob:
    """One training episode for an actor.

    Attributes:
        seed: the run seed.
        index: the episode's 0-based index in the run.
        reset_seed: its env reset seed.
        epsilon: its exploration rate.
        policy: the round's network, as a policy file's bytes.
        demo: acted by the task's oracle instead (``dqn.demo_every``); ε and the network unused.
        hole_error_mm: the episode's hole error (``dqn.focus``), or None: the env draws it.
        head: ``dqn.bootstrap``: the member of ``policy`` (an ensemble of the heads) that acts the
            episode; None: the whole policy (argmax of its mean Q).
        repeat: ``dqn.temporal_exploration``'s (mu, max_steps): an exploring step draws a duration
            n ~ zeta(mu), capped at max_steps, and holds its random action for n steps; None: plain
            ε-greedy (n = 1).
    """

    seed: int
    index: int
    reset_seed: int
    epsilon: float
    policy: bytes
    demo: bool = False
    hole_error_mm: tuple[float, float] | None = None
    head: int | None = None
    repeat: tuple[float, int] | None = None


@dataclass
class ActorEpisode:
    """What an actor sends back: the transitions of one episode and how it ended.

    Attributes:
        index: the episode's 0-based index.
        obs: observations ``(T + 1, obs_dim)`` float32 (the first after reset, then after each step).
        actions: ``(T,)`` actions.
        rewards: ``(T,)`` rewards.
        terminated: ``(T,)`` whether each step ended the MDP (only the last may).
        info: the final step's ``info`` (plain values).
        env_s: seconds in ``env.reset``/``env.step``.
        wall_s: seconds for the whole episode.
    """

    index: int
    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    info: dict[str, Any]
    env_s: float
    wall_s: float


class _Greedy:
    """The round's network, loaded once per round (cached by the bytes' hash)."""

    def __init__(self) -> None:
        self._key: str | None = None
        self._policy: Any = None
        self._oracle: Any = None

    def oracle(self, task: Any) -> Any:
        """The task's oracle (``dqn.demo_every``'s demonstrator), built once."""
        if self._oracle is None:
            from stiffrl.agents.baselines import make_baseline

            self._oracle = make_baseline(task, "oracle")
        return self._oracle

    def q_values(self, policy: bytes, head: int | None = None) -> Callable[[np.ndarray], np.ndarray]:
        """Q(s, ·) of the round's network, or of its member ``head`` (``dqn.bootstrap``)."""
        key = hashlib.sha256(policy).hexdigest()
        if key != self._key:
            from stiffrl.agents.dqn import load_policy

            self._policy = load_policy(".actor-policy.pt", content=policy)
            self._key = key
        policy = self._policy if head is None else self._policy.member(head)
        return policy.q_values  # type: ignore[no-any-return]


def run_actor_episode(env: Any, greedy: _Greedy, job: ActorJob) -> ActorEpisode:
    """Run one training episode: uniform random with probability ε (held for a drawn number of steps
    with ``job.repeat``), else argmax Q of the round; a demonstration (``job.demo``) is acted by the
    task's oracle from the env's privileged info."""
    steps = actor_episode_steps(env, greedy, job)
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value  # type: ignore[no-any-return]


def actor_episode_steps(env: Any, greedy: _Greedy, job: ActorJob) -> Generator[None, None, ActorEpisode]:
    """:func:`run_actor_episode` as a generator that yields after every env step and returns the
    episode: a process with other work (the learner) runs an episode a step at a time."""
    t_ep = time.perf_counter()
    q_values = None if job.demo else greedy.q_values(job.policy, job.head)
    rng = actor_rng(job.seed, job.index)
    n_actions = int(env.action_space.n)
    t0 = time.perf_counter()
    options = None if job.hole_error_mm is None else {"hole_error_mm": list(job.hole_error_mm)}
    obs, info = env.reset(seed=job.reset_seed, options=options)
    env_s = time.perf_counter() - t0
    demo = greedy.oracle(env.task) if job.demo else None
    if demo is not None:
        demo.reset(rng)
    observations = [np.asarray(obs, dtype=np.float32)]
    actions: list[int] = []
    rewards: list[float] = []
    terminated: list[bool] = []
    held, left = 0, 0  # job.repeat: the random action held and for how many more steps
    while True:
        if demo is not None:
            a = int(demo.act(obs, info))
        elif left > 0:
            a, left = held, left - 1
        elif rng.random() < job.epsilon:
            a = int(rng.integers(n_actions))
            if job.repeat is not None:
                held, left = a, hold_steps(rng, *job.repeat) - 1
        else:
            assert q_values is not None
            a = int(np.argmax(q_values(obs)))
        t0 = time.perf_counter()
        obs, r, term, trunc, info = env.step(a)
        env_s += time.perf_counter() - t0
        observations.append(np.asarray(obs, dtype=np.float32))
        actions.append(a)
        rewards.append(float(r))
        terminated.append(bool(term))
        if term or trunc:
            break
        yield
    return ActorEpisode(
        job.index,
        np.stack(observations),
        np.asarray(actions, dtype=np.int64),
        np.asarray(rewards, dtype=np.float64),
        np.asarray(terminated, dtype=bool),
        dict(info),
        env_s,
        time.perf_counter() - t_ep,
    )


Collector = Callable[..., list[ActorEpisode]]
"""``collect(jobs, meanwhile=None) → episodes`` (in job order): how a round's episodes are collected.

``meanwhile`` (an iterator, optional) is work for this process while the episodes run — the
learner's steps on the round before, with ``dqn.pipeline`` — exhausted before ``collect`` returns
(see :meth:`stiffrl.experiments.backends.Backend.map`). A collector in one process simply runs it
first: the episodes never depend on it.
"""


def drain(steps: Iterator[Any] | None) -> None:
    """Run an iterator of work steps to its end."""
    for _ in steps or ():
        pass


def local_collector(env: Any) -> Collector:
    """Collect a round's episodes one after another on ``env`` (this process)."""
    greedy = _Greedy()

    def collect(jobs: Sequence[ActorJob], meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]:
        drain(meanwhile)
        return [run_actor_episode(env, greedy, job) for job in jobs]

    return collect


class _ActorWorker:
    """A worker's env, built once from the task's YAML, and its cached round network."""

    def __init__(self, task_yaml: str) -> None:
        from stiffrl.config import task_from_yaml_text
        from stiffrl.envs.insertion import InsertionEnv

        self.env = InsertionEnv(task_from_yaml_text(task_yaml, "<task>"), diagnostics=False)
        self.greedy = _Greedy()

    def close(self) -> None:
        self.env.close()


def _run_actor_job(worker: _ActorWorker, job: ActorJob) -> ActorEpisode:
    return run_actor_episode(worker.env, worker.greedy, job)


def _actor_job_steps(worker: _ActorWorker, job: ActorJob) -> Generator[None, None, ActorEpisode]:
    return actor_episode_steps(worker.env, worker.greedy, job)


def parallel_collector(task: Any, backend: Any, here: bool = True) -> Collector:
    """Collect a round's episodes of an insertion task on a backend's workers (local pool or Ray).

    Every job carries the round's network; the episodes equal :func:`local_collector`'s on the
    task's env, for any number of workers. Use the backend as a context manager around training,
    so that a local pool stays up between rounds — and so that rounds submitted ahead
    (:func:`round_stream`) start at once. On a local backend of W workers this process is one of
    them (a pool of W − 1): it runs episodes a step at a time once the learner's steps
    (``meanwhile``) are done, so that W busy processes share the W cores. ``here=False``: a pool of
    W, this process only learns (W + 1 busy processes: the earlier layout, kept for comparison).
    """
    from stiffrl.experiments.backends import Work

    steps = _actor_job_steps if here else None
    return _StreamCollector(
        backend, Work(_ActorWorker, _run_actor_job, (task.to_yaml(),), "training episode", steps)
    )


class _StreamCollector:
    """A collector on a backend's :class:`~stiffrl.experiments.backends.Stream` of one Work: a
    round collected at once (a call), or submitted ahead and gathered later."""

    def __init__(self, backend: Any, work: Any) -> None:
        self._backend, self._work = backend, work
        self._stream: Any = None

    def _live(self) -> Any:
        if self._stream is None or getattr(self._stream, "closed", False):
            self._stream = self._backend.stream(self._work)
        return self._stream

    def __call__(
        self, jobs: Sequence[ActorJob], meanwhile: Iterator[Any] | None = None
    ) -> list[ActorEpisode]:
        stream = self._live()
        return stream.gather(stream.submit(list(jobs)), meanwhile)

    def submit(self, jobs: Sequence[ActorJob]) -> Any:
        return self._live().submit(list(jobs))

    def gather(self, ticket: Any, meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]:
        return self._live().gather(ticket, meanwhile)


class RoundStream(Protocol):
    """Rounds of actor episodes: ``submit(jobs) → ticket`` now, ``gather(ticket, meanwhile)`` later."""

    def submit(self, jobs: Sequence[ActorJob]) -> Any: ...

    def gather(self, ticket: Any, meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]: ...


class _CollectedWhenGathered:
    """A plain collector as a :class:`RoundStream`: a round runs when it is gathered."""

    def __init__(self, collect: Collector) -> None:
        self._collect = collect

    def submit(self, jobs: Sequence[ActorJob]) -> Any:
        return list(jobs)

    def gather(self, ticket: Any, meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]:
        return self._collect(ticket, meanwhile)


def round_stream(collect: Collector) -> RoundStream:
    """``collect`` as a :class:`RoundStream`. :func:`parallel_collector`'s starts a round's
    episodes when it is submitted (inside the backend's ``with`` block, on a local pool), so the
    workers need not wait for the learner between rounds; any other collector runs a round when it
    is gathered; a collector with ``submit`` and ``gather`` of its own is one already. The
    episodes are the same either way."""
    if callable(getattr(collect, "submit", None)) and callable(getattr(collect, "gather", None)):
        return collect  # type: ignore[return-value]
    return _CollectedWhenGathered(collect)


def epsilons(start: float, decay: float, floor: float, n: int) -> list[float]:
    """The per-episode ε of the next ``n`` episodes from ``start``: each ``max(floor, decay·ε)`` of
    the one before — the same float operations as :meth:`DQNAgent.end_episode`."""
    out, eps = [], float(start)
    for _ in range(n):
        out.append(eps)
        eps = max(floor, decay * eps)
    return out
