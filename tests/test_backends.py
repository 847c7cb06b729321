"""Backends: local pool and Ray give the results of one process; dead workers are retried; Ctrl-C
mid-sweep leaves a file that --resume completes; Ray is optional."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _jobs import (
    Folder,
    die_always,
    die_once,
    die_once_steps,
    fail_on_3_steps,
    marked_square,
    marked_square_steps,
    pid,
    square,
    square_steps,
    state_id,
    state_id_steps,
)
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import load_task
from stiffrl.experiments import backends as be
from stiffrl.experiments import rollout as ro
from stiffrl.io.results import read_sweep

TASKS = Path(__file__).resolve().parents[1] / "tasks"
SMOKE = str(TASKS / "peg-smoke.yaml")
runner = CliRunner()


def _rows(episodes: list[Any]) -> list[str]:
    return [json.dumps(e.summary, sort_keys=True) for e in episodes]


def _one_error_line(res: Any, *needles: str) -> str:
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in res.output, res.output
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------------------ dead workers
def test_a_job_whose_worker_dies_is_run_again(tmp_path: Path) -> None:
    backend = be.LocalBackend(2)
    seen: list[Any] = []
    out = backend.map(be.Work(Folder, die_once, (str(tmp_path),)), list(range(6)), seen.append)
    assert out == [(k, k * k) for k in range(6)]
    assert sorted(seen) == out  # every result reported once, also those retried
    assert backend.lost_workers == 1


def test_a_job_that_keeps_killing_its_worker_gives_up_after_the_retries(tmp_path: Path) -> None:
    backend = be.LocalBackend(2, retries=1)
    with pytest.raises(be.WorkerLost, match=r"job 1: its worker process died 2 times; giving up"):
        backend.map(be.Work(Folder, die_always, (str(tmp_path),), "job"), [0, 1, 2])
    assert backend.lost_workers == 2


@pytest.mark.parametrize("workers", [1, 2])
def test_meanwhile_steps_all_run_beside_the_jobs(tmp_path: Path, workers: int) -> None:
    """``map(…, meanwhile=steps)``: every step runs once, the jobs' results come back in order."""
    done: list[int] = []

    def steps() -> Any:
        for k in range(5):
            done.append(k)
            yield

    with be.LocalBackend(workers) as backend:
        out = backend.map(be.Work(Folder, die_once, (str(tmp_path),)), [0, 1, 3, 4, 5], meanwhile=steps())
    assert out == [(k, k * k) for k in [0, 1, 3, 4, 5]]
    assert done == [0, 1, 2, 3, 4]


def test_an_error_in_the_meanwhile_steps_stops_the_jobs(tmp_path: Path) -> None:
    def steps() -> Any:
        yield
        raise RuntimeError("the learner failed")

    with be.LocalBackend(2) as backend:
        work = be.Work(Folder, die_once, (str(tmp_path),))
        with pytest.raises(RuntimeError, match="the learner failed"):
            backend.map(work, [0, 1, 3, 4], meanwhile=steps())
        assert work not in (backend._kept or {})  # its pool was stopped, not kept


def test_a_backend_context_keeps_few_pools(tmp_path: Path) -> None:
    """A Work whose args change every call (a policy in the setup) gets a new pool each time: the
    context keeps the two most recently used and stops the others' processes."""
    works = [be.Work(Folder, pid, (str(tmp_path / str(i)),)) for i in range(3)]
    with be.LocalBackend(2) as backend:
        first = set(backend.map(works[0], [0, 1, 2, 3]))
        backend.map(works[1], [0, 1])
        assert len(backend._kept or {}) == 2
        backend.map(works[2], [0, 1])
        assert list(backend._kept or {}) == works[1:]
        again = set(backend.map(works[1], [0, 1, 2, 3]))  # still kept: the same processes
        assert len(backend._kept or {}) == 2
    for p in first:
        with pytest.raises(ProcessLookupError):
            os.kill(p, 0)
    assert again and not again & first


