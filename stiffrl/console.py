"""What the commands show in a terminal: rich tables and lines built from summaries, never printed here.

The CLI (:mod:`stiffrl.cli`) wires and prints; these builders turn the library's summaries
(:func:`stiffrl.experiments.rollout.summarise`, an evaluation's records, a sampling study, a training
result) into :class:`rich.table.Table` objects and lines, so that what a user reads is one piece of
code per view and can be tested without running a command.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table


def fmt(v: float | None, digits: int = 3) -> str:
    """A number with ``digits`` decimals, or "—" for a missing one."""
    return "—" if v is None else f"{v:.{digits}f}"


def progress_bar(console: Console) -> Progress:
    """The progress bar of a run of jobs: description, bar, done/total, a status field, time left."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[status]}"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
    )


def rollout_table(summary: dict[str, Any], title: str) -> Table:
    """``rollout``'s table: success, times, peak forces, penetration, failures."""

    def val(v: Any, unit: str = "", scale: float = 1.0, digits: int = 3) -> str:
        return "—" if v is None else f"{v * scale:.{digits}f}{unit}"

    t = Table(title=title, show_header=False)
    t.add_column("metric")
    t.add_column("value", justify="right")
    rate = summary["success_rate"]
    t.add_row("episodes", str(summary["episodes"]))
    t.add_row("success", f"{summary['successes']} ({val(rate, ' %', 100, 1)})")
    t.add_row(
        "execution time mean / median",
        f"{val(summary['mean_time_s'], ' s')} / {val(summary['median_time_s'], ' s')}",
    )
    t.add_row("search time mean", val(summary["mean_search_s"], " s"))
    t.add_row("insertion time mean", val(summary["mean_insert_s"], " s"))
    t.add_row("peak |F| (10 ms mean, F/T)", val(summary["max_force_N"], " N", digits=2))
    t.add_row("peak |τ| (10 ms mean, F/T)", val(summary["max_torque_Nm"], " Nm", digits=3))
    t.add_row("peak raw contact |F|", val(summary["max_contact_force_N"], " N", digits=2))
    t.add_row("worst geometric overlap", val(summary["max_penetration_geometric_um"], " µm", digits=2))
    t.add_row(
        "deepest Bullet contact depth (stale points)", val(summary["max_penetration_um"], " µm", digits=2)
    )
    if summary["failures"]:
        t.add_row("failures", ", ".join(f"{k} {v}" for k, v in sorted(summary["failures"].items())))
    return t


def evaluation_table(summary: dict[str, Any], records: list[Any], title: str) -> Table:
    """``evaluate``'s table: success, mean / median / max of times and peaks, failures by reason."""
    from stiffrl.analysis import metric_rows

    t = Table(title=title)
    t.add_column("metric")
    t.add_column("mean", justify="right")
    t.add_column("median", justify="right")
    t.add_column("max", justify="right")
    n = summary["episodes"]
    rate = summary["success_rate"]
    t.add_row("episodes", str(n), "", "")
    t.add_row("success", f"{summary['successes']} ({fmt(None if rate is None else 100 * rate, 1)} %)", "", "")
    for row in metric_rows(records):
        t.add_row(
            f"{row.label} ({row.unit})",
            fmt(row.mean, row.digits),
            fmt(row.median, row.digits),
            fmt(row.max, row.digits),
        )
    for reason, count in sorted(summary["failures"].items()):
        t.add_row(f"failed: {reason}", f"{count} ({100 * count / max(n, 1):.1f} %)", "", "")
    return t


def training_lines(result: Any, run_dir: Path) -> list[str]:
    """What ``train`` says at the end: the best greedy evaluation, and where the time went."""
    lines = []
    best = result.best_eval
    if best is not None:
        lines.append(
            f"best greedy evaluation: {best.success_rate:.0%} success over {best.n} held-out episodes "
            f"(after episode {best.episode}) → {run_dir / 'best.pt'}"
        )
    share_env = result.time_in_env_s / result.wall_s if result.wall_s else float("nan")
    share_learn = result.time_in_learning_s / result.wall_s if result.wall_s else float("nan")
    lines.append(
        f"{result.episodes_done} episodes in {result.wall_s:.0f} s "
        f"({60 * result.episodes_done / max(result.wall_s, 1e-9):.1f} episodes/min; "
        f"{share_env:.0%} in the simulator, {share_learn:.0%} in learning)"
    )
    return lines


STUDY_NOTE = (
    "recognition: true contact → first agent step with another stiffness (mean over the episodes "
    "that switched / made contact); deviations: F/T f_z over [contact, end of search], mean over "
    "episodes of each episode's max / mean; ripple: f_z minus its 50 ms moving mean (docs/study.md)"
)
"""The line under the sampling study's table: what its columns measure."""


def study_table(study: Any, title: str) -> Table:
    """``study sampling``'s table (the paper's Table II): one row per admittance period."""
    t = Table(title=title)
    for col in (
        "admittance period",
        "success",
        "unstable",
        "recognition of contact",
        "max |f_z − f̄_z|",
        "mean |f_z − f̄_z|",
        "ripple (rms)",
        "execution time",
    ):
        t.add_column(col, justify="right")
    for s in study.summaries():
        rec = fmt(s["recognition_mean_ms"], 0)
        t.add_row(
            f"{s['period_ms']:g} ms",
            f"{s['successes']}/{s['episodes']}",
            str(s["unstable"]),
            f"{rec} ms ({s['recognised']}/{s['contacted']})" if rec != "—" else f"— (0/{s['contacted']})",
            f"{fmt(s['max_dev_mean_N'], 2)} N",
            f"{fmt(s['mean_dev_mean_N'], 2)} N",
            f"{fmt(s['ripple_rms_mean_N'], 3)} N",
            f"{fmt(s['mean_time_s'], 2)} s",
        )
    return t
