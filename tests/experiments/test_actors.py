"""Parallel actors (``dqn.actors`` > 1): rounds of episodes with one round's weights, then the learner.

The run depends on ``actors`` and the seed only: who collects the episodes (this process, fresh envs,
worker processes), and in what order they finish, never changes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from test_train import TINY, TOY, Corridor, _assert_same_run
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.experiments.actors import ActorEpisode, ActorJob, _Greedy, epsilons, run_actor_episode
from stiffrl.experiments.train import load_checkpoint, train
from stiffrl.io.trainlog import read_trainlog

ROOT = Path(__file__).resolve().parents[2]
ACTORS3 = TINY.model_copy(update={"actors": 3, "eval_every_episodes": 4})


def _fresh_envs_reversed(jobs: Sequence[ActorJob]) -> list[ActorEpisode]:
    """A collector as unlike the default as possible: a new env and network cache per episode, the
    episodes run last to first (as workers finishing out of order would)."""
    done = {job.index: run_actor_episode(Corridor(), _Greedy(), job) for job in reversed(jobs)}
    return [done[job.index] for job in jobs]


def test_a_run_with_actors_is_the_same_whoever_collects(tmp_path: Path) -> None:
    train(Corridor, "corridor", ACTORS3, 11, 2, tmp_path / "a", record_steps=True)
    train(
        Corridor,
        "corridor",
        ACTORS3,
        11,
        2,
        tmp_path / "b",
        record_steps=True,
        collector=_fresh_envs_reversed,
    )
    _assert_same_run(tmp_path / "a", tmp_path / "b")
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


@pytest.mark.slow
def test_train_with_actors_gives_the_same_run_folder_on_1_and_2_processes(tmp_path: Path) -> None:
    """`stiffrl train` on the simulator with dqn.actors: 2: the episodes of each round run in two
    worker processes or in this one, and the run folders are identical but for wall-clock fields."""
    task = tmp_path / "peg-smoke-actors.yaml"
    task.write_text(
        f"extends: {ROOT / 'tasks' / 'peg-smoke.yaml'}\nname: peg-smoke-actors\ndqn:\n  actors: 2\n"
    )
    runner = CliRunner()
    runs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        res = runner.invoke(
            app,
            [
                "train",
                str(task),
                "--episodes",
                "4",
                "--seed",
                "3",
                "--out",
                str(out),
                "--workers",
                str(workers),
            ],
        )
        assert res.exit_code == 0, res.output
        (run,) = out.iterdir()
        runs.append(run)
    _assert_same_run(*runs)
    assert len(read_trainlog(runs[0] / "train.h5").episodes()["episode"]) == 4
