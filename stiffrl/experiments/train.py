"""Train a DQN on any Gymnasium env with a ``Discrete`` action space and a flat ``Box`` observation.

:func:`train` is a CleanRL-style loop in readable sections — arguments, seeding, env, agent,
resume, loop, evaluation, saving — that writes into ``run_dir``:

* ``latest.pt`` — a training checkpoint: the full agent state (networks, optimiser, replay buffer,
  ε, counters, both RNG states), the episode counter, the log so far, the best evaluation. Written
  after every evaluation, at the end, and on Ctrl-C (then holding the state at the end of the last
  *complete* episode, so ``resume=True`` replays the interrupted episode exactly).
* ``best.pt`` — a policy file (:func:`stiffrl.agents.dqn.save_policy`) of the network with the best
  greedy evaluation so far: highest success rate, ties broken by mean return (DESIGN §3, sixth
  round: select checkpoints by greedy success on held-out seeds; training curves overstate it).
  With ``dqn.average_tau`` the greedy network (evaluated, saved) is the Polyak average of the
  online one, which alone explores and learns.
* ``train.h5`` — the training log (:mod:`stiffrl.io.trainlog`), after every evaluation and at the end.
* ``snapshots/epNNNNN.pt`` — with ``dqn.keep_snapshots``, a policy file of every evaluated network
  (its evaluation in the metadata), for ``stiffrl ensemble``.

All three are written atomically. Episode ``i`` (0-based) is reset with
:func:`train_episode_seed` ``(seed, i)``; evaluations use the fixed held-out seeds
:func:`eval_episode_seed` ``(j)`` — the same for every run and disjoint from every training seed by
construction (the top bit) — so a resumed run sees the same episodes and runs of different seeds are
judged on the same held-out set.

Equality guarantee: ``train(N)`` equals ``train(k)`` followed by ``train(N, resume=True)`` in every
episode row except ``wall_s``, in the network weights, optimiser and buffer — provided ``k`` is an
evaluation point (a multiple of ``eval_every_episodes``) or the first call was interrupted; a first
call that simply *ends* at another ``k`` adds its end-of-run evaluation row at ``k``, which the
uninterrupted run does not have (and which may have written ``best.pt``).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import math
import re
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from stiffrl import __version__
from stiffrl.agents.dqn import (
    DQNAgent,
    atomic_torch_save,
    bootstrap_head,
    config_diff,
    policy_bytes,
    safe_torch_load,
    save_policy,
)
from stiffrl.atomic import atomic_target, atomic_write_text
from stiffrl.config import DQNConfig, HoleErrorDistribution, Task, task_from_yaml_text
from stiffrl.experiments.actors import (
    ActorEpisode,
    ActorJob,
    Collector,
    RoundStream,
    drain,
    epsilons,
    local_collector,
    round_stream,
)
from stiffrl.experiments.backends import Backend, Work
from stiffrl.experiments.focus import ERROR_COLUMNS, draw_focus, failure_rates
from stiffrl.io.trainlog import TrainLog
from stiffrl.reproducible import kernel_report

CHECKPOINT_FORMAT = "stiffrl-train-checkpoint"
CHECKPOINT_VERSION = 1
LATEST = "latest.pt"
BEST = "best.pt"
SNAPSHOTS = "snapshots"
LOG = "train.h5"
ROLLING_WINDOW = 20
"""Episodes in the rolling success rate / mean return handed to ``progress``."""

_EVAL_STREAM = 0x5EED_E7A1  # entropy of the held-out evaluation stream, shared by all runs


class TrainError(ValueError):
    """A training run that cannot start or resume; ``str()`` is the one line shown to the user."""


@dataclass(frozen=True)
class EvalResult:
    """One greedy evaluation.

    Attributes:
        episode: training episodes done when it ran.
        success_rate: fraction of successful evaluation episodes.
        mean_return: mean undiscounted return.
        mean_time_s: mean execution time of the successes (simulated s; NaN when none or unknown).
        n: evaluation episodes.
    """

    episode: int
    success_rate: float
    mean_return: float
    mean_time_s: float
    n: int


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` returns.

    Attributes:
        run_dir: the run folder.
        best_eval: the best greedy evaluation (the one ``best.pt`` holds), None if none ran.
        episodes_done: training episodes completed (over all sessions of the run).
        wall_s: wall-clock seconds spent in :func:`train`, summed over all sessions of the run.
        time_in_env_s: of which in ``env.reset``/``env.step`` (training and evaluation).
        time_in_learning_s: of which in ``agent.observe`` (buffer insert + gradient steps).
    """

    run_dir: Path
    best_eval: EvalResult | None
    episodes_done: int
    wall_s: float
    time_in_env_s: float
    time_in_learning_s: float


# --------------------------------------------------------------------------------------------------
# seeds and names
# --------------------------------------------------------------------------------------------------
def snapshot_path(run_dir: str | Path, episodes: int) -> Path:
    """Where ``dqn.keep_snapshots`` puts the network evaluated after ``episodes`` episodes."""
    return Path(run_dir) / SNAPSHOTS / f"ep{episodes:05d}.pt"


