"""Fingerprints of whole episodes, to prove a change bit-identical (benchmarks/trace_hashes.py, and
the kernel tests, which compare the compiled kernels with the pure-Python references)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from stiffrl.agents.baselines import OraclePolicy, RandomPolicy
from stiffrl.envs.insertion import InsertionEnv


def fingerprint(task: str | Path, policy: str, seed: int) -> dict[str, str]:
    """Run one episode of ``task`` with ``policy`` (``oracle`` or ``random``) reset with ``seed``.

    Returns:
        ``trace``: sha256 of every 1 kHz trace channel (name and bytes, in name order);
        ``summary``: sha256 of the summary's sorted items; ``success``: ``"True"`` or ``"False"``.
    """
    env = InsertionEnv(task, record=True)
    try:
        pol = (OraclePolicy if policy == "oracle" else RandomPolicy)(env.task)
        obs, info = env.reset(seed=seed)
        pol.reset(np.random.default_rng(seed))
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(pol.act(obs, info))
            done = term or trunc
        h = hashlib.sha256()
        for name, v in sorted(env.episode.trace.arrays().items()):
            h.update(name.encode())
            h.update(np.ascontiguousarray(v).tobytes())
        summary = env.episode.summary.as_dict()
    finally:
        env.close()
    return {
        "trace": h.hexdigest(),
        "summary": hashlib.sha256(repr(sorted(summary.items())).encode()).hexdigest(),
        "success": str(summary.get("success")),
    }
