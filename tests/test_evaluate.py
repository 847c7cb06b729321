"""The evaluation suite: ranges, sweeps and their resume, region counts, the commands and their errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from _synthetic import region_action, synthetic_results, synthetic_sweep
from typer.testing import CliRunner

from stiffrl import analysis as an
from stiffrl.cli import app
from stiffrl.config import load_task
from stiffrl.experiments import evaluate as ev
from stiffrl.experiments import rollout as ro
from stiffrl.io.results import (
    EpisodeRecord,
    ResultsFileError,
    Sweep,
    read_attrs,
    read_episode,
    read_results,
    read_summary,
    read_sweep,
    write_sweep,
)
from stiffrl.io.trainlog import TrainLog
from stiffrl.reproducible import kernel_report

TASKS = Path(__file__).resolve().parents[1] / "tasks"
SMOKE = str(TASKS / "peg-smoke.yaml")
runner = CliRunner()


def _one_error_line(res: Any, *needles: str) -> str:
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1, res.output
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


def _json(output: str) -> Any:
    return json.loads(output[output.index("{") :])


def _rows(episodes: list[EpisodeRecord]) -> list[str]:
    """Summary rows, comparable with NaN == NaN."""
    return [json.dumps(e.summary, sort_keys=True) for e in episodes]


# ---------------------------------------------------------------------------------------- ranges
def test_range_includes_its_end_without_float_drift() -> None:
    xs = ev.parse_range("-1:1:0.1", "--x-mm")
    assert len(xs) == 21 and xs[0] == -1.0 and xs[-1] == 1.0
    assert xs[3] == -0.7 and xs[10] == 0.0 and xs[13] == 0.3
    assert ev.parse_range("0:1:0.3", "--x-mm") == (0.0, 0.3, 0.6, 0.9)
    assert ev.parse_range("-3:3:3", "--x-mm") == (-3.0, 0.0, 3.0)
    assert ev.parse_range("2.5", "--y-mm") == (2.5,)
    assert ev.parse_range("1:1:0.5", "--y-mm") == (1.0,)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("1:0:0.5", "START must not exceed STOP"),
        ("0:1:0", "STEP must be positive"),
        ("0:1:-1", "STEP must be positive"),
        ("a:b:c", "not a range"),
        ("0:1", "not a range"),
        ("0:1:0.5:2", "not a range"),
        ("0:nan:1", "finite"),
        ("0:100:0.01", "at most"),
    ],
)
def test_bad_ranges_name_the_option(text: str, needle: str) -> None:
    with pytest.raises(ValueError, match=needle) as info:
        ev.parse_range(text, "--y-mm")
    assert str(info.value).startswith(f"--y-mm {text!r}")


# --------------------------------------------------------------------------------------- regions
def test_region_counts_on_synthetic_points() -> None:
    x = np.array([-3.0, -3.0, 0.2, 0.5, -2.0, 0.0, 0.5, 0.51])
    y = np.array([3.0, 3.0, 2.0, 1.0, 0.1, 0.0, -0.5, 0.0])
    k = np.array([0, 1, 2, 2, 1, 3, 3, 1])
    counts = an.count_regions(x, y, k, ["K1", "K2", "K3", "K4"], radius_mm=0.5)
    assert counts == {
        "off on both axes": {"K1": 1, "K2": 1, "K3": 0, "K4": 0},
        "aligned in x only": {"K1": 0, "K2": 0, "K3": 2, "K4": 0},  # |x| = 0.5 is within r
        "aligned in y only": {"K1": 0, "K2": 2, "K3": 0, "K4": 0},
        "over the hole": {"K1": 0, "K2": 0, "K3": 0, "K4": 2},
    }
    with pytest.raises(ValueError, match="outside"):
        an.count_regions(x, y, k + 1, ["K1", "K2", "K3", "K4"], 0.5)


def test_agent_steps_sample_the_state_they_were_chosen_from() -> None:
    tip = np.arange(100, dtype=float)[:, None] * np.ones((1, 3))
    xy, k = an.agent_step_samples({"tip_pos": tip}, np.array([0, 1, 2, 3, 0, 1, 2]), ticks_per_action=20)
    assert xy[:, 0].tolist() == [0, 19, 39, 59, 79, 99]  # the 7th step is beyond the trace
    assert k.tolist() == [0, 1, 2, 3, 0, 1]


def test_action_map_of_a_synthetic_file_counts_each_region(tmp_path: Path) -> None:
    res = synthetic_results(tmp_path / "a.h5", n=5)
    task = load_task(TASKS / "peg.yaml")
    amap = an.action_map(read_results(tmp_path / "a.h5").episodes, task, radius_mm=0.5)
    # the synthetic policy chose by region, so every region holds one stiffness only
    want = {r: {n: 0 for n in task.stiffness.action_names} for r in an.REGIONS}
    for ep in res.episodes:
        for r in np.maximum(np.arange(len(ep.actions)) * task.ticks_per_action - 1, 0):
            x, y = ep.traces["tip_pos"][r, :2] * 1e3
            want[an.REGIONS[[0, 2, 1, 3][region_action(x, y)]]][f"K{region_action(x, y) + 1}"] += 1
    assert amap.counts == want
    assert amap.k.size == sum(len(ep.actions) for ep in res.episodes)
    assert amap.hole_radius_mm == pytest.approx(10.07 / 2)
    true = an.action_map(read_results(tmp_path / "a.h5").episodes, task, radius_mm=0.5, frame="true")
    np.testing.assert_allclose(true.x_mm, amap.x_mm + 0.1)  # part_tip_pos is shifted 0.1 mm in x
    synthetic_results(tmp_path / "n.h5", n=2, traces=False)
    with pytest.raises(ValueError, match="no episode has traces"):
        an.action_map(read_results(tmp_path / "n.h5").episodes, task)


# ---------------------------------------------------------------------------------- result files
def test_optional_summary_columns_round_trip(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "g.h5", n=3, align=True)
    s = read_summary(tmp_path / "g.h5")
    assert s["align_time_s"].dtype == np.float64
    assert np.isnan(s["align_time_s"][2]) and s["align_time_s"][0] == pytest.approx(0.2)
    synthetic_results(tmp_path / "p.h5", n=3)
    assert "align_time_s" not in read_summary(tmp_path / "p.h5")
    assert "cell_ix" not in read_summary(tmp_path / "p.h5")
    assert read_episode(tmp_path / "p.h5", 2).summary["steps"] == 36
    with pytest.raises(ResultsFileError, match=r"no episode 3 \(the file has 3 episodes: 0–2\)"):
        read_episode(tmp_path / "p.h5", 3)


def test_sweep_file_layout_and_kind_check(tmp_path: Path) -> None:
    rates = np.array([[0.5, 1.0], [np.nan, 0.0]])
    synthetic_sweep(tmp_path / "s.h5", rates, [0.0, 1.0], [-1.0, 0.0], n=2)
    with h5py.File(tmp_path / "s.h5") as f:
        assert f.attrs["format"] == "stiffrl-results" and f.attrs["schema_version"] == 1
        assert f.attrs["kind"] == "sweep" and f.attrs["episodes_per_cell"] == 2
        g = f["grid"]
        assert g["success_rate"].shape == (2, 2) and g["x_mm"][()].tolist() == [0.0, 1.0]
        np.testing.assert_array_equal(g["success_rate"][()], rates)
        assert g["episodes"][()].tolist() == [[2, 2], [0, 2]]
        assert g["episodes"].dtype == np.int32
        t = g["mean_time_s"][()]
        assert np.isnan(t[1, 0]) and np.isnan(t[1, 1]) and t[0, 1] == pytest.approx(1.8 + 0.5 * 0.12)
        assert f["summary"]["cell_iy"][()].tolist() == [0, 0, 0, 0, 1, 1]
        assert f["summary"]["episode_index"][()].tolist() == [0, 1, 2, 3, 6, 7]
    assert len(read_results(tmp_path / "s.h5").episodes) == 6  # also an ordinary results file
    synthetic_results(tmp_path / "r.h5", n=2)
    with pytest.raises(ResultsFileError, match="a evaluate results file; expected sweep"):
        read_sweep(tmp_path / "r.h5")


# ---------------------------------------------------------------------------------------- sweeps
def test_sweep_plan_indexes_and_seeds_cells() -> None:
    plan = ev.SweepPlan((-1.0, 0.0, 1.0), (0.0, 2.0), 3, seed=7, options={"tilt_deg": 1.0})
    assert plan.cells == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]
    jobs = plan.jobs([(1, 2)])
    assert [j.index for j in jobs] == [15, 16, 17]
    assert [j.seed for j in jobs] == [ro.episode_seed(7, i) for i in (15, 16, 17)]
    assert jobs[0].options == {"tilt_deg": 1.0, "offset_mm": (1.0, 2.0)}
    assert plan.cell_of(16) == (1, 2) and plan.cell_of(2) == (0, 0) and plan.cell_of(3) == (0, 1)


def _fake_run_episodes(calls: list[list[int]], stop_after: int | None = None) -> Any:
    """A stand-in for rollout.run_episodes: success iff the start offset's x ≥ 0; may 'Ctrl-C'."""

    def run(task: Any, policy: str, jobs: Any, workers: int = 1, record: bool = False, on_result: Any = None):
        calls.append([j.index for j in jobs])
        out: list[EpisodeRecord] = []
        for j in jobs:
            if stop_after is not None and len(out) == stop_after:
                exc = KeyboardInterrupt()
                exc.partial = list(out)  # type: ignore[attr-defined]
                raise exc
            x, y = j.options["offset_mm"]
            ok = x >= 0
            summary = {
                "success": ok,
                "failure_reason": None if ok else "timeout",
                "steps": 3,
                "execution_time_s": 1.0 + x if ok else None,
                "offset_mm": [x, y],
                "episode_seed": j.seed,
                "index": j.index,
            }
            rec = EpisodeRecord(summary, np.array([0, 1, 2], dtype=np.int16))
            out.append(rec)
            if on_result:
                on_result(rec)
        return out

    return run


