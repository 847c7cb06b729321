"""Reward as a pure function of the task's reward settings and the episode's outcome."""

from __future__ import annotations

from stiffrl.config import RewardConfig
from stiffrl.envs.episode import EpisodeSummary


def step_reward(cfg: RewardConfig, summary: EpisodeSummary, done: bool) -> float:
    """The paper's sparse reward: 1 − t/K on success, ``failure`` on failure, else ``step_cost``.

    With ``force_cost_per_N`` > 0 the last reward also pays for the episode's peak 10 ms-mean force
    above ``force_soft_limit_N`` (N), whatever the outcome.

    Args:
        cfg: the task's reward section.
        summary: the episode state after this step (``steps`` = t, agent steps taken).
        done: whether the episode ended with this step.
    """
    if not done:
        return float(cfg.step_cost)
    r = 1.0 - summary.steps / cfg.horizon_K if summary.success else float(cfg.failure)
    if cfg.force_cost_per_N:
        r -= cfg.force_cost_per_N * max(0.0, summary.peak_force_N - cfg.force_soft_limit_N)
    return r
