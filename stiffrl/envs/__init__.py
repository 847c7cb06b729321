"""Gymnasium environments. ``import stiffrl.envs`` registers ``stiffrl/PegInHole-v0``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

#: The shipped task ``stiffrl/PegInHole-v0`` uses unless ``gym.make(..., task=...)`` names another
#: (a task file, a validated :class:`~stiffrl.config.Task`, or another shipped task's name).
DEFAULT_PEG_TASK = "peg"


def _peg_entry(task: object = None, **kwargs: Any) -> gym.Env:
    from stiffrl.envs.insertion import InsertionEnv

    return InsertionEnv(task if task is not None else DEFAULT_PEG_TASK, **kwargs)


if "stiffrl/PegInHole-v0" not in gym.registry:
    gym.register(id="stiffrl/PegInHole-v0", entry_point=_peg_entry, disable_env_checker=False)
