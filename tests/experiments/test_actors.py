"""Parallel actors (``dqn.actors`` > 1): rounds of episodes with one round's weights, then the learner.

The run depends on ``actors`` and the seed only: who collects the episodes (this process, fresh envs,
worker processes), and in what order they finish, never changes it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from test_train import TINY, TOY, Corridor, _assert_same_run, _same
from typer.testing import CliRunner

from stiffrl.agents.dqn import load_policy
from stiffrl.cli import app
from stiffrl.config import BootstrapConfig
from stiffrl.experiments.actors import (
    ActorEpisode,
    ActorJob,
    _Greedy,
    drain,
    epsilons,
    local_collector,
    run_actor_episode,
)
from stiffrl.experiments.train import collector_evaluator, evaluate_greedy, load_checkpoint, train
from stiffrl.io.trainlog import differing_columns, read_trainlog

ROOT = Path(__file__).resolve().parents[2]
ACTORS3 = TINY.model_copy(update={"actors": 3, "eval_every_episodes": 4})
PIPE3 = ACTORS3.model_copy(update={"pipeline": True})
BOOT3 = PIPE3.model_copy(update={"bootstrap": BootstrapConfig(heads=3, mask_probability=0.5)})


def reversed_collector(make_env: Callable[[], Any]) -> Callable[..., list[ActorEpisode]]:
    """A collector as unlike the default as possible: a new env (``make_env()``) and network cache
    per episode, the episodes run last to first (as workers finishing out of order would), the
    learner's steps (``dqn.pipeline``) interleaved with them, one after each episode."""

    def collect(jobs: Sequence[ActorJob], meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]:
        done = {}
        for job in reversed(jobs):
            done[job.index] = run_actor_episode(make_env(), _Greedy(), job)
            next(meanwhile, None) if meanwhile is not None else None
        drain(meanwhile)
        return [done[job.index] for job in jobs]

    return collect


_fresh_envs_reversed = reversed_collector(Corridor)


def _sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


def _train_both_ways(cfg: Any, evals: int, tmp_path: Path) -> None:
    """Train the corridor with ``cfg`` (seed 11) into ``tmp_path``/a with the default collector and
    into ``tmp_path``/b with fresh envs run last to first (the learner's steps interleaved): the
    same run, and with ``dqn.pipeline`` the same actor weights in the checkpoints."""
    a, b = tmp_path / "a", tmp_path / "b"
    train(Corridor, "corridor", cfg, 11, evals, a, record_steps=True)
    train(Corridor, "corridor", cfg, 11, evals, b, record_steps=True, collector=_fresh_envs_reversed)
    _assert_same_run(a, b)
    if cfg.pipeline:
        _assert_same_actor_weights(a, b)


def test_a_run_with_actors_is_the_same_whoever_collects(tmp_path: Path) -> None:
    _train_both_ways(ACTORS3, 2, tmp_path)
    # and it is another run than the classic loop's (the actors act with the round's weights)
    train(Corridor, "corridor", TINY.model_copy(update={"eval_every_episodes": 4}), 11, 2, tmp_path / "c")
    ea, ec = (read_trainlog(tmp_path / d / "train.h5").episodes() for d in "ac")
    assert not (np.array_equal(ea["return"], ec["return"]) and np.array_equal(ea["steps"], ec["steps"]))


def test_rounds_stop_at_evaluations_and_the_run_end(tmp_path: Path) -> None:
    """Rounds of 3 with evaluations every 4: rounds 1–3, 4, 5–7, 8, 9–11 — the evaluations run
    after the same episodes as in the classic loop, and ε follows the per-episode schedule."""
    calls: list[list[int]] = []

    def spy(jobs: Sequence[ActorJob]) -> list[ActorEpisode]:
        calls.append([j.index for j in jobs])
        return _fresh_envs_reversed(jobs)

    train(Corridor, "corridor", ACTORS3, 11, 0, tmp_path, collector=spy)
    assert calls == [[0, 1, 2], [3], [4, 5, 6], [7], [8, 9, 10]]
    log = read_trainlog(tmp_path / "train.h5")
    assert log.evals()["episode"].tolist() == [4, 8, 11]
    eps = log.episodes()["epsilon"].tolist()
    assert eps == epsilons(TINY.epsilon_start, TINY.epsilon_decay, TINY.epsilon_min, 11)
    assert log.episodes()["env_steps"][-1] == log.episodes()["steps"].sum()


