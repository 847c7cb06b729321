"""`stiffrl rollout`: the results file, its reader, faults that end an episode, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.io.results import ResultsFileError, read_results, read_summary

TASKS = Path(__file__).resolve().parents[1] / "tasks"
runner = CliRunner()


def test_unreachable_start_ends_the_episode_with_a_reason_and_keeps_the_file(tmp_path: Path) -> None:
    out = tmp_path / "r.h5"
    res = runner.invoke(
        app, ["rollout", str(TASKS / "peg.yaml"), "--offset-mm", "900", "0", "--json", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.output[res.output.index("{") :])
    assert data["failures"] == {"unreachable": 1}
    assert "beyond the arm's reach" in data["results"][0]["detail"]
    summary = read_summary(out)
    assert list(summary["failure_reason"]) == ["unreachable"]
    assert np.isnan(summary["end_tip_mm"]).all()  # no part was placed: nowhere to end
    assert (out.stat().st_mode & 0o044) == 0o044  # readable by others, not mkstemp's 0600


def test_results_file_round_trip_and_reader_checks(tmp_path: Path) -> None:
    out = tmp_path / "r.h5"
    res = runner.invoke(
        app,
        [
            "rollout",
            str(TASKS / "peg.yaml"),
            "--policy",
            "fixed:K4",
            "--offset-mm",
            "0",
            "0",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    r = read_results(out)
    assert r.attrs["format"] == "stiffrl-results"
    assert r.attrs["policy"] == "fixed:K4"
    (ep,) = r.episodes
    assert set(ep.actions.tolist()) == {3}
    assert ep.traces is not None and ep.traces["t"].shape[0] == ep.traces["wrench"].shape[0] > 0
    bad = tmp_path / "other.h5"
    with h5py.File(bad, "w") as f:
        f.attrs["format"] = "something-else"
    with pytest.raises(ResultsFileError, match="not a stiffrl results file"):
        read_summary(bad)
    text = tmp_path / "t.h5"
    text.write_text("hello")
    with pytest.raises(ResultsFileError, match="not an HDF5 file"):
        read_summary(text)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--policy", "fixed:K9"], "no action 'K9'"),
        (["--policy", "bogus"], "unknown policy"),
        (["--policy", "missing/best.pt"], "no such policy file"),
        (["--tilt-deg", "80"], "--tilt-deg"),
    ],
)
def test_bad_rollout_options_exit_2(args: list[str], needle: str) -> None:
    res = runner.invoke(app, ["rollout", str(TASKS / "peg.yaml"), *args])
    assert res.exit_code == 2, res.output
    assert needle in res.output


@pytest.mark.slow
def test_results_are_identical_for_any_worker_count(tmp_path: Path) -> None:
    """Episode i is seeded from (seed, i) alone: 1 and 2 worker processes write the same summaries."""
    outs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}.h5"
        res = runner.invoke(
            app,
            ["rollout", str(TASKS / "peg.yaml"), "--policy", "random", "--episodes", "3", "--seed", "5",
             "--workers", str(workers), "--no-traces", "--out", str(out)],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
        outs.append(read_results(out, traces=False))
    a, b = outs
    for ea, eb in zip(a.episodes, b.episodes, strict=True):
        assert ea.actions.tolist() == eb.actions.tolist()
        for key in ("success", "failure_reason", "steps", "t_end_s", "peak_force_N", "hole_error_mm"):
            assert ea.summary[key] == eb.summary[key], key
