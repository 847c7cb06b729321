"""Figures as PNGs. Plots read results files and training logs; they never run the simulator."""

from __future__ import annotations

import json
from pathlib import Path, PurePath

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from stiffrl import analysis
from stiffrl.analysis import FRAMES, PHASES, ActionMap, action_map, phase_times, task_of
from stiffrl.atomic import atomic_target
from stiffrl.io.results import (
    EpisodeRecord,
    ResultsFileError,
    Sweep,
    read_attrs,
    read_episode,
    read_results,
    read_sweep,
)
from stiffrl.io.trainlog import read_trainlog

#: One column of a two-column paper, inches.
COLUMN_WIDTH_IN = 3.5


def policy_label(policy: object) -> str:
    """How a figure names a policy: a built-in as given (``oracle``, ``fixed:K4``), a policy file by
    its run folder and name (``peg__1__20261216-101010/best.pt``), never by the absolute path it had
    on the machine that made the results."""
    text = str(policy)
    if "/" not in text and "\\" not in text and not text.endswith(".pt"):
        return text
    path = PurePath(text.replace("\\", "/"))
    return f"{path.parent.name}/{path.name}" if path.parent.name else path.name


def _save(fig: plt.Figure, out: Path) -> None:
    """Write a figure atomically (temp file + rename)."""
    try:
        with atomic_target(out, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=200, bbox_inches="tight")
    finally:
        plt.close(fig)


def learning_curve(log_path: Path, out: Path, window: int = 20, confidence: float = 0.9) -> None:
    """The paper's reward figure: moving mean return (window episodes) with a confidence band,
    and the training success rate over the same window."""
    log = read_trainlog(log_path)
    ep, mean, lo, hi = analysis.learning_curve(log, window=window, confidence=confidence)
    cols = log.episodes()
    success = np.asarray(cols["success"], dtype=float)
    roll = np.array([success[max(0, i - window + 1) : i + 1].mean() for i in range(len(success))])
    fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, 2.4))
    ax.fill_between(ep, lo, hi, color="0.8", label=f"{confidence:.0%} confidence")
    ax.plot(ep, mean, color="k", lw=1.2, label=f"mean return ({window} episodes)")
    ax.set_xlabel("episode")
    ax.set_ylabel("return")
    ax.set_ylim(-1.1, 1.05)
    ax2 = ax.twinx()
    ax2.plot(ep, roll, color="tab:blue", lw=0.8, alpha=0.7, label="training success rate")
    ax2.set_ylabel(f"training success ({window}-ep. mean)", color="tab:blue")
    ax2.set_ylim(0, 1.05)
    first = np.flatnonzero((roll >= 0.9) & (np.arange(len(roll)) >= window - 1))
    if first.size:
        ax.axvline(ep[first[0]], color="tab:red", lw=0.8, ls="--")
        ax.text(ep[first[0]], -1.05, f" 90 % at {int(ep[first[0]])}", color="tab:red", fontsize=7)
    ax.legend(loc="lower right", fontsize=MIN_FONT_PT, frameon=False)
    ax.set_title(str(log.attrs.get("task_name", "")), fontsize=8)
    ax.tick_params(labelsize=7)
    ax2.tick_params(labelsize=7)
    _save(fig, out)


# ------------------------------------------------------------------------------ evaluation suite
#: Two columns of a two-column paper, inches.
PAGE_WIDTH_IN = 7.0
#: Smallest font size on any figure, points.
MIN_FONT_PT = 7


