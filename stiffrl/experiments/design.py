"""`stiffrl design-stiffness`: design matrices from deformation specs and analyse action sets."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from rich.console import Console
from rich.table import Table

from stiffrl.atomic import atomic_write_text
from stiffrl.config import (
    AXES,
    AdmittanceConfig,
    TaskError,
    load_design_spec,
    load_task,
    resolve_task_path,
)
from stiffrl.control import stiffness as stf


@dataclass
class DesignResult:
    """The analysed matrices, and the designed one when a spec was given."""

    reports: list[stf.StiffnessReport]
    discretisation: str
    periods_s: tuple[float, ...]
    designed: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = ""

    def to_json(self) -> dict[str, object]:
        """``{"matrices": [...], "discretisation", "periods_ms", "designed"}``."""
        return {
            "matrices": [stf.report_to_json_dict(r) for r in self.reports],
            "discretisation": self.discretisation,
            "periods_ms": [stf.period_key_ms(p) for p in self.periods_s],
            "designed": sorted(self.designed),
            "source": self.source,
        }


def design_and_analyse(
    task_path: Path | None,
    spec_path: Path | None,
    only: list[str] | None = None,
    periods_s: tuple[float, ...] = (0.001, 0.002, 0.005, 0.02),
    discretisation: Literal["exact", "euler"] | None = None,
) -> DesignResult:
    """Load the task and/or spec, design, and analyse.

    The admittance inertia, damping and discretisation come from the task when one is given, else
    from the schema's defaults (``AdmittanceConfig()``).

    Raises:
        TaskError: bad files, an unknown ``only`` name, or a spec whose design is singular.
    """
    task = load_task(task_path) if task_path is not None else None
    adm = task.admittance if task is not None else AdmittanceConfig()
    disc = discretisation or adm.discretisation
    matrices: dict[str, stf.TimeVaryingStiffness | np.ndarray] = {}
    designed: dict[str, np.ndarray] = {}
    if task is not None:
        matrices.update(stf.action_set(task.stiffness))
    if spec_path is not None:
        spec = load_design_spec(spec_path)
        defo, wrench = spec.arrays()
        rot = stf.axis_rotation(spec.rotate.axis, spec.rotate.angle_rad) if spec.rotate is not None else None
        try:
            k = stf.design_stiffness(defo, wrench, rot)
        except ValueError as exc:
            raise TaskError(f"{spec_path}: axes: {exc}") from None
        designed[spec.name] = k
        matrices[spec.name] = k
        if only is None:
            only = [spec.name]
    if only is not None:
        unknown = [n for n in only if n not in matrices]
        if unknown:
            where = task_path or spec_path
            raise TaskError(f"{where}: --matrix {unknown[0]!r}: no such matrix (have {', '.join(matrices)})")
        matrices = {n: matrices[n] for n in only}
    d = np.asarray(adm.damping, dtype=float) if adm.damping is not None else None
    try:
        reports = stf.analyse_action_set(
            matrices, adm.mass_matrix, d, adm.damping_ratio if d is None else None, periods_s, disc
        )
    except stf.SingularStiffnessError as exc:
        raise TaskError(f"{spec_path or task_path}: {exc}") from None
    source = ", ".join(str(p) for p in (task_path, spec_path) if p is not None)
    return DesignResult(reports, disc, periods_s, designed, source)


def write_designed(result: DesignResult, out: Path, task_path: Path | None) -> None:
    """Write the designed matrices in task-file format (atomically).

    With a task: a variant task file that ``extends`` it and appends the designed matrices to its
    action set, so it validates as it stands. Without: a ``stiffness.matrices`` fragment.
    """
    entries = {
        name: {"full": [[round(float(v), 9) for v in row] for row in k], "note": "designed"}
        for name, k in result.designed.items()
    }
    header = f"# Written by `stiffrl design-stiffness` from {result.source}.\n"
    if task_path is not None:
        task = load_task(task_path)
        rel = os.path.relpath(resolve_task_path(task_path).resolve(), out.resolve().parent)
        actions = [
            *task.stiffness.action_names,
            *[n for n in entries if n not in task.stiffness.action_names],
        ]
        data = {
            "extends": rel,
            "name": f"{task.name}-designed",
            "stiffness": {"matrices": entries, "actions": actions},
        }
    else:
        data = {"stiffness": {"matrices": entries}}
    atomic_write_text(out, header + yaml.safe_dump(data, sort_keys=False))


def _fmt_vec_mm(v: np.ndarray) -> str:
    return " ".join(f"{x * 1e3:+.3f}" for x in v[:3])


def print_report(result: DesignResult, console: Console) -> None:
    """Render the analysis as rich tables: one summary table, then each designed matrix."""
    periods = result.periods_s
    table = Table(
        title=f"Stiffness analysis ({result.discretisation} discretisation of M ẍ + D ẋ + K x = F)",
        header_style="bold",
    )
    table.add_column("K")
    table.add_column("Δ under +1 N f_z\nx, y, z [mm]", justify="right")
    table.add_column("sym")
    table.add_column("min eig\nsym part", justify="right")
    table.add_column("cond", justify="right")
    for p in periods:
        table.add_column(f"ρ\n{stf.period_key_ms(p)} ms", justify="right")
    warnings: list[str] = []
    for r in result.reports:
        warnings.extend(r.warnings)
        cells = []
        for p in periods:
            rho = r.spectral_radius[p]
            style = "green" if r.stable_at[p] else "red"
            cells.append(f"[{style}]{rho:.4f}[/{style}]")
        name = r.name + (" (t-var)" if r.time_varying else "")
        table.add_row(
            name,
            _fmt_vec_mm(r.fz_deflection),
            "yes" if r.symmetric else "[yellow]no[/yellow]",
            f"{r.min_eig_sym:.4g}",
            f"{r.condition:.3g}",
            *cells,
        )
    console.print(table)
    console.print(
        "ρ: spectral radius of the discrete transition at each admittance period (stable when < 1, "
        "green); for a time-varying K, of the monodromy over one period of its variation."
    )
    for w in warnings:
        console.print(f"[yellow]warning[/yellow]: {w}", highlight=False)
    for name, k in result.designed.items():
        kt = Table(title=f"designed {name} (N/m, N/rad, Nm/m, Nm/rad)", show_header=True)
        kt.add_column("")
        for a in AXES:
            kt.add_column(a, justify="right")
        tiny = 1e-12 * float(np.max(np.abs(k)))  # round-off of the inversion, not design
        for a, row in zip(AXES, k, strict=True):
            kt.add_row(a, *[f"{(v if abs(v) > tiny else 0.0):.6g}" for v in row])
        console.print(kt)
