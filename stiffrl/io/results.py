"""The stiffrl results file (HDF5): the only module that imports h5py.

Layout, schema version 1 (documented in the README, "Results files")::

    /                          attrs: format = "stiffrl-results", schema_version = 1, kind,
                                      stiffrl_version, created (UTC ISO 8601), task_name,
                                      task_yaml (the validated task, resolved), seed, policy,
                                      plus any extra attrs of the run (JSON strings for non-scalars)
    /summary/<field>           one entry per episode, episode order: success (bool), failure_reason
                               (str, "" on success), steps, t_end_s, t_contact_s, t_search_end_s,
                               t_insert_end_s, search_time_s, insert_time_s, execution_time_s (NaN
                               where undefined), peak_force_N, peak_torque_Nm, peak_contact_force_N,
                               max_penetration_m, max_penetration_geometric_m (NaN: not
                               checked), switches, offset_mm (n, 2), hole_error_mm (n, 2),
                               end_tip_mm (n, 3: where the part's tip ended, from the true
                               hole's top centre; NaN for an episode that raised or never
                               placed the part, absent from files written before it),
                               tilt_deg, episode_seed
    /episodes/<i:06d>/actions  (steps,) int16 — the stiffness index chosen at each agent step
    /episodes/<i:06d>/traces/<channel>   1 kHz traces (optional), units in each dataset's "units"
                               attr: t [s], tip_pos [m], part_tip_pos [m], x_traj [m], x_adm [m, rad],
                               wrench [N, Nm], contact_wrench [N, Nm], q [rad], tau [Nm], k_index

Optional /summary columns, present only when some episode has them: align_time_s, t_align_end_s and
mesh_error_deg (the drawn fixed-gear phase, degrees) (gear tasks),
watchdog_events, watchdog_late and watchdog_lost (int32; ``--policy tcp://``: the controller's
watchdog, docs/protocol.md), substep_ticks (int32; tasks with ``physics.substep_zones``: the ticks
whose physics step ran sub-stepped, docs/physics.md), and in sweep files cell_ix, cell_iy (int32)
and episode_index (int64).

A **sweep** file (``kind = "sweep"``, same format and schema version) is a results file without
traces, plus the grid (``docs/results-files.md``)::

    /                          attrs as above, plus episodes_per_cell, nx, ny, reset_options (JSON)
    /grid/x_mm (nx,), /grid/y_mm (ny,)      cell centres: start offsets from the nominal hole, mm
    /grid/success_rate (ny, nx)             NaN where the cell has not been run
    /grid/successes, /grid/episodes (ny, nx) int32
    /grid/mean_time_s (ny, nx)              mean execution time of the successes, NaN where none

Files are written whole to a temporary file in the same folder and renamed over the target, so a
reader never sees a half-written file, and an interrupted run leaves the last complete version.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from stiffrl.atomic import atomic_target
from stiffrl.io.hdf5 import open_checked

FORMAT = "stiffrl-results"
SCHEMA_VERSION = 1

TRACE_UNITS = {
    "t": "s",
    "tip_pos": "m",
    "part_tip_pos": "m",
    "x_traj": "m",
    "x_adm": "m, m, m, rad, rad, rad",
    "wrench": "N, N, N, Nm, Nm, Nm",
    "contact_wrench": "N, N, N, Nm, Nm, Nm",
    "q": "rad",
    "tau": "Nm",
    "k_index": "action index",
}

SUMMARY_FLOAT_FIELDS = (
    "t_end_s",
    "t_contact_s",
    "t_search_end_s",
    "t_insert_end_s",
    "search_time_s",
    "insert_time_s",
    "execution_time_s",
    "peak_force_N",
    "peak_torque_Nm",
    "peak_contact_force_N",
    "max_penetration_m",
    "max_penetration_geometric_m",
    "tilt_deg",
)


OPTIONAL_SUMMARY_FIELDS: dict[str, Any] = {
    "align_time_s": np.float64,
    "t_align_end_s": np.float64,
    "mesh_error_deg": np.float64,
    "cell_ix": np.int32,
    "cell_iy": np.int32,
    "episode_index": np.int64,
    "watchdog_events": np.int32,
    "watchdog_late": np.int32,
    "watchdog_lost": np.int32,
    "substep_ticks": np.int32,
}
"""/summary columns written only when some episode has the key (NaN or −1 where another lacks it)."""

SWEEP_KIND = "sweep"


class ResultsFileError(ValueError):
    """A file that is not a readable stiffrl results file; ``str()`` is the one-line reason."""


@dataclass
class EpisodeRecord:
    """One episode as stored: the summary row, the actions, and optionally the traces."""

    summary: dict[str, Any]
    actions: np.ndarray
    traces: dict[str, np.ndarray] | None = None


@dataclass
class Results:
    """A whole results file in memory."""

    attrs: dict[str, Any]
    episodes: list[EpisodeRecord] = field(default_factory=list)

    def summary_table(self) -> dict[str, np.ndarray]:
        """The /summary columns."""
        return _summary_columns(self.episodes)


def _nan(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _summary_columns(episodes: list[EpisodeRecord]) -> dict[str, np.ndarray]:
    rows = [e.summary for e in episodes]
    cols: dict[str, np.ndarray] = {
        "success": np.array([bool(r["success"]) for r in rows], dtype=bool),
        "failure_reason": np.array([r.get("failure_reason") or "" for r in rows], dtype=object),
        "steps": np.array([int(r["steps"]) for r in rows], dtype=np.int32),
        "switches": np.array([int(r.get("switches", 0)) for r in rows], dtype=np.int32),
        "episode_seed": np.array([int(r.get("episode_seed", 0)) for r in rows], dtype=np.int64),
        "offset_mm": np.array([r.get("offset_mm", (np.nan, np.nan)) for r in rows], dtype=float).reshape(
            -1, 2
        ),
        "hole_error_mm": np.array(
            [r.get("hole_error_mm", (np.nan, np.nan)) for r in rows], dtype=float
        ).reshape(-1, 2),
        "end_tip_mm": np.array(
            [r.get("end_tip_mm") or (np.nan, np.nan, np.nan) for r in rows], dtype=float
        ).reshape(-1, 3),
    }
    for name in SUMMARY_FLOAT_FIELDS:
        cols[name] = np.array([_nan(r.get(name)) for r in rows], dtype=float)
    for name, dtype in OPTIONAL_SUMMARY_FIELDS.items():
        if any(r.get(name) is not None for r in rows):
            if np.issubdtype(dtype, np.floating):
                cols[name] = np.array([_nan(r.get(name)) for r in rows], dtype=dtype)
            else:
                ints = [-1 if r.get(name) is None else int(r[name]) for r in rows]
                cols[name] = np.array(ints, dtype=dtype)
    return cols


def _attr_value(v: Any) -> Any:
    if isinstance(v, str | int | float | bool | np.integer | np.floating):
        return v
    return json.dumps(v)


def write_results(path: str | Path, results: Results, traces: bool = True) -> None:
    """Write ``results`` to ``path`` atomically (temp file + rename).

    Args:
        path: the target file.
        results: attributes and episodes.
        traces: store the 1 kHz traces of episodes that have them.
    """
    with atomic_target(path) as tmp:
        with h5py.File(tmp, "w") as f:
            _write_into(f, results, traces)


def _write_into(f: h5py.File, results: Results, traces: bool) -> None:
    """Root attributes, /summary and /episodes of ``results`` into an open, empty file."""
    f.attrs["format"] = FORMAT
    f.attrs["schema_version"] = SCHEMA_VERSION
    f.attrs.setdefault("created", _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
    for k, v in results.attrs.items():
        f.attrs[k] = _attr_value(v)
    f.attrs["n_episodes"] = len(results.episodes)
    summ = f.create_group("summary")
    for name, col in _summary_columns(results.episodes).items():
        if col.dtype == object:
            summ.create_dataset(name, data=col.astype(str).astype(object), dtype=h5py.string_dtype())
        else:
            summ.create_dataset(name, data=col)
    eps = f.create_group("episodes")
    for i, ep in enumerate(results.episodes):
        g = eps.create_group(f"{i:06d}")
        g.create_dataset("actions", data=np.asarray(ep.actions, dtype=np.int16))
        if traces and ep.traces is not None:
            tg = g.create_group("traces")
            for name, arr in ep.traces.items():
                ds = tg.create_dataset(name, data=arr, compression="lzf" if arr.size > 1024 else None)
                ds.attrs["units"] = TRACE_UNITS.get(name, "")


def _open(path: Path) -> h5py.File:
    return open_checked(path, FORMAT, SCHEMA_VERSION, "results file", ResultsFileError)


def read_attrs(path: str | Path) -> dict[str, Any]:
    """The root attributes of a results file (checked)."""
    path = Path(path)
    with _open(path) as f:
        return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}


def read_summary(path: str | Path) -> dict[str, np.ndarray]:
    """The /summary columns of a results file (checked)."""
    path = Path(path)
    with _open(path) as f:
        out = {}
        for name, ds in f["summary"].items():
            arr = ds[()]
            if arr.dtype == object:
                arr = np.array([v.decode() if isinstance(v, bytes) else v for v in arr], dtype=object)
            out[name] = arr
        return out


def _row(summary: dict[str, np.ndarray], i: int) -> dict[str, Any]:
    row = {
        k: (v[i].tolist() if np.ndim(v[i]) else v[i].item() if hasattr(v[i], "item") else v[i])
        for k, v in summary.items()
    }
    row["failure_reason"] = row["failure_reason"] or None
    return row


def _episode(
    f: h5py.File, summary: dict[str, np.ndarray], i: int, traces: bool, channels: Iterable[str] | None = None
) -> EpisodeRecord:
    g = f["episodes"][f"{i:06d}"]
    tr = None
    if traces and "traces" in g:
        keep = None if channels is None else set(channels)
        tr = {k: ds[()] for k, ds in g["traces"].items() if keep is None or k in keep}
    return EpisodeRecord(_row(summary, i), g["actions"][()], tr)


def read_results(path: str | Path, traces: bool = True, channels: Iterable[str] | None = None) -> Results:
    """A whole results file (checked); the inverse of :func:`write_results`.

    Args:
        path: the file.
        traces: read the episodes' traces (where stored).
        channels: only these trace channels (default: all).
    """
    path = Path(path)
    summary = read_summary(path)
    attrs = read_attrs(path)
    with _open(path) as f:
        n = int(f.attrs["n_episodes"])
        episodes = [_episode(f, summary, i, traces, channels) for i in range(n)]
    return Results(attrs, episodes)


def read_episode(path: str | Path, index: int, traces: bool = True) -> EpisodeRecord:
    """Episode ``index`` (0-based, file order) of a results file (checked).

    Raises:
        ResultsFileError: not a results file, or no such episode (one line naming the file).
    """
    path = Path(path)
    summary = read_summary(path)
    with _open(path) as f:
        n = int(f.attrs["n_episodes"])
        if not 0 <= index < n:
            span = f"0–{n - 1}" if n else "none"
            raise ResultsFileError(f"{path}: no episode {index} (the file has {n} episodes: {span})")
        return _episode(f, summary, index, traces)


def require_kind(path: str | Path, attrs: Mapping[str, Any], *kinds: str) -> None:
    """Refuse a results file whose ``kind`` attribute is not one of ``kinds`` (one line)."""
    kind = attrs.get("kind", "")
    if kind not in kinds:
        raise ResultsFileError(f"{path}: a {kind or 'kind-less'} results file; expected {' or '.join(kinds)}")


# ---------------------------------------------------------------------------------------- sweeps
@dataclass
class Sweep:
    """An offset sweep: a grid of start offsets, ``episodes_per_cell`` episodes in each cell.

    Every episode's summary carries ``cell_ix``, ``cell_iy`` (its cell: ``x_mm[cell_ix]``,
    ``y_mm[cell_iy]``) and ``episode_index`` (the run-wide index its seed came from). Cells not yet
    run have no episodes.
    """

    attrs: dict[str, Any]
    x_mm: np.ndarray
    y_mm: np.ndarray
    episodes_per_cell: int
    episodes: list[EpisodeRecord] = field(default_factory=list)

    @property
    def vary(self) -> str:
        """What the grid set: ``start`` (start offsets; files without the attribute) or ``hole``."""
        return str(self.attrs.get("vary", "start"))

    def grids(self) -> dict[str, np.ndarray]:
        """``success_rate``, ``successes``, ``episodes``, ``mean_time_s``, each (ny, nx)."""
        shape = (len(self.y_mm), len(self.x_mm))
        n = np.zeros(shape, dtype=np.int32)
        ok = np.zeros(shape, dtype=np.int32)
        t_sum = np.zeros(shape)
        for ep in self.episodes:
            s = ep.summary
            iy, ix = int(s["cell_iy"]), int(s["cell_ix"])
            n[iy, ix] += 1
            if s.get("success"):
                ok[iy, ix] += 1
                t_sum[iy, ix] += _nan(s.get("execution_time_s"))
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(n > 0, ok / np.maximum(n, 1), np.nan)
            mean_t = np.where(ok > 0, t_sum / np.maximum(ok, 1), np.nan)
        return {"success_rate": rate, "successes": ok, "episodes": n, "mean_time_s": mean_t}


def write_sweep(path: str | Path, sweep: Sweep) -> None:
    """Write a sweep file atomically: a results file of kind "sweep" (no traces) plus ``/grid``."""
    attrs = {
        **sweep.attrs,
        "kind": SWEEP_KIND,
        "episodes_per_cell": int(sweep.episodes_per_cell),
        "nx": len(sweep.x_mm),
        "ny": len(sweep.y_mm),
    }
    with atomic_target(path) as tmp:
        with h5py.File(tmp, "w") as f:
            _write_into(f, Results(attrs, sweep.episodes), traces=False)
            g = f.create_group("grid")
            g.create_dataset("x_mm", data=np.asarray(sweep.x_mm, dtype=np.float64)).attrs["units"] = "mm"
            g.create_dataset("y_mm", data=np.asarray(sweep.y_mm, dtype=np.float64)).attrs["units"] = "mm"
            units = {"success_rate": "", "successes": "", "episodes": "", "mean_time_s": "s"}
            for name, arr in sweep.grids().items():
                g.create_dataset(name, data=arr).attrs["units"] = units[name]


def read_sweep(path: str | Path) -> Sweep:
    """A sweep file (checked: format, schema version, kind)."""
    path = Path(path)
    attrs = read_attrs(path)
    require_kind(path, attrs, SWEEP_KIND)
    res = read_results(path, traces=False)
    with _open(path) as f:
        if "grid" not in f:
            raise ResultsFileError(f"{path}: a sweep file without its /grid group")
        x, y = f["grid"]["x_mm"][()], f["grid"]["y_mm"][()]
    return Sweep(attrs, x, y, int(attrs["episodes_per_cell"]), res.episodes)


def episode_record(
    summary: Mapping[str, Any], actions: Iterable[int], traces: dict[str, np.ndarray] | None
) -> EpisodeRecord:
    """Build a record from an episode summary dict (keys as :class:`EpisodeSummary.as_dict`)."""
    s = dict(summary)
    rename = {
        "t_end": "t_end_s",
        "t_contact": "t_contact_s",
        "t_search_end": "t_search_end_s",
        "t_insert_end": "t_insert_end_s",
        "t_align_end": "t_align_end_s",
    }
    for old, new in rename.items():
        if old in s:
            s[new] = s.pop(old)
    return EpisodeRecord(s, np.asarray(list(actions), dtype=np.int16), traces)