def _k_colour(i: int) -> tuple[float, float, float, float]:
    """The colour of stiffness index ``i`` (the same on every figure)."""
    return plt.get_cmap("tab10")(i % 10)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted cell centres (±0.5 around a single centre)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def sweep_heatmap_figure(sweep: Sweep) -> plt.Figure:
    """Success rate per start-offset cell, the rate (%) printed in each cell ("–": not run)."""
    grids = sweep.grids()
    rate = grids["success_rate"]
    x, y = np.asarray(sweep.x_mm, float), np.asarray(sweep.y_mm, float)
    nx, ny = len(x), len(y)
    width = max(COLUMN_WIDTH_IN, 0.25 * nx + 1.2)
    height = min(max(2.2, width * 0.85 * ny / max(nx, 1)), 8.0)
    fig, ax = plt.subplots(figsize=(width, height))
    ax.set_facecolor("0.88")
    cmap = plt.get_cmap("viridis")
    mesh = ax.pcolormesh(
        _edges(x), _edges(y), np.ma.masked_invalid(100 * rate), cmap=cmap, vmin=0, vmax=100, shading="flat"
    )
    for iy in range(ny):
        for ix in range(nx):
            r = rate[iy, ix]
            text, colour = ("–", "0.3") if np.isnan(r) else (f"{100 * r:.0f}", "k" if r >= 0.5 else "w")
            ax.text(x[ix], y[iy], text, ha="center", va="center", fontsize=MIN_FONT_PT, color=colour)
    cb = fig.colorbar(mesh, ax=ax, fraction=0.05, pad=0.03)
    cb.set_label("success rate (%)", fontsize=8)
    cb.ax.tick_params(labelsize=MIN_FONT_PT)
    hole = sweep.vary == "hole"
    ax.set_xlabel("hole error e_x (mm)" if hole else "start offset Δx (mm)", fontsize=8)
    ax.set_ylabel("hole error e_y (mm)" if hole else "start offset Δy (mm)", fontsize=8)
    if nx <= 12:
        ax.set_xticks(x)
    if ny <= 12:
        ax.set_yticks(y)
    ax.tick_params(labelsize=MIN_FONT_PT)
    span_x, span_y = np.ptp(_edges(x)), np.ptp(_edges(y))
    if 1 / 3 <= span_x / span_y <= 3:
        ax.set_aspect("equal")
    n = sweep.episodes_per_cell
    tilt = json.loads(str(sweep.attrs.get("reset_options", "{}")) or "{}").get("tilt_deg")
    what = "hole error swept" if hole else "start offset swept"
    jitter = float(sweep.attrs.get("cell_jitter_mm", 0.0))
    ax.set_title(
        f"{sweep.attrs.get('task_name', '')}: {policy_label(sweep.attrs.get('policy', ''))}\n"
        f"{what}{'' if tilt is None else f', {tilt:g}°'}, {n} episode{'s' if n != 1 else ''} per cell"
        f"{f' (±{jitter:g} mm)' if jitter else ''}",
        fontsize=8,
    )
    return fig


def sweep_heatmap(sweep: Sweep | Path, out: Path) -> None:
    """Write the success-rate heatmap of a sweep (or a sweep file) as a PNG."""
    if not isinstance(sweep, Sweep):
        sweep = read_sweep(sweep)
    _save(sweep_heatmap_figure(sweep), out)


_PHASE_COLOURS = {"search": "tab:blue", "alignment": "tab:green", "insertion": "tab:orange"}
_PHASE_STYLES = {"search": "--", "alignment": "-.", "insertion": ":"}


def histogram_figure(
    datasets: list[tuple[str, dict[str, list[float]], int]], overlay: bool = False, bins: int | None = None
) -> plt.Figure:
    """Execution-time histograms of successful episodes, one panel per dataset or overlaid.

    Args:
        datasets: ``(label, times, n_episodes)`` with ``times`` from
            :func:`stiffrl.analysis.phase_times` (``total`` and the phases present).
        overlay: all datasets in one panel, coloured by dataset.
        bins: number of bins (default: automatic, at most 40), shared by all panels and phases.
    """
    everything = np.concatenate([np.asarray(v, float) for _, t, _ in datasets for v in t.values()] or [[]])
    if everything.size:
        lo, hi = 0.0, float(everything.max()) * 1.05 or 1.0
        edges = np.histogram_bin_edges(everything, bins=bins or "auto", range=(lo, hi))
        if bins is None and len(edges) > 41:
            edges = np.linspace(lo, hi, 41)
    else:
        edges = np.linspace(0.0, 1.0, 11)
    phases = [p for p, _ in PHASES]

    n_panels = 1 if overlay else len(datasets)
    width = COLUMN_WIDTH_IN if n_panels == 1 else min(PAGE_WIDTH_IN, 2.4 * n_panels)
    fig, axes = plt.subplots(1, n_panels, figsize=(width, 2.2), sharex=True, sharey=True, squeeze=False)
    for di, (label, times, n_eps) in enumerate(datasets):
        ax = axes[0, 0 if overlay else di]
        colour = plt.get_cmap("tab10")(di % 10) if overlay else "k"
        prefix = f"{label}: " if overlay else ""
        total = times.get("total", [])
        if total:
            if overlay:
                ax.hist(
                    total,
                    edges,
                    histtype="step",
                    color=colour,
                    lw=1.4,
                    label=f"{prefix}total (n = {len(total)})",
                )
            else:
                ax.hist(total, edges, histtype="stepfilled", color="0.82", label=f"total (n = {len(total)})")
        for name in phases:
            v = times.get(name)
            if v:
                ax.hist(
                    v,
                    edges,
                    histtype="step",
                    color=colour if overlay else _PHASE_COLOURS[name],
                    ls=_PHASE_STYLES[name] if overlay else "-",
                    lw=0.9 if overlay else 1.1,
                    label=f"{prefix}{name}, mean {np.mean(v):.2f} s",
                )
        if total:
            ax.axvline(np.mean(total), color=colour, lw=0.9, label=f"{prefix}mean {np.mean(total):.2f} s")
            ax.axvline(
                np.median(total),
                color=colour,
                lw=0.9,
                ls=(0, (3, 2)),
                label=f"{prefix}median {np.median(total):.2f} s",
            )
        if not overlay:
            sep = "\n" if n_panels > 2 else " "  # three panels and more: the count on its own line
            ax.set_title(f"{label}{sep}({len(total)}/{n_eps} successful)", fontsize=8)
            if not total:
                ax.text(0.5, 0.5, "no successful episodes", transform=ax.transAxes, ha="center", fontsize=8)
    for ax in axes[0]:
        ax.set_xlabel("time (s)", fontsize=8)
        ax.tick_params(labelsize=MIN_FONT_PT)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        handles, _ = ax.get_legend_handles_labels()
        if handles:
            ax.legend(
                fontsize=MIN_FONT_PT,
                frameon=False,
                loc="upper center",
                bbox_to_anchor=(0.5, -0.28),
                ncol=2 if n_panels == 1 else 1,
                handlelength=1.6,
                columnspacing=1.0,
            )
    axes[0, 0].set_ylabel("episodes", fontsize=8)
    axes[0, 0].set_xlim(edges[0], edges[-1])
    if overlay:
        axes[0, 0].set_title(
            ", ".join(f"{lab} {len(t.get('total', []))}/{n}" for lab, t, n in datasets) + " successful",
            fontsize=8,
        )
    return fig


