"""The task schema: shipped tasks validate, bad files fail with file, field and reason."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stiffrl.config import TaskError, load_design_spec, load_task
from stiffrl.control.stiffness import action_set

TASKS = Path(__file__).resolve().parents[1] / "tasks"
ALL_TASKS = sorted(TASKS.glob("*.yaml"))
BENCHMARK_TASKS = sorted((TASKS.parent / "benchmarks").rglob("*.yaml"))


@pytest.mark.parametrize("path", ALL_TASKS, ids=lambda p: p.name)
def test_every_shipped_task_validates(path: Path) -> None:
    task = load_task(path)
    assert task.n_actions == len(task.action_names) >= 1
    if task.method == "stiffness":
        assert task.action_names == [name for name, _ in action_set(task.stiffness)]
    assert task.ticks_per_action == round(task.agent.period_ms / task.controller.period_ms)


@pytest.mark.parametrize("path", BENCHMARK_TASKS, ids=lambda p: str(p.relative_to(TASKS.parent)))
def test_every_benchmark_task_validates(path: Path) -> None:
    """The task files the benchmarks' tables were measured with stay loadable as the schema moves."""
    assert load_task(path).n_actions >= 1


def test_the_default_peg_task_has_a_soft_rotational_block_and_the_paper_translational_ones() -> None:
    t = load_task(TASKS / "peg.yaml")
    ks = dict(action_set(t.stiffness))
    np.testing.assert_allclose(np.diag(ks["K4"].base), [300, 300, 800, 0.75, 0.75, 0.75])
    assert t.initial.hole_error.distribution == "square" and t.initial.hole_error.half_width_mm == 3.5
    assert t.initial.tilt_deg == (0.0, 2.0)
    assert t.termination.max_steps == 300  # 6 s since session 20 (4 s in sessions 9-19)
    assert t.initial.tilt_upright_probability == 0.3  # 30 % of the episodes upright since session 20


def test_the_3s_variant_is_the_default_but_for_its_episode_length() -> None:
    """benchmarks/peg/steps150.yaml reproduces the 3 s default the session-6 policies were trained on."""
    default = load_task(TASKS / "peg.yaml").model_dump(mode="json")
    old = load_task(TASKS.parent / "benchmarks" / "peg" / "steps150.yaml").model_dump(mode="json")
    assert old["termination"].pop("max_steps") == 150 and default["termination"].pop("max_steps") == 300
    # the tilt range alone (the default holds 30 % of its episodes upright since session 20)
    assert (
        old["initial"].pop("tilt_upright_probability"),
        default["initial"].pop("tilt_upright_probability"),
    ) == (
        None,
        0.3,
    )
    old.pop("description"), default.pop("description")
    # its policies were the online network's (the default averages since session 15)
    assert (old["dqn"].pop("average_tau"), default["dqn"].pop("average_tau")) == (None, 0.001)
    # one network and ε-greedy (the default learns bootstrapped heads with held random actions since
    # session 20, and keeps its snapshots)
    assert (old["dqn"].pop("bootstrap"), default["dqn"].pop("bootstrap")) == (
        None,
        {"heads": 5, "mask_probability": 1.0},
    )
    assert (old["dqn"].pop("temporal_exploration"), default["dqn"].pop("temporal_exploration")) == (
        None,
        {"mu": 2.0, "max_steps": 10000},
    )
    assert old["dqn"].pop("keep_snapshots") is default["dqn"].pop("keep_snapshots") is True  # files only
    # and the classic DQN loop with γ 0.99, the default's learner until session 10
    assert (old["dqn"].pop("actors"), old["dqn"].pop("pipeline"), old["dqn"].pop("gamma")) == (1, False, 0.99)
    assert (default["dqn"].pop("actors"), default["dqn"].pop("pipeline"), default["dqn"].pop("gamma")) == (
        4,
        True,
        0.995,
    )
    assert old == default


