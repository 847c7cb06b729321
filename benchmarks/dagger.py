"""Is the paper's 8-number state enough for the whole grid? A student imitating the oracle (DAgger).

    python benchmarks/dagger.py tasks/peg.yaml --iterations 8 --episodes 48 --seed 1 --workers 2 \
        --out runs/dagger
    stiffrl sweep-offsets tasks/peg.yaml --policy runs/dagger/student-08.pt --vary hole ...

The learned DQN policies of issue 15 insert 90–95 % of the ±3 mm hole-error grid and always miss a
few cells (the far corner e = (3, −3) above all), while the privileged oracle inserts all of them.
Either no policy on the paper's 8 numbers can do what the oracle does there (the state aliases
cells that need different actions: a policy would need memory), or one can and the learner does not
find it. This script asks which: it trains a *student* — a network of the DQN's shape acting on the
8 numbers only — to imitate the oracle's action on the states the student itself visits (DAgger,
Ross, Gordon & Bagnell 2011). Iteration 0 runs the oracle; iteration i ≥ 1 runs the student, the
oracle taking over a step with probability ``--mix ** i``; every visited state is labelled with the
oracle's action, and the student is retrained (cross-entropy, from its last weights) on all labels
so far. The oracle's knowledge of the hole reaches the student through its labels only; the
student's policy file (``student-NN.pt``, argmax of its outputs) runs on ``stiffrl sweep-offsets``
like any other. Episodes draw from the task's training distribution with training seeds
(``train_episode_seed``), never the held-out ones.

Prints, per iteration, the fraction of the collected episodes that succeeded, how often the
executed action was the student's, and how many of the student's choices matched the oracle's
label (on-policy agreement); writes ``dagger.json`` with the same and ``labels.npz`` (every
labelled observation, ``obs`` and ``labels``). Deterministic for a seed, for
any ``--workers``.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from stiffrl.agents.baselines import OraclePolicy
from stiffrl.agents.dqn import DQNAgent, load_policy, policy_bytes
from stiffrl.atomic import atomic_target, atomic_write_text
from stiffrl.config import DQNConfig, load_task, task_from_yaml_text
from stiffrl.experiments.backends import Work, as_backend
from stiffrl.experiments.rollout import EpisodeJob, run_episode
from stiffrl.experiments.train import train_episode_seed


class _Worker:
    def __init__(self, task_yaml: str) -> None:
        from stiffrl.envs.insertion import InsertionEnv

        task = task_from_yaml_text(task_yaml, "<task>")
        self.env = InsertionEnv(task, record=False)
        self.oracle = OraclePolicy(task)

    def close(self) -> None:
        self.env.close()


class _Labelled:
    """The Policy that acts in a DAgger episode: the student (the oracle with probability ``mix``),
    every state labelled with the oracle's action."""

    def __init__(self, oracle: OraclePolicy, student: Any, mix: float, mix_seed: int) -> None:
        self.oracle, self.student, self.mix = oracle, student, mix
        self.rng = np.random.default_rng(mix_seed)  # its own stream, not run_episode's reset rng
        self.xs: list[np.ndarray] = []
        self.labels: list[int] = []
        self.own = self.agree = 0

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        label = self.oracle.act(obs, info)
        a = label
        if self.student is not None:
            choice = self.student.act(obs, info)
            self.agree += int(choice == label)
            if self.rng.random() >= self.mix:
                a, self.own = choice, self.own + 1
        self.xs.append(np.asarray(obs, dtype=np.float32))
        self.labels.append(label)
        return a


def _episode(w: _Worker, job: tuple[int, bytes | None, float, int]) -> dict[str, Any]:
    """One episode: the student acts (the oracle with probability ``mix``), the oracle labels."""
    seed, student_bytes, mix, mix_seed = job
    student = load_policy("student.pt", content=student_bytes) if student_bytes is not None else None
    policy = _Labelled(w.oracle, student, mix, mix_seed)
    rec = run_episode(w.env, policy, EpisodeJob(0, seed), record=False)
    return {
        "obs": np.array(policy.xs, dtype=np.float32).reshape(-1, w.env.observation_space.shape[0]),
        "labels": np.array(policy.labels, dtype=np.int64),
        "success": bool(rec.summary["success"]),
        "own": policy.own,
        "agree": policy.agree,
    }


