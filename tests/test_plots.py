"""Evaluation-suite figures from synthetic results files: they exist, read right, are legible."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pytest
from _synthetic import synthetic_results, synthetic_sweep
from matplotlib.text import Text

from stiffrl import plots
from stiffrl.analysis import phase_times
from stiffrl.config import load_task
from stiffrl.io.results import (
    Results,
    ResultsFileError,
    read_episode,
    read_results,
    read_sweep,
    write_results,
)

TASKS = Path(__file__).resolve().parents[1] / "tasks"


def _png_ok(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 5000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = matplotlib.image.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 400
    assert not any(p.name.endswith(".tmp") or p.name.startswith(".") for p in path.parent.iterdir())


def _fonts_at_least(fig: plt.Figure, pt: float) -> None:
    sizes = [t.get_fontsize() for t in fig.findobj(Text) if t.get_text().strip() and t.get_visible()]
    assert sizes and min(sizes) >= pt, sorted(sizes)[:5]


def test_heatmap_cells_show_the_rates(tmp_path: Path) -> None:
    rates = np.array([[0.0, 0.25, 0.5], [0.75, 1.0, np.nan]])
    x, y = [-1.0, -0.5, 0.0], [0.0, 0.5]
    synthetic_sweep(tmp_path / "grid.h5", rates, x, y, n=4)
    sweep = read_sweep(tmp_path / "grid.h5")
    np.testing.assert_array_equal(sweep.grids()["success_rate"], rates)
    fig = plots.sweep_heatmap_figure(sweep)
    ax = fig.axes[0]
    cells = {(t.get_position()[0], t.get_position()[1]): t.get_text() for t in ax.texts}
    for iy, yy in enumerate(y):
        for ix, xx in enumerate(x):
            want = "–" if np.isnan(rates[iy, ix]) else f"{100 * rates[iy, ix]:.0f}"
            assert cells[(xx, yy)] == want
    assert ax.get_xlabel() == "start offset Δx (mm)" and ax.get_ylabel() == "start offset Δy (mm)"
    assert fig.axes[1].get_ylabel() == "success rate (%)"  # the colour bar
    assert fig.get_size_inches()[0] == pytest.approx(plots.COLUMN_WIDTH_IN)
    _fonts_at_least(fig, plots.MIN_FONT_PT)
    plt.close(fig)
    plots.sweep_heatmap(tmp_path / "grid.h5", tmp_path / "grid.png")
    _png_ok(tmp_path / "grid.png")


def test_histogram_panels_phases_mean_and_median(tmp_path: Path) -> None:
    a = synthetic_results(tmp_path / "a.h5", n=9, align=True)
    synthetic_results(tmp_path / "b.h5", n=6)
    times = phase_times([e.summary for e in a.episodes])
    assert set(times) == {"total", "search", "alignment", "insertion"}
    assert len(times["total"]) == 6  # every third episode timed out
    datasets = [
        ("a", times, 9),
        ("b", phase_times([e.summary for e in read_results(tmp_path / "b.h5", traces=False).episodes]), 6),
    ]
    fig = plots.histogram_figure(datasets)
    ax_a, ax_b = fig.axes
    labels_a = ax_a.get_legend_handles_labels()[1]
    labels_b = ax_b.get_legend_handles_labels()[1]
    assert any(lab.startswith("alignment") for lab in labels_a)
    assert not any(lab.startswith("alignment") for lab in labels_b)  # skipped where the file lacks it
    mean, median = np.mean(times["total"]), np.median(times["total"])
    assert f"mean {mean:.2f} s" in labels_a and f"median {median:.2f} s" in labels_a
    assert ax_a.get_shared_x_axes().joined(ax_a, ax_b)
    assert ax_a.get_title() == "a (6/9 successful)"
    _fonts_at_least(fig, plots.MIN_FONT_PT)
    plt.close(fig)
    fig = plots.histogram_figure([*datasets, ("c", datasets[1][1], 6)])  # three panels: the count below
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["a\n(6/9 successful)", "b\n(4/6 successful)", "c\n(4/6 successful)"]
    plt.close(fig)
    fig = plots.histogram_figure(datasets, overlay=True)
    assert len(fig.axes) == 1
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any(lab.startswith("a: total") for lab in labels) and any(
        lab.startswith("b: total") for lab in labels
    )
    plt.close(fig)
    plots.time_histograms([tmp_path / "a.h5", tmp_path / "b.h5"], tmp_path / "h.png")
    _png_ok(tmp_path / "h.png")


def test_histogram_of_a_file_without_successes(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "a.h5", n=6)
    res = read_results(tmp_path / "a.h5", traces=False)
    rows = [dict(e.summary, success=False) for e in res.episodes]
    fig = plots.histogram_figure([("none", phase_times(rows), 6)])
    assert "no successful episodes" in [t.get_text() for t in fig.axes[0].texts]
    plt.close(fig)


def test_response_has_eight_panels_with_units_and_stiffness_spans(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "r.h5", n=3)
    ep = read_episode(tmp_path / "r.h5", 1)
    names = load_task(TASKS / "peg.yaml").stiffness.action_names
    fig = plots.response_figure(ep, names, "title")
    axes = [ax for ax in fig.axes]
    assert [ax.get_ylabel() for ax in axes] == [
        "$p_x$ (mm)",
        "$p_y$ (mm)",
        "$p_z$ (mm)",
        "$f_x$ (N)",
        "$f_y$ (N)",
        "$f_z$ (N)",
        "$τ_x$ (Nm)",
        "$τ_y$ (Nm)",
    ]
    assert axes[-1].get_xlabel() == "time (s)"
    line = axes[0].get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), ep.traces["tip_pos"][:, 0] * 1e3)  # mm
    runs = plots._runs(ep.traces["k_index"])
    assert len(axes[0].patches) == len(runs) > 1
    legend = fig.legends[0]
    assert [t.get_text() for t in legend.get_texts()] == [names[k] for k in sorted({k for *_, k in runs})]
    _fonts_at_least(fig, plots.MIN_FONT_PT)
    plt.close(fig)
    plots.response(tmp_path / "r.h5", 2, tmp_path / "r.png")
    _png_ok(tmp_path / "r.png")


def test_response_without_traces_is_refused(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "r.h5", n=2, traces=False)
    with pytest.raises(ResultsFileError, match="episode 1 has no traces"):
        plots.response(tmp_path / "r.h5", 1, tmp_path / "r.png")
    with pytest.raises(ResultsFileError, match="no episode 2"):
        plots.response(tmp_path / "r.h5", 2, tmp_path / "r.png")
    assert not (tmp_path / "r.png").exists()


def test_action_map_plot(tmp_path: Path) -> None:
    synthetic_results(tmp_path / "a.h5", n=4)
    amap = plots.action_map_plot(tmp_path / "a.h5", tmp_path / "a.png")
    _png_ok(tmp_path / "a.png")
    fig = plots.action_map_figure(amap, "t")
    ax = fig.axes[0]
    assert ax.get_xlabel().endswith("(mm)") and ax.get_ylabel().endswith("(mm)")
    total = sum(len(c.get_offsets()) for c in ax.collections)
    assert total == amap.k.size
    _fonts_at_least(fig, plots.MIN_FONT_PT)
    plt.close(fig)


def test_figure_titles_name_the_run_not_the_machine(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A policy file is named by its run folder and file in every title, never by its absolute path."""
    assert plots.policy_label("/home/someone/runs/peg__1__20261216-101010/best.pt") == (
        "peg__1__20261216-101010/best.pt"
    )
    assert plots.policy_label("runs/peg__1__20261216-101010/latest.pt") == "peg__1__20261216-101010/latest.pt"
    assert plots.policy_label("C:\\Users\\someone\\peg__2__x\\best.pt") == "peg__2__x/best.pt"
    assert plots.policy_label("best.pt") == "best.pt"
    for builtin in ("oracle", "random", "spiral", "fixed:K4"):
        assert plots.policy_label(builtin) == builtin

    res = synthetic_results(tmp_path / "r.h5", n=4)
    policy = str(tmp_path.resolve() / "runs" / "peg__1__20261216-101010" / "best.pt")
    write_results(tmp_path / "r.h5", Results({**res.attrs, "policy": policy}, res.episodes))
    titles: list[str] = []

    def keep_title(fig: plt.Figure, out: Path) -> None:
        texts = [fig._suptitle.get_text()] if fig._suptitle is not None else []
        titles.extend([*texts, *(ax.get_title() for ax in fig.axes)])
        plt.close(fig)

    monkeypatch.setattr(plots, "_save", keep_title)
    plots.response(tmp_path / "r.h5", 1, tmp_path / "r.png")
    plots.action_map_plot(tmp_path / "r.h5", tmp_path / "a.png")
    sweep = synthetic_sweep(tmp_path / "s.h5", np.array([[1.0, 0.5]]), [0.0, 1.0], [0.0], n=2)
    sweep.attrs["policy"] = policy
    keep_title(plots.sweep_heatmap_figure(sweep), tmp_path / "s.png")
    joined = " | ".join(titles)
    assert joined.count("peg__1__20261216-101010/best.pt") == 3, joined
    assert str(tmp_path.resolve()) not in joined
