"""benchmarks/dagger.py: the oracle's student, collected and fitted the same for any --workers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stiffrl.agents.dqn import load_policy

ROOT = Path(__file__).resolve().parents[1]


def _run(out: Path, workers: int) -> dict:
    cmd = [sys.executable, str(ROOT / "benchmarks" / "dagger.py"), str(ROOT / "tasks" / "peg-smoke.yaml"),
           "--iterations", "1", "--episodes", "2", "--epochs", "2", "--seed", "3",
           "--workers", str(workers), "--out", str(out)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads((out / "dagger.json").read_text())


@pytest.mark.slow
def test_dagger_labels_every_state_and_is_the_same_for_any_workers(tmp_path: Path) -> None:
    one, two = _run(tmp_path / "w1", 1), _run(tmp_path / "w2", 2)
    assert one["iterations"] == two["iterations"]
    it0, it1 = one["iterations"]
    assert it0["student_steps"] == 0.0 and it0["agreement"] is None  # iteration 0: the oracle acts
    assert 0.0 < it1["student_steps"] < 1.0 and 0.0 <= it1["agreement"] <= 1.0  # mix 0.5
    data = np.load(tmp_path / "w1" / "labels.npz")
    assert data["obs"].shape == (it1["labels"], 8) and data["labels"].shape == (it1["labels"],)
    assert it1["labels"] > it0["labels"] > 0
    assert set(np.unique(data["labels"])) <= {0, 1, 2, 3}
    a, b = (
        load_policy(d / "student-01.pt", expect_obs_dim=8, expect_n_actions=4)
        for d in (tmp_path / "w1", tmp_path / "w2")
    )
    x = data["obs"][:50]
    assert np.array_equal(a.q_values(x), b.q_values(x))
