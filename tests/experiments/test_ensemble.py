"""Snapshots of a run's evaluated networks (``dqn.keep_snapshots``) and ensembles of networks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from test_train import TINY, Corridor, _same
from typer.testing import CliRunner

from stiffrl.agents.dqn import PolicyFileError, QNetwork, load_policy, save_ensemble
from stiffrl.cli import app
from stiffrl.experiments.ensemble import EnsembleError, ranked_snapshots, write_ensemble
from stiffrl.experiments.train import load_checkpoint, snapshot_path, train
from stiffrl.io.trainlog import differing_columns, read_trainlog

SNAP = TINY.model_copy(update={"keep_snapshots": True})
STATES = torch.tensor(np.random.default_rng(0).random((50, 6)), dtype=torch.float32)


def _net(seed: int, obs_dim: int = 6, n_actions: int = 3, hidden: tuple[int, ...] = (16, 16)) -> QNetwork:
    return QNetwork(obs_dim, n_actions, hidden, generator=torch.Generator().manual_seed(seed))


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The same corridor run (12 episodes, evaluations after 3, 6, 9, 12) without and with snapshots."""
    root = tmp_path_factory.mktemp("runs")
    train(Corridor, "corridor", TINY, 12, 4, root / "plain", meta={"task_yaml": ""})
    train(Corridor, "corridor", SNAP, 12, 4, root / "snap", meta={"task_yaml": ""})
    return root / "plain", root / "snap"


def test_keeping_snapshots_changes_nothing_else_of_the_run(runs: tuple[Path, Path]) -> None:
    plain, snap = runs
    l1, l2 = read_trainlog(plain / "train.h5"), read_trainlog(snap / "train.h5")
    assert differing_columns(l1.episodes(), l2.episodes()) == []
    assert differing_columns(l1.evals(), l2.evals()) == []
    a1, a2 = (load_checkpoint(d / "latest.pt")["agent"] for d in runs)
    for key in ("q", "q_target", "optimizer", "buffer", "np_rng", "torch_rng"):
        assert _same(a1[key], a2[key]), key
    b1, b2 = (torch.load(d / "best.pt", weights_only=True) for d in runs)
    assert _same(b1["weights"], b2["weights"])
    assert not (plain / "snapshots").exists()


def test_a_snapshot_per_evaluation_holds_that_evaluations_network(runs: tuple[Path, Path]) -> None:
    _, snap = runs
    evals = read_trainlog(snap / "train.h5").evals()
    files = sorted((snap / "snapshots").iterdir())
    assert [f.name for f in files] == [snapshot_path(snap, int(k)).name for k in evals["episode"]]
    for f, rate in zip(files, evals["success_rate"], strict=True):
        assert load_policy(f).meta["eval"]["success_rate"] == pytest.approx(float(rate))
    # the last evaluation's network is the checkpoint's online network
    last = torch.load(files[-1], weights_only=True)["weights"]
    assert _same(last, load_checkpoint(snap / "latest.pt")["agent"]["q"])
    # ranked as best.pt is chosen: the first is best.pt's network
    ranked = ranked_snapshots(snap)
    assert _same(
        torch.load(ranked[0], weights_only=True)["weights"],
        torch.load(snap / "best.pt", weights_only=True)["weights"],
    )
    scores = [load_policy(f).meta["eval"] for f in ranked]
    keys = [(-s["success_rate"], -s["mean_return"], s["episode"]) for s in scores]
    assert keys == sorted(keys)


def test_an_ensemble_acts_on_its_members_mean_q(tmp_path: Path) -> None:
    nets = [_net(1), _net(2), _net(3)]
    save_ensemble(tmp_path / "e.pt", nets, {"task_name": "corridor"})
    policy = load_policy(tmp_path / "e.pt", expect_obs_dim=6, expect_n_actions=3)
    with torch.no_grad():
        want = torch.stack([n(STATES) for n in nets]).mean(0).numpy()
    q = policy.q_values(STATES.numpy())
    np.testing.assert_allclose(q, want, rtol=0, atol=1e-7)
    assert [policy.act(s) for s in STATES.numpy()] == list(np.argmax(want, axis=1))
    assert policy.meta["task_name"] == "corridor"
    # one member is that network's policy
    save_ensemble(tmp_path / "one.pt", [nets[1]])
    with torch.no_grad():
        np.testing.assert_array_equal(
            load_policy(tmp_path / "one.pt").q_values(STATES.numpy()), nets[1](STATES).numpy()
        )


