"""Figures as PNGs. Plots read results files and training logs; they never run the simulator."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt
import numpy as np

from stiffrl.atomic import atomic_target
from stiffrl.io.trainlog import read_trainlog

#: One column of a two-column paper, inches.
COLUMN_WIDTH_IN = 3.5


def _save(fig: plt.Figure, out: Path) -> None:
    """Write a figure atomically (temp file + rename)."""
    try:
        with atomic_target(out, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=200, bbox_inches="tight")
    finally:
        plt.close(fig)


def learning_curve(log_path: Path, out: Path, window: int = 20, confidence: float = 0.9) -> None:
    """The paper's reward figure: moving mean return (window episodes) with a confidence band,
    and the training success rate over the same window."""
    from stiffrl.experiments.train import learning_curve as curve

    log = read_trainlog(log_path)
    ep, mean, lo, hi = curve(log, window=window, confidence=confidence)
    cols = log.episodes()
    success = np.asarray(cols["success"], dtype=float)
    roll = np.array([success[max(0, i - window + 1) : i + 1].mean() for i in range(len(success))])
    fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, 2.4))
    ax.fill_between(ep, lo, hi, color="0.8", label=f"{confidence:.0%} confidence")
    ax.plot(ep, mean, color="k", lw=1.2, label=f"mean return ({window} episodes)")
    ax.set_xlabel("episode")
    ax.set_ylabel("return")
    ax.set_ylim(-1.1, 1.05)
    ax2 = ax.twinx()
    ax2.plot(ep, roll, color="tab:blue", lw=0.8, alpha=0.7, label="training success rate")
    ax2.set_ylabel("success rate", color="tab:blue")
    ax2.set_ylim(0, 1.05)
    first = np.flatnonzero((roll >= 0.9) & (np.arange(len(roll)) >= window - 1))
    if first.size:
        ax.axvline(ep[first[0]], color="tab:red", lw=0.8, ls="--")
        ax.text(ep[first[0]], -1.05, f" 90 % at {int(ep[first[0]])}", color="tab:red", fontsize=7)
    ax.legend(loc="lower right", fontsize=6, frameon=False)
    ax.set_title(str(log.attrs.get("task_name", "")), fontsize=8)
    ax.tick_params(labelsize=7)
    ax2.tick_params(labelsize=7)
    _save(fig, out)
