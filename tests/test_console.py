"""The terminal views: tables built from real summaries say what the summaries hold."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from rich.console import Console

from stiffrl import console as view
from stiffrl.experiments.rollout import summarise
from stiffrl.io.results import episode_record


def _text(renderable: object) -> str:
    c = Console(width=200, record=True)
    c.print(renderable)
    return c.export_text()


def _records() -> list:
    ok = {"success": True, "execution_time_s": 1.5, "search_time_s": 1.2, "insert_time_s": 0.3,
          "peak_force_N": 8.0, "peak_torque_Nm": 0.05, "steps": 80}  # fmt: skip
    bad = {"success": False, "failure_reason": "timeout", "peak_force_N": 12.5, "steps": 150}
    return [episode_record(ok, [0, 3], None), episode_record(bad, [1], None)]


def test_the_rollout_table_reports_the_summary() -> None:
    records = _records()
    text = _text(view.rollout_table(summarise(records), "peg: oracle"))
    assert "peg: oracle" in text
    assert "1 (50.0 %)" in text  # one success of two
    assert "1.500 s / 1.500 s" in text  # execution time mean / median over the successes
    assert "12.50 N" in text  # the peak over all episodes
    assert "timeout 1" in text


def test_the_evaluation_table_counts_failures_by_reason() -> None:
    records = _records()
    text = _text(view.evaluation_table(summarise(records), records, "eval"))
    assert "failed: timeout" in text and "1 (50.0 %)" in text


def test_training_lines_name_the_best_evaluation_and_the_rate() -> None:
    best = SimpleNamespace(success_rate=0.9, n=20, episode=450)
    result = SimpleNamespace(best_eval=best, time_in_env_s=45.0, time_in_learning_s=5.0, wall_s=60.0,
                             episodes_done=30)  # fmt: skip
    lines = view.training_lines(result, Path("runs/peg__1__t"))
    assert lines[0].startswith(
        "best greedy evaluation: 90% success over 20 held-out episodes (after episode 450)"
    )
    assert lines[1] == "30 episodes in 60 s (30.0 episodes/min; 75% in the simulator, 8% in learning)"
    assert view.fmt(None) == "—" and view.fmt(1.23456, 2) == "1.23"