def time_histograms(
    paths: list[Path],
    out: Path,
    labels: list[str] | None = None,
    overlay: bool = False,
    bins: int | None = None,
) -> list[tuple[str, dict[str, list[float]], int]]:
    """Write execution-time histograms of results files; returns what was plotted."""
    labels = labels or [p.stem for p in paths]
    datasets = []
    for path, label in zip(paths, labels, strict=True):
        res = read_results(path, traces=False)
        rows = [e.summary for e in res.episodes]
        datasets.append((label, phase_times(rows), len(rows)))
    _save(histogram_figure(datasets, overlay=overlay, bins=bins), out)
    return datasets


def _runs(k: np.ndarray) -> list[tuple[int, int, int]]:
    """Runs of equal values: ``(start, stop, value)`` with stop exclusive."""
    k = np.asarray(k)
    if k.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(k)) + 1
    starts = np.concatenate([[0], cuts])
    stops = np.concatenate([cuts, [k.size]])
    return [(int(a), int(b), int(k[a])) for a, b in zip(starts, stops, strict=True)]


def response_figure(ep: EpisodeRecord, names: list[str], title: str = "") -> plt.Figure:
    """The paper's eight-panel response: tip position (mm, from the nominal hole), F/T force (N)
    and torque (Nm) against time, the chosen stiffness as coloured background spans."""
    from matplotlib.patches import Patch

    tr = ep.traces
    assert tr is not None
    t = np.asarray(tr["t"], float)
    p = np.asarray(tr["tip_pos"], float) * 1e3
    w = np.asarray(tr["wrench"], float)
    panels = [
        (p[:, 0], "$p_x$ (mm)"),
        (p[:, 1], "$p_y$ (mm)"),
        (p[:, 2], "$p_z$ (mm)"),
        (w[:, 0], "$f_x$ (N)"),
        (w[:, 1], "$f_y$ (N)"),
        (w[:, 2], "$f_z$ (N)"),
        (w[:, 3], "$τ_x$ (Nm)"),
        (w[:, 4], "$τ_y$ (Nm)"),
    ]
    fig, axes = plt.subplots(len(panels), 1, figsize=(COLUMN_WIDTH_IN, 7.2), sharex=True)
    dt = float(t[1] - t[0]) if t.size > 1 else 1e-3
    spans = _runs(tr["k_index"]) if "k_index" in tr else []
    used = sorted({k for _, _, k in spans})
    for ax, (v, ylabel) in zip(axes, panels, strict=True):
        for a, b, k in spans:
            ax.axvspan(t[a] - dt, t[b - 1], color=_k_colour(k), alpha=0.22, lw=0)
        ax.plot(t, v, color="k", lw=0.7)
        ax.set_ylabel(ylabel, fontsize=MIN_FONT_PT, rotation=0, ha="right", va="center")
        ax.tick_params(labelsize=MIN_FONT_PT)
        ax.yaxis.set_major_locator(MaxNLocator(3))
    axes[-1].set_xlabel("time (s)", fontsize=8)
    if t.size:
        axes[-1].set_xlim(max(0.0, t[0] - dt), t[-1])
    handles = [
        Patch(color=_k_colour(k), alpha=0.4, label=names[k] if 0 <= k < len(names) else f"#{k}") for k in used
    ]
    if handles:
        fig.legend(
            handles=handles,
            loc="upper center",
            ncol=len(handles),
            fontsize=MIN_FONT_PT,
            frameon=False,
            bbox_to_anchor=(0.55, 0.975),
            title="stiffness",
            title_fontsize=MIN_FONT_PT,
        )
    if title:
        fig.suptitle(title, fontsize=8, y=0.995)
    fig.align_ylabels(axes)
    fig.subplots_adjust(hspace=0.12, top=0.9)
    return fig