def test_a_worker_killed_mid_episode_changes_nothing() -> None:
    """SIGKILL the pool's processes while they run episodes: the jobs they held run again, and the
    records equal those of one process."""
    import multiprocessing as mp

    task = load_task(SMOKE)
    jobs = ro.make_jobs(11, 3)
    reference = ro.run_episodes(task, "random", jobs, workers=1)
    backend = be.LocalBackend(2)
    killed: list[int] = []

    def kill_on_first(rec: Any) -> None:
        if not killed:
            for child in mp.active_children():
                os.kill(child.pid, signal.SIGKILL)  # the other worker is inside its episode
                killed.append(child.pid)

    records = ro.run_episodes(task, "random", jobs, workers=backend, on_result=kill_on_first)
    assert killed and backend.lost_workers == 1
    assert _rows(records) == _rows(reference)
    assert [r.actions.tolist() for r in records] == [r.actions.tolist() for r in reference]


# ------------------------------------------------------------------------------ Ctrl-C, resume
def test_ctrl_c_mid_sweep_leaves_the_finished_cells_and_resume_completes_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args = ["sweep-offsets", SMOKE, "--policy", "random", "--x-mm", "-0.3:0.3:0.3", "--y-mm", "0.3",
            "--episodes-per-cell", "1", "--seed", "2"]  # fmt: skip
    full = tmp_path / "full.h5"
    res = runner.invoke(app, [*args, "--workers", "1", "--out", str(full)])
    assert res.exit_code == 0, res.output

    real_map = be.LocalBackend.map

    hits: list[int] = []

    def ctrl_c_after_one(self: Any, work: Any, jobs: Any, on_result: Any = None) -> Any:
        def hit(rec: Any) -> None:
            on_result(rec)  # the cell is saved here
            hits.append(1)
            # what Ctrl-C does in the main thread; a real SIGINT sent with os.kill raced with the sweep's
            # end under load (the signal may land in the pool's manager thread)
            raise KeyboardInterrupt

        return real_map(self, work, jobs, hit)

    part = tmp_path / "part.h5"
    monkeypatch.setattr(be.LocalBackend, "map", ctrl_c_after_one)
    res = runner.invoke(app, [*args, "--workers", "2", "--out", str(part)])
    assert hits == [1], hits
    assert res.exit_code == 130, res.output
    assert "1 of 3 cells saved" in res.output
    saved = read_sweep(part)  # a valid sweep file with the finished cell
    assert saved.grids()["episodes"].sum() == 1 and saved.attrs["workers"] == 2
    monkeypatch.setattr(be.LocalBackend, "map", real_map)
    res = runner.invoke(app, [*args, "--workers", "1", "--out", str(part), "--resume"])
    assert res.exit_code == 0, res.output
    assert "resumed: 1 cells" in res.output
    a, b = read_sweep(full), read_sweep(part)
    assert _rows(a.episodes) == _rows(b.episodes)
    assert [e.actions.tolist() for e in a.episodes] == [e.actions.tolist() for e in b.episodes]


# ------------------------------------------------------------------------------ options, no Ray
def test_without_ray_the_ray_backend_exits_2_saying_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    base = ["--policy", "oracle", "--out", str(tmp_path / "x.h5"), "--backend", "ray"]
    _one_error_line(runner.invoke(app, ["evaluate", SMOKE, *base]), 'pip install "stiffrl[ray]"')
    _one_error_line(
        runner.invoke(app, ["sweep-offsets", SMOKE, *base, "--x-mm", "0", "--y-mm", "0"]),
        'pip install "stiffrl[ray]"',
    )
    _one_error_line(
        runner.invoke(app, ["train", SMOKE, "--seeds", "1,2", "--backend", "ray", "--out", str(tmp_path)]),
        'pip install "stiffrl[ray]"',
    )
    _one_error_line(
        runner.invoke(app, ["study", "sampling", SMOKE, *base, "--periods", "1,2", "--episodes", "1"]),
        'pip install "stiffrl[ray]"',
    )
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--backend", "dask"], ["--backend 'dask'", "local, ray"]),
        (["--ray-address", "auto"], ["--ray-address needs --backend ray"]),
        (["--backend", "ray", "--ray-address", "127.0.0.1:9"], ["--ray-address 127.0.0.1:9", "no Ray head"]),
    ],
)
def test_bad_backend_options_exit_2(tmp_path: Path, args: list[str], needles: list[str]) -> None:
    cmd = ["evaluate", SMOKE, "--policy", "oracle", "--out", str(tmp_path / "x.h5"), *args]
    _one_error_line(runner.invoke(app, cmd), *needles)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--seeds", "1,x"], "--seeds '1,x': give comma-separated integers"),
        (["--seeds", "1,1"], "distinct seeds"),
        (["--seeds", "1,2", "--seed", "3"], "without --seed"),
    ],
)
def test_bad_seeds_exit_2(tmp_path: Path, args: list[str], needle: str) -> None:
    _one_error_line(runner.invoke(app, ["train", SMOKE, "--out", str(tmp_path), *args]), needle)