def test_actors_learn_the_corridor(tmp_path: Path) -> None:
    res = train(Corridor, "corridor", TOY.model_copy(update={"actors": 4}), 150, 3, tmp_path)
    ev = read_trainlog(tmp_path / "train.h5").evals()
    assert ev["success_rate"][0] <= 0.2
    assert ev["success_rate"][-3:].mean() >= 0.9
    assert res.best_eval is not None and res.best_eval.success_rate == 1.0


def test_an_interrupted_round_resumes_exactly(tmp_path: Path) -> None:
    train(Corridor, "corridor", ACTORS3, 11, 5, tmp_path / "straight", record_steps=True)
    n = [0]

    def dies_in_round_3(jobs: Sequence[ActorJob]) -> list[ActorEpisode]:
        n[0] += 1
        if n[0] == 3:
            raise KeyboardInterrupt
        return _fresh_envs_reversed(jobs)

    with pytest.raises(KeyboardInterrupt):
        train(
            Corridor,
            "corridor",
            ACTORS3,
            11,
            5,
            tmp_path / "cut",
            record_steps=True,
            collector=dies_in_round_3,
        )
    assert load_checkpoint(tmp_path / "cut" / "latest.pt")["episodes_done"] == 4  # rounds 1–3 and 4
    train(Corridor, "corridor", ACTORS3, 11, 5, tmp_path / "cut", resume=True, record_steps=True)
    _assert_same_run(tmp_path / "straight", tmp_path / "cut")


def _smoke_task(tmp_path: Path, name: str, dqn: str) -> Path:
    """tasks/peg-smoke.yaml with a ``dqn`` section of its own (YAML lines), written to tmp_path."""
    task = tmp_path / f"{name}.yaml"
    task.write_text(f"extends: {ROOT / 'tasks' / 'peg-smoke.yaml'}\nname: {name}\ndqn:\n{dqn}")
    return task


def _train_on_1_and_2_workers(task: Path, episodes: int, tmp_path: Path) -> list[Path]:
    """`stiffrl train TASK --seed 3` with --workers 1 and with 2; the two run folders."""
    runner = CliRunner()
    runs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        args = ["train", str(task), "--episodes", str(episodes), "--seed", "3", "--out", str(out)]
        res = runner.invoke(app, [*args, "--workers", str(workers)])
        assert res.exit_code == 0, res.output
        (run,) = out.iterdir()
        runs.append(run)
    return runs


@pytest.mark.slow
def test_train_with_actors_gives_the_same_run_folder_on_1_and_2_processes(tmp_path: Path) -> None:
    """`stiffrl train` on the simulator with dqn.actors: 2: the episodes of each round run in two
    worker processes or in this one, and the run folders are identical but for wall-clock fields."""
    task = _smoke_task(tmp_path, "peg-smoke-actors", "  actors: 2\n")
    runs = _train_on_1_and_2_workers(task, 4, tmp_path)
    _assert_same_run(*runs)
    assert len(read_trainlog(runs[0] / "train.h5").episodes()["episode"]) == 4


# ------------------------------------------------------------------------------------ pipeline
def _assert_same_actor_weights(d1: Path, d2: Path) -> None:
    c1, c2 = (load_checkpoint(d / "latest.pt") for d in (d1, d2))
    assert c1["actor_policy"].numpy().tobytes() == c2["actor_policy"].numpy().tobytes()


def test_a_pipelined_run_is_the_same_whoever_collects(tmp_path: Path) -> None:
    """dqn.pipeline: the learner's steps run before, between or after the episodes of the next
    round, depending on the collector; the run does not change."""
    _train_both_ways(PIPE3, 2, tmp_path)
    # and it is another run than the rounds' without the pipeline (the weights are one round staler)
    train(Corridor, "corridor", ACTORS3, 11, 2, tmp_path / "c", record_steps=True)
    sa, sc = (read_trainlog(tmp_path / d / "train.h5").steps() for d in "ac")
    assert sa is not None and sc is not None and not np.array_equal(sa[0], sc[0])  # actions