def test_the_default_learns_from_pipelined_rounds_and_the_old_loop_stays_reproducible() -> None:
    """tasks/peg.yaml learns from pipelined rounds of 4 with γ 0.995 (session 10), which is
    benchmarks/peg/pipeline-gamma0995.yaml (where it was measured); actors4-pipeline.yaml is it with
    γ 0.99 and actors1.yaml (session 9's default) the classic loop with γ 0.99; the tasks whose results
    were measured with the classic loop pin it and γ 0.99."""
    bench = TASKS.parent / "benchmarks" / "peg"
    default = load_task(TASKS / "peg.yaml").model_dump(mode="json")
    gamma = load_task(bench / "pipeline-gamma0995.yaml").model_dump(mode="json")
    pipe = load_task(bench / "actors4-pipeline.yaml").model_dump(mode="json")
    classic = load_task(bench / "actors1.yaml").model_dump(mode="json")
    snap = load_task(bench / "snapshots.yaml").model_dump(mode="json")
    average = load_task(bench / "average.yaml").model_dump(mode="json")
    heads = load_task(bench / "temporal-bootstrap.yaml").model_dump(mode="json")
    chosen = load_task(bench / "temporal-bootstrap-upright-6s.yaml").model_dump(mode="json")
    for t in (default, gamma, pipe, classic, snap, average, heads, chosen):
        t.pop("name")
        t.pop("description")
    # session 20 measured the default (since session 20) as temporal-bootstrap-upright-6s.yaml
    assert chosen == default
    # the files measured before it: 4 s episodes, the tilt range alone
    for t in (gamma, pipe, classic, snap, average, heads):
        assert (
            t["termination"].pop("max_steps") == 200 and t["initial"].pop("tilt_upright_probability") is None
        )
    assert default["termination"].pop("max_steps") == 300
    assert default["initial"].pop("tilt_upright_probability") == 0.3
    # session 19 measured the bootstrapped heads with held random actions as temporal-bootstrap.yaml
    assert heads == default
    # the files measured before them keep one network and ε-greedy
    for t in (gamma, pipe, classic, snap, average):
        assert t["dqn"].pop("bootstrap") is None and t["dqn"].pop("temporal_exploration") is None
    assert default["dqn"].pop("bootstrap") == {"heads": 5, "mask_probability": 1.0}
    assert default["dqn"].pop("temporal_exploration") == {"mu": 2.0, "max_steps": 10000}
    # session 15 measured the Polyak-averaged greedy policy as average.yaml (with snapshots); the
    # files measured before it keep the online network (snapshots change no result: files only)
    assert default["dqn"].pop("keep_snapshots") is True
    for t in (gamma, pipe, classic, snap, average):
        t["dqn"].pop("keep_snapshots")
    assert average == default
    for t in (gamma, pipe, classic, snap):
        assert t["dqn"].pop("average_tau") is None
    assert default["dqn"].pop("average_tau") == 0.001
    assert gamma == default
    assert snap == default
    assert (pipe["dqn"].pop("gamma"), default["dqn"].pop("gamma")) == (0.99, 0.995)
    assert pipe == default
    assert (classic["dqn"].pop("actors"), classic["dqn"].pop("pipeline"), classic["dqn"].pop("gamma")) == (
        1,
        False,
        0.99,
    )
    assert (default["dqn"].pop("actors"), default["dqn"].pop("pipeline")) == (4, True)
    assert classic == default
    for name in ("peg-paper-kr50", "gear", "peg-smoke", "peg-omni", "peg-conventional-wide"):
        t = load_task(TASKS / f"{name}.yaml")
        dqn = t.dqn
        assert (dqn.actors, dqn.pipeline, dqn.gamma, dqn.average_tau) == (1, False, 0.99, None), name
        assert (dqn.bootstrap, dqn.temporal_exploration) == (None, None), name
        assert t.initial.tilt_upright_probability is None and t.termination.max_steps < 300, name


