"""benchmarks/grid_rings.py: a hole-error sweep's success ring by ring and by border side."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from _synthetic import synthetic_sweep

from stiffrl.io.results import Sweep, read_sweep, write_sweep

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "grid_rings.py"
AXIS = [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0]


def _hole_sweep(path: Path, rates: np.ndarray, n: int) -> None:
    s = synthetic_sweep(path, rates, AXIS, AXIS, n)
    write_sweep(path, Sweep({**s.attrs, "vary": "hole"}, s.x_mm, s.y_mm, n, s.episodes))


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)


def test_rings_and_sides_count_each_cell_where_it_lies(tmp_path: Path) -> None:
    rates = np.ones((7, 7))
    rates[3, 3] = 0.5  # the centre: ring 0
    rates[1, 4] = 0.75  # (e_x, e_y) = (1, -2): ring 2
    rates[6, 0] = 0.0  # (-3, +3): a corner, on the -x and +y sides
    rates[2, 6] = 0.25  # (+3, -1): the +x side
    f = tmp_path / "g.h5"
    _hole_sweep(f, rates, 4)
    out = _run(str(f), "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["outer_mm"] == 3.0
    assert r["rings"] == {"0": [2, 4], "1": [32, 32], "2": [63, 64], "3": [89, 96]}
    assert r["inner"] == {"successes": 97, "episodes": 100, "cells": 25, "cells_ge_95": 23}
    assert r["border"] == {"successes": 89, "episodes": 96, "cells": 24, "cells_ge_95": 22}
    assert r["sides"] == {"-x": [24, 28], "+x": [25, 28], "-y": [28, 28], "+y": [24, 28]}
    # the default task starts at (-3, +3): e_x = -3 puts the hole on the start's x line
    assert "e_x = -3 (x on the start's line)" in out.stdout and "e_x = +3 (+6 mm in x)" in out.stdout
    assert read_sweep(f).vary == "hole"


def test_a_start_offset_sweep_is_one_line_and_exit_2(tmp_path: Path) -> None:
    f = tmp_path / "start.h5"
    synthetic_sweep(f, np.ones((7, 7)), AXIS, AXIS, 1)  # no "vary": a start-offset sweep
    out = _run(str(f))
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "hole-error sweep" in out.stderr
