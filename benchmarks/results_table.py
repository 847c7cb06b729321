"""Markdown rows of the README's results tables from `stiffrl evaluate --json` outputs.

    python benchmarks/results_table.py "oracle=runs/oracle-0deg.json" "random=runs/random-0deg.json"

Each argument is LABEL=FILE; FILE holds the JSON summary that `evaluate`/`rollout --json` print.
Columns: episodes, success, execution time mean / median, search / insertion mean, peak 10 ms-mean
|F| and |τ| (F/T reading), worst geometric penetration. Nothing here runs the simulator.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import json
import sys
from pathlib import Path


def _s(v: float | None, unit: str = " s", digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}{unit}"


def row(label: str, summary: dict) -> str:
    n, ok = summary["episodes"], summary["successes"]
    fails = ", ".join(f"{k} {v}" for k, v in sorted(summary.get("failures", {}).items()))
    success = f"**{100 * ok / n:.0f} %**" + (f" ({fails})" if fails else "")
    geo = summary.get("max_penetration_geometric_um")
    return " | ".join(
        [
            f"| {label}",
            str(n),
            success,
            f"{_s(summary['mean_time_s'])} / {_s(summary['median_time_s'])}",
            f"{_s(summary['mean_search_s'])} / {_s(summary['mean_insert_s'])}",
            _s(summary["max_force_N"], " N", 1),
            _s(summary["max_torque_Nm"], " Nm", 3),
            _s(geo, " µm", 1) + " |",
        ]
    )


def main(argv: list[str]) -> int:
    print(
        "| policy (task) | episodes | success | execution time mean / median | search / insertion mean "
        "| peak 10 ms-mean \\|F\\| | peak \\|τ\\| | worst geometric penetration |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for arg in argv:
        label, _, path = arg.partition("=")
        if not path:
            print(f"error: {arg!r}: expected LABEL=FILE", file=sys.stderr)
            return 2
        try:
            summary = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            print(f"error: {path}: {exc}", file=sys.stderr)
            return 2
        print(row(label, summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
