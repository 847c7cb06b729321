"""The spiral search script: its geometry and phases on synthetic measurements (no simulator)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stiffrl.agents.baselines import SpiralPolicy, make_baseline
from stiffrl.config import load_task
from stiffrl.envs.episode import ReferenceCommand

TASKS = Path(__file__).resolve().parents[2] / "tasks"


def _obs(task, x: float, y: float, z: float, fz: float) -> np.ndarray:
    """The observation a robot with its tip at (x, y, z) (m, relative to the nominal hole) and f_z sees."""
    st = task.state
    pzi = task.trajectory.start_height_mm * 1e-3
    o = np.zeros(8, dtype=np.float32)
    o[0], o[1] = x / st.xy_scale_m, y / st.xy_scale_m
    o[2] = (z - pzi) / (pzi + st.goal_depth_mm * 1e-3)
    o[5] = fz / st.force_scale_N[2]
    return o


def test_spiral_approaches_presses_spirals_and_stops_on_the_drop() -> None:
    task = load_task(TASKS / "peg.yaml")
    cfg, period = task.spiral, task.agent.period_ms * 1e-3
    pol = make_baseline(task, "spiral")
    assert isinstance(pol, SpiralPolicy)
    pol.reset(np.random.default_rng(0))
    traj = task.trajectory
    speed = traj.descent_speed_mm_s * 1e-3
    travel = (traj.start_height_mm + traj.travel_below_surface_mm) * 1e-3
    floor = -traj.travel_below_surface_mm * 1e-3
    n = 0  # steps sent
    z_off = 0.0  # the reference height the script added to the trajectory's

    def send(obs: np.ndarray) -> ReferenceCommand:
        nonlocal n, z_off
        cmd = pol.act(obs, {})
        assert isinstance(cmd, ReferenceCommand) and cmd.action == task.action_names.index("K4")
        n += 1
        z_off += cmd.velocity_m_s[2] * period
        return cmd

    def z_ref() -> float:  # trajectory (start height, constant speed, stops after `travel`) + offset
        return traj.start_height_mm * 1e-3 - min(speed * n * period, travel) + z_off

    ref = np.array([-3e-3, 3e-3])
    dist = float(np.hypot(*ref))
    steps_needed = math.ceil(dist / (cfg.approach_speed_mm_s * 1e-3 * period))
    # 1. approach: straight to the nominal hole at the approach speed, the trajectory's descent untouched
    for _ in range(steps_needed):
        cmd = send(_obs(task, *ref, 1.5e-3, 0.0))
        v = np.array(cmd.velocity_m_s[:2])
        assert cmd.velocity_m_s[2] == 0.0
        assert float(np.linalg.norm(v)) <= cfg.approach_speed_mm_s * 1e-3 * (1 + 1e-9)
        ref = ref + v * period
    assert np.allclose(ref, 0.0, atol=1e-9) and pol.phase == "press"  # (float32 observations)
    # 2. press: no lateral motion, the trajectory's descent, until f_z reaches the press force
    cmd = send(_obs(task, 0.0, 0.0, 0.0, 0.5 * cfg.press_force_N))
    assert cmd.velocity_m_s == (0.0, 0.0, 0.0)
    # 3. spiral: the height is held (also across the trajectory's stop), path speed and pitch as set
    z_hold = z_ref()
    pts = []
    for _ in range(400):
        cmd = send(_obs(task, 0.0, 0.0, -0.05e-3, cfg.press_force_N))
        assert z_ref() == pytest.approx(z_hold, abs=1e-12)
        ref = ref + np.array(cmd.velocity_m_s[:2]) * period
        pts.append(ref.copy())
    assert n * period > travel / speed  # the trajectory stopped during the spiral
    pts = np.array(pts)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    # chords of the arcs: the path speed within 1 % once the curvature radius is a few steps
    assert np.allclose(seg[50:], cfg.speed_mm_s * 1e-3 * period, rtol=1e-2)
    theta = np.unwrap(np.arctan2(pts[:, 1], pts[:, 0]))
    r = np.hypot(pts[:, 0], pts[:, 1])
    turns = (theta - theta[0]) / (2 * math.pi)
    growth = np.polyfit(turns, r, 1)[0]
    assert growth == pytest.approx(cfg.pitch_mm * 1e-3, rel=1e-3)  # Archimedean: r grows one pitch a turn
    # 4. the drop: lateral motion stops; the reference descends at the trajectory's speed down to the
    # trajectory's final depth, which the held height would otherwise have cut short
    zs = []
    for _ in range(300):
        cmd = send(_obs(task, *ref, -0.05e-3 - cfg.drop_mm * 1e-3 - 1e-6, cfg.press_force_N))
        assert cmd.velocity_m_s[:2] == (0.0, 0.0) and pol.phase == "insert"
        zs.append(z_ref())
    dz = np.diff([z_hold, *zs])
    moving = dz < -1e-12
    steps = dz[moving]  # every step at the trajectory's speed; the last may stop part-way, at the floor
    assert moving[0] and np.allclose(steps[:-1], -speed * period)
    assert -speed * period - 1e-12 <= steps[-1] < 0.0
    assert min(zs) == pytest.approx(floor, abs=1e-12) and zs[-1] == pytest.approx(floor, abs=1e-12)
    # a new episode starts from scratch
    pol.reset(np.random.default_rng(1))
    assert pol.phase == "approach" and pol.ref is None


def test_spiral_stiffness_must_be_the_position_methods_fixed_one() -> None:
    task = load_task(TASKS / "peg-conventional.yaml")
    cmd = make_baseline(task, "spiral").act(_obs(task, -3e-3, 3e-3, 1.5e-3, 0.0), {})
    assert cmd.action == task.action_names.index("hold")
    bad = task.model_copy(update={"spiral": task.spiral.model_copy(update={"stiffness": "K1"})})
    with pytest.raises(ValueError, match="differs from the position method's fixed stiffness"):
        SpiralPolicy(bad)
