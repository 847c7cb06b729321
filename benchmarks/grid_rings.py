"""Success of a hole-error sweep ring by ring: the inner cells against the grid's border.

    python benchmarks/grid_rings.py runs/grid-s1-0deg.h5 [more sweep files] [--json]

Reads sweep files of ``stiffrl sweep-offsets --vary hole`` and groups their cells by ring, the
larger of |e_x|, |e_y| at the cell's centre (0, 1, 2, 3 mm on the issue's −3…3 mm grid). For each
file it prints one Markdown row: every ring's successes, the cells within the inner rings (all but
the outermost) — their success and how many reach ≥ 95 % — and the outermost ring by side. The
side names say where the true hole lies from the start: with the paper's start at (−3, +3) mm from
the believed hole, the hole lies at (e_x + 3, e_y − 3) mm from the start, so the e_x = −3 side puts
it on the start's x line (a search that moves +x at all passes it) and e_y = +3 on its y line, while
e_x = +3 and e_y = −3 put it 6 mm away. The start offset is read from each file's task. A cell of
``--cell-jitter-mm`` j keeps its episodes inside the grid (the edge cells' errors lie within j of
the edge, inward): the border ring is the outermost j of the error square, which the grid weights
as 24 of 49 cells. Exit 2 on a file that is not a hole-error sweep.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from stiffrl.config import TaskError, task_from_yaml_text
from stiffrl.io.results import ResultsFileError, Sweep, read_sweep


def _side_names(start_mm: tuple[float, float], outer: float) -> dict[str, str]:
    """Each border side's label: the true hole's place relative to the start."""

    def where(axis: str, e: float, start: float) -> str:
        d = e - start
        return f"{axis} on the start's line" if abs(d) < 1e-9 else f"{d:+g} mm in {axis}"

    sx, sy = start_mm
    return {
        "-x": f"e_x = {-outer:g} ({where('x', -outer, sx)})",
        "+x": f"e_x = {outer:+g} ({where('x', outer, sx)})",
        "-y": f"e_y = {-outer:g} ({where('y', -outer, sy)})",
        "+y": f"e_y = {outer:+g} ({where('y', outer, sy)})",
    }


def rings(sweep: Sweep) -> dict[str, Any]:
    """The sweep's success by ring and by side of its outermost ring (see the module docstring)."""
    if sweep.vary != "hole":
        raise ResultsFileError("not a hole-error sweep (stiffrl sweep-offsets --vary hole)")
    g = sweep.grids()
    ok, n = g["successes"].astype(int), g["episodes"].astype(int)
    xs, ys = np.asarray(sweep.x_mm, float), np.asarray(sweep.y_mm, float)
    cx, cy = np.meshgrid(xs, ys)
    ring = np.maximum(np.abs(cx), np.abs(cy))
    on = n > 0
    radii = sorted({round(float(r), 9) for r in ring[on]})
    if not radii:
        raise ResultsFileError("no episodes")
    outer = radii[-1]
    inner = on & (ring < outer - 1e-9)
    border = on & ~inner
    rate = g["success_rate"]  # NaN where a cell has no episodes

    def count(mask: np.ndarray) -> list[int]:
        return [int(ok[mask].sum()), int(n[mask].sum())]

    def part(mask: np.ndarray) -> dict[str, int]:
        s, e = count(mask)
        return {
            "successes": s,
            "episodes": e,
            "cells": int(mask.sum()),
            "cells_ge_95": int((rate[mask] >= 0.95).sum()),
        }

    sides = {
        "-x": np.isclose(cx, -outer),
        "+x": np.isclose(cx, outer),
        "-y": np.isclose(cy, -outer),
        "+y": np.isclose(cy, outer),
    }
    return {
        "outer_mm": outer,
        "rings": {f"{r:g}": count(on & np.isclose(ring, r)) for r in radii},
        "inner": part(inner),
        "border": part(border),
        "sides": {k: count(border & m) for k, m in sides.items()},
    }


def _start_mm(sweep: Sweep) -> tuple[float, float] | None:
    text = sweep.attrs.get("task_yaml")
    if not text:
        return None
    try:
        task = task_from_yaml_text(str(text), "sweep")
    except TaskError:
        return None
    c = task.initial.offset.center_mm
    return float(c[0]), float(c[1])


def _pct(pair: list[int] | tuple[int, int]) -> str:
    s, n = pair
    return f"{s}/{n} = {100 * s / n:.1f} %" if n else "—"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweeps", nargs="+", type=Path)
    ap.add_argument("--json", action="store_true", help="also print one JSON object per file")
    args = ap.parse_args()
    rows = []
    for path in args.sweeps:
        try:
            sweep = read_sweep(path)
            r, start = rings(sweep), _start_mm(sweep)
        except (ResultsFileError, OSError) as exc:
            print(f"{path}: {exc}", file=sys.stderr)
            return 2
        rows.append((path, r, start))
    for path, r, start in rows:
        names = _side_names(start, r["outer_mm"]) if start else {k: k for k in ("-x", "+x", "-y", "+y")}
        inner, border = r["inner"], r["border"]
        print(f"\n**{path.name}** (outermost ring |e| = {r['outer_mm']:g} mm)\n")
        print("| | episodes | success | cells ≥ 95 % |")
        print("|---|---|---|---|")
        for k, pair in r["rings"].items():
            print(f"| ring {k} mm | {pair[1]} | {_pct(pair)} | |")
        for label, part in (
            (f"inner rings ({inner['cells']} cells)", inner),
            (f"border ({border['cells']} cells)", border),
        ):
            cells = f"{part['cells_ge_95']} / {part['cells']}"
            print(
                f"| {label} | {part['episodes']} | {_pct((part['successes'], part['episodes']))} | {cells} |"
            )
        for k, pair in r["sides"].items():  # a corner cell counts on both its sides
            print(f"| border side {names[k]} | {pair[1]} | {_pct(pair)} | |")
        if args.json:
            print(json.dumps({"file": str(path), **r}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