def test_the_pipeline_acts_one_round_stale_and_learns_while_the_next_round_runs(tmp_path: Path) -> None:
    """Rounds 1–3, 4, 5–7, 8, 9–11 (evaluations every 4): rounds 0 and 1 act with the initial
    weights, round r+1 with the weights from before round r was learnt; every round but the first
    comes with the learner's steps on the round before, which start unlearnt."""
    cfg = PIPE3.model_copy(update={"learning_starts": 0})
    calls: list[tuple[list[int], str, int]] = []
    learnt: list[int] = []

    def spy(jobs: Sequence[ActorJob], meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]:
        steps = 0
        if meanwhile is not None:
            for _ in meanwhile:
                steps += 1
        calls.append(([j.index for j in jobs], _sha(jobs[0].policy), steps))
        assert len({_sha(j.policy) for j in jobs}) == 1
        return _fresh_envs_reversed(jobs)

    def progress(row: dict[str, Any]) -> None:
        learnt.append(row["episode"])

    train(Corridor, "corridor", cfg, 11, 0, tmp_path, collector=spy, progress=progress)
    assert [c[0] for c in calls] == [[0, 1, 2], [3], [4, 5, 6], [7], [8, 9, 10]]
    # the learner's episodes of the round before, one step each (corridor episodes < LEARN_STEP transitions)
    assert [c[2] for c in calls] == [0, 3, 1, 3, 1]
    hashes = [c[1] for c in calls]
    assert hashes[0] == hashes[1]  # round 1 was collected while round 0 was being learnt
    assert len(set(hashes[1:])) == 4  # then new weights every round
    assert learnt == list(range(1, 12))
    log = read_trainlog(tmp_path / "train.h5")
    assert log.evals()["episode"].tolist() == [4, 8, 11]
    eps = log.episodes()["epsilon"].tolist()
    assert eps == epsilons(cfg.epsilon_start, cfg.epsilon_decay, cfg.epsilon_min, 11)
    # the checkpoint holds the weights the next round would act with: from before round 9–11
    assert load_checkpoint(tmp_path / "latest.pt")["actor_policy"].numpy().tobytes() != b""


def test_the_pipeline_learns_the_corridor(tmp_path: Path) -> None:
    cfg = TOY.model_copy(update={"actors": 4, "pipeline": True})
    res = train(Corridor, "corridor", cfg, 150, 3, tmp_path)
    ev = read_trainlog(tmp_path / "train.h5").evals()
    assert ev["success_rate"][0] <= 0.2
    assert ev["success_rate"][-3:].mean() >= 0.9
    assert res.best_eval is not None and res.best_eval.success_rate == 1.0


@pytest.mark.parametrize("cfg", [PIPE3, BOOT3], ids=["one-network", "bootstrap"])
@pytest.mark.parametrize("cut_at", ["collect", "learning"])
def test_an_interrupted_pipelined_run_resumes_exactly(tmp_path: Path, cut_at: str, cfg: Any) -> None:
    """Ctrl-C while the third round is collected — before, or in the middle of, the learner's steps
    on the second — saves the state after the rounds learnt; resuming gives the uninterrupted run
    (with dqn.bootstrap too: the heads, their masks and the masks' stream are in the checkpoint)."""
    train(Corridor, "corridor", cfg, 11, 5, tmp_path / "straight", record_steps=True)
    n = [0]

    def dies_in_round_3(
        jobs: Sequence[ActorJob], meanwhile: Iterator[Any] | None = None
    ) -> list[ActorEpisode]:
        n[0] += 1
        if n[0] == 3:
            if cut_at == "learning":
                assert meanwhile is not None
                next(meanwhile)
            raise KeyboardInterrupt
        return _fresh_envs_reversed(jobs, meanwhile)

    with pytest.raises(KeyboardInterrupt):
        train(
            Corridor, "corridor", cfg, 11, 5, tmp_path / "cut", record_steps=True, collector=dies_in_round_3
        )
    # round 3 (episodes 5–7) was being collected while round 2 (episode 4) was learnt: 3 episodes done
    assert load_checkpoint(tmp_path / "cut" / "latest.pt")["episodes_done"] == 3
    assert len(read_trainlog(tmp_path / "cut" / "train.h5").episodes()["episode"]) == 3
    train(Corridor, "corridor", cfg, 11, 5, tmp_path / "cut", resume=True, record_steps=True)
    _assert_same_run(tmp_path / "straight", tmp_path / "cut")
    _assert_same_actor_weights(tmp_path / "straight", tmp_path / "cut")