def test_a_bad_ensemble_file_is_one_line(tmp_path: Path) -> None:
    save_ensemble(tmp_path / "e.pt", [_net(1), _net(2)])
    data = torch.load(tmp_path / "e.pt", weights_only=True)
    for change, why in (
        ({"members": []}, "members"),
        ({"members": [*data["members"][:1], {"bogus": torch.zeros(1)}]}, "inconsistent"),
        ({"combine": "vote"}, "combine"),
        ({"version": 3}, "version 3"),
        ({"hidden": [10**9, 16]}, "at most 16 hidden layers"),  # refused before anything is allocated
        ({"hidden": [16] * 17}, "at most 16 hidden layers"),
    ):
        torch.save({**data, **change}, tmp_path / "bad.pt")
        with pytest.raises(PolicyFileError) as err:
            load_policy(tmp_path / "bad.pt")
        assert why in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ValueError, match="member 1"):
        save_ensemble(tmp_path / "x.pt", [_net(1), _net(2, hidden=(8,))])


def test_ensemble_from_run_folders_takes_their_best_snapshots(
    runs: tuple[Path, Path], tmp_path: Path
) -> None:
    plain, snap = runs
    rep = write_ensemble([snap, plain / "best.pt"], tmp_path / "e.pt", top=2)
    ranked = ranked_snapshots(snap)
    assert [m["source"] for m in rep.members] == [str(ranked[0]), str(ranked[1]), str(plain / "best.pt")]
    policy = load_policy(tmp_path / "e.pt")
    assert len(policy.net.members) == 3
    assert [m["source"] for m in policy.meta["ensemble"]["members"]] == [m["source"] for m in rep.members]
    assert policy.meta["seed"] == 4  # both runs are seed 4: kept; "eval" differs: not at the top level
    assert "eval" not in policy.meta
    # an ensemble file joins another ensemble with all its networks
    rep2 = write_ensemble([tmp_path / "e.pt"], tmp_path / "e2.pt", top=1)
    assert len(rep2.members) == 3
    with pytest.raises(EnsembleError, match="exists already"):
        write_ensemble([snap], tmp_path / "e.pt")
    with pytest.raises(EnsembleError, match="keep_snapshots"):
        write_ensemble([plain], tmp_path / "f.pt")
    with pytest.raises(EnsembleError, match="--top 0"):
        write_ensemble([snap], tmp_path / "f.pt", top=0)


def test_stiffrl_ensemble_command_and_its_errors(runs: tuple[Path, Path], tmp_path: Path) -> None:
    plain, snap = runs
    runner = CliRunner()
    res = runner.invoke(app, ["ensemble", str(snap), "--top", "2", "--out", str(tmp_path / "e.pt")])
    assert res.exit_code == 0, res.output
    assert "2 networks" in res.output
    for args in (
        [str(tmp_path / "missing"), "--out", str(tmp_path / "x.pt")],
        [str(plain), "--out", str(tmp_path / "x.pt")],
        [str(snap), "--out", str(tmp_path / "e.pt")],
    ):
        res = runner.invoke(app, ["ensemble", *args])
        assert res.exit_code == 2 and res.output.count("\n") == 1 and "error:" in res.output, res.output
    assert not (tmp_path / "x.pt").exists()


@pytest.mark.slow
def test_train_seeds_brings_the_snapshots_back_from_its_workers(tmp_path: Path) -> None:
    """`stiffrl train --seeds` on worker processes: each run folder gets its snapshots/ too."""
    root = Path(__file__).resolve().parents[2]
    task = tmp_path / "smoke-snap.yaml"
    task.write_text(
        f"extends: {root / 'tasks' / 'peg-smoke.yaml'}\nname: smoke-snap\ndqn:\n  keep_snapshots: true\n"
    )
    out = tmp_path / "runs"
    res = CliRunner().invoke(
        app, ["train", str(task), "--episodes", "2", "--seeds", "4,5", "--workers", "2", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    for run in out.iterdir():
        (snap,) = (run / "snapshots").iterdir()  # one evaluation, after episode 2
        assert snap.name == "ep00002.pt"
        assert _same(
            torch.load(snap, weights_only=True)["weights"],
            torch.load(run / "best.pt", weights_only=True)["weights"],
        )
