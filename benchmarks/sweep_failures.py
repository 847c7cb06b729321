"""Where a sweep's failures stopped: the cells below a success rate, with the failed episodes'
end of episode (``end_tip_mm`` in the results file: the part's tip from the true hole's top centre).

Prints a Markdown table, one row per cell below ``--below``: the cell, its success, the failure
reasons, and over its failed episodes the median distance of the tip from the true hole's axis, the
median of where it ended (x, y from the true hole's axis, z from its top face: z < 0 is inside the
hole), and how many ended on the top face (|z| < 0.05 mm), in the hole (z below that) or above it.
It tells a search that stopped beside the hole (a few mm off, on the top face) from one that
jammed in the bore or ran off.

    python benchmarks/sweep_failures.py runs/grids/s1-0deg.h5 --below 0.95

Sweep files written before stiffrl recorded ``end_tip_mm`` are refused with one line.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from stiffrl.io.results import ResultsFileError, Sweep, read_sweep

TOP_FACE_MM = 0.05  # |z| below this: the tip ended on the block's top face


def failure_rows(sweep: Sweep, below: float) -> list[dict]:
    """One dict per cell whose success rate is below ``below``: the cell and its failures' ends."""
    grid = sweep.grids()  # the per-cell counts the sweep file's /grid holds
    failed_in: dict[tuple[int, int], list[dict]] = {}
    for ep in sweep.episodes:
        if not ep.summary["success"]:
            failed_in.setdefault((int(ep.summary["cell_iy"]), int(ep.summary["cell_ix"])), []).append(
                ep.summary
            )
    out = []
    for iy, ix in sorted(
        zip(*np.nonzero(grid["success_rate"] < below), strict=True), key=lambda c: (-c[0], c[1])
    ):
        failed = failed_in.get((int(iy), int(ix)), [])
        ends = np.array([r.get("end_tip_mm", (np.nan,) * 3) for r in failed], dtype=float).reshape(-1, 3)
        z = ends[:, 2]
        out.append(
            {
                "x_mm": float(sweep.x_mm[ix]),
                "y_mm": float(sweep.y_mm[iy]),
                "successes": int(grid["successes"][iy, ix]),
                "episodes": int(grid["episodes"][iy, ix]),
                "reasons": Counter(str(r["failure_reason"]) for r in failed),
                "axis_mm": float(np.nanmedian(np.hypot(ends[:, 0], ends[:, 1]))) if len(ends) else math.nan,
                "end_mm": np.nanmedian(ends, axis=0) if len(ends) else np.full(3, np.nan),
                "top": int(np.sum(np.abs(z) < TOP_FACE_MM)),
                "in_hole": int(np.sum(z <= -TOP_FACE_MM)),
                "above": int(np.sum(z >= TOP_FACE_MM)),
            }
        )
    return out


def markdown(rows: list[dict], vary: str) -> list[str]:
    """The table's lines."""
    what = "hole error" if vary == "hole" else "start offset"
    lines = [
        f"| {what} (mm) | success | failures | tip from the axis, median | end x, y, z (median, mm) "
        "| on the top face / in the hole / above |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        reasons = ", ".join(f"{k} {n}" for k, n in sorted(r["reasons"].items()))
        x, y, z = r["end_mm"]
        lines.append(
            f"| ({r['x_mm']:g}, {r['y_mm']:g}) | {r['successes']}/{r['episodes']} | {reasons} "
            f"| {r['axis_mm']:.2f} mm | ({x:.2f}, {y:.2f}, {z:.2f}) "
            f"| {r['top']} / {r['in_hole']} / {r['above']} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path, help="a sweep file (stiffrl sweep-offsets --out)")
    ap.add_argument("--below", type=float, default=0.95, help="cells with a success rate below this")
    args = ap.parse_args(argv)
    try:
        sweep = read_sweep(args.sweep)
    except (ResultsFileError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if sweep.episodes and "end_tip_mm" not in sweep.episodes[0].summary:
        print(
            f"error: {args.sweep}: written before stiffrl recorded end_tip_mm; rerun the sweep",
            file=sys.stderr,
        )
        return 2
    rows = failure_rows(sweep, args.below)
    print("\n".join(markdown(rows, sweep.vary)) if rows else f"no cell below {args.below:.0%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