def test_a_pipelined_run_continued_from_an_evaluation_equals_one_run(tmp_path: Path) -> None:
    train(Corridor, "corridor", PIPE3, 11, 4, tmp_path / "one", record_steps=True)
    train(Corridor, "corridor", PIPE3, 8, 4, tmp_path / "two", record_steps=True)
    train(Corridor, "corridor", PIPE3, 11, 4, tmp_path / "two", resume=True, record_steps=True)
    _assert_same_run(tmp_path / "one", tmp_path / "two")
    _assert_same_actor_weights(tmp_path / "one", tmp_path / "two")


def test_a_pipelined_checkpoint_without_actor_weights_is_refused(tmp_path: Path) -> None:
    import torch

    from stiffrl.experiments.train import TrainError

    train(Corridor, "corridor", PIPE3, 4, 4, tmp_path)
    ck = torch.load(tmp_path / "latest.pt", weights_only=True)
    del ck["actor_policy"]
    torch.save(ck, tmp_path / "latest.pt")
    with pytest.raises(TrainError, match="no actor weights"):
        train(Corridor, "corridor", PIPE3, 8, 4, tmp_path, resume=True)


def test_the_collector_evaluator_equals_the_greedy_evaluation(tmp_path: Path) -> None:
    """Evaluations on the actors' collector (ε = 0) give evaluate_greedy's numbers, bit for bit."""
    from stiffrl.agents.dqn import DQNAgent

    agent = DQNAgent(6, 3, TINY, 7)
    for _ in range(40):  # some learning, so that the greedy policy is not trivial
        o = np.eye(6, dtype=np.float32)[np.random.default_rng(len(agent.buffer)).integers(6)]
        agent.observe(o, 2, 0.5, o, False)
    seeds = [11, 12, 13, 14, 15]
    want = evaluate_greedy(lambda o: agent.act(o, greedy=True), Corridor(), seeds)
    assert collector_evaluator(local_collector(Corridor()))(agent, seeds) == want
    assert collector_evaluator(_fresh_envs_reversed)(agent, seeds) == want


@pytest.mark.slow
def test_train_with_the_pipeline_gives_the_same_run_folder_on_1_and_2_processes(tmp_path: Path) -> None:
    """`stiffrl train` on the simulator with dqn.actors: 2 and dqn.pipeline: true: the learner
    overlaps the next round on two worker processes, or runs before it in this one; the run
    folders are identical but for wall-clock fields."""
    task = _smoke_task(
        tmp_path, "peg-smoke-pipe", "  actors: 2\n  pipeline: true\n  eval_every_episodes: 3\n"
    )
    runs = _train_on_1_and_2_workers(task, 5, tmp_path)
    _assert_same_run(*runs)
    _assert_same_actor_weights(*runs)
    assert read_trainlog(runs[0] / "train.h5").evals()["episode"].tolist() == [3, 5]


# ------------------------------------------------------------------------------ demonstrations
def test_demo_every_marks_episodes_and_needs_actors() -> None:
    cfg = TINY.model_copy(update={"actors": 2, "demo_every": 3})
    assert [i for i in range(10) if cfg.is_demo(i)] == [2, 5, 8]
    assert not any(TINY.is_demo(i) for i in range(10))  # 0: off
    with pytest.raises(ValueError, match="demo_every needs actors"):
        type(TINY).model_validate({**TINY.model_dump(), "actors": 1, "demo_every": 2})


class _NoNetwork(_Greedy):
    def q_values(self, policy: bytes) -> Any:
        raise AssertionError("a demonstration read the round's network")


