"""The Ray backend on a local Ray instance (2 CPUs): the same results as the local backend, policy
files shipped as bytes, a killed Ray worker retried."""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import torch
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import load_task
from stiffrl.experiments import backends as be
from stiffrl.experiments import rollout as ro
from stiffrl.io.results import read_sweep
from stiffrl.io.trainlog import differing_columns, read_trainlog

ray = pytest.importorskip("ray")

TASKS = Path(__file__).resolve().parents[1] / "tasks"
SMOKE = str(TASKS / "peg-smoke.yaml")
runner = CliRunner()


@pytest.fixture(scope="module", autouse=True)
def ray_instance() -> Iterator[None]:
    """One local Ray instance for the module (the backend joins it and leaves it running)."""
    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="warning")
    print(f"ray.init: {time.perf_counter() - t0:.1f} s")
    yield
    ray.shutdown()


def _rows(episodes: list[Any]) -> list[str]:
    return [json.dumps(e.summary, sort_keys=True) for e in episodes]


def test_sweep_on_ray_equals_the_local_backend(tmp_path: Path) -> None:
    args = ["sweep-offsets", SMOKE, "--policy", "random", "--x-mm", "-0.3:0:0.3", "--y-mm", "0.3",
            "--episodes-per-cell", "2", "--seed", "6"]  # fmt: skip
    res = runner.invoke(app, [*args, "--workers", "1", "--out", str(tmp_path / "local.h5")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, [*args, "--backend", "ray", "--workers", "2", "--out", str(tmp_path / "ray.h5")])
    assert res.exit_code == 0, res.output
    a, b = read_sweep(tmp_path / "local.h5"), read_sweep(tmp_path / "ray.h5")
    assert b.attrs["backend"] == "ray" and a.attrs["backend"] == "local"
    assert len(b.episodes) == 4
    assert _rows(a.episodes) == _rows(b.episodes)
    assert [e.actions.tolist() for e in a.episodes] == [e.actions.tolist() for e in b.episodes]
    assert len({tuple(e.actions.tolist()) for e in b.episodes}) > 1  # random: episodes differ


def test_sampling_study_on_ray_equals_the_local_backend() -> None:
    args = ["study", "sampling", SMOKE, "--policy", "random", "--periods", "1,5", "--episodes", "2",
            "--seed", "3", "--json"]  # fmt: skip
    local = runner.invoke(app, [*args, "--workers", "1"])
    assert local.exit_code == 0, local.output
    on_ray = runner.invoke(app, [*args, "--backend", "ray", "--workers", "2"])
    assert on_ray.exit_code == 0, on_ray.output

    def periods(out: str) -> list[Any]:
        return json.loads(out[out.index("{") :])["periods"]

    assert periods(local.output) == periods(on_ray.output)


def test_policy_file_goes_to_ray_workers_as_bytes(tmp_path: Path) -> None:
    from stiffrl.agents.dqn import DQNAgent, save_policy

    task = load_task(SMOKE)
    path = tmp_path / "best.pt"
    save_policy(path, DQNAgent(8, task.n_actions, task.dqn, seed=1), {"task_name": task.name})
    jobs = ro.make_jobs(3, 2)
    local = ro.run_episodes(task, str(path), jobs, workers=1)
    # a path no worker could open: only the bytes travel
    shipped = ro.PolicySource("/nonexistent/best.pt", path.read_bytes())
    remote = ro.run_episodes(task, shipped, jobs, workers=be.RayBackend(workers=2))
    assert _rows(local) == _rows(remote)
    assert [e.actions.tolist() for e in local] == [e.actions.tolist() for e in remote]


def _ray_task_pids() -> list[int]:
    """Ray worker processes running a stiffrl job (Ray names them ``ray::_ray_run``)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(b"ray::_ray_run"):
                pids.append(int(entry.name))
    return pids


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="finds Ray workers through /proc")
def test_a_ray_worker_killed_mid_episode_is_retried() -> None:
    task = load_task(SMOKE)
    jobs = ro.make_jobs(8, 4)
    reference = ro.run_episodes(task, "random", jobs, workers=1)
    killed: list[int] = []

    def kill_on_first(rec: Any) -> None:
        if not killed:
            for pid in _ray_task_pids():
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

    records = ro.run_episodes(task, "random", jobs, workers=be.RayBackend(workers=2), on_result=kill_on_first)
    assert killed, "no Ray worker was running an episode"
    assert _rows(records) == _rows(reference)


def test_pipelined_training_actors_on_ray_give_the_local_run(tmp_path: Path) -> None:
    """`train --backend ray` with dqn.actors: 2 and dqn.pipeline: true: the rounds' episodes and
    the evaluations run as Ray tasks (the workers keep their env across rounds) while the learner
    learns; the run folder is the one `--workers 1` makes, but for wall-clock fields."""
    task = tmp_path / "peg-smoke-pipe.yaml"
    task.write_text(f"extends: {SMOKE}\nname: peg-smoke-pipe\ndqn:\n  actors: 2\n  pipeline: true\n")
    runs = []
    for extra in (["--workers", "1"], ["--backend", "ray", "--workers", "2"]):
        out = tmp_path / extra[-1]
        args = ["train", str(task), "--episodes", "4", "--seed", "3", "--out", str(out), *extra]
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output
        (run,) = out.iterdir()
        runs.append(run)
    (la, ca), (lb, cb) = (
        (read_trainlog(r / "train.h5"), torch.load(r / "latest.pt", weights_only=True)) for r in runs
    )
    ea, eb = la.episodes(), lb.episodes()
    assert len(ea["episode"]) == 4
    assert differing_columns(ea, eb) == []
    assert differing_columns(la.evals(), lb.evals()) == []
    assert all(torch.equal(ca["agent"]["q"][k], cb["agent"]["q"][k]) for k in ca["agent"]["q"])
    assert torch.equal(ca["actor_policy"], cb["actor_policy"])
