"""The sampling-study file (HDF5), written atomically; layout in ``docs/study.md``::

    /                               attrs: format = "stiffrl-study", schema_version = 1, kind = "sampling",
                                           stiffrl_version, created, task_name, task_file, task_yaml (the
                                           base task), policy, seed, episodes, workers, periods_ms,
                                           metric_definitions (JSON), plus any extra attrs
    /summary/<field>                (n_periods,) one row per period, in the order run: period_ms,
                                    episodes, successes, success_rate, unstable, contacted, recognised,
                                    mean_time_s, median_time_s, recognition_mean_ms,
                                    recognition_median_ms, max_dev_mean_N, max_dev_max_N, mean_dev_mean_N,
                                    max_dev_contact_mean_N, mean_dev_contact_mean_N, ripple_rms_mean_N,
                                    max_force_N (NaN
                                    where undefined), failures (JSON per period)
    /periods/<k:02d>/               attrs: period_ms, task_yaml (the validated task at this period)
    /periods/<k:02d>/episodes/<f>   per-episode rows, episode order: the results file's /summary
                                    columns (docs/results-files.md) plus t_touch_s, recognition_s,
                                    max_dev_N, mean_dev_N, max_dev_contact_N, mean_dev_contact_N,
                                    contact_window_s, ripple_rms_N (NaN where undefined)
    /periods/<k:02d>/actions/<i:06d>  (steps,) int16: each episode's stiffness index per agent step

No 1 kHz traces are stored (``stiffrl rollout`` with the period set in the task keeps them).
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from stiffrl.atomic import atomic_target
from stiffrl.io.hdf5 import open_checked
from stiffrl.io.results import EpisodeRecord, _attr_value, _summary_columns

FORMAT = "stiffrl-study"
SCHEMA_VERSION = 1

SUMMARY_FIELDS = (
    "period_ms",
    "episodes",
    "successes",
    "success_rate",
    "unstable",
    "contacted",
    "recognised",
    "mean_time_s",
    "median_time_s",
    "recognition_mean_ms",
    "recognition_median_ms",
    "max_dev_mean_N",
    "max_dev_max_N",
    "mean_dev_mean_N",
    "max_dev_contact_mean_N",
    "mean_dev_contact_mean_N",
    "ripple_rms_mean_N",
    "max_force_N",
)
_INT_FIELDS = {"episodes", "successes", "unstable", "contacted", "recognised"}


class StudyFileError(ValueError):
    """A file that is not a readable stiffrl study file; ``str()`` is the one-line reason."""


@dataclass
class StudyPeriod:
    """One period as stored: its task YAML, summary row, per-episode rows and actions."""

    period_ms: float
    task_yaml: str
    summary: dict[str, Any]
    rows: dict[str, np.ndarray]
    actions: list[np.ndarray]


PeriodData = tuple[float, str, Mapping[str, Any], Sequence[EpisodeRecord], Sequence[Mapping[str, Any]]]
"""(period_ms, validated task YAML, summary, episode records, per-episode metrics) of one period."""


def _nan(v: Any) -> float:
    return float("nan") if v is None else float(v)


def write_study(
    path: str | Path,
    attrs: Mapping[str, Any],
    periods: Sequence[
        tuple[float, str, Mapping[str, Any], Sequence[EpisodeRecord], Sequence[Mapping[str, Any]]]
    ],
    metric_units: Mapping[str, str],
) -> None:
    """Write a study file atomically.

    Args:
        path: the target file.
        attrs: root attributes (non-scalars stored as JSON).
        periods: per period: (period_ms, validated task YAML, summary, episode records, per-episode
            metrics with the keys of ``metric_units``).
        metric_units: the per-episode metric columns and their units.
    """
    with atomic_target(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        for k, v in attrs.items():
            f.attrs[k] = _attr_value(v)
        f.attrs["periods_ms"] = np.array([p[0] for p in periods], dtype=float)
        summ = f.create_group("summary")
        for name in SUMMARY_FIELDS:
            vals = [p[2].get(name) for p in periods]
            if name in _INT_FIELDS:
                summ.create_dataset(name, data=np.array([int(v or 0) for v in vals], dtype=np.int32))
            else:
                summ.create_dataset(name, data=np.array([_nan(v) for v in vals], dtype=float))
        summ.create_dataset(
            "failures",
            data=np.array([json.dumps(p[2].get("failures", {})) for p in periods], dtype=object),
            dtype=h5py.string_dtype(),
        )
        pg = f.create_group("periods")
        for k, (period, task_yaml, _summary, records, metrics) in enumerate(periods):
            g = pg.create_group(f"{k:02d}")
            g.attrs["period_ms"] = float(period)
            g.attrs["task_yaml"] = task_yaml
            eg = g.create_group("episodes")
            for name, col in _summary_columns(list(records)).items():
                if col.dtype == object:
                    eg.create_dataset(name, data=col.astype(str).astype(object), dtype=h5py.string_dtype())
                else:
                    eg.create_dataset(name, data=col)
            for name, unit in metric_units.items():
                ds = eg.create_dataset(name, data=np.array([_nan(m.get(name)) for m in metrics], dtype=float))
                ds.attrs["units"] = unit
            ag = g.create_group("actions")
            for i, rec in enumerate(records):
                ag.create_dataset(f"{i:06d}", data=np.asarray(rec.actions, dtype=np.int16))


def _decode(v: Any) -> Any:
    return v.decode() if isinstance(v, bytes) else v


def read_study(path: str | Path) -> tuple[dict[str, Any], list[StudyPeriod]]:
    """Root attributes and the periods of a study file (checked: format and schema version).

    Raises:
        StudyFileError: missing, not HDF5, not a study file or another schema version (one line).
    """
    path = Path(path)
    with open_checked(path, FORMAT, SCHEMA_VERSION, "study file", StudyFileError) as f:
        attrs = {k: _decode(v) for k, v in f.attrs.items()}
        summ = {name: ds[()] for name, ds in f["summary"].items()}
        out: list[StudyPeriod] = []
        for k, key in enumerate(sorted(f["periods"])):
            g = f["periods"][key]
            rows = {}
            for name, ds in g["episodes"].items():
                arr = ds[()]
                if arr.dtype == object:
                    arr = np.array([_decode(v) for v in arr], dtype=object)
                rows[name] = arr
            row = {}
            for name, col in summ.items():
                v = col[k]
                row[name] = json.loads(_decode(v)) if name == "failures" else v.item()
            actions = [g["actions"][a][()] for a in sorted(g["actions"])]
            out.append(
                StudyPeriod(float(g.attrs["period_ms"]), _decode(g.attrs["task_yaml"]), row, rows, actions)
            )
    return attrs, out