def test_ray_is_imported_only_for_the_ray_backend() -> None:
    code = (
        "import sys; from stiffrl.cli import app; from stiffrl.experiments import backends, rollout, train;"
        "backends.make_backend('local', 2); assert 'ray' not in sys.modules, 'ray imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ})


# ------------------------------------------------------------------------------ train --seeds
@pytest.mark.slow
def test_train_seeds_in_parallel_equals_training_them_one_by_one(tmp_path: Path) -> None:
    from stiffrl.agents.dqn import load_policy
    from stiffrl.io.trainlog import differing_columns, read_trainlog

    base = ["train", SMOKE, "--episodes", "2"]
    res = runner.invoke(app, [*base, "--seeds", "4,5", "--workers", "2", "--out", str(tmp_path / "multi")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, [*base, "--seed", "5", "--out", str(tmp_path / "one")])
    assert res.exit_code == 0, res.output
    runs = {p.name.split("__")[1]: p for p in (tmp_path / "multi").iterdir()}
    assert sorted(runs) == ["4", "5"]
    (single,) = (tmp_path / "one").iterdir()
    for name in ("task.yaml", "latest.pt", "best.pt", "train.h5"):
        assert (runs["5"] / name).is_file(), name
    assert (runs["5"] / "task.yaml").read_text() == (single / "task.yaml").read_text()
    a, b = read_trainlog(runs["5"] / "train.h5"), read_trainlog(single / "train.h5")
    assert differing_columns(a.episodes(), b.episodes()) == []
    assert differing_columns(a.evals(), b.evals()) == []
    x = np.linspace(-1, 1, 8, dtype=np.float32)
    pa, pb = load_policy(runs["5"] / "best.pt"), load_policy(single / "best.pt")
    assert np.array_equal(pa.q_values(x), pb.q_values(x))
    p4 = load_policy(runs["4"] / "best.pt")
    assert not np.array_equal(p4.q_values(x), pa.q_values(x))  # another seed, another network


@pytest.mark.parametrize(
    ("args", "expected"), [([], None), (["--workers", "1"], 1), (["--seeds", "1,2"], None)]
)
def test_train_workers_default_to_the_cpus(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], expected: int | None
) -> None:
    """`train` without --workers asks for the CPUs (None), as evaluate and the sweeps do."""
    from stiffrl import cli

    asked: list[int | None] = []

    def make(self: cli.BackendChoice, workers: int | None) -> None:
        asked.append(workers)
        raise cli.UsageError("stop here")

    monkeypatch.setattr(cli.BackendChoice, "make", make)
    _one_error_line(runner.invoke(app, ["train", SMOKE, "--out", str(tmp_path), *args]), "stop here")
    assert asked == [expected]


# ------------------------------------------------------------------------------ this process as a worker
def test_a_stepped_work_runs_on_w_minus_1_processes_and_this_one(tmp_path: Path) -> None:
    """A Work with ``steps`` on 2 workers: one pool process, and this process takes jobs too; the
    results come back in job order, as from one process."""
    work = be.Work(Folder, square, (str(tmp_path),), steps=square_steps)
    seen: list[Any] = []
    with be.LocalBackend(2) as backend:
        out = backend.map(work, list(range(8)), seen.append)
        pool = (backend._kept or {})[work]._pool
        assert pool is not None and len(pool._processes) == 1  # type: ignore[attr-defined]
    assert out == [(k, k * k) for k in range(8)] and sorted(seen) == out
    here = sorted(p.name for p in tmp_path.glob("here-*"))
    assert here and all(name.endswith(f"-{os.getpid()}") for name in here)  # only this process marks
    assert "here-1-" + str(os.getpid()) in here  # the pool has job 0; job 1 is this process's


def test_a_stepped_work_waits_for_the_meanwhile_steps_before_taking_jobs(tmp_path: Path) -> None:
    """The other work first: while it runs, the pool alone takes jobs; then this process helps."""
    import time

    work = be.Work(Folder, die_once, (str(tmp_path),), steps=die_once_steps)
    order: list[str] = []

    def steps() -> Any:
        t0 = time.monotonic()  # until the pool has started job 2 (and died on it), at most 60 s
        while not (tmp_path / "started-2").exists() and time.monotonic() - t0 < 60:
            time.sleep(0.01)
            yield
        order.append("meanwhile done")

    with be.LocalBackend(2) as backend:
        out = backend.map(work, list(range(6)), lambda r: order.append(f"job {r[0]}"), meanwhile=steps())
        assert backend.lost_workers == 1  # job 2 killed the pool's process; run again
    assert out == [(k, k * k) for k in range(6)]
    assert order.index("meanwhile done") > order.index("job 1")  # the pool ran jobs 0 and 1 meanwhile


def test_an_error_in_a_job_run_here_stops_the_jobs(tmp_path: Path) -> None:
    work = be.Work(Folder, square, (str(tmp_path),), steps=fail_on_3_steps)
    with be.LocalBackend(3) as backend:  # pool: 2 processes, jobs 0, 1; this process: job 2, then 3
        with pytest.raises(RuntimeError, match="job 3 failed here"):
            backend.map(work, list(range(4)))
        assert work not in (backend._kept or {})  # its pool was stopped, not kept


def test_a_backend_context_keeps_this_process_state_of_a_stepped_work(tmp_path: Path) -> None:
    work = be.Work(Folder, state_id, (str(tmp_path),), steps=state_id_steps)
    me = os.getpid()
    with be.LocalBackend(2) as backend:
        first = backend.map(work, list(range(4)))
        second = backend.map(work, list(range(4)))
        kept = (backend._kept or {})[work]._own._state  # type: ignore[union-attr]
    mine = {s for _, p, s in first + second if p == me}
    assert mine == {id(kept)}  # set up once here, reused by the second map
    assert {p for _, p, _ in first + second} - {me}  # and the pool ran some


# ------------------------------------------------------------------------------ streams
@pytest.mark.parametrize("steps", [None, marked_square_steps], ids=["pool", "pool and this process"])
def test_a_batch_submitted_ahead_runs_before_it_is_gathered(tmp_path: Path, steps: Any) -> None:
    """Inside a with block, a stream's jobs start when submitted: the batch after the one being
    gathered keeps the workers busy, and every gather returns its own batch's results in order."""
    import time

    work = be.Work(Folder, marked_square, (str(tmp_path),), steps=steps)
    with be.LocalBackend(2) as backend:
        stream = backend.stream(work)
        first = stream.submit([0, 1])
        ahead: list[list[int]] = []

        def learner() -> Any:  # the other work of this process submits the next batch
            yield
            ahead.append(stream.submit([2, 3, 4, 5]))

        assert stream.gather(first, learner()) == [(0, 0), (1, 1)]
        t0 = time.monotonic()  # nobody gathers: the pool still starts the next batch
        while not any((tmp_path / f"ran-{k}").exists() for k in (2, 3, 4, 5)) and time.monotonic() - t0 < 60:
            time.sleep(0.01)
        assert any((tmp_path / f"ran-{k}").exists() for k in (2, 3, 4, 5))
        assert stream.gather(ahead[0]) == [(k, k * k) for k in (2, 3, 4, 5)]
        assert backend.stream(work) is stream  # the Work's one stream in the block
        with pytest.raises(ValueError, match=r"keys \[0, 1\] were never submitted or were gathered already"):
            stream.gather(first)


def test_a_stream_outside_a_with_block_runs_a_batch_when_gathered(tmp_path: Path) -> None:
    backend = be.LocalBackend(2)
    stream = backend.stream(be.Work(Folder, marked_square, (str(tmp_path),)))
    seen: list[Any] = []
    a, b = stream.submit([0, 1], seen.append), stream.submit([2, 3])
    assert not list(tmp_path.glob("ran-*"))  # nothing started: no pool may outlive a call
    assert stream.gather(b) == [(2, 4), (3, 9)] and not seen
    assert stream.gather(a) == [(0, 0), (1, 1)] and seen == [(0, 0), (1, 1)]