def test_the_faithful_task_is_the_zone_file_where_it_was_measured() -> None:
    """tasks/peg-faithful.yaml is benchmarks/penetration/peg-zones-mouth10-ce30.yaml (whose every-tick
    audits docs/physics.md reports) but for its name and description, and tasks/peg.yaml but for its
    physics: a policy trained on the default runs on it."""
    faithful = load_task(TASKS / "peg-faithful.yaml").model_dump(mode="json")
    measured = load_task(
        TASKS.parent / "benchmarks" / "penetration" / "peg-zones-mouth10-ce30.yaml"
    ).model_dump(mode="json")
    default = load_task(TASKS / "peg.yaml").model_dump(mode="json")
    for t in (faithful, measured, default):
        t.pop("name"), t.pop("description")
    assert faithful == measured
    assert faithful["physics"]["substep_zones"] is not None and default["physics"]["substep_zones"] is None
    assert {**faithful, "physics": None} == {**default, "physics": None}


def test_peg_task_values() -> None:
    t = load_task(TASKS / "peg-paper-kr50.yaml")  # the paper's K_r = 50 (the default before issue 15)
    assert t.geometry.clearance_m == pytest.approx(20e-6, abs=1e-12)
    assert t.stiffness.action_names == ["K1", "K2", "K3", "K4"]
    assert t.ticks_per_action == 20
    assert t.controller.kp == (500.0,) * 6
    ks = dict(action_set(t.stiffness))
    k4 = ks["K4"].base
    np.testing.assert_allclose(np.diag(k4), [300, 300, 800, 50, 50, 50])
    # K1 is K2 rotated by -45° about z: equal +x and -y deflection under +f_z.
    d = np.linalg.solve(ks["K1"].base, [0, 0, 1.0, 0, 0, 0])[:3] * 1e3
    np.testing.assert_allclose(d, [0.972, -0.972, 2.625], atol=1e-3)


def test_printed_k1_variant_keeps_the_paper_matrix() -> None:
    t = load_task(TASKS / "peg-printed-k1.yaml")
    k1 = dict(action_set(t.stiffness))["K1"].base
    np.testing.assert_allclose(k1[:3, :3], [[525, 194, -194], [194, 662, 137], [-194, 137, 662]])
    d = np.linalg.solve(k1, [0, 0, 1.0, 0, 0, 0])[:3] * 1e3
    np.testing.assert_allclose(d, [0.968, -0.684, 1.936], atol=1e-3)
    # everything else is inherited from peg.yaml
    assert t.geometry == load_task(TASKS / "peg.yaml").geometry


def test_gear_task_has_time_varying_k5() -> None:
    t = load_task(TASKS / "gear.yaml")
    assert t.geometry.kind == "gear"
    names = t.stiffness.action_names
    assert names == ["K1", "K2", "K3", "K4", "K5"]
    k5 = dict(action_set(t.stiffness))["K5"]
    assert k5.is_time_varying
    out = np.empty((6, 6))
    k5.at(0.25, out=out)  # sin(2π·0.25) = 1
    assert out[5, 2] == pytest.approx(200.0)
    assert out[2, 2] == pytest.approx(400.0)


