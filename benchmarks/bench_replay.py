"""Cost of the learner's replay: a gradient step with uniform replay, with prioritised replay and
with bootstrapped heads, in µs.

Run: ``python benchmarks/bench_replay.py [TASK] [--number 500] [--repeat 5] [--heads 5]``. The
task's ``dqn`` section (``tasks/peg.yaml``: 64 × 64, minibatches of 64, a 50 000-row buffer) with
``prioritized`` off and on, and with ``bootstrap: {heads: H}`` (one batched module of H networks),
each buffer filled with random rows; then the prioritised buffer's own operations (a minibatch draw,
a priority update, one new row). Each entry is the best of ``repeat`` timings of ``number`` calls,
the agents alternated (the machine is shared).
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from stiffrl.agents.dqn import DQNAgent, PrioritizedReplayBuffer
from stiffrl.config import BootstrapConfig, PrioritizedConfig, load_task


def _fill(agent: DQNAgent, rng: np.random.Generator) -> None:
    for _ in range(agent.buffer.capacity):
        mask = None if agent.buffer.masks is None else (rng.random(agent.heads) < 0.5).astype(np.float32)
        agent.buffer.add(
            rng.normal(size=8), int(rng.integers(agent.n_actions)), 0.0, rng.normal(size=8), False, mask
        )


def _time(fn: Callable[[], object], number: int) -> float:
    t = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t) / number * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task", nargs="?", default=str(Path(__file__).parents[1] / "tasks" / "peg.yaml"))
    ap.add_argument("--number", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--heads", type=int, default=5, help="dqn.bootstrap heads for the third agent")
    args = ap.parse_args()
    torch.set_num_threads(1)
    task = load_task(Path(args.task))
    cfg = task.dqn.model_copy(update={"prioritized": None, "bootstrap": None})
    per_cfg = cfg.model_copy(update={"prioritized": task.dqn.prioritized or PrioritizedConfig()})
    boot_cfg = cfg.model_copy(
        update={"bootstrap": BootstrapConfig(heads=args.heads), "actors": max(cfg.actors, 2)}
    )
    agents = {
        "uniform": DQNAgent(8, task.n_actions, cfg, 0),
        "prioritized": DQNAgent(8, task.n_actions, per_cfg, 0),
        "bootstrap": DQNAgent(8, task.n_actions, boot_cfg, 0),
    }
    for agent in agents.values():
        _fill(agent, np.random.default_rng(0))
    best = dict.fromkeys(agents, np.inf)
    for _ in range(args.repeat):
        for name, agent in agents.items():
            best[name] = min(best[name], _time(agent.learn, args.number))
    buf = agents["prioritized"].buffer
    assert isinstance(buf, PrioritizedReplayBuffer)
    rng = np.random.default_rng(1)
    ops = {
        "draw a minibatch": lambda: buf.sample(cfg.batch_size, rng, beta=0.5),
        "update its priorities": lambda: buf.update_priorities(
            rng.integers(0, buf.size, cfg.batch_size), rng.normal(size=cfg.batch_size)
        ),
        "add a row": lambda: buf.add(rng.normal(size=8), 0, 0.0, rng.normal(size=8), False),
    }
    print(
        f"{task.name}: {cfg.hidden} network, minibatch {cfg.batch_size}, buffer {cfg.buffer_size} "
        f"(µs, best of {args.repeat} × {args.number})"
    )
    u = best["uniform"]
    print(f"| gradient step, uniform | prioritised | ratio | {args.heads} bootstrapped heads | ratio |")
    print("|---|---|---|---|---|")
    print(
        f"| {u:.0f} | {best['prioritized']:.0f} | {best['prioritized'] / u:.2f} "
        f"| {best['bootstrap']:.0f} | {best['bootstrap'] / u:.2f} |"
    )
    print()
    print("| prioritised buffer | µs |")
    print("|---|---|")
    for name, fn in ops.items():
        print(f"| {name} | {min(_time(fn, args.number) for _ in range(args.repeat)):.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
