"""``stiffrl ensemble``: one policy file from several networks — argmax of their mean Q.

A source is a policy file (``RUN_DIR/best.pt``, or an ensemble file: all its networks) or a run
folder trained with ``dqn.keep_snapshots: true``, which gives the networks of its ``top`` best
greedy evaluations (``snapshots/epNNNNN.pt``: highest success rate, then mean return, then the
earlier evaluation — the order in which ``best.pt`` is chosen, so the first is ``best.pt``'s
network). Those evaluations ran on the training run's held-out episodes, never on what the
ensemble will be judged on.

The members must see the same observation: the same sizes and network shape, and the same
``state`` section in their training tasks (:func:`stiffrl.experiments.rollout.state_mismatch`).
The file keeps the first member's training task (``task_yaml``), the metadata every member agrees
on, and under ``ensemble`` where each member came from and its evaluation.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stiffrl.agents.dqn import PolicyFileError, QEnsemble, QNetwork, load_policy, save_ensemble
from stiffrl.config import TaskError, task_from_yaml_text
from stiffrl.experiments.rollout import state_mismatch
from stiffrl.experiments.train import SNAPSHOTS


class EnsembleError(ValueError):
    """A source that cannot join the ensemble; ``str()`` is one line naming it."""


@dataclass(frozen=True)
class Member:
    """One network of the ensemble: where it came from and its training run's evaluation."""

    source: str
    net: QNetwork
    meta: dict[str, Any]

    def describe(self) -> dict[str, Any]:
        """Plain provenance for the file's metadata."""
        ev = self.meta.get("eval")
        return {
            "source": self.source,
            "seed": self.meta.get("seed"),
            "eval": ev if isinstance(ev, dict) else None,
        }


def ranked_snapshots(run_dir: Path) -> list[Path]:
    """A run folder's snapshots, best greedy evaluation first (success, mean return, earlier).

    Raises:
        EnsembleError: no ``snapshots/`` folder, or a snapshot without its evaluation.
    """
    return [f for f, _ in ranked_snapshot_policies(run_dir)]


def ranked_snapshot_policies(run_dir: Path) -> list[tuple[Path, Any]]:
    """:func:`ranked_snapshots` with each snapshot's loaded policy (each file read once); its
    ``meta["eval"]`` holds the evaluation (``episode``, ``success_rate``, ``mean_return``, …)."""
    folder = run_dir / SNAPSHOTS
    files = sorted(folder.glob("ep*.pt")) if folder.is_dir() else []
    if not files:
        raise EnsembleError(
            f"{run_dir}: no {SNAPSHOTS}/ in this run folder (train with dqn.keep_snapshots: true), "
            "or give its best.pt"
        )
    keyed = []
    for f in files:
        policy = _load(f)
        ev = policy.meta.get("eval")
        if not isinstance(ev, dict) or not {"success_rate", "mean_return", "episode"} <= set(ev):
            raise EnsembleError(
                f"{f}: a snapshot without its evaluation (success_rate, mean_return, episode)"
            )
        keyed.append(((-float(ev["success_rate"]), -float(ev["mean_return"]), int(ev["episode"])), f, policy))
    return [(f, policy) for _, f, policy in sorted(keyed, key=lambda row: row[:2])]


def _load(path: Path) -> Any:
    try:
        return load_policy(path)
    except PolicyFileError as exc:
        raise EnsembleError(str(exc)) from None


def gather(sources: Sequence[str | Path], top: int) -> list[Member]:
    """The members named by ``sources`` (policy files whole, run folders' ``top`` best snapshots).

    Raises:
        EnsembleError: a missing or unreadable source, ``top`` < 1, or no members.
    """
    if top < 1:
        raise EnsembleError(f"--top {top}: must be ≥ 1")
    if not sources:
        raise EnsembleError("no sources: give policy files or run folders")
    members: list[Member] = []
    for src in map(Path, sources):
        if src.is_dir():
            loaded = ranked_snapshot_policies(src)[:top]
        elif src.exists():
            loaded = [(src, _load(src))]
        else:
            raise EnsembleError(f"{src}: no such policy file or run folder")
        for f, policy in loaded:
            nets = list(policy.net.members) if isinstance(policy.net, QEnsemble) else [policy.net]
            members += [Member(str(f), n, dict(policy.meta)) for n in nets]
    return members


def _common_meta(members: Sequence[Member]) -> dict[str, Any]:
    """The metadata items every member has with the same value (``eval`` and ``ensemble`` aside)."""
    first = {k: v for k, v in members[0].meta.items() if k not in ("eval", "ensemble", "stiffrl_version")}
    return {k: v for k, v in first.items() if all(k in m.meta and _same(m.meta[k], v) for m in members[1:])}


def _same(a: Any, b: Any) -> bool:
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


def check_members(members: Sequence[Member]) -> None:
    """Refuse members that would read the observation differently from the first.

    Raises:
        EnsembleError: other sizes or network shapes, or another ``state`` section.
    """
    first = members[0]
    text = first.meta.get("task_yaml")
    task = None
    if text:
        try:
            task = task_from_yaml_text(str(text), f"{first.source}'s task_yaml")
        except TaskError:
            task = None
    for m in members[1:]:
        shape, want = (
            (m.net.obs_dim, m.net.n_actions, m.net.hidden),
            (first.net.obs_dim, first.net.n_actions, first.net.hidden),
        )
        if shape != want:
            raise EnsembleError(
                f"{m.source}: {shape[0]} → {shape[2]} → {shape[1]}, but {first.source} is "
                f"{want[0]} → {want[2]} → {want[1]}; an ensemble's networks share one shape"
            )
        if task is not None:
            why = state_mismatch(m.meta, task)
            if why is not None:
                raise EnsembleError(f"{m.source}: {why}")


@dataclass(frozen=True)
class EnsembleReport:
    """What :func:`write_ensemble` wrote."""

    out: Path
    members: list[dict[str, Any]]
    task_name: str


def write_ensemble(
    sources: Sequence[str | Path], out: str | Path, top: int = 3, force: bool = False
) -> EnsembleReport:
    """Gather, check and write the ensemble policy file ``out`` (atomically).

    Raises:
        EnsembleError: a bad source, members that do not fit together, or ``out`` existing without
            ``force``.
    """
    out = Path(out)
    if out.exists() and not force:
        raise EnsembleError(f"--out {out}: exists already; give another file or --force")
    if out.is_dir():
        raise EnsembleError(f"--out {out}: is a folder")
    members = gather(sources, top)
    check_members(members)
    described = [m.describe() for m in members]
    meta = {
        **_common_meta(members),
        "task_yaml": members[0].meta.get("task_yaml", ""),
        "ensemble": {"rule": "argmax of the members' mean Q (first index on ties)", "members": described},
    }
    meta["task_name"] = members[0].meta.get("task_name", "")
    meta["normalisation"] = members[0].meta.get("normalisation", "")
    save_ensemble(out, [m.net for m in members], meta)
    return EnsembleReport(out, described, str(meta["task_name"]))
