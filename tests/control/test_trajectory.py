"""Straight-line descent planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stiffrl.control.trajectory import LinearDescent

START = np.array([0.4, -0.1, 0.3])


def test_descends_at_constant_speed_and_stops_at_floor() -> None:
    traj = LinearDescent(START, speed_m_s=0.005, floor_z=0.29)
    assert traj.travel_m == pytest.approx(0.01, abs=1e-15)
    assert traj.duration_s == pytest.approx(2.0, rel=1e-12)
    assert np.allclose(traj.position(0.0), START, atol=0)
    assert np.allclose(traj.position(1.0), [0.4, -0.1, 0.295], rtol=0, atol=1e-15)
    assert np.allclose(traj.position(5.0), [0.4, -0.1, 0.29], rtol=0, atol=1e-15)
    assert np.allclose(traj.velocity(1.0), [0, 0, -0.005]) and np.allclose(traj.velocity(3.0), 0.0)


def test_oblique_direction_with_travel_limit() -> None:
    d = np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
    traj = LinearDescent(START, direction=d, speed_m_s=0.01, travel_limit_m=0.02, floor_z=0.0)
    # Travel limit (0.02 m) is reached before the floor (0.3·√2 m): stop at start + 0.02·d.
    assert np.allclose(traj.position(10.0), START + 0.02 * d, rtol=0, atol=1e-15)
    assert np.allclose(traj.position(1.0), START + 0.01 * d, rtol=0, atol=1e-15)


def test_position_writes_into_out() -> None:
    traj = LinearDescent(START, speed_m_s=0.005)
    out = np.zeros(3)
    assert traj.position(0.2, out=out) is out
    assert out[2] == pytest.approx(0.299, abs=1e-15)
    assert math.isinf(traj.duration_s)


def test_validation() -> None:
    with pytest.raises(ValueError, match="unit"):
        LinearDescent(START, direction=np.array([0.0, 0.0, -2.0]), speed_m_s=0.005)
    with pytest.raises(ValueError, match="speed"):
        LinearDescent(START, speed_m_s=0.0)
    with pytest.raises(ValueError, match="not ahead"):
        LinearDescent(START, speed_m_s=0.005, floor_z=0.5)
    with pytest.raises(ValueError, match="t must"):
        LinearDescent(START, speed_m_s=0.005).position(-0.1)
