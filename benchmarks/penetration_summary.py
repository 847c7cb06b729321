"""The per-episode overlap of results files, as docs/physics.md's penetration tables give it.

    python benchmarks/penetration_summary.py runs/sub/a10-l-0.h5 runs/sub/a10-l-2.h5 --over 5

For each file (``stiffrl evaluate … --out FILE``, best with ``--penetration-audit``): episodes and
success, mean execution time, the peak 10 ms-mean |F| (median / max over episodes), the worst
geometric overlap of part and hole per episode (median / 90th percentile / max, µm), how many
episodes exceed ``--over`` µm and which (index: µm), and the sub-stepped ticks an episode. Nothing
here runs the simulator.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import sys

import numpy as np

from stiffrl.analysis import task_of
from stiffrl.config import TaskError
from stiffrl.io.results import ResultsFileError, read_results


def summary_line(path: str, over_um: float) -> str:
    r = read_results(path)
    s = [e.summary for e in r.episodes]
    pen = np.array([(x["max_penetration_geometric_m"] or 0.0) * 1e6 for x in s])
    peak = np.array([x["peak_force_N"] for x in s])
    times = [x["execution_time_s"] for x in s if x["success"] and x["execution_time_s"] is not None]
    sub = [x["substep_ticks"] for x in s if x.get("substep_ticks") is not None]
    worst = [(i, pen[i]) for i in np.argsort(pen)[::-1] if pen[i] > over_um]
    audited = task_of(r.attrs, path).diagnostics.penetration_check == "every_tick"
    mode = "every tick" if audited else "sampled"
    return (
        f"{path}: {len(s)} episodes, success {100 * np.mean([x['success'] for x in s]):.0f} %, "
        f"mean time {np.mean(times) if times else float('nan'):.3f} s, "
        f"peak |F| {np.median(peak):.2f} / {peak.max():.1f} N, "
        f"worst overlap ({mode}) {np.median(pen):.2f} / {np.percentile(pen, 90):.2f} / {pen.max():.2f} µm, "
        f"> {over_um:g} µm: {len(worst)}"
        + (f" ({', '.join(f'{i}: {v:.2f}' for i, v in worst[:8])})" if worst else "")
        + (f", sub-stepped ticks {np.mean(sub):.0f} an episode" if sub else "")
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+")
    ap.add_argument("--over", type=float, default=5.0, help="count the episodes above this overlap (µm)")
    args = ap.parse_args()
    for path in args.files:
        try:
            print(summary_line(path, args.over))
        except (ResultsFileError, TaskError) as exc:
            print(exc, file=sys.stderr)
            sys.exit(2)


if __name__ == "__main__":
    main()