def train_episode_seed(seed: int, index: int) -> int:
    """Reset seed of training episode ``index`` (0-based) of a run seeded ``seed``: < 2³¹."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint32)[0]) & 0x7FFF_FFFF


def eval_episode_seed(index: int) -> int:
    """Reset seed of held-out evaluation episode ``index``: ≥ 2³¹, so never a training seed."""
    return int(np.random.SeedSequence([_EVAL_STREAM, index]).generate_state(1, np.uint32)[0]) | 0x8000_0000


def run_name(task_name: str, seed: int, when: _dt.datetime | None = None) -> str:
    """CleanRL-style run folder name ``{task}__{seed}__{YYYYmmdd-HHMMSS}`` (local time by default).

    Characters other than letters, digits, ``.``, ``_`` and ``-`` in the task name become ``-``.
    """
    when = when or _dt.datetime.now()
    safe = re.sub(r"[^A-Za-z0-9._-]", "-", task_name) or "task"
    return f"{safe}__{seed}__{when:%Y%m%d-%H%M%S}"


# --------------------------------------------------------------------------------------------------
# helpers of the loop
# --------------------------------------------------------------------------------------------------
@dataclass
class _Clock:
    wall: float = 0.0
    env: float = 0.0
    learn: float = 0.0


def _spaces(env: gym.Env, what: str) -> tuple[int, int]:
    act, obs = env.action_space, env.observation_space
    if not isinstance(act, gym.spaces.Discrete) or int(act.start) != 0:
        raise TrainError(f"DQN needs a Discrete action space starting at 0; the {what} env has {act}")
    if not isinstance(obs, gym.spaces.Box) or len(obs.shape) != 1:
        raise TrainError(f"DQN needs a flat Box observation space; the {what} env has {obs}")
    return int(obs.shape[0]), int(act.n)


def _outcome(
    info: Mapping[str, Any], episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None
) -> tuple[bool, float, dict[str, float]]:
    """(success, execution time in s or NaN, extra columns) from an episode's final ``info``."""
    success = bool(info.get("success", False))
    t_exec = info.get("execution_time_s")
    # InsertionEnv reports the phase times, not their difference (DESIGN §4: contact → success depth).
    if t_exec is None and info.get("t_contact") is not None and info.get("t_insert_end") is not None:
        t_exec = float(info["t_insert_end"]) - float(info["t_contact"])
    extra: dict[str, float] = {}
    if episode_info is not None:
        d = dict(episode_info(dict(info)))
        success = bool(d.pop("success", success))
        t_exec = d.pop("execution_time_s", t_exec)
        extra = {str(k): math.nan if v is None else float(v) for k, v in d.items()}
    return success, (float(t_exec) if success and t_exec is not None else math.nan), extra


def _eval_figures(
    successes: int, returns: Sequence[float], times: Sequence[float]
) -> tuple[float, float, float]:
    """(success rate, mean return, mean execution time of the successes or NaN) of an evaluation."""
    return successes / len(returns), float(np.mean(returns)), (float(np.mean(times)) if times else math.nan)


def evaluate_greedy(
    act: Callable[[np.ndarray], int],
    env: gym.Env,
    seeds: Sequence[int],
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
    clock: _Clock | None = None,
) -> tuple[float, float, float]:
    """Run one episode per seed with ``act`` (greedy); return (success rate, mean return, mean time s).

    The mean time is over successes with a known execution time (NaN when there are none).
    """
    successes, returns, times = 0, [], []
    for s in seeds:
        t0 = time.perf_counter()
        obs, info = env.reset(seed=int(s))
        env_s = time.perf_counter() - t0
        ret, done = 0.0, False
        while not done:
            a = act(obs)
            t0 = time.perf_counter()
            obs, r, term, trunc, info = env.step(a)
            env_s += time.perf_counter() - t0
            ret += float(r)
            done = bool(term or trunc)
        if clock is not None:
            clock.env += env_s
        ok, t_exec, _ = _outcome(info, episode_info)
        successes += ok
        returns.append(ret)
        if ok and not math.isnan(t_exec):
            times.append(t_exec)
    return _eval_figures(successes, returns, times)


def parallel_evaluator(
    task: Any, workers: int | Backend
) -> Callable[[DQNAgent, Sequence[int]], tuple[float, float, float]]:
    """A greedy evaluator for :func:`train` that runs the episodes of one evaluation on ``workers``
    (a process count, or a :class:`~stiffrl.experiments.backends.Backend` such as Ray) through
    :func:`stiffrl.experiments.rollout.run_episodes`.

    The current network goes to the workers as a policy file's bytes (no file is written). Every
    episode is seeded by its reset seed and the policy is greedy, so the numbers equal
    :func:`evaluate_greedy` on the task's env, for any ``workers``.
    """
    from stiffrl.experiments import rollout

    def evaluate(agent: DQNAgent, seeds: Sequence[int]) -> tuple[float, float, float]:
        policy = rollout.PolicySource(".eval-policy.pt", policy_bytes(agent))
        jobs = [rollout.EpisodeJob(i, int(s), {}) for i, s in enumerate(seeds)]
        records = rollout.run_episodes(task, policy, jobs, workers=workers, record=False)
        rows = [r.summary for r in records]
        ok = [bool(r.get("success")) for r in rows]
        times = [
            float(r["execution_time_s"])
            for r in rows
            if r.get("success") and r.get("execution_time_s") is not None
        ]
        returns = [float(r.get("return", math.nan)) for r in rows]
        return _eval_figures(sum(ok), returns, times)

    return evaluate


def collector_evaluator(
    collect: Collector, episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None = None
) -> Callable[[DQNAgent, Sequence[int]], tuple[float, float, float]]:
    """A greedy evaluator for :func:`train` that runs the episodes of one evaluation as actor
    episodes with ε = 0 on a collector, e.g. the training actors' own worker processes
    (:func:`~stiffrl.experiments.actors.parallel_collector`): no pool of its own to start.

    ε = 0 never explores, so an episode is argmax Q of the current network from its reset seed, and
    the numbers equal :func:`evaluate_greedy` on the task's env (the return summed in the same
    order), for any collector.
    """

    def evaluate(agent: DQNAgent, seeds: Sequence[int]) -> tuple[float, float, float]:
        weights = policy_bytes(agent)
        episodes = collect([ActorJob(0, j, int(s), 0.0, weights) for j, s in enumerate(seeds)])
        successes, returns, times = 0, [], []
        for ep in episodes:
            ret = 0.0
            for r in ep.rewards.tolist():
                ret += float(r)
            ok, t_exec, _ = _outcome(ep.info, episode_info)
            successes += ok
            returns.append(ret)
            if ok and not math.isnan(t_exec):
                times.append(t_exec)
        return _eval_figures(successes, returns, times)

    return evaluate


