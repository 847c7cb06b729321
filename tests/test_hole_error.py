"""The hole position error (the paper's x-y stage): config, draws, env, CLI options and sweeps."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yaml
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import HoleErrorDistribution, InitialConfig, TaskError, load_task, task_from_yaml_text
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.experiments import evaluate as ev
from stiffrl.experiments.train import _episode_columns
from stiffrl.io.results import read_sweep

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "tasks"
SMOKE = str(TASKS / "peg-smoke.yaml")
runner = CliRunner()


def _one_error_line(res: object, *needles: str) -> None:
    assert res.exit_code == 2, res.output  # type: ignore[attr-defined]
    lines = [ln for ln in res.output.strip().splitlines() if ln.strip()]  # type: ignore[attr-defined]
    assert len(lines) == 1, res.output  # type: ignore[attr-defined]
    assert "Traceback" not in lines[0]
    for n in needles:
        assert n in lines[0], lines[0]


# ------------------------------------------------------------------------------------- config
def test_the_legacy_jitter_is_a_square_hole_error() -> None:
    init = InitialConfig.model_validate({"hole_jitter_mm": 0.7})
    assert init.hole_error.distribution == "square" and init.hole_error.half_width_mm == 0.7
    # the old key replaces a hole_error inherited from the file it extends
    init = InitialConfig.model_validate(
        {"hole_error": {"distribution": "disc", "radius_mm": 3.0}, "hole_jitter_mm": 0.0}
    )
    assert init.hole_error.distribution == "square" and init.hole_error.half_width_mm == 0.0
    # and draws exactly what the old rng.uniform(-J, J, 2) drew
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    np.testing.assert_array_equal(init.hole_error.draw(a), b.uniform(-0.0, 0.0, 2))
    sq = HoleErrorDistribution(distribution="square", half_width_mm=0.5)
    np.testing.assert_array_equal(sq.draw(a), b.uniform(-0.5, 0.5, 2))


def test_a_disc_error_stays_in_its_disc_and_fills_it() -> None:
    d = HoleErrorDistribution(distribution="disc", radius_mm=3.0, center_mm=(1.0, -1.0))
    rng = np.random.default_rng(0)
    e = np.array([d.draw(rng) for _ in range(4000)]) - np.array([1.0, -1.0])
    r = np.hypot(e[:, 0], e[:, 1])
    assert r.max() <= 3.0 + 1e-12
    # uniform in area: half the draws within r/√2, and every quadrant about a quarter
    assert abs(np.mean(r < 3.0 / math.sqrt(2.0)) - 0.5) < 0.03
    for sx in (1, -1):
        for sy in (1, -1):
            assert abs(np.mean((sx * e[:, 0] > 0) & (sy * e[:, 1] > 0)) - 0.25) < 0.03
    assert d.max_mm == 4.0


def test_an_edge_share_trains_the_outer_band_that_often_and_leaves_the_square_alone() -> None:
    sq = HoleErrorDistribution(distribution="square", half_width_mm=3.5, center_mm=(0.5, -1.0))
    edge = sq.model_copy(update={"edge_probability": 0.4, "edge_band_mm": 1.0})
    # the uniform draw comes first: without the share the stream is the square's alone
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    np.testing.assert_array_equal(sq.draw(a), b.uniform(-3.5, 3.5, 2) + np.array([0.5, -1.0]))
    # replayed by hand: per axis, below p the error is the band's, at either sign
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    for _ in range(200):
        got = edge.draw(a) - np.array([0.5, -1.0])
        uni = b.uniform(-3.5, 3.5, 2)
        pick, u = b.uniform(0.0, 1.0, (2, 2))
        for k in range(2):
            if pick[k] < 0.4:
                sign, frac = (-1.0, 2 * u[k]) if u[k] < 0.5 else (1.0, 2 * u[k] - 1)
                assert got[k] == pytest.approx(sign * (2.5 + frac))
            else:
                assert got[k] == pytest.approx(uni[k], abs=1e-12)
    rng = np.random.default_rng(0)
    e = np.abs(np.array([edge.draw(rng) for _ in range(8000)]) - np.array([0.5, -1.0]))
    assert e.max() <= 3.5
    # the band |e| >= 2.5 holds p + (1 - p) w / h of each axis' draws: 0.4 + 0.6 / 3.5 = 0.571
    for k in range(2):
        assert abs(np.mean(e[:, k] >= 2.5) - (0.4 + 0.6 / 3.5)) < 0.02
    # and the two axes are drawn independently
    both = np.mean((e[:, 0] >= 2.5) & (e[:, 1] >= 2.5))
    assert abs(both - (0.4 + 0.6 / 3.5) ** 2) < 0.02
    assert edge.max_mm == sq.max_mm


@pytest.mark.parametrize(
    ("initial", "needle"),
    [
        ({"hole_error": {"distribution": "disc", "half_width_mm": 1.0}}, "disc takes radius_mm"),
        ({"hole_error": {"distribution": "square", "radius_mm": 1.0}}, "square takes half_width_mm"),
        ({"hole_error": {"distribution": "ring", "radius_mm": 1.0}}, "initial.hole_error.distribution"),
        ({"hole_error": {"distribution": "square", "half_width_mm": -1.0}}, "half_width_mm"),
        ({"hole_error": {"edge_probability": 0.4}}, "come together"),
        ({"hole_error": {"edge_band_mm": 1.0}}, "come together"),
        ({"hole_error": {"edge_probability": 1.0, "edge_band_mm": 1.0}}, "edge_probability"),
        ({"hole_error": {"edge_probability": 0.4, "edge_band_mm": 4.0}}, "exceeds half_width_mm"),
        ({"hole_error": {"edge_probability": 0.4, "edge_band_mm": 0.0}}, "edge_band_mm"),
        (
            {
                "hole_error": {
                    "distribution": "disc",
                    "radius_mm": 3.0,
                    "edge_probability": 0.4,
                    "edge_band_mm": 1.0,
                }
            },
            "for distribution square",
        ),
        ({"tilt_deg": [2.0, 0.0]}, "must not exceed"),
        ({"tilt_deg": 2.0, "tilt_upright_probability": 0.3}, "containing 0°"),
        ({"tilt_deg": [0.5, 2.0], "tilt_upright_probability": 0.3}, "containing 0°"),
        ({"tilt_upright_probability": 1.0}, "initial.tilt_upright_probability"),
        ({"tilt_upright_probability": 0.0}, "initial.tilt_upright_probability"),
        ({"tilt_deg": 2.0, "tilt_upright_probability": None, "tilt_top_probability": 0.3}, "lo < hi"),
        ({"tilt_deg": [1.0, 1.0], "tilt_upright_probability": None, "tilt_top_probability": 0.3}, "lo < hi"),
        ({"tilt_upright_probability": 0.6, "tilt_top_probability": 0.4}, "sum to less than 1"),
        ({"tilt_top_probability": 1.0}, "initial.tilt_top_probability"),
    ],
)
def test_bad_initial_sections_name_the_field(tmp_path: Path, initial: dict, needle: str) -> None:
    f = tmp_path / "t.yaml"
    f.write_text(yaml.safe_dump({"extends": str(TASKS / "peg.yaml"), "initial": initial}))
    with pytest.raises(TaskError) as info:
        load_task(f)
    msg = str(info.value)
    assert "\n" not in msg and str(f) in msg and needle in msg, msg


def test_a_variant_switching_to_a_disc_does_not_inherit_the_square(tmp_path: Path) -> None:
    f = tmp_path / "t.yaml"
    disc = {"hole_error": {"distribution": "disc", "radius_mm": 3.0}}
    f.write_text(yaml.safe_dump({"extends": str(TASKS / "peg.yaml"), "initial": disc}))
    err = load_task(f).initial.hole_error
    assert (err.distribution, err.radius_mm, err.half_width_mm) == ("disc", 3.0, None)


def test_the_default_task_round_trips_and_draws_tilts_in_its_range() -> None:
    task = load_task(TASKS / "peg.yaml")
    again = task_from_yaml_text(task.to_yaml(), "peg")
    assert again == task
    init = task.initial
    assert init.hole_error.max_mm >= 3.0  # the paper's stage errors, up to ±3 mm on both axes
    assert isinstance(init.tilt_deg, tuple) and init.tilt_deg[0] <= 0.0 and init.tilt_deg[1] >= 2.0
    rng = np.random.default_rng(1)
    tilts = [init.draw_tilt(rng) for _ in range(200)]
    assert min(tilts) >= init.tilt_deg[0] and max(tilts) <= init.tilt_deg[1]
    assert np.ptp(tilts) > 1.5


def test_an_upright_share_holds_that_fraction_at_zero_and_draws_the_rest_from_the_range() -> None:
    init = InitialConfig.model_validate({"tilt_deg": [0.0, 2.0], "tilt_upright_probability": 0.3})
    rng = np.random.default_rng(3)
    tilts = np.array([init.draw_tilt(rng) for _ in range(4000)])
    upright = tilts == 0.0
    assert abs(upright.mean() - 0.3) < 0.025
    rest = tilts[~upright]
    assert rest.min() > 0.0 and rest.max() <= 2.0
    assert abs(np.mean(rest < 1.0) - 0.5) < 0.03  # the rest uniform over the range
    # each draw is u, then the range's uniform only when u ≥ p: replayed by hand
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(50):
        u = b.uniform()
        assert init.draw_tilt(a) == (0.0 if u < 0.3 else b.uniform(0.0, 2.0))
    # without it the range's draw is the only one: every earlier task's stream is as it was
    plain = InitialConfig.model_validate({"tilt_deg": [0.0, 2.0]})
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    assert [plain.draw_tilt(a) for _ in range(20)] == [b.uniform(0.0, 2.0) for _ in range(20)]


def test_a_top_share_holds_the_range_top_and_composes_with_the_upright_share() -> None:
    both = {"tilt_deg": [0.0, 2.0], "tilt_upright_probability": 0.3, "tilt_top_probability": 0.2}
    init = InitialConfig.model_validate(both)
    rng = np.random.default_rng(4)
    tilts = np.array([init.draw_tilt(rng) for _ in range(5000)])
    assert abs(np.mean(tilts == 0.0) - 0.3) < 0.025
    assert abs(np.mean(tilts == 2.0) - 0.2) < 0.025
    rest = tilts[(tilts > 0.0) & (tilts < 2.0)]
    assert abs(rest.size / tilts.size - 0.5) < 0.025
    assert abs(np.mean(rest < 1.0) - 0.5) < 0.04  # the rest uniform over the range
    # one u per draw: [0, p) upright, [p, p + q) the top, else the range's uniform; replayed by hand
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(60):
        u = b.uniform()
        want = 0.0 if u < 0.3 else 2.0 if u < 0.5 else b.uniform(0.0, 2.0)
        assert init.draw_tilt(a) == want
    # the top share alone, on a range that does not start at 0°
    top = InitialConfig.model_validate({"tilt_deg": [0.5, 1.5], "tilt_top_probability": 0.4})
    a, b = np.random.default_rng(2), np.random.default_rng(2)
    for _ in range(60):
        u = b.uniform()
        assert top.draw_tilt(a) == (1.5 if u < 0.4 else b.uniform(0.5, 1.5))


# ---------------------------------------------------------------------------------------- env
def test_the_hole_error_moves_the_true_hole_and_not_the_observation() -> None:
    env = InsertionEnv(TASKS / "peg.yaml", diagnostics=False)
    try:
        seen = []
        for err in ((0.0, 0.0), (2.5, -1.5), (-3.0, 3.0)):
            obs, info = env.reset(seed=11, options={"hole_error_mm": err, "tilt_deg": 0.0})
            cell = env.episode.cell
            pos, _ = p.getBasePositionAndOrientation(cell.fixture, physicsClientId=cell.client)
            seen.append((obs, np.asarray(pos) / cell.units.length, info["hole_error_m"]))
        base_obs, base_pos, _ = seen[0]
        for (obs, pos, reported), err in zip(seen[1:], ((2.5, -1.5), (-3.0, 3.0)), strict=True):
            np.testing.assert_array_equal(obs, base_obs)  # the error is never observed
            moved = (pos - base_pos) * 1e3  # mm
            np.testing.assert_allclose(moved[:2], err, atol=1e-9)
            assert abs(moved[2]) < 1e-9
            np.testing.assert_allclose(np.asarray(reported) * 1e3, err, atol=1e-12)
        # the start is at the task's offset from the *believed* hole whatever the error
        tip = env.episode.tip - env.episode.nominal_hole
        np.testing.assert_allclose(tip[:2], (-3e-3, 3e-3), atol=5e-6)
    finally:
        env.close()


def test_the_info_and_the_training_log_report_the_episodes_tilt(tmp_path: Path) -> None:
    f = tmp_path / "t.yaml"
    upright = {"tilt_deg": [0.0, 2.0], "tilt_upright_probability": 0.5}
    f.write_text(yaml.safe_dump({"extends": str(TASKS / "peg.yaml"), "initial": upright}))
    env = InsertionEnv(f, diagnostics=False)
    try:
        _, info = env.reset(seed=3, options={"tilt_deg": 1.25})
        assert info["tilt_deg"] == pytest.approx(1.25, abs=1e-12)
        assert _episode_columns(info)["tilt_deg"] == info["tilt_deg"]  # train.h5's column
        tilts = [env.reset(seed=s)[1]["tilt_deg"] for s in range(8)]
    finally:
        env.close()
    # drawn: exactly upright, or from the range (where 0° itself has probability zero)
    assert all(t == 0.0 or 0.0 < t <= 2.0 for t in tilts), tilts
    assert 0.0 in tilts and any(t > 0.0 for t in tilts), tilts
    assert math.isnan(_episode_columns({})["tilt_deg"])  # an env that does not say


def test_without_an_option_the_error_comes_from_the_tasks_distribution() -> None:
    env = InsertionEnv(TASKS / "peg.yaml", diagnostics=False)
    try:
        e = np.array([env.reset(seed=seed)[1]["hole_error_m"] for seed in range(6)]) * 1e3
        h = env.task.initial.hole_error.half_width_mm
        assert np.all(np.abs(e) <= h) and np.ptp(e) > 1.0
    finally:
        env.close()


# ---------------------------------------------------------------------------------------- CLI
@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--hole-error-mm", "nan", "0"], ["--hole-error-mm", "finite"]),
        (["--hole-error-mm", "9", "0"], ["--hole-error-mm", "lateral_limit_mm"]),
        (["--hole-error-mm", "1"], ["--hole-error-mm"]),
    ],
)
@pytest.mark.parametrize("command", ["rollout", "evaluate"])
def test_bad_hole_errors_exit_2_with_one_line(
    tmp_path: Path, command: str, extra: list[str], needles: list[str]
) -> None:
    args = [command, SMOKE, "--policy", "oracle", "--out", str(tmp_path / "r.h5"), *extra]
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    for n in needles:
        assert n in res.output
    assert not (tmp_path / "r.h5").exists()


def test_rollout_runs_at_the_given_hole_error(tmp_path: Path) -> None:
    out = tmp_path / "r.h5"
    args = ["rollout", SMOKE, "--policy", "oracle", "--seed", "3", "--out", str(out), "--no-traces"]
    res = runner.invoke(app, [*args, "--hole-error-mm", "0.2", "-0.1", "--json"])
    assert res.exit_code == 0, res.output
    row = json.loads(res.output[res.output.index("{") :])["results"][0]
    assert row["hole_error_mm"] == pytest.approx([0.2, -0.1], abs=1e-12)


def test_results_record_where_the_tip_ended_from_the_true_hole(tmp_path: Path) -> None:
    """`end_tip_mm`: the part's tip at the episode's end, from the true hole's top centre — the 1 kHz
    trace's last sample (the tip from the true hole). A success ends inside the success criterion,
    the smoke task's short oracle episode on the hole's axis part-way down the bore, K4 beside the
    hole on the top face."""
    from stiffrl.io.results import read_results

    def episode(task: str, policy: str, error: tuple[str, str]) -> dict:
        out = tmp_path / "r.h5"
        args = [
            "rollout",
            task,
            "--seed",
            "3",
            "--out",
            str(out),
            "--policy",
            policy,
            "--hole-error-mm",
            *error,
        ]
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output
        (ep,) = read_results(out).episodes
        assert ep.traces is not None
        assert ep.summary["end_tip_mm"] == pytest.approx(ep.traces["part_tip_pos"][-1] * 1e3, abs=1e-9)
        return ep.summary

    term = load_task(TASKS / "peg.yaml").termination
    row = episode(str(TASKS / "peg.yaml"), "oracle", ("0", "0"))
    x, y, z = row["end_tip_mm"]
    assert row["success"] and math.hypot(x, y) <= term.success_lateral_mm and z <= -term.success_depth_mm
    smoke = load_task(SMOKE).termination
    row = episode(SMOKE, "oracle", ("0.1", "-0.1"))  # 1.2 s: not yet at the success depth
    x, y, z = row["end_tip_mm"]
    assert row["failure_reason"] == "timeout"
    assert math.hypot(x, y) < 0.1 and -smoke.success_depth_mm < z < -1.0
    row = episode(SMOKE, "fixed:K4", ("3", "0"))  # no slide toward a hole 3.3 mm away: the top face
    x, y, z = row["end_tip_mm"]
    assert row["failure_reason"] == "timeout" and math.hypot(x, y) > 2.0 and abs(z) < 0.01


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--vary", "tilt"], ["--vary 'tilt'", "start, hole"]),
        (["--vary", "hole", "--hole-error-mm", "0", "0"], ["--hole-error-mm", "--vary hole"]),
        (["--vary", "start", "--offset-mm", "0", "0"], ["--offset-mm", "--vary start"]),
        (["--vary", "hole", "--x-mm", "-9:0:1"], ["--x-mm", "lateral_limit_mm"]),
    ],
)
def test_sweep_vary_bad_options_exit_2(tmp_path: Path, extra: list[str], needles: list[str]) -> None:
    args = ["sweep-offsets", SMOKE, "--policy", "oracle", "--out", str(tmp_path / "g.h5")]
    if "--x-mm" not in extra:
        args += ["--x-mm", "0"]
    _one_error_line(runner.invoke(app, [*args, "--y-mm", "0", *extra]), *needles)
    assert not (tmp_path / "g.h5").exists()


def test_a_hole_sweep_records_what_it_varied(tmp_path: Path) -> None:
    out = tmp_path / "h.h5"
    args = ["sweep-offsets", SMOKE, "--policy", "oracle", "--vary", "hole", "--x-mm", "-0.2:0:0.2",
            "--y-mm", "0.1", "--episodes-per-cell", "1", "--seed", "2", "--workers", "1"]  # fmt: skip
    res = runner.invoke(app, [*args, "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output[res.output.index("{") :])
    assert data["vary"] == "hole"
    sweep = read_sweep(out)
    assert sweep.attrs["vary"] == "hole" and sweep.vary == "hole"
    start = list(load_task(SMOKE).initial.offset.center_mm)
    for ep, x in zip(sweep.episodes, (-0.2, 0.0), strict=True):
        assert ep.summary["hole_error_mm"] == pytest.approx([x, 0.1], abs=1e-12)
        assert ep.summary["offset_mm"] == pytest.approx(start, abs=1e-12)  # the start stays the task's
    # resuming it as a start sweep is refused, in one line
    res = runner.invoke(app, [*args[:5], "start", *args[6:], "--out", str(out), "--resume"])
    _one_error_line(res, "--resume", "varies the hole")
    # the heatmap says what was varied (labels and title)
    fig = __import__("stiffrl.plots", fromlist=["x"]).sweep_heatmap_figure(sweep)
    ax = fig.axes[0]
    assert "hole error" in ax.get_xlabel() and "hole error" in ax.get_title()


def test_a_start_sweep_is_still_the_default_and_says_so(tmp_path: Path) -> None:
    plan = ev.SweepPlan((0.0,), (1.0,), 1, seed=0)
    assert plan.vary == "start" and "offset_mm" in plan.jobs(plan.cells)[0].options
    hole = ev.SweepPlan((0.0,), (1.0,), 1, seed=0, options={"offset_mm": (-1.0, 1.0)}, vary="hole")
    assert hole.jobs(hole.cells)[0].options == {"offset_mm": (-1.0, 1.0), "hole_error_mm": (0.0, 1.0)}
    with pytest.raises(ValueError, match="vary"):
        ev.SweepPlan((0.0,), (1.0,), 1, seed=0, vary="tilt")


# ------------------------------------------------------------------------------- cell jitter
def test_cell_jitter_draws_each_episode_about_its_cell_centre() -> None:
    xs, ys = (-1.0, 0.0, 1.0), (0.0, 2.0)
    plan = ev.SweepPlan(xs, ys, 10, seed=4, options={"tilt_deg": 2.0}, vary="hole", jitter_mm=0.4)
    jobs = plan.jobs(plan.cells)
    for job in jobs:
        iy, ix = plan.cell_of(job.index)
        e = np.asarray(job.options["hole_error_mm"])
        assert np.all(np.abs(e - (xs[ix], ys[iy])) <= 0.4 + 1e-12)
        assert -1.0 <= e[0] <= 1.0 and 0.0 <= e[1] <= 2.0  # never outside the grid's span
        assert job.options["tilt_deg"] == 2.0  # the shared options are kept
    draws = np.array([j.options["hole_error_mm"] for j in jobs if plan.cell_of(j.index) == (0, 1)])
    assert len({tuple(d) for d in draws}) == 10  # a cell's ten episodes differ …
    assert (
        np.ptp(draws[:, 0]) > 0.5 and draws[:, 0].min() < -0.1 < 0.1 < draws[:, 0].max()
    )  # … on both sides in x
    assert np.all(draws[:, 1] >= 0.0) and draws[:, 1].max() > 0.2  # on the grid's edge y = 0: inward only
    corner = np.array([j.options["hole_error_mm"] for j in jobs if plan.cell_of(j.index) == (1, 2)])
    assert np.all(corner[:, 0] <= 1.0) and np.all(corner[:, 1] <= 2.0) and corner[:, 0].min() < 0.8
    # resume-safe: a cell's draws depend only on the episode, not on which cells are run
    assert plan.jobs([(1, 2)]) == [j for j in jobs if plan.cell_of(j.index) == (1, 2)]
    assert (
        ev.SweepPlan(xs, ys, 10, seed=4, vary="hole", jitter_mm=0.4)
        .jobs([(0, 0)])[0]
        .options["hole_error_mm"]
        == jobs[0].options["hole_error_mm"]
    )
    # another seed, other draws; no jitter, the centre exactly
    other = ev.SweepPlan(xs, ys, 10, seed=5, vary="hole", jitter_mm=0.4).jobs([(0, 0)])
    assert other[0].options["hole_error_mm"] != jobs[0].options["hole_error_mm"]
    plain = ev.SweepPlan(xs, ys, 2, seed=4, vary="hole")
    assert [j.options["hole_error_mm"] for j in plain.jobs([(1, 2)])] == [(1.0, 2.0), (1.0, 2.0)]
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="jitter"):
            ev.SweepPlan(xs, ys, 1, seed=0, jitter_mm=bad)


def test_a_jittered_sweep_records_each_episodes_error_and_refuses_another_jitter(tmp_path: Path) -> None:
    out = tmp_path / "j.h5"
    args = ["sweep-offsets", SMOKE, "--policy", "oracle", "--vary", "hole", "--x-mm", "-0.3:0.3:0.6",
            "--y-mm", "0", "--episodes-per-cell", "2", "--seed", "2", "--workers", "1",
            "--out", str(out)]  # fmt: skip
    res = runner.invoke(app, [*args, "--cell-jitter-mm", "0.3", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output[res.output.index("{") :])["cell_jitter_mm"] == 0.3
    sweep = read_sweep(out)
    assert float(sweep.attrs["cell_jitter_mm"]) == 0.3
    errors = [ep.summary["hole_error_mm"] for ep in sweep.episodes]
    plan = ev.SweepPlan((-0.3, 0.3), (0.0,), 2, seed=2, vary="hole", jitter_mm=0.3)
    assert errors == [
        pytest.approx(list(j.options["hole_error_mm"]), abs=1e-12) for j in plan.jobs(plan.cells)
    ]
    assert errors[0] != errors[1] and all(e[1] == 0.0 for e in errors)  # y's span is one value
    assert (
        "±0.3 mm"
        in __import__("stiffrl.plots", fromlist=["x"]).sweep_heatmap_figure(sweep).axes[0].get_title()
    )
    _one_error_line(runner.invoke(app, [*args, "--cell-jitter-mm", "0.2", "--resume"]), "--resume", "±0.3")
    _one_error_line(runner.invoke(app, [*args, "--cell-jitter-mm", "nan"]), "--cell-jitter-mm")
    _one_error_line(runner.invoke(app, [*args, "--cell-jitter-mm", "-1"]), "--cell-jitter-mm")


# ------------------------------------------------------------------ a policy keeps its own scales
def test_a_policy_runs_only_on_a_task_with_its_training_state_scales(tmp_path: Path) -> None:
    from stiffrl.agents.dqn import DQNAgent, PolicyFileError, save_policy
    from stiffrl.experiments.rollout import make_policy

    scaled = load_task(ROOT / "benchmarks" / "peg" / "state-scaled.yaml")  # f^m, tau^m of this cell's contact
    peg = load_task(TASKS / "peg.yaml")  # the paper's f^m, tau^m
    assert scaled.state.force_scale_N != peg.state.force_scale_N
    path = tmp_path / "best.pt"
    save_policy(
        path, DQNAgent(8, 4, scaled.dqn, 0), {"task_name": scaled.name, "task_yaml": scaled.to_yaml()}
    )
    assert make_policy(scaled, str(path)).n_actions == 4  # its own task
    for task in (peg, load_task(TASKS / "peg-soft-rot.yaml")):  # any task with another state: refused
        with pytest.raises(PolicyFileError) as exc:
            make_policy(task, str(path))
        line = str(exc.value)
        assert (
            line.startswith(f"{path}: trained with state.force_scale_N [2.0, 2.0, 10.0]") and "\n" not in line
        )
        assert repr(task.name) in line
    # a file that does not say what it was trained on is not checked (external or older files)
    bare = tmp_path / "bare.pt"
    save_policy(bare, DQNAgent(8, 4, scaled.dqn, 0), {"task_name": "peg"})
    assert make_policy(peg, str(bare)).n_actions == 4
    # and through the CLI: one line, exit 2, nothing written
    res = runner.invoke(
        app,
        [
            "evaluate",
            str(TASKS / "peg.yaml"),
            "--policy",
            str(path),
            "--episodes",
            "1",
            "--out",
            str(tmp_path / "e.h5"),
        ],
    )
    _one_error_line(res, "state.force_scale_N", "'peg'")
    assert not (tmp_path / "e.h5").exists()


def test_sweep_failures_tells_where_a_cells_failures_stopped(tmp_path: Path) -> None:
    """benchmarks/sweep_failures.py: K4 alone 3.3 mm beside the hole stops on the top face."""
    import subprocess
    import sys

    out = tmp_path / "g.h5"
    args = ["sweep-offsets", SMOKE, "--policy", "fixed:K4", "--vary", "hole", "--x-mm", "3", "--y-mm", "0",
            "--episodes-per-cell", "1", "--seed", "2", "--workers", "1", "--out", str(out)]  # fmt: skip
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    script = str(ROOT / "benchmarks" / "sweep_failures.py")
    done = subprocess.run([sys.executable, script, str(out)], capture_output=True, text=True, check=True)
    (row,) = [ln for ln in done.stdout.splitlines() if ln.startswith("| (")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:3] == ["(3, 0)", "0/1", "timeout 1"]
    assert float(cells[3].removesuffix(" mm")) > 2.0 and cells[5] == "1 / 0 / 0"
    bad = subprocess.run([sys.executable, script, str(tmp_path / "none.h5")], capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_an_ensemble_file_sweeps_like_its_policy(tmp_path: Path) -> None:
    """`stiffrl ensemble` of one policy file twice (the mean of equal Q-values) runs sweep-offsets'
    episodes with that policy's actions: the same successes per cell (tasks/peg.yaml: start (−3, +3)
    mm from the believed hole, hole errors (−3, 3) and (0, 3) mm, each ±0.25)."""
    import torch

    from stiffrl.agents.dqn import DQNAgent, save_policy
    from stiffrl.config import DQNConfig
    from stiffrl.io.results import read_sweep

    agent = DQNAgent(8, 4, DQNConfig(hidden=[8]), 5)
    with torch.no_grad():
        list(agent.q.parameters())[-1][3] += 100.0  # the output bias: K4 wins whatever the state
    pol = tmp_path / "p.pt"
    save_policy(pol, agent, {})
    res = runner.invoke(app, ["ensemble", str(pol), str(pol), "--out", str(tmp_path / "e.pt")])
    assert res.exit_code == 0, res.output
    grid = ["--x-mm=-3:0:3", "--y-mm=3:3:1", "--episodes-per-cell", "1", "--cell-jitter-mm", "0.25",
            "--seed", "4", "--tilt-deg", "0", "--workers", "1"]  # fmt: skip
    got = []
    for name in ("p", "e"):
        out = tmp_path / f"s-{name}.h5"
        policy = str(tmp_path / f"{name}.pt")
        res = runner.invoke(app, ["sweep-offsets", str(TASKS / "peg.yaml"), "--policy", policy,
                                  "--vary", "hole", *grid, "--out", str(out)])  # fmt: skip
        assert res.exit_code == 0, res.output
        got.append(read_sweep(out).grids()["successes"].tolist())
    # K4 inserts a hole under the start, not one 4.2 mm away: both outcomes are compared
    assert got[0] == got[1] == [[1, 0]]