def _write(tmp_path: Path, text: str, name: str = "t.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


MINIMAL = """
name: t
geometry: {kind: peg_in_hole, peg_diameter_mm: 10.05, hole_diameter_mm: 10.07}
stiffness:
  matrices:
    K4: {translational: [300, 300, 800]}
"""

ROLES = MINIMAL + "oracle: {roles: {both_off: K4, y_aligned: K4, x_aligned: K4, captured: hold}}\n"


def test_minimal_task_validates(tmp_path: Path) -> None:
    t = load_task(_write(tmp_path, MINIMAL))
    assert t.n_actions == 1


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("", "the file is empty"),
        ("- a\n- b\n", "top level must be a mapping"),
        ("name: [unclosed\n", "not valid YAML at line"),
        (MINIMAL + "bogus: 1\n", "bogus: unknown key"),
        (MINIMAL.replace("10.05", "'wide'"), "geometry.peg_diameter_mm"),
        (MINIMAL.replace("10.07}", "10.07, clearance_um: -3}"), "clearance_um -3.0 disagrees"),
        (MINIMAL.replace("hole_diameter_mm: 10.07", "clearance_um: -30000"), "not positive"),
        (MINIMAL + "controller: {period_ms: -1}\n", "controller.period_ms"),
        (MINIMAL + "agent: {period_ms: 2.5}\n", "agent.period_ms = 2.5 is not a whole multiple"),
        (MINIMAL + "admittance: {period_ms: 1.5}\n", "admittance.period_ms = 1.5 is not a whole multiple"),
        (MINIMAL.replace("[300, 300, 800]", "[[1, 0, 0], [0, 1]]"), "must be 3×3"),
        (MINIMAL.replace("[300, 300, 800]", "[0, 300, 800]"), "K4: the matrix is singular"),
        (MINIMAL + "controller: {kp: [1, 2]}\n", "controller.kp"),
        (MINIMAL.replace("stiffness:", "stiffnes:"), "stiffnes: unknown key"),
        (MINIMAL.replace("K4: {translational", "K4: {full: [[1]], translational"), "exactly one of"),
        (MINIMAL + "  actions: [K9]\n", "not in matrices"),
        (MINIMAL + "admittance: {damping_ratio: null}\n", "exactly one of damping_ratio and damping"),
        (MINIMAL + "method: position\n", ": position: method 'position' needs a position section"),
        (MINIMAL + "method: forces\n", "method"),
        (
            MINIMAL + "method: position\nposition: {stiffness: K9, directions: {a: [1, 0]}}\n",
            "no matrix named 'K9'",
        ),
        (MINIMAL + "method: position\nposition: {stiffness: K4, directions: {}}\n", "at least one action"),
        (
            MINIMAL + "method: position\nposition: {stiffness: K4, step_mm: 0, directions: {a: [1, 0]}}\n",
            "step_mm",
        ),
        (MINIMAL.replace("10.07}", "10.07, peg_collision: mesh}"), "geometry.peg_collision"),
        (MINIMAL.replace("10.07}", "10.07, peg_hull_vertices: 8}"), "geometry.peg_hull_vertices"),
        (MINIMAL + "diagnostics: {penetration_check: always}\n", "diagnostics.penetration_check"),
        (MINIMAL + "spiral: {stiffness: K7}\n", "spiral.stiffness: no matrix named 'K7'"),
        (MINIMAL + "dqn: {pipeline: true}\n", "dqn: pipeline: true needs actors ≥ 2"),
        (MINIMAL + "dqn: {pipeline: true, actors: 1}\n", "dqn: pipeline: true needs actors ≥ 2"),
        (
            MINIMAL + "dqn: {pipeline: sometimes, actors: 2}\n",
            "dqn.pipeline: Input should be a valid boolean",
        ),
        (MINIMAL + "spiral: {center: middle}\n", "spiral.center"),
        (MINIMAL + "dqn: {gradient_steps: 0}\n", "dqn.gradient_steps: Input should be greater"),
        (MINIMAL + "dqn: {prioritized: {alpha: 2}}\n", "dqn.prioritized.alpha: Input should be less"),
        (MINIMAL + "dqn: {prioritized: {beta: 1}}\n", "dqn.prioritized.beta: unknown key"),
        (
            MINIMAL + "dqn: {actors: 2, bootstrap: {heads: 1}}\n",
            "dqn.bootstrap.heads: Input should be greater",
        ),
        (MINIMAL + "dqn: {bootstrap: {heads: 3}}\n", "bootstrap needs actors ≥ 2"),
        (MINIMAL + "dqn: {temporal_exploration: {}}\n", "temporal_exploration needs actors ≥ 2"),
        (
            MINIMAL + "dqn: {actors: 2, temporal_exploration: {mu: 1}}\n",
            "dqn.temporal_exploration.mu: Input should be greater than 1",
        ),
        (
            MINIMAL + "dqn: {actors: 2, temporal_exploration: {max_steps: 0}}\n",
            "dqn.temporal_exploration.max_steps: Input should be greater",
        ),
        (
            MINIMAL + "dqn: {actors: 2, bootstrap: {}, prioritized: {}}\n",
            "bootstrap and prioritized together are not supported",
        ),
        (
            MINIMAL + "oracle: {roles: {both_off: K4, y_aligned: K4, x_aligned: K4, captured: hold}}\n",
            "oracle.roles.captured: no action named 'hold'",
        ),
    ],
)
def test_bad_task_files_fail_with_file_field_and_reason(tmp_path: Path, text: str, needle: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(TaskError) as info:
        load_task(path)
    msg = str(info.value)
    assert msg.startswith(str(path) + ": ")
    assert needle in msg
    assert "\n" not in msg


def test_missing_file_and_extends_cycle(tmp_path: Path) -> None:
    with pytest.raises(TaskError, match="no such file"):
        load_task(tmp_path / "absent.yaml")
    _write(tmp_path, "extends: b.yaml\n", "a.yaml")
    _write(tmp_path, "extends: a.yaml\n", "b.yaml")
    with pytest.raises(TaskError, match="cycle"):
        load_task(tmp_path / "a.yaml")


def test_derivation_cycle_and_unknown_source(tmp_path: Path) -> None:
    cyc = MINIMAL + (
        "    A: {derive: {from: B, rotate: {axis: z, angle_deg: 1}}}\n"
        "    B: {derive: {from: A, rotate: {axis: z, angle_deg: 1}}}\n"
    )
    with pytest.raises(TaskError, match="derivation cycle"):
        load_task(_write(tmp_path, cyc))
    unk = MINIMAL + "    A: {derive: {from: Z, rotate: {axis: z, angle_deg: 1}}}\n"
    with pytest.raises(TaskError, match="no matrix named 'Z'"):
        load_task(_write(tmp_path, unk))


@pytest.mark.parametrize("path", ALL_TASKS, ids=lambda p: p.name)
def test_task_round_trips_through_yaml(tmp_path: Path, path: Path) -> None:
    t = load_task(path)
    again = load_task(_write(tmp_path, t.to_yaml()))
    assert again == t


def test_an_explicit_null_survives_the_round_trip(tmp_path: Path) -> None:
    """A null that overrides a default (damping_ratio, with an explicit damping) must reach worker
    processes and run folders as a null, not as the default (which made the task invalid)."""
    damping = [[60.0 if i == j else 0.0 for j in range(6)] for i in range(6)]
    t = load_task(_write(tmp_path, MINIMAL + f"admittance: {{damping_ratio: null, damping: {damping}}}\n"))
    again = load_task(_write(tmp_path, t.to_yaml()))
    assert again == t and again.admittance.damping_ratio is None


def test_design_spec(tmp_path: Path) -> None:
    spec = load_design_spec(TASKS.parent / "docs" / "examples" / "k2-design.yaml")
    defo, f = spec.arrays()
    assert defo.shape == (6, 6)
    assert f.shape == (6,)
    bad = _write(tmp_path, "name: K\naxes: {x: {wrench: 1, deformation_mm_mrad: [1, 0, 0, 0, 0, 0]}}\n")
    with pytest.raises(TaskError, match="axes is missing y, z, rx, ry, rz"):
        load_design_spec(bad)


def test_pipeline_with_actors_validates(tmp_path: Path) -> None:
    t = load_task(_write(tmp_path, MINIMAL + "dqn: {pipeline: true, actors: 2}\n"))
    assert t.dqn.pipeline and t.dqn.actors == 2
    assert load_task(_write(tmp_path, MINIMAL, "plain.yaml")).dqn.pipeline is False  # the default


def test_the_state_depth_formula_and_its_inverse() -> None:
    """p_z = (dz − dz_i)/(dz_i + goal depth): 0 at the start, −1 at the goal depth; depth_of undoes it."""
    st = load_task(TASKS / "peg.yaml").state
    dz_i = 1.5e-3
    assert st.depth_obs(dz_i, dz_i) == 0.0
    assert st.depth_obs(-st.goal_depth_mm * 1e-3, dz_i) == pytest.approx(-1.0, abs=1e-15)
    assert st.depth_obs(0.0, dz_i) == pytest.approx(-1.5 / 11.5)
    for dz in (-0.02, -3e-4, 0.0, 2e-3):
        assert st.depth_of(st.depth_obs(dz, dz_i), dz_i) == pytest.approx(dz, abs=1e-15)
