"""Stable-Baselines3's DQN on a stiffrl task, measured the way `stiffrl train` measures its own DQN.

SB3's DQN is the library most users would try first on the env. It is plain DQN (one-step targets,
no Double DQN); everything SB3 lets us match is matched to the task's ``dqn`` section: network,
learning rate, γ, buffer, batch, target sync, gradient clipping, learning starts, and ε decayed per
episode as the task says (ε ← max(ε_min, β ε) at each episode's end, through SB3's exploration
schedule). Every ``eval_every_episodes`` training episodes the
greedy policy runs the task's ``eval_episodes`` held-out episodes (evaluation seeds ≥ 2³¹, as
`stiffrl train`'s: never a training episode), and the script prints the first evaluation ≥ 90 %.

    pip install -e ".[sb3]"
    python benchmarks/sb3_dqn.py tasks/peg.yaml --episodes 300 --seed 1 --json runs/sb3-peg-s1.json
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import time
from pathlib import Path

from stiffrl.config import load_task
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.experiments.rollout import episode_seed


def evaluate_greedy(model, task, n: int, seed: int) -> float:
    """Success rate of the greedy policy over ``n`` held-out episodes."""
    env = InsertionEnv(task, diagnostics=False)
    ok = 0
    try:
        for i in range(n):
            obs, info = env.reset(seed=episode_seed(seed, i))
            done = env.episode.done
            while not done:
                action, _ = model.predict(obs, deterministic=True)
                obs, _, term, trunc, info = env.step(int(action))
                done = term or trunc
            ok += bool(info["success"])
    finally:
        env.close()
    return ok / n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", type=Path)
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, help="write the evaluations here")
    args = ap.parse_args()

    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    task = load_task(args.task)
    cfg = task.dqn
    env = InsertionEnv(task, diagnostics=False)
    env.reset(seed=args.seed)
    eps = [cfg.epsilon_start]  # the task's per-episode ε, read by SB3's schedule every step
    total = args.episodes * task.termination.max_steps  # an upper bound: the callback stops at --episodes
    evals: list[dict[str, float]] = []
    t0 = time.perf_counter()

    class EpisodeCounter(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes = 0
            self.successes = 0

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    self.episodes += 1
                    eps[0] = max(cfg.epsilon_min, cfg.epsilon_decay * eps[0])
                    self.successes += bool(info.get("success"))
                    if self.episodes % cfg.eval_every_episodes == 0:
                        rate = evaluate_greedy(self.model, task, cfg.eval_episodes, args.seed)
                        evals.append(
                            {
                                "episode": self.episodes,
                                "greedy_success": rate,
                                "training_successes": self.successes,
                                "steps": self.num_timesteps,
                                "wall_s": time.perf_counter() - t0,
                            }
                        )
                        print(
                            f"episode {self.episodes:4d}  steps {self.num_timesteps:6d}  greedy {rate:5.0%}  "
                            f"training successes {self.successes}  {time.perf_counter() - t0:6.0f} s",
                            flush=True,
                        )
            return self.episodes < args.episodes

    model = DQN(
        "MlpPolicy",
        env,
        learning_rate=cfg.learning_rate,
        buffer_size=cfg.buffer_size,
        learning_starts=cfg.learning_starts,
        batch_size=cfg.batch_size,
        gamma=cfg.gamma,
        train_freq=cfg.train_every_steps,
        gradient_steps=1,
        target_update_interval=cfg.target_sync_steps,
        max_grad_norm=cfg.grad_clip,
        policy_kwargs={"net_arch": list(cfg.hidden)},
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    model.exploration_schedule = lambda _progress: eps[0]
    counter = EpisodeCounter()
    model.learn(total_timesteps=total, callback=counter)
    first = next((e["episode"] for e in evals if e["greedy_success"] >= 0.9), None)
    best = max(evals, key=lambda e: e["greedy_success"]) if evals else None
    out = {
        "task": str(args.task),
        "seed": args.seed,
        "episodes": counter.episodes,
        "steps": model.num_timesteps,
        "wall_s": time.perf_counter() - t0,
        "first_greedy_ge_90": first,
        "best": best,
        "evaluations": evals,
    }
    print(json.dumps({k: v for k, v in out.items() if k != "evaluations"}))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