def _plain(value: Any) -> Any:
    if isinstance(value, str | int | float | bool | type(None)):
        return value
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    raise TrainError(f"meta values must be str, int, float, bool, list or dict, not {type(value).__name__}")


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a ``latest.pt`` training checkpoint (weights-only: tensors and plain values).

    Raises:
        TrainError: a missing, corrupt or foreign file, or another checkpoint version.
    """
    path = Path(path)
    try:
        ck = safe_torch_load(path)
    except FileNotFoundError:
        raise TrainError(f"{path}: no such checkpoint") from None
    except ValueError:
        raise TrainError(f"{path}: not a readable training checkpoint (corrupt or unsafe)") from None
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        raise TrainError(f"{path}: not a stiffrl training checkpoint")
    if ck.get("version") != CHECKPOINT_VERSION:
        raise TrainError(
            f"{path}: checkpoint version {ck.get('version')}, this stiffrl reads version {CHECKPOINT_VERSION}"
        )
    return ck


def run_info(run_dir: str | Path) -> dict[str, Any]:
    """What a CLI needs to resume a run folder: task_name, seed, config (dict), episodes_done,
    episodes_target, eval_seeds, meta (as given to :func:`train`, e.g. ``task_yaml``), best (dict).

    Raises:
        TrainError: the folder has no readable ``latest.pt``.
    """
    ck = load_checkpoint(Path(run_dir) / LATEST)
    keys = ("task_name", "seed", "config", "episodes_done", "episodes_target", "eval_seeds", "meta", "best")
    return {k: ck[k] for k in keys}


# --------------------------------------------------------------------------------------------------
# the pieces of the loop
# --------------------------------------------------------------------------------------------------
def _check_arguments(
    run_dir: Path, episodes: int, seed: int, resume: bool, eval_seeds: Sequence[int] | None, cfg: DQNConfig
) -> list[int]:
    """The held-out evaluation seeds, after checking the arguments of :func:`train`."""
    if episodes < 1:
        raise TrainError(f"episodes must be ≥ 1, got {episodes}")
    if seed < 0:
        raise TrainError(f"seed must be ≥ 0, got {seed}")
    ckpt_path = run_dir / LATEST
    if resume and not ckpt_path.is_file():
        raise TrainError(f"{run_dir}: nothing to resume (no {LATEST})")
    if not resume and ckpt_path.exists():
        raise TrainError(f"{run_dir}: already holds a run ({LATEST}); resume it or choose another folder")
    seeds = (
        [int(s) for s in eval_seeds]
        if eval_seeds is not None
        else [eval_episode_seed(j) for j in range(cfg.eval_episodes)]
    )
    if not seeds:
        raise TrainError("eval_seeds is empty")
    clash = set(seeds) & {train_episode_seed(seed, i) for i in range(episodes)}
    if clash:
        raise TrainError(f"evaluation seed(s) {sorted(clash)[:3]} are also training seeds of this run")
    return seeds


@dataclass
class _Episode:
    """One training episode as the log takes it: its row, extra columns, and (if kept) its steps."""

    row: dict[str, Any]
    extra: dict[str, float]
    actions: list[int] | None
    rewards: list[float] | None


def _train_episode(
    env: gym.Env,
    agent: DQNAgent,
    reset_seed: int,
    number: int,
    clock: _Clock,
    record_steps: bool,
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None,
) -> _Episode:
    """Run training episode ``number`` (1-based): ε-greedy actions, every transition learnt from."""
    t_ep = time.perf_counter()
    epsilon = agent.epsilon
    t0 = time.perf_counter()
    obs, info = env.reset(seed=reset_seed)
    clock.env += time.perf_counter() - t0
    ret, steps, losses = 0.0, 0, []
    counts = np.zeros(agent.n_actions, dtype=np.int64)
    actions: list[int] = []
    rewards: list[float] = []
    while True:
        a = agent.act(obs)
        t0 = time.perf_counter()
        next_obs, r, term, trunc, info = env.step(a)
        t1 = time.perf_counter()
        # terminated, not truncated: a time-limit cut still bootstraps from next_obs.
        loss = agent.observe(obs, a, float(r), next_obs, bool(term))
        t2 = time.perf_counter()
        clock.env += t1 - t0
        clock.learn += t2 - t1
        if loss is not None:
            losses.append(loss)
        counts[a] += 1
        ret += float(r)
        steps += 1
        if record_steps:
            actions.append(a)
            rewards.append(float(r))
        obs = next_obs
        if term or trunc:
            break
    agent.end_episode()
    success, t_exec, extra = _outcome(info, episode_info)
    row = {
        "episode": number,
        "return": ret,
        "success": success,
        "steps": steps,
        "execution_time_s": t_exec,
        "epsilon": epsilon,
        "mean_loss": float(np.mean(losses)) if losses else math.nan,
        "action_counts": counts.tolist(),
        "wall_s": time.perf_counter() - t_ep,
        "env_steps": agent.env_steps,
    }
    return _Episode(row, extra, actions if record_steps else None, rewards if record_steps else None)


def _round_size(run: _Run, start: int) -> int:
    """Episodes in the round from episode ``start`` (0-based): ``actors``, cut at the next
    evaluation and at the run's end."""
    k = start + 1
    while k < run.episodes and not run.due(k) and k - start < run.cfg.actors:
        k += 1
    return k - start


def _round_jobs(
    agent: DQNAgent, run: _Run, seed: int, start: int, weights: bytes, learnt: int | None = None
) -> list[ActorJob]:
    """The jobs of the round from episode ``start``, acting with ``weights``. ε continues the
    per-episode schedule from the agent's, which has learnt ``learnt`` (default ``run.done``) ≤
    ``start`` episodes."""
    cfg = run.cfg
    n, ahead = _round_size(run, start), start - (run.done if learnt is None else learnt)
    eps = epsilons(agent.epsilon, cfg.epsilon_decay, cfg.epsilon_min, ahead + n)[ahead:]
    errors = _focus_errors(run, seed, start, n)
    repeat = _repeat(cfg)
    return [
        ActorJob(
            seed,
            start + j,
            train_episode_seed(seed, start + j),
            eps[j],
            weights,
            cfg.is_demo(start + j),
            errors[j],
            None if cfg.bootstrap is None else bootstrap_head(seed, start + j, cfg.bootstrap.heads),
            repeat,
        )
        for j in range(n)
    ]


def _repeat(cfg: DQNConfig) -> tuple[float, int] | None:
    """``dqn.temporal_exploration`` as an actor job's ``repeat``."""
    t = cfg.temporal_exploration
    return None if t is None else (float(t.mu), int(t.max_steps))


