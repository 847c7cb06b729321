"""Reward as a pure function of the task's reward settings and the episode's outcome."""

from __future__ import annotations

from stiffrl.config import RewardConfig
from stiffrl.envs.episode import EpisodeSummary


def step_reward(cfg: RewardConfig, summary: EpisodeSummary, done: bool) -> float:
    """The paper's sparse reward: 1 − t/K on success, ``failure`` on failure, else ``step_cost``.

    Args:
        cfg: the task's reward section.
        summary: the episode state after this step (``steps`` = t, agent steps taken).
        done: whether the episode ended with this step.
    """
    if not done:
        return float(cfg.step_cost)
    if summary.success:
        return 1.0 - summary.steps / cfg.horizon_K
    return float(cfg.failure)
