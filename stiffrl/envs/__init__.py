"""Gymnasium environments. ``import stiffrl.envs`` registers ``stiffrl/PegInHole-v0``."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

#: The task file ``stiffrl/PegInHole-v0`` uses unless ``gym.make(..., task=...)`` names another.
DEFAULT_PEG_TASK = Path(__file__).resolve().parents[2] / "tasks" / "peg.yaml"


def _peg_entry(task: object = None, record: bool = False) -> gym.Env:
    from stiffrl.envs.insertion import InsertionEnv

    return InsertionEnv(task if task is not None else DEFAULT_PEG_TASK, record=record)


if "stiffrl/PegInHole-v0" not in gym.registry:
    gym.register(id="stiffrl/PegInHole-v0", entry_point=_peg_entry, disable_env_checker=False)