def _focus_errors(run: _Run, seed: int, start: int, n: int) -> list[tuple[float, float] | None]:
    """``dqn.focus``: the hole errors of the round's episodes (None: drawn by the task).

    The failure rates count the training episodes up to episode ``start − actors``: those the log
    holds whenever the round is made (after the learnt rounds, or one round stale with the
    pipeline) and after a resume alike, so the draws never depend on when the round was made.
    """
    focus = run.cfg.focus
    if focus is None or run.focus_distribution is None:
        return [None] * n
    eps = run.log.episodes()
    cols = [eps.get(c) for c in ERROR_COLUMNS]
    if cols[0] is None or cols[1] is None:
        ex = ey = ok = np.empty(0)
    else:
        seen = eps["episode"] <= start - run.cfg.actors
        ex, ey, ok = cols[0][seen], cols[1][seen], eps["success"][seen]
    rates = failure_rates(focus, run.focus_distribution, ex, ey, ok)
    return [draw_focus(focus, run.focus_distribution, seed, start + j, rates) for j in range(n)]


def _train_round(
    agent: DQNAgent,
    collect: Collector,
    run: _Run,
    seed: int,
    record_steps: bool,
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None,
) -> list[_Episode]:
    """One round of ``cfg.actors`` episodes: collect them with this round's weights, then learn from
    their transitions in episode order (:mod:`stiffrl.experiments.actors`)."""
    jobs = _round_jobs(agent, run, seed, run.done, policy_bytes(agent, online=True))
    out = []
    for job, ep in zip(jobs, collect(jobs), strict=True):
        out.append(_learn_episode(agent, ep, job, run.clock, record_steps, episode_info))
    return out


@dataclass
class _Pipeline:
    """``dqn.pipeline``'s state between rounds: the round collected but not learnt yet (its jobs and
    episodes) and the round after it, submitted to the actors but not gathered (its jobs and
    ticket); None before the first round of a session (or past the run's end). ``run.actor_policy``
    holds the weights the round in hand acted with, so that a checkpoint can collect it again."""

    in_hand: tuple[list[ActorJob], list[ActorEpisode]] | None = None
    ahead: tuple[list[ActorJob], Any] | None = None


def _pipelined_round(
    agent: DQNAgent,
    rounds: RoundStream,
    run: _Run,
    seed: int,
    record_steps: bool,
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None,
    pipe: _Pipeline,
) -> tuple[list[_Episode], bytes]:
    """Learn the round in hand while the actors collect the next one with the weights from before
    that learning (one round stale); add the learnt episodes to the log; return them and the next
    round's weights.

    The round after the next is submitted as soon as this learning is done (its jobs need only
    these weights and the log up to this round), so that the actors go on with it while the next
    round's last episodes finish — no barrier between rounds. The first round of a session is
    collected first (with ``run.actor_policy``) and nothing is learnt meanwhile. Every round's
    episodes depend only on its jobs, so the run is the same for any collector; what it overlaps
    with what depends on the collector alone.
    """
    if run.actor_policy is None:
        raise TrainError("dqn.pipeline: no actor weights for the next round (a checkpoint without them?)")
    # the next round acts with the (online) weights from before this learning
    weights = policy_bytes(agent, online=True)
    if pipe.in_hand is None:
        jobs = _round_jobs(agent, run, seed, run.done, run.actor_policy)
        ticket = rounds.submit(jobs)
        pipe.ahead = _submit_round(agent, run, seed, run.done + len(jobs), weights, rounds, run.done)
        pipe.in_hand = (jobs, rounds.gather(ticket))
    jobs, episodes = pipe.in_hand
    following, after = pipe.ahead, None
    out: list[_Episode] = []

    def learn() -> Iterator[None]:
        nonlocal after
        for job, ep in zip(jobs, episodes, strict=True):
            yield from _learn_episode_steps(agent, ep, job, run.clock, record_steps, episode_info, out)
            yield
        for learnt in out:  # before the round after next reads the log (dqn.focus)
            run.log.add_episode(learnt.row, learnt.extra, learnt.actions, learnt.rewards)
        if following is not None:  # the round after next, with the weights after this learning
            done = run.done + len(jobs)
            start = done + len(following[0])
            after = _submit_round(agent, run, seed, start, policy_bytes(agent, online=True), rounds, done)

    steps = learn()
    if following is not None:
        pipe.in_hand = (following[0], rounds.gather(following[1], steps))
        drain(steps)  # a collector that left some of it
        pipe.ahead = after
    else:
        drain(steps)
        pipe.in_hand = pipe.ahead = None
    return out, weights


def _submit_round(
    agent: DQNAgent, run: _Run, seed: int, start: int, weights: bytes, rounds: RoundStream, learnt: int
) -> tuple[list[ActorJob], Any] | None:
    """Submit the round from episode ``start`` (None past the run's end): its jobs and ticket."""
    if start >= run.episodes:
        return None
    jobs = _round_jobs(agent, run, seed, start, weights, learnt)
    return jobs, rounds.submit(jobs)


LEARN_STEP = 32
"""Transitions the learner takes between two looks at the workers (``dqn.pipeline``)."""


def _learn_episode(
    agent: DQNAgent,
    ep: ActorEpisode,
    job: ActorJob,
    clock: _Clock,
    record_steps: bool,
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None,
) -> _Episode:
    """The learner's side of one actor episode: every transition observed, then the episode ended."""
    out: list[_Episode] = []
    drain(_learn_episode_steps(agent, ep, job, clock, record_steps, episode_info, out))
    return out[0]


