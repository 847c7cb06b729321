"""The start pose: offset and the sense of the initial tilt."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as p

from stiffrl.envs.insertion import InsertionEnv

TASKS = Path(__file__).resolve().parents[2] / "tasks"


def test_a_positive_tilt_leans_the_parts_top_away_from_the_hole() -> None:
    env = InsertionEnv(TASKS / "peg.yaml")
    try:
        env.reset(seed=0, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0), "tilt_deg": 2.0})
        cell = env.episode.cell
        _, quat = p.getBasePositionAndOrientation(cell.part, physicsClientId=cell.client)
        axis = np.asarray(p.getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]  # tip → grasp
        tilt = math.degrees(math.acos(axis[2]))
        away = np.array([-1.0, 1.0]) / math.sqrt(2.0)  # from the hole toward the start
        horizontal = axis[:2] / np.linalg.norm(axis[:2])
        assert abs(tilt - 2.0) < 0.1  # the grasp's sag under the part's weight is far below 0.1°
        assert float(horizontal @ away) > 0.999
        tip = env.episode.tip - env.episode.nominal_hole
        assert np.allclose(tip[:2], (-3e-3, 3e-3), atol=5e-6)
    finally:
        env.close()
