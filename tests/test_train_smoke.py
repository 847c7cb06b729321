"""CI smoke run of the real pipeline: `stiffrl train` on the simulator, end to end, twice."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from stiffrl.agents.dqn import load_policy
from stiffrl.cli import app
from stiffrl.io.trainlog import differing_columns, read_trainlog

TASKS = Path(__file__).resolve().parents[1] / "tasks"
runner = CliRunner()


def _train(out: Path, workers: int = 1) -> Path:
    res = runner.invoke(
        app,
        [
            *("train", str(TASKS / "peg-smoke.yaml"), "--episodes", "4", "--seed", "3"),
            *("--out", str(out), "--workers", str(workers)),
        ],
    )
    assert res.exit_code == 0, res.output
    (run,) = out.iterdir()
    return run


@pytest.mark.slow
def test_smoke_training_run_is_real_and_deterministic(tmp_path: Path) -> None:
    a = _train(tmp_path / "a")
    assert a.name.startswith("peg-smoke__3__")
    for name in ("task.yaml", "latest.pt", "best.pt", "train.h5"):
        assert (a / name).is_file(), name
    log = read_trainlog(a / "train.h5")
    eps = log.episodes()
    assert list(eps["episode"]) == [1, 2, 3, 4]
    assert np.all(eps["steps"] >= 1)
    assert np.all(eps["action_counts"].sum(axis=1) == eps["steps"])
    assert eps["env_steps"][-1] == eps["steps"].sum()
    # where each episode ended: the phase reached agrees with success, and a success is deep in the hole
    reached, ok = eps["reached"], eps["success"].astype(bool)
    assert set(reached.tolist()) <= {0.0, 1.0, 2.0, 3.0, 4.0}
    assert np.array_equal(reached == 4, ok)
    assert np.all(eps["final_depth_mm"][ok] >= 10.0)  # peg-smoke's success depth
    assert np.all(eps["final_lateral_mm"][ok] < 1.0)
    assert np.all(eps["tilt_deg"] == 0.0)  # peg-smoke's fixed 0°
    assert len(log.evals()["episode"]) >= 2  # every 2 episodes
    policy = load_policy(a / "best.pt", expect_obs_dim=8, expect_n_actions=4)
    assert policy.act(np.zeros(8, dtype=np.float32), {}) in range(4)
    # the same seed again, its greedy evaluations now in 2 processes: the identical log (wall-clock
    # columns aside), evaluations and policy
    b = _train(tmp_path / "b", workers=2)
    assert not (b / ".eval-policy.pt").exists()
    log_b = read_trainlog(b / "train.h5")
    eb = log_b.episodes()
    assert differing_columns(eps, eb) == []
    assert differing_columns(log.evals(), log_b.evals()) == []
    pa, pb = load_policy(a / "best.pt"), load_policy(b / "best.pt")
    x = np.linspace(-1, 1, 8, dtype=np.float32)
    assert np.array_equal(pa.q_values(x), pb.q_values(x))


def test_train_refuses_bad_input(tmp_path: Path) -> None:
    res = runner.invoke(app, ["train"])
    assert res.exit_code == 2
    res = runner.invoke(app, ["train", "--resume", str(tmp_path)])
    assert res.exit_code == 2
    assert "not a run folder" in res.output