def _learn_episode_steps(
    agent: DQNAgent,
    ep: ActorEpisode,
    job: ActorJob,
    clock: _Clock,
    record_steps: bool,
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None,
    out: list[_Episode],
) -> Iterator[None]:
    """:func:`_learn_episode` in steps of :data:`LEARN_STEP` transitions; appends the row to ``out``."""
    epsilon = job.epsilon
    assert agent.epsilon == epsilon, "the actors' ε schedule and the agent's diverged"
    t0 = time.perf_counter()
    losses = []
    for t, a in enumerate(ep.actions.tolist()):
        loss = agent.observe(ep.obs[t], a, float(ep.rewards[t]), ep.obs[t + 1], bool(ep.terminated[t]))
        if loss is not None:
            losses.append(loss)
        if (t + 1) % LEARN_STEP == 0:
            clock.learn += time.perf_counter() - t0
            yield
            t0 = time.perf_counter()
    agent.end_episode()
    clock.learn += time.perf_counter() - t0
    clock.env += ep.env_s
    success, t_exec, extra = _outcome(ep.info, episode_info)
    if agent.cfg.demo_every:  # which episodes the oracle acted (dqn.demo_every)
        extra = {**extra, "demo": float(job.demo)}
    if agent.cfg.focus is not None:  # which episodes drew a focused hole error (dqn.focus)
        extra = {**extra, "focus": float(job.hole_error_mm is not None)}
    if job.head is not None:  # which head acted the episode (dqn.bootstrap)
        extra = {**extra, "head": float(job.head)}
    row = {
        "episode": ep.index + 1,
        "return": float(np.sum(ep.rewards)),
        "success": success,
        "steps": len(ep.actions),
        "execution_time_s": t_exec,
        "epsilon": epsilon,
        "mean_loss": float(np.mean(losses)) if losses else math.nan,
        "action_counts": np.bincount(ep.actions, minlength=agent.n_actions).tolist(),
        "wall_s": ep.wall_s,
        "env_steps": agent.env_steps,
    }
    keep = record_steps
    out.append(
        _Episode(
            row,
            extra,
            ep.actions.tolist() if keep else None,
            [float(r) for r in ep.rewards] if keep else None,
        )
    )


@dataclass
class _Run:
    """A run's state between episodes, and how it is saved, evaluated and resumed.

    ``meta`` is the run's plain metadata; ``best`` the best greedy evaluation so far; ``done`` the
    training episodes completed (over all sessions); ``actor_policy`` (``dqn.pipeline``) the weights,
    as a policy file's bytes, that the round from episode ``done`` acts with.
    """

    run_dir: Path
    task_name: str
    seed: int
    cfg: DQNConfig
    episodes: int
    eval_seeds: list[int]
    meta: dict[str, Any]
    agent: DQNAgent
    log: TrainLog
    best: EvalResult | None = None
    clock: _Clock = field(default_factory=lambda: _Clock())
    done: int = 0
    actor_policy: bytes | None = None
    focus_distribution: HoleErrorDistribution | None = None

    def resume(self) -> None:
        """Load ``latest.pt``; refuse it if the task, seed, configuration or seeds differ."""
        ckpt_path = self.run_dir / LATEST
        ck = load_checkpoint(ckpt_path)
        problems = []
        if ck["task_name"] != self.task_name:
            problems.append(f"task {ck['task_name']!r} → {self.task_name!r}")
        if int(ck["seed"]) != self.seed:
            problems.append(f"seed {ck['seed']} → {self.seed}")
        diff = config_diff(ck["config"], self.cfg.model_dump(mode="json"))
        if diff:
            problems.append(f"dqn config {diff}")
        if list(ck["eval_seeds"]) != self.eval_seeds:
            problems.append("evaluation seeds differ")
        if problems:
            raise TrainError(f"{self.run_dir}: cannot resume with other settings: {'; '.join(problems)}")
        try:
            self.agent.load_state_dict(ck["agent"])
        except ValueError as exc:
            raise TrainError(f"{ckpt_path}: {exc}") from None
        self.log = TrainLog.from_state_dict(ck["log"])
        self.best = EvalResult(**ck["best"]) if ck["best"] is not None else None
        self.done = int(ck["episodes_done"])
        self.clock = _Clock(**ck["timing"])
        if self.cfg.pipeline:
            if "actor_policy" not in ck:
                raise TrainError(f"{ckpt_path}: dqn.pipeline: the checkpoint has no actor weights")
            self.actor_policy = ck["actor_policy"].numpy().tobytes()
        self.meta = {**ck["meta"], **self.meta}

    def due(self, k: int) -> bool:
        """Is there a greedy evaluation after episode ``k``?"""
        return k % self.cfg.eval_every_episodes == 0 or k == self.episodes

    def save(self, k: int) -> None:
        """Write ``latest.pt`` (the state after ``k`` episodes) and ``train.h5``, atomically."""
        cfg = self.cfg.model_dump(mode="json")
        best = asdict(self.best) if self.best is not None else None
        checkpoint = {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "stiffrl_version": __version__,
            "task_name": self.task_name,
            "seed": self.seed,
            "config": cfg,
            "episodes_done": k,
            "episodes_target": self.episodes,
            "eval_seeds": self.eval_seeds,
            "meta": self.meta,
            "agent": self.agent.state_dict(),
            "log": self.log.state_dict(),
            "best": best,
            "timing": asdict(self.clock),
        }
        if self.actor_policy is not None:
            checkpoint["actor_policy"] = torch.frombuffer(bytearray(self.actor_policy), dtype=torch.uint8)
        atomic_torch_save(checkpoint, self.run_dir / LATEST)
        attrs = {
            "task_name": self.task_name,
            "seed": self.seed,
            "config": cfg,
            "eval_seeds": self.eval_seeds,
            **{k: v for k, v in self.meta.items() if k not in ("task_name", "seed", "config")},
        }
        self.log.write(
            self.run_dir / LOG,
            {
                **attrs,
                "episodes_target": self.episodes,
                "best": best if best is not None else "",
                "wall_s": self.clock.wall,
                "time_in_env_s": self.clock.env,
                "time_in_learning_s": self.clock.learn,
                "cpu_kernels": kernel_report(),
            },
        )

    def evaluate(
        self, k: int, greedy: Callable[[DQNAgent, Sequence[int], _Clock], tuple[float, float, float]]
    ) -> EvalResult:
        """Evaluate the greedy policy after episode ``k``; a new best goes to ``best.pt``; then save."""
        t0 = time.perf_counter()
        rate, mean_ret, mean_t = greedy(self.agent, self.eval_seeds, self.clock)
        self.clock.wall += time.perf_counter() - t0  # the run's clock at its end, saved below too
        ev = EvalResult(k, rate, mean_ret, mean_t, len(self.eval_seeds))
        best = self.best
        policy_meta = {**self.meta, "task_name": self.task_name, "seed": self.seed, "eval": asdict(ev)}
        if best is None or (ev.success_rate, ev.mean_return) > (best.success_rate, best.mean_return):
            # best.pt first: if interrupted here, the resumed run re-runs this (identical) evaluation.
            save_policy(self.run_dir / BEST, self.agent, policy_meta)
            self.best = ev
        if self.cfg.keep_snapshots:
            save_policy(snapshot_path(self.run_dir, k), self.agent, policy_meta)
        self.log.add_eval(k, rate, mean_ret, mean_t, len(self.eval_seeds), self.clock.wall)
        self.save(k)
        return ev


