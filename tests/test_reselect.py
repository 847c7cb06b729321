"""benchmarks/reselect.py: a run's snapshots re-evaluated on held-out episodes, per listed tilt."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from stiffrl.config import load_task
from stiffrl.experiments import rollout

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "reselect.py"


def _reselect(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 4-episode smoke run that keeps its two evaluated networks (after episodes 2 and 4)."""
    d = tmp_path_factory.mktemp("reselect")
    task = d / "snap.yaml"
    smoke = {"dqn": {"keep_snapshots": True, "eval_episodes": 1}}
    task.write_text(yaml.safe_dump({"extends": str(ROOT / "tasks" / "peg-smoke.yaml"), **smoke}))
    cmd = [sys.executable, "-m", "stiffrl", "train", str(task), "--episodes", "4", "--seed", "2",
           "--workers", "1", "--out", str(d / "runs")]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    (folder,) = (d / "runs").iterdir()
    return folder


@pytest.mark.slow
def test_each_tilt_gets_its_own_held_out_episodes_and_the_weakest_tilt_chooses(run: Path) -> None:
    out = _reselect(str(run), "--episodes", "1", "--tilt-deg", "0", "--tilt-deg", "1.5", "--seed", "1000",
                    "--from-episode", "0", "--workers", "1", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["tilts_deg"] == [0.0, 1.5]
    rows = report["rows"]
    assert [r["episode"] for r in rows] == [2, 4]
    task = load_task(run / "task.yaml")
    for r in rows:
        assert r["episodes"] == 2 and len(r["successes_per_tilt"]) == 2
        assert sum(r["successes_per_tilt"]) == r["successes"]
        # replayed here: episode index 0 at 0°, index 1 at 1.5° (the indices run on across tilts)
        snap = run / "snapshots" / f"ep{r['episode']:05d}.pt"
        source = rollout.PolicySource(str(snap), snap.read_bytes())
        jobs = [
            rollout.EpisodeJob(0, rollout.episode_seed(1000, 0), {"tilt_deg": 0.0}),
            rollout.EpisodeJob(1, rollout.episode_seed(1000, 1), {"tilt_deg": 1.5}),
        ]
        recs = rollout.run_episodes(task, source, jobs, workers=1)
        assert [int(bool(x.summary["success"])) for x in recs] == r["successes_per_tilt"]
        assert [x.summary["tilt_deg"] for x in recs] == pytest.approx([0.0, 1.5])

    def key(r: dict) -> tuple:
        t = r["mean_time_s"]
        return (min(r["successes_per_tilt"]), r["successes"], -(t if t is not None else float("inf")))

    best = max(rows, key=key)
    assert report["chosen"].endswith(f"ep{best['episode']:05d}.pt")
    assert "| 0° | 1.5° |" in out.stdout


def test_a_run_without_snapshots_is_one_line_and_exit_2(tmp_path: Path) -> None:
    out = _reselect(str(tmp_path), "--tilt-deg", "0")
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