def _fit(agent: DQNAgent, x: np.ndarray, y: np.ndarray, epochs: int, gen: torch.Generator) -> float:
    """Cross-entropy on (x, y), minibatches of 256, Adam 1e-3; returns the last epoch's mean loss."""
    net = agent.q
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    last = float("nan")
    for _ in range(epochs):
        order = torch.randperm(len(xt), generator=gen)
        total, n = 0.0, 0
        for i in range(0, len(order), 256):
            idx = order[i : i + 256]
            loss = F.cross_entropy(net(xt[idx]), yt[idx])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total, n = total + float(loss.detach()) * len(idx), n + len(idx)
        last = total / n
    return last


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task")
    ap.add_argument("--iterations", type=int, default=8, help="student iterations after the oracle's")
    ap.add_argument("--episodes", type=int, default=48, help="episodes collected per iteration")
    ap.add_argument("--mix", type=float, default=0.5, help="the oracle acts with probability mix**i")
    ap.add_argument("--epochs", type=int, default=30, help="passes over the labels per iteration")
    ap.add_argument(
        "--hidden", type=int, nargs="+", default=None, help="the student's layers (the task's dqn.hidden)"
    )
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    task = load_task(Path(args.task))
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    n_actions = task.n_actions
    hidden = list(args.hidden or task.dqn.hidden)
    agent = DQNAgent(8, n_actions, DQNConfig(hidden=hidden), args.seed)
    gen = torch.Generator().manual_seed(args.seed)
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    rows = []
    work = Work(_Worker, _episode, (task.to_yaml(),), "episode")
    student: bytes | None = None
    with as_backend(args.workers) as backend:
        for it in range(args.iterations + 1):
            mix = args.mix**it if it > 0 else 1.0
            jobs = [
                (
                    train_episode_seed(args.seed, it * args.episodes + j),
                    student,
                    mix,
                    int(np.random.SeedSequence([args.seed, it, j, 7]).generate_state(1)[0]),
                )
                for j in range(args.episodes)
            ]
            res = backend.map(work, jobs)
            steps = sum(len(r["labels"]) for r in res)
            row = {
                "iteration": it,
                "mix": mix,
                "episodes": len(res),
                "success": sum(r["success"] for r in res) / len(res),
                "student_steps": sum(r["own"] for r in res) / steps,
                "agreement": (sum(r["agree"] for r in res) / steps) if student is not None else None,
            }
            xs += [r["obs"] for r in res]
            ys += [r["labels"] for r in res]
            x, y = np.concatenate(xs), np.concatenate(ys)
            row["labels"] = len(y)
            row["loss"] = _fit(agent, x, y, args.epochs, gen)
            with torch.no_grad():
                row["train_accuracy"] = float((agent.q(torch.from_numpy(x)).argmax(1).numpy() == y).mean())
            student = policy_bytes(agent, {"task_name": task.name, "dagger_iteration": it})
            with atomic_target(args.out / f"student-{it:02d}.pt") as tmp:
                tmp.write_bytes(student)
            rows.append(row)
            agreement = "—" if row["agreement"] is None else f"{row['agreement']:.3f}"
            print(
                f"iteration {it}: {row['episodes']} episodes (oracle acts with p {mix:.3g}), success "
                f"{row['success']:.3f}, student's steps {row['student_steps']:.3f}, agreement "
                f"{agreement}; {row['labels']} labels, train accuracy {row['train_accuracy']:.3f}",
                flush=True,
            )
    with atomic_target(args.out / "labels.npz", suffix=".npz") as tmp:
        np.savez_compressed(tmp, obs=np.concatenate(xs), labels=np.concatenate(ys))
    summary = {"task": task.name, "args": vars(args) | {"out": str(args.out)}, "iterations": rows}
    atomic_write_text(args.out / "dagger.json", json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