def response(path: Path, episode: int, out: Path) -> EpisodeRecord:
    """Write the eight-panel response of episode ``episode`` of a results file.

    Raises:
        ResultsFileError: not a results file, no such episode, or no traces for it.
        TaskError: the stored task does not validate.
    """
    attrs = read_attrs(path)
    ep = read_episode(path, episode)
    if ep.traces is None or "tip_pos" not in ep.traces or "wrench" not in ep.traces:
        raise ResultsFileError(f"{path}: episode {episode} has no traces (run without --no-traces)")
    names = list(task_of(attrs, path).action_names)
    s = ep.summary
    outcome = "success" if s.get("success") else f"failed: {s.get('failure_reason') or 'unknown'}"
    policy = policy_label(attrs.get("policy", ""))
    title = f"{attrs.get('task_name', '')}, {policy}, episode {episode} ({outcome})"
    _save(response_figure(ep, names, title), out)
    return ep


def action_map_figure(amap: ActionMap, title: str = "") -> plt.Figure:
    """Each agent step's stiffness at the tip's (x, y) at that step, with the hole and the capture
    band ±r."""
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, 3.4))
    for ki, name in enumerate(amap.names):
        sel = amap.k == ki
        if sel.any():
            ax.scatter(
                amap.x_mm[sel],
                amap.y_mm[sel],
                s=6,
                color=_k_colour(ki),
                alpha=0.7,
                lw=0,
                label=f"{name} ({int(sel.sum())})",
                zorder=3,
            )
    ax.add_patch(
        Circle((0, 0), amap.hole_radius_mm, fill=False, color="0.4", lw=0.8, label=f"{amap.hole_label} rim")
    )
    r = amap.capture_radius_mm
    for v in (-r, r):
        ax.axvline(v, color="0.5", lw=0.6, ls="--", zorder=1)
        ax.axhline(v, color="0.5", lw=0.6, ls="--", zorder=1)
    ax.plot([], [], color="0.5", lw=0.6, ls="--", label=f"±r = {r:g} mm")
    ext = max(
        amap.hole_radius_mm,
        float(np.max(np.abs(amap.x_mm))) if amap.x_mm.size else 0.0,
        float(np.max(np.abs(amap.y_mm))) if amap.y_mm.size else 0.0,
    )
    lim = 1.08 * ext
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    where = "nominal" if amap.frame == "nominal" else "true"
    ax.set_xlabel(f"$p_x$ from the {where} {amap.hole_label} (mm)", fontsize=8)
    ax.set_ylabel(f"$p_y$ from the {where} {amap.hole_label} (mm)", fontsize=8)
    ax.tick_params(labelsize=MIN_FONT_PT)
    ax.legend(
        fontsize=MIN_FONT_PT,
        frameon=False,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.14),
        ncol=3,
        markerscale=2,
        handlelength=1.4,
        columnspacing=1.0,
    )
    if title:
        ax.set_title(title, fontsize=8)
    return fig


def action_map_plot(path: Path, out: Path, radius_mm: float = 0.5, frame: str = "nominal") -> ActionMap:
    """Write the action map of a results file; returns the map (with its region counts).

    Raises:
        ResultsFileError: not a results file, or no episode with traces.
        TaskError: the stored task does not validate.
    """
    res = read_results(path, channels=[FRAMES[frame]] if frame in FRAMES else None)
    task = task_of(res.attrs, path)
    try:
        amap = action_map(res.episodes, task, radius_mm=radius_mm, frame=frame)
    except ValueError as exc:
        raise ResultsFileError(f"{path}: {exc}") from None
    n = amap.episodes
    policy = policy_label(res.attrs.get("policy", ""))
    title = f"{res.attrs.get('task_name', '')}, {policy}: {n} episode{'s' * (n != 1)}"
    _save(action_map_figure(amap, title), out)
    return amap