@pytest.mark.slow
def test_a_demonstration_is_the_oracles_episode_and_the_run_is_the_same_on_1_and_2_processes(
    tmp_path: Path,
) -> None:
    """dqn.demo_every: a demonstration episode takes exactly the oracle's actions from its reset seed
    (whatever the round's network and ε), and `stiffrl train` with demonstrations gives identical run
    folders on 1 and 2 worker processes, its log marking which episodes the oracle acted."""
    from stiffrl.agents.baselines import make_baseline
    from stiffrl.config import load_task
    from stiffrl.envs.insertion import InsertionEnv
    from stiffrl.experiments.rollout import EpisodeJob, run_episode

    task = load_task(ROOT / "tasks" / "peg-smoke.yaml")
    env = InsertionEnv(task, diagnostics=False)
    random_net = np.random.default_rng(0).bytes(8)  # not a policy file: a demo must not load it
    oracle = run_episode(env, make_baseline(task, "oracle"), EpisodeJob(0, 1234), record=False)
    demo = run_actor_episode(env, _NoNetwork(), ActorJob(3, 5, 1234, 1.0, random_net, demo=True))
    env.close()
    assert demo.actions.tolist() == oracle.actions.tolist()
    assert bool(demo.info["success"]) == bool(oracle.summary["success"])

    yaml = _smoke_task(
        tmp_path,
        "peg-smoke-demos",
        "  actors: 2\n  pipeline: true\n  eval_every_episodes: 3\n  demo_every: 2\n",
    )
    runs = _train_on_1_and_2_workers(yaml, 4, tmp_path)
    _assert_same_run(*runs)
    eps = read_trainlog(runs[0] / "train.h5").episodes()
    assert eps["demo"].tolist() == [0.0, 1.0, 0.0, 1.0]


@pytest.mark.parametrize("cfg", [TINY, PIPE3], ids=["classic", "pipeline"])
def test_an_averaged_greedy_policy_changes_the_evaluations_only(tmp_path: Path, cfg: Any) -> None:
    """dqn.average_tau: the training episodes (actions, returns, ε) are the run without it, step for
    step; the evaluations and best.pt are the averaged network's; the run resumes exactly."""
    avg = cfg.model_copy(update={"average_tau": 0.2, "keep_snapshots": True})
    train(Corridor, "corridor", cfg, 11, 2, tmp_path / "plain", record_steps=True)
    train(Corridor, "corridor", avg, 11, 2, tmp_path / "avg", record_steps=True)
    lp, la = (read_trainlog(tmp_path / d / "train.h5") for d in ("plain", "avg"))
    assert differing_columns(lp.episodes(), la.episodes()) == []
    sp, sa = lp.steps(), la.steps()
    assert sp is not None and sa is not None
    assert all(np.array_equal(x, y) for x, y in zip(sp, sa, strict=True))
    ck = load_checkpoint(tmp_path / "avg" / "latest.pt")["agent"]
    assert _same(ck["q"], load_checkpoint(tmp_path / "plain" / "latest.pt")["agent"]["q"])
    last = torch.load(sorted((tmp_path / "avg" / "snapshots").iterdir())[-1], weights_only=True)
    assert _same(last["weights"], ck["q_avg"]) and not _same(last["weights"], ck["q"])
    # split at an evaluation and resumed: the same run
    train(Corridor, "corridor", avg, cfg.eval_every_episodes, 2, tmp_path / "split", record_steps=True)
    train(Corridor, "corridor", avg, 11, 2, tmp_path / "split", record_steps=True, resume=True)
    _assert_same_run(tmp_path / "avg", tmp_path / "split")


class EagerStream:
    """A collector that runs a round when it is submitted, as a pool of workers starts it — last
    episode first, a fresh env each — and keeps a log of the submits and gathers."""

    def __init__(self) -> None:
        self.events: list[tuple[str, int]] = []
        self._rounds: dict[int, list[ActorEpisode]] = {}

    def __call__(self, jobs: Sequence[ActorJob], meanwhile: Iterator[Any] | None = None) -> Any:
        return self.gather(self.submit(jobs), meanwhile)

    def submit(self, jobs: Sequence[ActorJob]) -> int:
        first = jobs[0].index
        self.events.append(("submit", first))
        done = {job.index: run_actor_episode(Corridor(), _Greedy(), job) for job in reversed(jobs)}
        self._rounds[first] = [done[job.index] for job in jobs]
        return first

    def gather(self, ticket: int, meanwhile: Iterator[Any] | None = None) -> list[ActorEpisode]:
        drain(meanwhile)
        self.events.append(("gather", ticket))
        return self._rounds.pop(ticket)


