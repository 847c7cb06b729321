"""The gear task through the same env (issue #6): phases, the random fixed-gear phase, task checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from stiffrl.agents.baselines import make_baseline
from stiffrl.config import TaskError, load_task, task_from_yaml_text
from stiffrl.envs.insertion import make_env
from stiffrl.sim.cells import make_cell

TASKS = Path(__file__).resolve().parents[2] / "tasks"


@pytest.fixture(scope="module")
def gear_task():
    return load_task(TASKS / "gear.yaml")


def test_oracle_seats_an_in_phase_gear_through_the_three_phases(gear_task):
    env = make_env(gear_task)
    try:
        policy = make_baseline(gear_task, "oracle")
        obs, info = env.reset(seed=3, options={"mesh_error_deg": 0.0, "hole_error_mm": (0.2, -0.3)})
        policy.reset(np.random.default_rng(0))
        actions = []
        done = False
        while not done:
            a = policy.act(obs, info)
            actions.append(a)
            obs, _, done, _, info = env.step(a)
        s = env.episode.summary
        assert s.success, s.failure_reason
        assert 0 < s.t_contact < s.t_search_end < s.t_insert_end < s.t_align_end == info["t_align_end"]
        assert info["execution_time_s"] == pytest.approx(s.t_align_end - s.t_contact)
        assert s.align_time_s == pytest.approx(s.t_align_end - s.t_insert_end)
        # seated (within 0.2 mm of the seat 13 mm below the shaft top) and meshed
        depth = -info["part_tip_rel_hole_m"][2]
        assert 12.8e-3 < depth < 13.0e-3 + 5e-6
        assert abs(env.episode.cell.mesh_error()) < math.radians(1.0)
        assert actions[-1] == gear_task.stiffness.action_names.index("K5")
        assert s.as_dict()["align_time_s"] == s.align_time_s
    finally:
        env.close()


def test_oracle_from_the_capture_corner_seats_under_10_N(gear_task):
    # evaluate --seed 204's first episode (true shaft -0.40, -0.35 mm off the nominal): with the
    # capture square at 0.4 mm the bore rim came to rest at (-0.39, +0.39) mm, 0.55 mm off the axis
    # and beyond the 0.5 mm chamfer, in K4, which does not slide it: a timeout at 14.5 N
    env = make_env(gear_task)
    try:
        policy = make_baseline(gear_task, "oracle")
        obs, info = env.reset(seed=3014055978)
        policy.reset(np.random.default_rng(0))
        done = False
        while not done:
            obs, _, done, _, info = env.step(policy.act(obs, info))
        s = env.episode.summary
        assert s.success, s.failure_reason
        # issue #6: 10 ms-mean peak force <= 10 N (the landing on the tooth face sets it here)
        assert 5.0 < s.peak_force_N <= 10.0
    finally:
        env.close()


def test_fixed_gear_phase_is_drawn_per_episode_and_reproducible(gear_task):
    env = make_env(gear_task)
    try:
        draws = []
        for seed in (1, 2, 1):
            _, info = env.reset(seed=seed)
            draws.append(info["mesh_error_deg"])
            cell = env.episode.cell
            # the gear at its start yaw is that far from a meshing yaw
            assert math.degrees(cell.mesh_error()) == pytest.approx(info["mesh_error_deg"], abs=0.05)
        assert draws[0] == draws[2] != draws[1]
        span = gear_task.geometry.fixed_gear_phase_range_deg
        assert all(abs(d) <= span for d in draws)
    finally:
        env.close()


def test_mesh_error_option_is_for_gear_tasks():
    env = make_env(TASKS / "peg.yaml")
    try:
        with pytest.raises(ValueError, match="mesh_error_deg is for gear tasks"):
            env.reset(seed=0, options={"mesh_error_deg": 1.0})
    finally:
        env.close()


def _gear_yaml(**geometry: object) -> str:
    task = load_task(TASKS / "gear.yaml")
    data = task.model_dump(mode="json", by_alias=True, exclude_none=True)
    data["geometry"].update(geometry)

    return yaml.safe_dump(data)


def test_fixed_gears_must_sit_at_the_centre_distance():
    with pytest.raises(
        TaskError, match=r"geometry: fixed_gear_offsets_mm \(-38, 0\) is 38 mm from the shaft"
    ):
        task_from_yaml_text(_gear_yaml(fixed_gear_offsets_mm=[[-38.0, 0.0], [40.0, 0.0]]), "g.yaml")


def test_success_depth_below_the_seat_is_refused():
    text = _gear_yaml()
    task = task_from_yaml_text(text.replace("success_depth_mm: 12.8", "success_depth_mm: 13.5"), "g.yaml")
    with pytest.raises(TaskError, match=r"success_depth_mm 13\.5 is below the gear.s seat"):
        make_cell(task)