def test_interrupted_sweep_keeps_complete_cells_and_resume_runs_only_the_rest(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    task = load_task(TASKS / "peg.yaml")
    plan = ev.SweepPlan((-1.0, 0.0, 1.0), (0.0, 1.0), 2, seed=3)
    attrs = {"task_yaml": task.to_yaml(), "policy": "oracle", "seed": 3, "reset_options": "{}"}

    def save_to(path: Path) -> Any:
        return lambda recs: write_sweep(path, Sweep(attrs, np.array(plan.x_mm), np.array(plan.y_mm), 2, recs))

    calls: list[list[int]] = []
    monkeypatch.setattr(ro, "run_episodes", _fake_run_episodes(calls))
    full = ev.run_sweep(task, "oracle", plan, 1, save=save_to(tmp_path / "full.h5"))
    assert [r.summary["episode_index"] for r in full] == list(range(12))

    calls.clear()
    monkeypatch.setattr(ro, "run_episodes", _fake_run_episodes(calls, stop_after=5))
    with pytest.raises(KeyboardInterrupt) as info:
        ev.run_sweep(task, "oracle", plan, 1, save=save_to(tmp_path / "part.h5"))
    assert len(info.value.partial) == 4  # type: ignore[attr-defined]
    part = read_sweep(tmp_path / "part.h5")
    assert part.grids()["episodes"].tolist() == [[2, 2, 0], [0, 0, 0]]  # the half-done third cell is dropped

    calls.clear()
    monkeypatch.setattr(ro, "run_episodes", _fake_run_episodes(calls))
    assert ev.resume_mismatch(part, attrs, plan) is None
    resumed = ev.run_sweep(task, "oracle", plan, 1, done=part.episodes, save=save_to(tmp_path / "part.h5"))
    assert calls == [list(range(4, 12))]
    a, b = read_sweep(tmp_path / "full.h5"), read_sweep(tmp_path / "part.h5")
    np.testing.assert_array_equal(a.grids()["success_rate"], b.grids()["success_rate"])
    assert _rows(a.episodes) == _rows(b.episodes)
    assert len(resumed) == 12

    calls.clear()
    ev.run_sweep(task, "oracle", plan, 1, done=b.episodes)
    assert calls == []  # nothing left to run


def test_resume_mismatch_names_what_differs(tmp_path: Path) -> None:
    sweep = synthetic_sweep(tmp_path / "s.h5", np.ones((1, 2)), [0.0, 1.0], [0.0], n=2)
    existing = read_sweep(tmp_path / "s.h5")
    attrs = {**sweep.attrs, "reset_options": existing.attrs.get("reset_options")}
    plan = ev.SweepPlan((0.0, 1.0), (0.0,), 2, seed=0)
    existing.attrs["reset_options"] = "{}"
    attrs["reset_options"] = "{}"
    assert ev.resume_mismatch(existing, attrs, plan) is None
    assert "policy" in ev.resume_mismatch(existing, {**attrs, "policy": "oracle"}, plan)
    assert "seed" in ev.resume_mismatch(existing, {**attrs, "seed": 1}, plan)
    assert "task" in ev.resume_mismatch(existing, {**attrs, "task_yaml": "x"}, plan)
    assert "grid" in ev.resume_mismatch(existing, attrs, ev.SweepPlan((0.0, 1.5), (0.0,), 2, 0))
    assert "episodes per cell" in ev.resume_mismatch(existing, attrs, ev.SweepPlan((0.0, 1.0), (0.0,), 3, 0))
    assert "tilt" in ev.resume_mismatch(existing, {**attrs, "reset_options": '{"tilt_deg": 2}'}, plan)


# ----------------------------------------------------------------------------------- the commands
def test_evaluate_writes_traces_and_prints_rollouts_summary(tmp_path: Path) -> None:
    out = tmp_path / "e.h5"
    res = runner.invoke(
        app,
        ["evaluate", SMOKE, "--policy", "fixed:K4", "--episodes", "1", "--workers", "1", "--out", str(out),
         "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    data = _json(res.output)
    r = read_results(out)
    assert r.attrs["kind"] == "evaluate" and r.attrs["workers"] == 1
    assert r.attrs["cpu_kernels"] == kernel_report()  # the numerical kernels it ran (reproducible.py)
    again = json.loads(json.dumps(ro.summarise(r.episodes)))
    assert {k: v for k, v in data.items() if k != "results"} == {
        k: v for k, v in again.items() if k != "results"
    }
    assert set(data["results"][0]) >= {"success", "failure_reason", "execution_time_s", "peak_force_N"}
    (ep,) = r.episodes
    assert ep.traces is not None and ep.traces["tip_pos"].shape[1] == 3
    res = runner.invoke(
        app,
        ["evaluate", SMOKE, "--policy", "fixed:K4", "--episodes", "1", "--workers", "1", "--out", str(out)],
    )
    assert res.exit_code == 0, res.output
    for needle in ("success", "median", "search time", "insertion time", "peak |F|", "peak |τ|", "failed: "):
        assert needle in res.output, needle


def test_evaluate_ctrl_c_saves_the_finished_episodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[list[int]] = []
    monkeypatch.setattr(ro, "run_episodes", _fake_run_episodes(calls, stop_after=2))
    out = tmp_path / "e.h5"
    res = runner.invoke(
        app,
        ["evaluate", SMOKE, "--policy", "oracle", "--episodes", "5", "--offset-mm", "1", "0", "--out",
         str(out)],
    )  # fmt: skip
    assert res.exit_code == 130, res.output
    assert "2 finished episodes saved" in res.output
    r = read_results(out)
    assert len(r.episodes) == 2 and r.attrs["interrupted"]
    assert calls == [[0, 1, 2, 3, 4]]
    assert r.attrs["workers"] == ro.default_workers()  # workers default to the usable CPUs


def test_sweep_offsets_resume_equals_an_uninterrupted_sweep(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args = ["sweep-offsets", SMOKE, "--policy", "oracle", "--x-mm", "-0.3:0:0.3", "--y-mm", "0.3",
            "--episodes-per-cell", "1", "--seed", "4", "--workers", "1"]  # fmt: skip
    full = tmp_path / "full.h5"
    res = runner.invoke(app, [*args, "--out", str(full), "--json"])
    assert res.exit_code == 0, res.output
    data = _json(res.output)
    assert data["x_mm"] == [-0.3, 0.0] and data["y_mm"] == [0.3]
    assert data["episodes"] == [[1, 1]]
    assert (tmp_path / "full.png").stat().st_size > 5000  # the heatmap, next to the file by default
    a = read_sweep(full)
    assert a.attrs["kind"] == "sweep"
    np.testing.assert_array_equal(np.nan_to_num(a.grids()["success_rate"], nan=-1), np.nan_to_num(
        np.array(data["success_rate"], dtype=float), nan=-1))  # fmt: skip
    assert a.episodes[1].summary["offset_mm"] == [0.0, 0.3]

    part = tmp_path / "part.h5"
    write_sweep(part, Sweep(a.attrs, a.x_mm, a.y_mm, 1, a.episodes[1:]))  # only the second cell done
    seen: list[list[int]] = []
    real = ro.run_episodes

    def counting(task: Any, policy: str, jobs: Any, **kw: Any) -> Any:
        seen.append([j.index for j in jobs])
        return real(task, policy, jobs, **kw)

    monkeypatch.setattr(ro, "run_episodes", counting)
    res = runner.invoke(app, [*args, "--out", str(part), "--png", str(tmp_path / "p.png"), "--resume"])
    assert res.exit_code == 0, res.output
    assert seen == [[0]]
    assert "resumed: 1 cells" in res.output
    b = read_sweep(part)
    assert _rows(a.episodes) == _rows(b.episodes)
    assert [e.actions.tolist() for e in a.episodes] == [e.actions.tolist() for e in b.episodes]
    seen.clear()
    res = runner.invoke(app, [*args, "--out", str(part), "--resume", "--json"])
    assert res.exit_code == 0 and seen == []
    res = runner.invoke(app, [*args[:-2], "--workers", "1", "--seed", "5", "--out", str(part), "--resume"])
    _one_error_line(res, "--resume", str(part), "seed differs")


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--x-mm", "1:0:0.5", "--y-mm", "0"], ["--x-mm", "START must not exceed STOP"]),
        (["--x-mm", "0", "--y-mm", "0:1"], ["--y-mm", "not a range"]),
        (["--x-mm", "-3:-1:0", "--y-mm", "0"], ["--x-mm '-3:-1:0'", "STEP must be positive"]),  # no emoji
        (["--y-mm", "0"], ["--x-mm", "required"]),
        (["--x-mm", "0", "--y-mm", "0", "--policy", "fixed:K9"], ["--policy", "K9"]),
    ],
)
def test_sweep_offsets_bad_options_exit_2(tmp_path: Path, extra: list[str], needles: list[str]) -> None:
    args = ["sweep-offsets", SMOKE, "--out", str(tmp_path / "g.h5")]
    if "--policy" not in extra:
        args += ["--policy", "oracle"]
    _one_error_line(runner.invoke(app, [*args, *extra]), *needles)
    assert not (tmp_path / "g.h5").exists()


def test_sweep_resume_refuses_a_file_of_another_kind(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "e.h5", n=1)
    res = runner.invoke(
        app,
        ["sweep-offsets", SMOKE, "--policy", "oracle", "--x-mm", "0", "--y-mm", "0", "--out",
         str(tmp_path / "e.h5"), "--resume"],
    )  # fmt: skip
    _one_error_line(res, "--resume", "e.h5", "expected sweep")


def test_histogram_command(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "a.h5", n=6, align=True)
    synthetic_results(tmp_path / "b.h5", n=3)
    out = tmp_path / "h.png"
    res = runner.invoke(
        app,
        [
            "histogram",
            str(tmp_path / "a.h5"),
            str(tmp_path / "b.h5"),
            "--labels",
            "gear,peg",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "gear: 4/6 successful" in res.output and "alignment" in res.output
    assert out.stat().st_size > 5000
    res = runner.invoke(app, ["histogram", str(tmp_path / "a.h5"), "--overlay"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "a-hist.png").is_file()


def test_plot_commands(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "a.h5", n=3)
    res = runner.invoke(app, ["plot", "response", str(tmp_path / "a.h5"), "--episode", "2"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "a-response-2.png").stat().st_size > 5000
    res = runner.invoke(app, ["plot", "actions", str(tmp_path / "a.h5"), "--json"])
    assert res.exit_code == 0, res.output
    data = _json(res.output)
    assert data["capture_radius_mm"] == 0.5 and data["episodes"] == 3
    assert set(data["regions"]) == set(an.REGIONS)
    assert sum(sum(c.values()) for c in data["regions"].values()) == data["steps"] == 30 + 33 + 36
    res = runner.invoke(app, ["plot", "actions", str(tmp_path / "a.h5"), "--capture-radius-mm", "1"])
    assert res.exit_code == 0, res.output
    assert "over the hole" in res.output and (tmp_path / "a-actions.png").is_file()


def _bad_files(tmp_path: Path) -> dict[str, Path]:
    text = tmp_path / "t.h5"
    text.write_text("not hdf5")
    other = tmp_path / "o.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something-else"
    newer = tmp_path / "v9.h5"
    synthetic_results(newer, n=1)
    with h5py.File(newer, "a") as f:
        f.attrs["schema_version"] = 9
    log = tmp_path / "train.h5"
    TrainLog(n_actions=4).write(log, {"task_name": "x"})
    return {
        "no such file": tmp_path / "missing.h5",
        "not an HDF5 file": text,
        "not a stiffrl results file": other,
        "schema version 9": newer,
        "not a stiffrl results file ": log,
    }


@pytest.mark.parametrize("cmd", [["histogram"], ["plot", "response"], ["plot", "actions"]])
def test_bad_results_files_exit_2_with_one_line(tmp_path: Path, cmd: list[str]) -> None:
    for why, path in _bad_files(tmp_path).items():
        res = runner.invoke(app, [*cmd, str(path), "--out", str(tmp_path / "x.png")])
        _one_error_line(res, str(path), why.strip())
    assert not (tmp_path / "x.png").exists()


def test_plot_errors_exit_2_with_one_line(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "a.h5", n=2)
    synthetic_results(tmp_path / "n.h5", n=2, traces=False)
    a, n = str(tmp_path / "a.h5"), str(tmp_path / "n.h5")
    _one_error_line(runner.invoke(app, ["plot", "response", a, "--episode", "2"]), a, "no episode 2", "0–1")
    _one_error_line(runner.invoke(app, ["plot", "response", a, "--episode", "-1"]), "no episode -1")
    _one_error_line(runner.invoke(app, ["plot", "response", n, "--episode", "1"]), n, "no traces")
    _one_error_line(runner.invoke(app, ["plot", "actions", n]), n, "no episode has traces")
    _one_error_line(runner.invoke(app, ["plot", "actions", a, "--frame", "robot"]), "--frame")
    _one_error_line(
        runner.invoke(app, ["histogram", a, n, "--labels", "x"]), "--labels", "2 non-empty labels"
    )
    bad_task = tmp_path / "b.h5"
    synthetic_results(bad_task, n=1)
    with h5py.File(bad_task, "a") as f:
        f.attrs["task_yaml"] = "name: x\n"
    _one_error_line(runner.invoke(app, ["plot", "actions", str(bad_task)]), "b.h5 (task_yaml)")
    assert read_attrs(tmp_path / "a.h5")["kind"] == "evaluate"


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--out", "x.h5"], ["--policy", "required"]),
        (["--policy", "oracle"], ["--out", "required"]),
        (["--policy", "bogus", "--out", "x.h5"], ["--policy", "unknown policy"]),
        (["--policy", "missing/best.pt", "--out", "x.h5"], ["no such policy file"]),
        (["--policy", "oracle", "--out", "x.h5", "--tilt-deg", "45"], ["--tilt-deg"]),
    ],
)
def test_evaluate_bad_options_exit_2(args: list[str], needles: list[str]) -> None:
    _one_error_line(runner.invoke(app, ["evaluate", SMOKE, *args]), *needles)


@pytest.mark.slow
def test_evaluate_is_identical_for_1_and_2_workers(tmp_path: Path) -> None:
    """Episode i is seeded from (seed, i): 1 and 2 worker processes write the same episodes and traces."""
    outs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}.h5"
        res = runner.invoke(
            app,
            ["evaluate", SMOKE, "--policy", "random", "--episodes", "2", "--seed", "3", "--workers",
             str(workers), "--out", str(out)],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
        outs.append(read_results(out))
    a, b = outs
    for ea, eb in zip(a.episodes, b.episodes, strict=True):
        assert ea.actions.tolist() == eb.actions.tolist()
        assert _rows([ea]) == _rows([eb])
        assert ea.traces is not None and eb.traces is not None and set(ea.traces) == set(eb.traces)
        for name in ea.traces:
            np.testing.assert_array_equal(ea.traces[name], eb.traces[name])
