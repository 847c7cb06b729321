"""The training log (HDF5): one row per training episode, one per greedy evaluation.

Layout, schema version 1::

    /                    attrs: format = "stiffrl-trainlog", schema_version = 1, created (UTC ISO
                                8601), stiffrl_version, n_actions, n_episodes, n_evals, plus the
                                run's attrs (task_name, task_yaml, seed, config as JSON …; JSON
                                strings for non-scalars)
    /episodes/<field>    one entry per training episode, in order:
                         episode (int64, 1-based), return (float64), success (bool), steps (int32),
                         execution_time_s (float64, simulated s; NaN when failed or unknown),
                         epsilon (float64, ε used during the episode), mean_loss (float64, mean
                         Huber loss of its gradient steps; NaN when none), action_counts
                         (n, n_actions) int64, wall_s (float64, wall-clock s of the episode),
                         env_steps (int64, cumulative env steps at its end), and any extra float
                         columns the run asked for (listed in the group's ``extra`` attr)
    /evals/<field>       one entry per greedy evaluation: episode (int64, training episodes done),
                         success_rate, mean_return, mean_time_s (NaN when no success), n (int32),
                         wall_s (float64, the run's wall-clock s at the end of the evaluation, all
                         sessions; NaN in logs written before it was kept)
    /steps/              only when per-step records were kept: actions (int32), rewards (float64),
                         offsets (int64, n_episodes + 1; episode i is offsets[i]:offsets[i+1])

Written whole to a temporary file in the same folder and renamed over the target, so a reader never
sees a half-written log and an interrupted run leaves the last complete one.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from stiffrl import __version__
from stiffrl.atomic import atomic_target
from stiffrl.io.hdf5 import open_checked

FORMAT = "stiffrl-trainlog"
SCHEMA_VERSION = 1

EPISODE_FIELDS: dict[str, Any] = {
    "episode": np.int64,
    "return": np.float64,
    "success": np.bool_,
    "steps": np.int32,
    "execution_time_s": np.float64,
    "epsilon": np.float64,
    "mean_loss": np.float64,
    "wall_s": np.float64,
    "env_steps": np.int64,
}
"""Scalar per-episode columns and their dtypes (``action_counts`` is the 2-D one)."""

EVAL_FIELDS: dict[str, Any] = {
    "episode": np.int64,
    "success_rate": np.float64,
    "mean_return": np.float64,
    "mean_time_s": np.float64,
    "n": np.int32,
    "wall_s": np.float64,
}

WALL_CLOCK_FIELDS = frozenset({"wall_s"})
"""Columns (episode and evaluation) that measure time, so differ between equal runs."""


def differing_columns(
    a: Mapping[str, Any], b: Mapping[str, Any], *, ignore: frozenset[str] = WALL_CLOCK_FIELDS
) -> list[str]:
    """The columns in which two logs' tables (``episodes()``, ``evals()``) differ, NaN equal to NaN,
    the wall-clock ones aside: ``[]`` for two runs that are the same run. A column in one table only
    differs."""

    def same(x: Any, y: Any) -> bool:
        x, y = np.asarray(x), np.asarray(y)
        return x.dtype == y.dtype and np.array_equal(x, y, equal_nan=x.dtype.kind in "fc")

    return [k for k in sorted((set(a) | set(b)) - ignore) if k not in a or k not in b or not same(a[k], b[k])]


class TrainLogError(ValueError):
    """A file that is not a readable stiffrl training log; ``str()`` is the one-line reason."""


def _float(v: Any) -> float:
    return float("nan") if v is None else float(v)


class TrainLog:
    """Per-episode and per-evaluation rows of one training run, kept in memory as columns.

    :param n_actions: size of the action set (the width of ``action_counts``).
    """

    def __init__(self, n_actions: int) -> None:
        self.n_actions = int(n_actions)
        self._ep: dict[str, list[Any]] = {k: [] for k in EPISODE_FIELDS}
        self._counts: list[list[int]] = []
        self._extra: dict[str, list[float]] = {}
        self._ev: dict[str, list[Any]] = {k: [] for k in EVAL_FIELDS}
        self._actions: list[list[int]] | None = None
        self._rewards: list[list[float]] | None = None
        self.attrs: dict[str, Any] = {}

    def __len__(self) -> int:
        return len(self._ep["episode"])

    @property
    def n_evals(self) -> int:
        """Number of evaluation rows."""
        return len(self._ev["episode"])

    # ------------------------------------------------------------------------------ adding rows
    def add_episode(
        self,
        row: Mapping[str, Any],
        extra: Mapping[str, float] | None = None,
        actions: Sequence[int] | None = None,
        rewards: Sequence[float] | None = None,
    ) -> None:
        """Append one training episode.

        Args:
            row: every key of :data:`EPISODE_FIELDS` plus ``action_counts`` (n_actions ints); None
                in a float column is stored as NaN.
            extra: additional float columns (a new name is NaN-filled for earlier rows).
            actions: the episode's per-step actions (kept only if given for every episode).
            rewards: the episode's per-step rewards (same).

        Raises:
            ValueError: a missing field, a wrong ``action_counts`` width, or an extra column that
                shadows a standard one.
        """
        missing = [k for k in (*EPISODE_FIELDS, "action_counts") if k not in row]
        if missing:
            raise ValueError(f"episode row lacks {', '.join(missing)}")
        counts = [int(c) for c in row["action_counts"]]
        if len(counts) != self.n_actions:
            raise ValueError(f"action_counts has {len(counts)} entries, the log {self.n_actions} actions")
        n = len(self)
        for k, dtype in EPISODE_FIELDS.items():
            v = row[k]
            if dtype is np.float64:
                self._ep[k].append(_float(v))
            else:
                self._ep[k].append(bool(v) if dtype is np.bool_ else int(v))
        self._counts.append(counts)
        extra = dict(extra or {})
        for k in extra:
            if k in EPISODE_FIELDS or k == "action_counts":
                raise ValueError(f"extra column {k!r} shadows a standard column")
            if k not in self._extra:
                self._extra[k] = [math.nan] * n
        for k, col in self._extra.items():
            col.append(_float(extra.get(k)))
        if actions is not None and rewards is not None and (n == 0 or self._actions is not None):
            if self._actions is None or self._rewards is None:
                self._actions, self._rewards = [], []
            self._actions.append([int(a) for a in actions])
            self._rewards.append([float(r) for r in rewards])
        else:  # per-step records only make sense for every episode
            self._actions = self._rewards = None

    def add_eval(
        self,
        episode: int,
        success_rate: float,
        mean_return: float,
        mean_time_s: float | None,
        n: int,
        wall_s: float | None = None,
    ) -> None:
        """Append one greedy evaluation (after ``episode`` training episodes, over ``n`` episodes;
        ``wall_s``: the run's wall-clock seconds when it ended)."""
        self._ev["episode"].append(int(episode))
        self._ev["success_rate"].append(float(success_rate))
        self._ev["mean_return"].append(float(mean_return))
        self._ev["mean_time_s"].append(_float(mean_time_s))
        self._ev["n"].append(int(n))
        self._ev["wall_s"].append(_float(wall_s))

    def truncate(self, n_episodes: int) -> None:
        """Keep the first ``n_episodes`` episodes and the evaluations made at or before them."""
        for col in (*self._ep.values(), self._counts, *self._extra.values()):
            del col[n_episodes:]
        for seq in (self._actions, self._rewards):
            if seq is not None:
                del seq[n_episodes:]
        keep = sum(1 for e in self._ev["episode"] if e <= n_episodes)
        for col in self._ev.values():
            del col[keep:]

    # ---------------------------------------------------------------------------------- reading
    def episodes(self) -> dict[str, np.ndarray]:
        """The per-episode columns as arrays (``action_counts`` is ``(n, n_actions)``)."""
        out = {k: np.asarray(v, dtype=EPISODE_FIELDS[k]) for k, v in self._ep.items()}
        out["action_counts"] = np.asarray(self._counts, dtype=np.int64).reshape(-1, self.n_actions)
        for k, v in self._extra.items():
            out[k] = np.asarray(v, dtype=np.float64)
        return out

    def evals(self) -> dict[str, np.ndarray]:
        """The evaluation columns as arrays."""
        return {k: np.asarray(v, dtype=EVAL_FIELDS[k]) for k, v in self._ev.items()}

    @property
    def extra_fields(self) -> list[str]:
        """Names of the extra per-episode columns."""
        return list(self._extra)

    def steps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Per-step ``(actions, rewards, offsets)`` when they were kept, else None."""
        if self._actions is None or self._rewards is None:
            return None
        lengths = [len(a) for a in self._actions]
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        flat_a = np.asarray([a for ep in self._actions for a in ep], dtype=np.int32)
        flat_r = np.asarray([r for ep in self._rewards for r in ep], dtype=np.float64)
        return flat_a, flat_r, offsets

    # ------------------------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        """The whole log as plain lists (for a training checkpoint; weights-only loadable)."""
        return {
            "n_actions": self.n_actions,
            "episodes": {k: list(v) for k, v in self._ep.items()},
            "action_counts": [list(c) for c in self._counts],
            "extra": {k: list(v) for k, v in self._extra.items()},
            "evals": {k: list(v) for k, v in self._ev.items()},
            "actions": None if self._actions is None else [list(a) for a in self._actions],
            "rewards": None if self._rewards is None else [list(r) for r in self._rewards],
        }

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any]) -> TrainLog:
        """The inverse of :meth:`state_dict`."""
        log = cls(int(state["n_actions"]))
        log._ep = {k: list(state["episodes"][k]) for k in EPISODE_FIELDS}
        log._counts = [list(c) for c in state["action_counts"]]
        log._extra = {k: list(v) for k, v in state["extra"].items()}
        log._ev = _eval_columns(state["evals"])
        log._actions = None if state["actions"] is None else [list(a) for a in state["actions"]]
        log._rewards = None if state["rewards"] is None else [list(r) for r in state["rewards"]]
        return log

    def write(self, path: str | Path, attrs: Mapping[str, Any] | None = None) -> None:
        """Write the log to ``path`` atomically (temp file + rename).

        Args:
            path: the target HDF5 file.
            attrs: root attributes (task_name, task_yaml, seed, config …); non-scalars are stored
                as JSON strings. ``format`` and ``schema_version`` are always this module's.
        """
        with atomic_target(path) as tmp:
            with h5py.File(tmp, "w") as f:
                f.attrs["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
                f.attrs["stiffrl_version"] = __version__
                for k, v in {**self.attrs, **dict(attrs or {})}.items():
                    f.attrs[k] = _attr_value(v)
                f.attrs["format"] = FORMAT
                f.attrs["schema_version"] = SCHEMA_VERSION
                f.attrs["n_actions"] = self.n_actions
                f.attrs["n_episodes"] = len(self)
                f.attrs["n_evals"] = self.n_evals
                g = f.create_group("episodes")
                for k, v in self.episodes().items():
                    g.create_dataset(k, data=v)
                g.attrs["extra"] = json.dumps(self.extra_fields)
                e = f.create_group("evals")
                for k, v in self.evals().items():
                    e.create_dataset(k, data=v)
                steps = self.steps()
                if steps is not None:
                    s = f.create_group("steps")
                    for k, v in zip(("actions", "rewards", "offsets"), steps, strict=True):
                        s.create_dataset(k, data=v, compression="lzf" if v.size > 1024 else None)


def _eval_columns(cols: Mapping[str, Any]) -> dict[str, list[Any]]:
    """The evaluation columns from a checkpoint or file; ``wall_s``, kept since session 9, is NaN
    in older ones (every other column is required)."""
    out = {k: list(cols[k]) for k in EVAL_FIELDS if k != "wall_s"}
    out["wall_s"] = list(cols["wall_s"]) if "wall_s" in cols else [math.nan] * len(out["episode"])
    return out


def _attr_value(v: Any) -> Any:
    if isinstance(v, str | int | float | bool | np.integer | np.floating):
        return v
    return json.dumps(v)


def read_trainlog(path: str | Path) -> TrainLog:
    """Read a training log written by :meth:`TrainLog.write`; ``.attrs`` holds its root attributes.

    Raises:
        TrainLogError: a missing file, not HDF5, not a stiffrl training log, or another schema
            version; the message is one line naming the file.
    """
    path = Path(path)
    with open_checked(path, FORMAT, SCHEMA_VERSION, "training log", TrainLogError) as f:
        log = TrainLog(int(f.attrs["n_actions"]))
        g = f["episodes"]
        log._ep = {k: g[k][()].tolist() for k in EPISODE_FIELDS}
        log._counts = g["action_counts"][()].reshape(-1, log.n_actions).tolist()
        log._extra = {k: g[k][()].tolist() for k in json.loads(g.attrs.get("extra", "[]"))}
        e = f["evals"]
        log._ev = _eval_columns({k: e[k][()].tolist() for k in EVAL_FIELDS if k in e})
        if "steps" in f:
            a, r, off = (f["steps"][k][()] for k in ("actions", "rewards", "offsets"))
            log._actions = [a[off[i] : off[i + 1]].tolist() for i in range(len(off) - 1)]
            log._rewards = [r[off[i] : off[i + 1]].tolist() for i in range(len(off) - 1)]
        log.attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    return log