def _greedy_evaluator(
    evaluator: Callable[[DQNAgent, Sequence[int]], tuple[float, float, float]] | None,
    eval_env: gym.Env,
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None,
) -> Callable[[DQNAgent, Sequence[int], _Clock], tuple[float, float, float]]:
    """``(agent, seeds, clock) → (success rate, mean return, mean time s)``: the given evaluator
    (its wall time counted as env time), or :func:`evaluate_greedy` on ``eval_env``."""

    def greedy(agent: DQNAgent, seeds: Sequence[int], clock: _Clock) -> tuple[float, float, float]:
        if evaluator is not None:
            t0 = time.perf_counter()
            figures = evaluator(agent, seeds)
            clock.env += time.perf_counter() - t0
            return figures
        return evaluate_greedy(lambda o: agent.act(o, greedy=True), eval_env, seeds, episode_info, clock)

    return greedy


def _progress_row(
    run: _Run, row: dict[str, Any], recent: tuple[list[bool], list[float]], ev: EvalResult | None
) -> dict[str, Any]:
    """What ``progress`` gets after an episode (see :func:`train`)."""
    recent_success, recent_return = recent
    return {
        **{k: v for k, v in row.items() if k != "action_counts"},
        "episodes": run.episodes,
        "rolling_success": float(np.mean(recent_success)),
        "rolling_return": float(np.mean(recent_return)),
        "eval": asdict(ev) if ev is not None else None,
        "best": asdict(run.best) if run.best is not None else None,
    }


# --------------------------------------------------------------------------------------------------
# the loop
# --------------------------------------------------------------------------------------------------
def train(
    env_factory: Callable[[], gym.Env],
    task_name: str,
    cfg: DQNConfig,
    episodes: int,
    seed: int,
    run_dir: str | Path,
    eval_env_factory: Callable[[], gym.Env] | None = None,
    eval_seeds: Sequence[int] | None = None,
    evaluator: Callable[[DQNAgent, Sequence[int]], tuple[float, float, float]] | None = None,
    resume: bool = False,
    progress: Callable[[dict[str, Any]], None] | None = None,
    record_steps: bool = False,
    episode_info: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
    meta: Mapping[str, Any] | None = None,
    device: str = "cpu",
    collector: Collector | None = None,
    focus_distribution: HoleErrorDistribution | None = None,
) -> TrainResult:
    """Train a DQN for ``episodes`` episodes (in total, counting earlier sessions when resuming).

    Args:
        env_factory: makes the training env (called once; closed at the end).
        task_name: stored in the log, checkpoints and policy files; checked on resume.
        cfg: DQN hyperparameters (DESIGN §5); must equal the checkpoint's on resume.
        episodes: total training episodes of the run.
        seed: run seed (≥ 0): the agent's generators and every training episode's reset seed.
        run_dir: the run folder (created); a fresh run refuses a folder that holds ``latest.pt``.
        eval_env_factory: makes the evaluation env; None evaluates on the training env (every reset
            is seeded, so that is deterministic too).
        eval_seeds: held-out reset seeds; None: ``cfg.eval_episodes`` seeds from
            :func:`eval_episode_seed`. Must not include a training seed.
        evaluator: runs the greedy evaluation instead of the evaluation env: ``(agent, seeds) →
            (success rate, mean return, mean time s)``, e.g. :func:`parallel_evaluator` (the same
            numbers, episodes spread over processes). None: :func:`evaluate_greedy` on the env.
        resume: continue the run in ``run_dir`` from ``latest.pt``.
        progress: called after every training episode with a dict: episode, episodes, return,
            success, steps, epsilon, mean_loss, env_steps, rolling_success, rolling_return (last
            :data:`ROLLING_WINDOW` episodes), eval (this episode's evaluation as a dict, or None),
            best (the best evaluation so far, or None).
        record_steps: also keep every step's action and reward in the log.
        episode_info: maps an episode's final ``info`` to a dict: its ``success`` and
            ``execution_time_s`` override the ones read from ``info``; other keys become extra float
            log columns. Default: ``info["success"]`` and ``info["execution_time_s"]`` (or
            ``t_insert_end − t_contact``).
        meta: plain metadata (str/int/float/bool/list/dict) for the log attrs and policy files, e.g.
            ``task_yaml`` and ``normalisation``.
        device: torch device ("cpu" is bit-reproducible).
        collector: with ``cfg.actors`` > 1, collects each round's episodes (``jobs → episodes``, see
            :mod:`stiffrl.experiments.actors`), e.g. :func:`~stiffrl.experiments.actors.parallel_collector`
            (the same episodes on several processes); None: one after another on the training env.
            With ``cfg.pipeline`` it also gets the learner's steps on the round before, to run
            while the episodes run.
        focus_distribution: the task's hole-error distribution, which ``cfg.focus`` cuts into
            cells (its envs must take the ``hole_error_mm`` reset option and report
            ``info["hole_error_m"]``); needed with ``cfg.focus``.

    Returns:
        The run's :class:`TrainResult`.

    Raises:
        TrainError: bad arguments, spaces DQN cannot handle, a folder that already holds a run (or
            has none to resume), or a resume with another task, seed, configuration or seeds.
        KeyboardInterrupt: after saving ``latest.pt`` (state at the last complete episode) and the log.
    """
    # ---------------------------------------------------------------- arguments
    session_start = time.perf_counter()  # wall time counts env creation and checkpoint loading too
    run_dir = Path(run_dir)
    seeds = _check_arguments(run_dir, episodes, seed, resume, eval_seeds, cfg)
    run_meta = _plain(dict(meta or {}))

    # ---------------------------------------------------------------- env
    env = env_factory()
    eval_env = env
    try:
        if eval_env_factory is not None:
            eval_env = eval_env_factory()
        obs_dim, n_actions = _spaces(env, "training")
        if _spaces(eval_env, "evaluation") != (obs_dim, n_actions):
            raise TrainError("the evaluation env's observation/action sizes differ from the training env's")

        # ------------------------------------------------------------ seeding, agent, resume
        agent = DQNAgent(obs_dim, n_actions, cfg, seed, device=device)
        run = _Run(run_dir, task_name, seed, cfg, episodes, seeds, run_meta, agent, TrainLog(n_actions))
        if cfg.focus is not None and focus_distribution is None:
            raise TrainError("dqn.focus needs the task's hole-error distribution (focus_distribution)")
        run.focus_distribution = focus_distribution
        if resume:
            run.resume()
        greedy = _greedy_evaluator(evaluator, eval_env, episode_info)

        # ------------------------------------------------------------ loop
        wall_before = run.clock.wall
        agent.snapshot()
        snap_done = run.done
        try:
            evals = run.log.evals()["episode"]
            if 0 < run.done <= episodes and run.due(run.done) and (len(evals) == 0 or evals[-1] != run.done):
                run.evaluate(run.done, greedy)  # the previous session was interrupted in this evaluation
            ep_cols = run.log.episodes()
            recent_success = ep_cols["success"][-ROLLING_WINDOW:].tolist()
            recent_return = ep_cols["return"][-ROLLING_WINDOW:].tolist()
            collect = collector or local_collector(env)
            rounds = round_stream(collect)
            pipe = _Pipeline()
            if cfg.pipeline and run.actor_policy is None:
                # a fresh run: round 0 acts with the initial weights
                run.actor_policy = policy_bytes(agent, online=True)
            while run.done < episodes:
                if cfg.actors == 1:  # the classic loop: act with the latest weights at every step
                    batch = [
                        _train_episode(
                            env, agent, train_episode_seed(seed, run.done), run.done + 1, run.clock,
                            record_steps, episode_info,
                        )
                    ]  # fmt: skip
                    next_policy = None
                elif cfg.pipeline:  # learn one round while the actors collect the next
                    batch, next_policy = _pipelined_round(
                        agent, rounds, run, seed, record_steps, episode_info, pipe
                    )
                else:  # a round of actors with this round's weights, then the learner
                    batch = _train_round(agent, collect, run, seed, record_steps, episode_info)
                    next_policy = None
                if not (cfg.pipeline and cfg.actors > 1):  # the pipeline logged its round itself
                    for ep in batch:
                        run.log.add_episode(ep.row, ep.extra, ep.actions, ep.rewards)
                run.done += len(batch)
                if next_policy is not None:
                    run.actor_policy = next_policy
                agent.snapshot()
                snap_done = run.done
                run.clock.wall = wall_before + time.perf_counter() - session_start

                ev = run.evaluate(run.done, greedy) if run.due(run.done) else None
                for i, ep in enumerate(batch):
                    recent_success = [*recent_success, ep.row["success"]][-ROLLING_WINDOW:]
                    recent_return = [*recent_return, ep.row["return"]][-ROLLING_WINDOW:]
                    last = i == len(batch) - 1
                    if progress is not None:
                        progress(
                            _progress_row(run, ep.row, (recent_success, recent_return), ev if last else None)
                        )
        except KeyboardInterrupt:
            # Save the state at the end of the last complete episode: the partial one is replayed
            # identically on resume (its reset seed and the agent's RNG state are both restored).
            agent.restore_snapshot()
            run.log.truncate(snap_done)
            run.clock.wall = wall_before + time.perf_counter() - session_start
            run.save(snap_done)
            raise
        run.clock.wall = wall_before + time.perf_counter() - session_start
    finally:
        env.close()
        if eval_env is not env:
            eval_env.close()
    return TrainResult(run_dir, run.best, run.done, run.clock.wall, run.clock.env, run.clock.learn)


