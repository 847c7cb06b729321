"""Reward as a pure function of the task's reward settings and the episode's outcome."""

from __future__ import annotations

from stiffrl.config import RewardConfig
from stiffrl.envs.episode import EpisodeSummary


def step_reward(cfg: RewardConfig, summary: EpisodeSummary, done: bool, prev_peak_N: float = 0.0) -> float:
    """The paper's sparse reward: 1 − t/K on success, ``failure`` on failure, else ``step_cost``.

    With ``force_cost_per_N`` > 0 the episode also pays for its peak 10 ms-mean force above
    ``force_soft_limit_N`` (N), whatever the outcome: with ``force_cost_at: end`` all of it in the
    last reward; with ``force_cost_at: peak`` in the steps that raise the peak, each paying for the
    newtons above the limit it adds (the same total, paid where it is caused).

    Args:
        cfg: the task's reward section.
        summary: the episode state after this step (``steps`` = t, agent steps taken).
        done: whether the episode ended with this step.
        prev_peak_N: the episode's peak force before this step (``force_cost_at: peak``).
    """
    if not done:
        r = float(cfg.step_cost)
    else:
        r = 1.0 - summary.steps / cfg.horizon_K if summary.success else float(cfg.failure)
    if cfg.force_cost_per_N:
        over = max(0.0, summary.peak_force_N - cfg.force_soft_limit_N)
        if cfg.force_cost_at == "peak":
            r -= cfg.force_cost_per_N * (over - max(0.0, prev_peak_N - cfg.force_soft_limit_N))
        elif done:
            r -= cfg.force_cost_per_N * over
    return r