def test_the_pipeline_submits_the_round_after_next_before_the_next_is_gathered(tmp_path: Path) -> None:
    """With a collector that starts rounds when they are submitted, round r + 2 goes to the actors
    as soon as round r is learnt, before round r + 1 is waited for — and the run is the one
    collected round by round in this process."""
    stream = EagerStream()
    train(Corridor, "corridor", PIPE3, 11, 2, tmp_path / "a", record_steps=True)
    train(Corridor, "corridor", PIPE3, 11, 2, tmp_path / "b", record_steps=True, collector=stream)
    _assert_same_run(tmp_path / "a", tmp_path / "b")
    # rounds of 3 cut at the evaluations after episodes 4, 8 and 11: from episodes 0, 3, 4, 7, 8
    assert [k for e, k in stream.events if e == "submit"] == [0, 3, 4, 7, 8]
    at = {event: i for i, event in enumerate(stream.events)}
    assert at["submit", 0] < at["submit", 3] < at["gather", 0]  # a session's first two rounds at once
    for r, r1, r2 in [(0, 3, 4), (3, 4, 7), (4, 7, 8)]:
        assert at["gather", r] < at["submit", r2] < at["gather", r1]


# ------------------------------------------------------------------------------ bootstrapped heads
def test_a_bootstrapped_run_is_the_same_whoever_collects_and_each_episode_is_one_heads(
    tmp_path: Path,
) -> None:
    """dqn.bootstrap: each actor episode is acted by the head drawn for it; the run does not depend
    on the collector; the greedy evaluations and best.pt are the heads' mean Q."""
    _train_both_ways(BOOT3, 9, tmp_path)
    ep = read_trainlog(tmp_path / "a" / "train.h5").episodes()
    assert len(set(ep["head"].tolist())) > 1 and set(ep["head"].tolist()) <= {0.0, 1.0, 2.0}
    best = load_policy(tmp_path / "a" / "best.pt")
    assert len(best.net.members) == 3
    # an actor job with a head acts as that member alone would (ε = 0: argmax of its Q)
    weights = load_checkpoint(tmp_path / "a" / "latest.pt")["actor_policy"].numpy().tobytes()
    env = Corridor()
    members = load_policy("actor.pt", content=weights).net.members
    for head in range(3):
        got = run_actor_episode(env, _Greedy(), ActorJob(11, 0, 5, 0.0, weights, head=head))
        obs = got.obs[:-1]
        with torch.no_grad():
            want = members[head](torch.from_numpy(obs)).argmax(1).numpy()
        assert np.array_equal(got.actions, want)


def test_a_bootstrapped_pipeline_learns_the_corridor(tmp_path: Path) -> None:
    cfg = TOY.model_copy(update={"actors": 4, "pipeline": True, "bootstrap": BootstrapConfig(heads=4)})
    res = train(Corridor, "corridor", cfg, 150, 3, tmp_path)
    ev = read_trainlog(tmp_path / "train.h5").evals()
    assert ev["success_rate"][0] <= 0.2
    assert ev["success_rate"][-3:].mean() >= 0.9
    assert res.best_eval is not None and res.best_eval.success_rate == 1.0


@pytest.mark.slow
def test_train_with_bootstrap_gives_the_same_run_folder_on_1_and_2_processes(tmp_path: Path) -> None:
    """`stiffrl train` on the simulator with dqn.bootstrap (pipelined actors, three heads): the run
    folders of 1 and 2 worker processes are identical but for wall-clock fields."""
    task = _smoke_task(
        tmp_path,
        "peg-smoke-boot",
        "  actors: 2\n  pipeline: true\n  eval_every_episodes: 3\n  bootstrap: {heads: 3}\n",
    )
    runs = _train_on_1_and_2_workers(task, 5, tmp_path)
    _assert_same_run(*runs)
    _assert_same_actor_weights(*runs)
    assert len(load_policy(runs[0] / "best.pt").net.members) == 3