# --------------------------------------------------------------------------------------------------
# the insertion task's run, one seed or several
# --------------------------------------------------------------------------------------------------
NORMALISATION = (
    "task.state: p_x, p_y / xy_scale_m; (p_z - p_z^i)/(p_z^i - p_z^g); "
    "f / force_scale_N; tau / torque_scale_Nm"
)
"""How the observation is scaled (the ``normalisation`` of the log and policy files)."""


def _episode_columns(info: dict[str, Any]) -> dict[str, Any]:
    """The log's extra columns: the peaks, and where the episode ended (what a failing run does).

    ``reached``: 0 no contact, 1 contact, 2 search done, 3 inserted (gear: on the tooth face), 4
    success. ``final_depth_mm``: the part's tip below the true hole's (shaft's) top at the end;
    ``final_lateral_mm``: its distance from the true axis; ``hole_error_x_mm``, ``hole_error_y_mm``:
    the episode's hole error (true − believed hole; what ``dqn.focus`` counts failures by);
    ``tilt_deg``: the part's initial tilt (since session 20; NaN where the env does not report it);
    ``mesh_error_deg`` (gear tasks): the yaw left to the nearest meshing yaw.
    """
    nan = float("nan")
    marks = (
        bool(info.get("contact")),
        info.get("t_search_end") is not None,
        info.get("t_insert_end") is not None,
        bool(info.get("success")),
    )
    reached = max((i + 1 for i, hit in enumerate(marks) if hit), default=0)
    rel = info.get("part_tip_rel_hole_m")
    cols = {
        "peak_force_N": float(info.get("peak_force_N", nan)),
        "peak_torque_Nm": float(info.get("peak_torque_Nm", nan)),
        "reached": float(reached),
        "final_depth_mm": nan if rel is None else -1e3 * float(rel[2]),
        "final_lateral_mm": nan if rel is None else 1e3 * math.hypot(float(rel[0]), float(rel[1])),
    }
    err = info.get("hole_error_m")
    cols[ERROR_COLUMNS[0]] = nan if err is None else 1e3 * float(err[0])
    cols[ERROR_COLUMNS[1]] = nan if err is None else 1e3 * float(err[1])
    cols["tilt_deg"] = float(info.get("tilt_deg", nan))
    if "mesh_error_deg" in info:
        m = info["mesh_error_deg"]
        cols["mesh_error_deg"] = nan if m is None else float(m)
    return cols


