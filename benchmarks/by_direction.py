"""Success and times per direction of the hole error (issue 15 item 4, tasks/peg-omni.yaml).

Reads results or sweep files (``stiffrl evaluate`` / ``stiffrl sweep-offsets --vary hole``) and
groups their episodes by the direction of the hole error e = true hole − believed hole: eight 45°
sectors centred on +x, +x+y, +y, … (a sector spans ±22.5°) and the centre (|e| < ``--centre-mm``).
Episodes with |e| > ``--within-mm`` are left out (a 1 mm grid over ±3 mm has 29 cells in the 3 mm
disc). Prints a Markdown table: episodes, successes, the mean execution time of the successes
(contact → inserted, the paper's measure; an episode that never touches has none), its search
part (contact → the tip 0.5 mm into the hole) and the mean time
from the episode's start to inserted (every success has one).

    python benchmarks/by_direction.py runs/omni/oracle-omni-0deg.h5 --within-mm 3
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import math
import sys
from pathlib import Path

from stiffrl.io.results import EpisodeRecord, ResultsFileError, read_results, read_sweep

SECTORS = ("+x", "+x+y", "+y", "−x+y", "−x", "−x−y", "−y", "+x−y")


def episodes_of(path: Path) -> list[EpisodeRecord]:
    """The episodes of a sweep file or a results file."""
    try:
        return list(read_sweep(path).episodes)
    except ResultsFileError:
        return list(read_results(path, traces=False).episodes)


def sector(ex: float, ey: float, centre_mm: float) -> str:
    """The direction label of a hole error (mm)."""
    if math.hypot(ex, ey) < centre_mm:
        return "centre"
    return SECTORS[round(math.degrees(math.atan2(ey, ex)) / 45.0) % 8]


def _times(rows: list[dict], key: str) -> list[float]:
    """The finite values of ``key`` (s)."""
    out = [float(r[key]) for r in rows if r.get(key) is not None]
    return [v for v in out if not math.isnan(v)]


def _mean(values: list[float]) -> str:
    return f"{sum(values) / len(values):.2f} s" if values else "—"


def table(episodes: list[EpisodeRecord], within_mm: float, centre_mm: float) -> list[str]:
    """Markdown rows: one per direction, then all."""
    groups: dict[str, list[dict]] = {k: [] for k in ("centre", *SECTORS)}
    for ep in episodes:
        ex, ey = (float(v) for v in ep.summary["hole_error_mm"])
        if math.hypot(ex, ey) <= within_mm + 1e-9:
            groups[sector(ex, ey, centre_mm)].append(ep.summary)
    groups["all"] = [s for k in ("centre", *SECTORS) for s in groups[k]]
    rows = [
        "| hole error direction | episodes | success | search (successes) | execution time (successes) "
        "| start → inserted |",
        "|---|---|---|---|---|---|",
    ]
    for name, rows_ in groups.items():
        if not rows_:
            continue
        ok = [s for s in rows_ if s.get("success")]
        search = _times(ok, "search_time_s")
        exe = _times(ok, "execution_time_s")
        end = [float(s["t_insert_end_s"]) for s in ok]
        rate = 100.0 * len(ok) / len(rows_)
        label = f"**{name}**" if name == "all" else name
        share = f"{len(ok)}/{len(rows_)} = {rate:.1f} %"
        rows.append(f"| {label} | {len(rows_)} | {share} | {_mean(search)} | {_mean(exe)} | {_mean(end)} |")
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path)
    parser.add_argument("--within-mm", type=float, default=3.0, help="keep |e| ≤ this (mm)")
    parser.add_argument("--centre-mm", type=float, default=0.5, help="|e| below this is the centre (mm)")
    args = parser.parse_args(argv)
    episodes = [ep for f in args.files for ep in episodes_of(f)]
    print("\n".join(table(episodes, args.within_mm, args.centre_mm)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
