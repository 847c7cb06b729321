"""`stiffrl study sampling`: the metrics against hand values, paired seeds, the file, bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import TaskError, load_task, task_from_yaml_text
from stiffrl.experiments.study import (
    METRIC_UNITS,
    episode_metrics,
    force_deviation,
    parse_periods_ms,
    period_task,
    recognition_time,
    with_overrides,
)
from stiffrl.io.results import EpisodeRecord
from stiffrl.io.study import StudyFileError, read_study

TASKS = Path(__file__).resolve().parents[2] / "tasks"
runner = CliRunner()


# ------------------------------------------------------------------------------ metrics by hand
def test_recognition_time_hand_values() -> None:
    acts = [0, 0, 0, 0, 2, 2, 3]  # steps chosen at 0, 20, 40, 60, 80 … ms
    # contact at 31 ms: step 1 (20–40 ms) is in effect, its action 0; step 4 (80 ms) is the first other
    assert recognition_time(acts, 0.031, 0.02) == pytest.approx(0.049, abs=1e-12)
    # a contact sampled at the end of step 1's window (40 ms) still belongs to step 1
    assert recognition_time(acts, 0.040, 0.02) == pytest.approx(0.040, abs=1e-12)
    # contact while step 4 (action 2) is in effect: the next different one is step 6 (action 3)
    assert recognition_time(acts, 0.085, 0.02) == pytest.approx(0.120 - 0.085, abs=1e-12)
    assert recognition_time(acts, None, 0.02) is None
    assert recognition_time([1, 1, 1], 0.01, 0.02) is None  # never switched
    assert recognition_time([1, 2], 0.5, 0.02) is None  # contact after the last step


def test_force_deviation_hand_values() -> None:
    t = np.arange(1, 7) * 1e-3
    fz = np.array([0.0, 0.0, 2.0, 4.0, 6.0, 0.0])
    # window 3–5 ms: f = 2, 4, 6, mean 4, |f − 4| = 2, 0, 2
    mx, mean = force_deviation(t, fz, 0.003, 0.005)
    assert mx == pytest.approx(2.0)
    assert mean == pytest.approx(4.0 / 3.0)
    # no end: to the last sample; f = 2, 4, 6, 0, mean 3, |f − 3| = 1, 1, 3, 3
    mx, mean = force_deviation(t, fz, 0.003, None)
    assert (mx, mean) == pytest.approx((3.0, 2.0))
    assert force_deviation(t, fz, None, None) == (None, None)
    assert force_deviation(t, fz, 0.010, None) == (None, None)


def test_episode_metrics_use_the_search_window_and_the_ft_reading() -> None:
    n = 100
    t = np.arange(1, n + 1) * 1e-3
    wrench = np.zeros((n, 6))
    wrench[:, 2] = np.where(t >= 0.020, 3.0, 0.0)
    wrench[59, 2] = 13.0  # a spike at 60 ms, inside the window
    wrench[89, 2] = 100.0  # after the search ended: outside
    contact = np.zeros((n, 6))
    contact[:, 2] = np.where(t >= 0.020, 2.0, 0.0)
    rec = EpisodeRecord(
        {"t_contact_s": 0.015, "t_search_end_s": 0.080, "t_end_s": 0.1, "steps": 5, "success": True},
        np.array([0, 0, 1, 1, 1], dtype=np.int16),
        {"t": t, "wrench": wrench, "contact_wrench": contact},
    )
    m = episode_metrics(rec, 0.02, threshold_N=0.5)
    assert set(m) == set(METRIC_UNITS)
    assert m["t_touch_s"] == pytest.approx(0.020)  # the true contact force's first sample above 0.5 N
    # window 20–80 ms: 61 samples, 60 at 3 N and one at 13 N; mean 3 + 10/61
    mean = 3.0 + 10.0 / 61
    assert m["max_dev_N"] == pytest.approx(13.0 - mean)
    assert m["mean_dev_N"] == pytest.approx((60 * (mean - 3.0) + (13.0 - mean)) / 61)
    assert m["max_dev_contact_N"] == pytest.approx(0.0) and m["mean_dev_contact_N"] == pytest.approx(0.0)
    assert m["contact_window_s"] == pytest.approx(0.060)
    # contact at 20 ms is the end of step 0 (action 0); step 2 (40 ms) switches
    assert m["recognition_s"] == pytest.approx(0.020)
    with pytest.raises(ValueError, match="traces"):
        episode_metrics(EpisodeRecord(rec.summary, rec.actions, None), 0.02, 0.5)
    # a contact too weak for the threshold is no contact: nothing is defined
    weak = EpisodeRecord(rec.summary, rec.actions, {**rec.traces, "contact_wrench": 0.2 * contact})
    m = episode_metrics(weak, 0.02, threshold_N=0.5)
    assert all(v is None for v in m.values())


# ------------------------------------------------------------------------------ parsing, tasks
@pytest.mark.parametrize(
    ("text", "needle"),
    [("1,x", "not a comma-separated"), ("0,5", "positive"), ("", "positive"), ("1,1", "repeated")],
)
def test_bad_periods_are_refused(text: str, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        parse_periods_ms(text)


def test_period_task_validates_and_keeps_everything_else() -> None:
    task = load_task(TASKS / "peg.yaml")
    t5 = period_task(task, 5)
    assert t5.admittance.period_ms == 5.0 and t5.ticks_per_admittance == 5
    assert t5.model_copy(update={"admittance": task.admittance}) == task
    with pytest.raises(TaskError, match="not a whole multiple"):
        period_task(task, 1.5)
    with pytest.raises(TaskError, match="no such task setting"):
        with_overrides(task, {"admittance.perid_ms": 2.0})


# ------------------------------------------------------------------------------ end to end
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--periods", "1,x"], "--periods"),
        (["--periods", "0"], "--periods"),
        (["--periods", "1,1"], "repeated"),
        (["--periods", "2.5"], "not a whole multiple"),
        (["--policy", "bogus"], "unknown policy"),
    ],
)
def test_bad_study_options_exit_2_with_one_line(args: list[str], needle: str) -> None:
    res = runner.invoke(app, ["study", "sampling", str(TASKS / "peg-smoke.yaml"), *args])
    assert res.exit_code == 2, res.output
    assert needle in res.output
    assert len(res.output.strip().splitlines()) == 1
    assert "Traceback" not in res.output


def _study(tmp_path: Path, name: str, periods: str, workers: int) -> tuple[dict, Path]:
    out = tmp_path / f"{name}.h5"
    res = runner.invoke(
        app,
        ["study", "sampling", str(TASKS / "peg-smoke.yaml"), "--periods", periods, "--episodes", "2",
         "--seed", "3", "--workers", str(workers), "--offset-mm", "-0.8", "0.8", "--out", str(out), "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    return json.loads(res.output[res.output.index("{") :]), out


def test_sampling_study_end_to_end_paired_and_worker_independent(tmp_path: Path) -> None:
    data, out = _study(tmp_path, "w1", "1,5", workers=1)
    assert [p["period_ms"] for p in data["periods"]] == [1.0, 5.0]
    p1, p5 = data["periods"]
    # paired: the same episode seeds, hence the same hole errors, at both periods
    for a, b in zip(p1["results"], p5["results"], strict=True):
        assert a["episode_seed"] == b["episode_seed"]
        assert a["hole_error_mm"] == b["hole_error_mm"]
    assert p1["results"][0]["episode_seed"] != p1["results"][1]["episode_seed"]

    attrs, periods = read_study(out)
    assert attrs["format"] == "stiffrl-study" and attrs["kind"] == "sampling"
    assert list(attrs["periods_ms"]) == [1.0, 5.0]
    assert "recognition_s" in json.loads(attrs["metric_definitions"])
    for sp, js in zip(periods, data["periods"], strict=True):
        task = task_from_yaml_text(sp.task_yaml)
        assert task.admittance.period_ms == sp.period_ms
        assert yaml.safe_load(sp.task_yaml)["admittance"]["period_ms"] == sp.period_ms
        assert sp.summary["successes"] == js["successes"] == int(sp.rows["success"].sum())
        assert sp.summary["episodes"] == 2
        assert sp.summary["recognised"] == 2  # from (−0.8, 0.8) mm the oracle starts in K1 and switches
        # the stored recognition time is the hand rule applied to the stored actions and contact time
        for i, acts in enumerate(sp.actions):
            t_c = sp.rows["t_touch_s"][i]
            expect = recognition_time(acts.tolist(), None if math.isnan(t_c) else t_c, 0.02)
            got = sp.rows["recognition_s"][i]
            assert (expect is None and math.isnan(got)) or got == pytest.approx(expect)
            assert (expect is None) == (js["results"][i]["recognition_s"] is None)
        # per-episode deviations are non-negative, the max at least the mean, where defined
        mx, mean = sp.rows["max_dev_N"], sp.rows["mean_dev_N"]
        ok = ~np.isnan(mx)
        assert ok.any()
        assert np.all(mx[ok] >= mean[ok]) and np.all(mean[ok] >= 0)
        assert sp.summary["max_dev_mean_N"] == pytest.approx(float(np.mean(mx[ok])))

    # 2 workers: the same rows for the same period
    data2, _ = _study(tmp_path, "w2", "5", workers=2)
    for a, b in zip(p5["results"], data2["periods"][0]["results"], strict=True):
        for key in (
            "episode_seed",
            "success",
            "steps",
            "t_contact_s",
            "t_touch_s",
            "recognition_s",
            "ripple_rms_N",
            "max_dev_N",
            "mean_dev_N",
        ):
            assert a[key] == b[key], key


def test_study_reader_refuses_other_files(tmp_path: Path) -> None:
    bad = tmp_path / "x.h5"
    bad.write_text("hello")
    with pytest.raises(StudyFileError, match="not an HDF5 file"):
        read_study(bad)
    with pytest.raises(StudyFileError, match="no such file"):
        read_study(tmp_path / "missing.h5")