def train_task(
    task: Task,
    seed: int,
    run_dir: str | Path,
    episodes: int,
    resume: bool = False,
    progress: Callable[[dict[str, Any]], None] | None = None,
    record_steps: bool = False,
    device: str = "cpu",
    evaluator: Callable[[DQNAgent, Sequence[int]], tuple[float, float, float]] | None = None,
    collector: Collector | None = None,
) -> TrainResult:
    """:func:`train` on an insertion task: what ``stiffrl train`` runs, for one seed.

    The log carries the peak force and torque of every episode; the log and policy files carry
    the task's YAML, the observation normalisation and the action names.
    """
    from stiffrl.envs.insertion import InsertionEnv

    meta = {
        "task_yaml": task.to_yaml(),
        "normalisation": NORMALISATION,
        "actions": task.action_names,
    }
    return train(
        lambda: InsertionEnv(task, diagnostics=False),
        task.name,
        task.dqn,
        episodes,
        seed,
        run_dir,
        resume=resume,
        progress=progress,
        record_steps=record_steps,
        episode_info=_episode_columns,
        meta=meta,
        device=device,
        evaluator=evaluator,
        collector=collector,
        focus_distribution=task.initial.hole_error if task.dqn.focus is not None else None,
    )


def new_run_dir(task: Task, seed: int, out: str | Path) -> Path:
    """Create the run folder ``out/{task}__{seed}__{time}`` with the task's ``task.yaml``.

    Raises:
        FileExistsError: the folder exists already.
    """
    run_dir = Path(out) / run_name(task.name, seed)
    run_dir.mkdir(parents=True, exist_ok=False)
    atomic_write_text(run_dir / "task.yaml", task.to_yaml())
    return run_dir


@dataclass(frozen=True)
class SeedJob:
    """One seed of a multi-seed run: its position, seed, and run folder name."""

    index: int
    seed: int
    run_name: str


@dataclass(frozen=True)
class SeedRun:
    """A finished training run of one seed as its worker sends it back: the run folder's files.

    Attributes:
        seed: the run seed.
        run_name: the run folder's name.
        files: path in the run folder → bytes (``latest.pt``, ``best.pt``, ``train.h5``,
            ``snapshots/…``).
        result: the run's :class:`TrainResult` (``run_dir`` as it was on the worker).
    """

    seed: int
    run_name: str
    files: dict[str, bytes]
    result: TrainResult


class _SeedTrainer:
    """A worker's side of a multi-seed run: the task, rebuilt from its YAML, and the settings."""

    def __init__(self, task_yaml: str, episodes: int, record_steps: bool, device: str) -> None:
        self.task = task_from_yaml_text(task_yaml, "<task>")
        self.episodes = episodes
        self.record_steps = record_steps
        self.device = device


def _train_seed(trainer: _SeedTrainer, job: SeedJob) -> SeedRun:
    """Train one seed in a scratch folder of the worker; send back the folder's files."""
    with tempfile.TemporaryDirectory(prefix="stiffrl-train-") as scratch:
        run_dir = Path(scratch) / job.run_name
        run_dir.mkdir()
        result = train_task(
            trainer.task, job.seed, run_dir, trainer.episodes, record_steps=trainer.record_steps,
            device=trainer.device,
        )  # fmt: skip
        files = {
            p.relative_to(run_dir).as_posix(): p.read_bytes()
            for p in sorted(run_dir.rglob("*"))
            if p.is_file()
        }
    return SeedRun(job.seed, job.run_name, files, result)


def train_seeds(
    task: Task,
    seeds: Sequence[int],
    out: str | Path,
    episodes: int,
    backend: int | Backend = 1,
    record_steps: bool = False,
    device: str = "cpu",
    on_run: Callable[[SeedRun, Path], None] | None = None,
) -> list[tuple[SeedRun, Path]]:
    """Train one run per seed, each a job on ``backend``; each lands in its own run folder.

    Every seed's folder (``task.yaml``, ``latest.pt``, ``best.pt``, ``train.h5``) is what
    ``train_task`` alone makes for that seed, greedy evaluations included (in the seed's own
    process): the same files as training the seeds one by one. The workers send the files back, so
    no shared filesystem is needed; each file is written atomically as its run finishes.

    Args:
        task: the validated task.
        seeds: run seeds (distinct, ≥ 0).
        out: the folder that receives the run folders.
        episodes: training episodes per run.
        backend: a worker count (local processes) or a backend.
        record_steps: log every step's action and reward too.
        device: torch device of every run.
        on_run: called with each finished run and its folder (any order), e.g. for a progress bar.

    Returns:
        (run, folder) per seed, in the order of ``seeds``.

    Raises:
        TrainError: repeated or negative seeds.
        KeyboardInterrupt: with ``partial``, the finished (run, folder) pairs; the folders of the
            unfinished seeds are removed.
    """
    from stiffrl.experiments.backends import as_backend

    if len(set(seeds)) != len(seeds):
        raise TrainError(f"seeds {list(seeds)}: each seed once")
    if any(s < 0 for s in seeds):
        raise TrainError(f"seeds {list(seeds)}: must be ≥ 0")
    dirs = {s: new_run_dir(task, s, out) for s in seeds}
    jobs = [SeedJob(i, s, dirs[s].name) for i, s in enumerate(seeds)]
    landed: set[int] = set()

    def land(run: SeedRun) -> None:
        for name, content in run.files.items():
            with atomic_target(dirs[run.seed] / name) as tmp:
                tmp.write_bytes(content)
        landed.add(run.seed)
        if on_run is not None:
            on_run(run, dirs[run.seed])

    work = Work(_SeedTrainer, _train_seed, (task.to_yaml(), episodes, record_steps, device), "training run")
    try:
        runs = as_backend(backend).map(work, jobs, land)
    except BaseException as exc:
        for s, d in dirs.items():
            if s not in landed:
                (d / "task.yaml").unlink(missing_ok=True)
                with contextlib.suppress(OSError):
                    d.rmdir()
        if isinstance(exc, KeyboardInterrupt):
            exc.partial = [(r, dirs[r.seed]) for r in getattr(exc, "partial", [])]  # type: ignore[attr-defined]
        raise
    return [(r, dirs[r.seed]) for r in runs]
