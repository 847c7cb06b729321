"""Concatenate evaluation results files (same task) into one, and print its summary as JSON.

Episodes keep their own seeds; the merged file's ``merged_seeds`` attribute lists the inputs' run
seeds. Used for the README's gear numbers, which were run as 5-episode batches (seeds 100-109,
200-209, ...) on a contended machine so that every finished batch was on disk.

Usage: python benchmarks/merge_results.py OUT.h5 IN.h5 [IN.h5 ...]
"""

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import json
import math
import statistics
import sys

from stiffrl.experiments.rollout import summarise
from stiffrl.io.results import Results, read_results, write_results


def main() -> None:
    out, inputs = sys.argv[1], sys.argv[2:]
    parts = [read_results(p, traces=False) for p in inputs]
    tasks = {r.attrs.get("task_yaml") for r in parts}
    if len(tasks) != 1:
        raise SystemExit("error: the files hold different tasks")
    attrs = dict(parts[0].attrs)
    attrs["merged_seeds"] = json.dumps([int(r.attrs.get("seed", -1)) for r in parts])
    episodes = [e for r in parts for e in r.episodes]
    write_results(out, Results(attrs, episodes), traces=False)
    summary = summarise(episodes)
    # how the alignment time goes with the drawn phase (gear tasks)
    pairs = [
        (abs(e.summary["mesh_error_deg"]), e.summary["align_time_s"])
        for e in episodes
        if e.summary.get("success")
        and e.summary.get("align_time_s") is not None
        and not math.isnan(e.summary["align_time_s"])
    ]
    if len(pairs) > 2:
        x, y = zip(*pairs, strict=True)
        summary["align_vs_abs_mesh_error_pearson"] = statistics.correlation(x, y)
        summary["align_stdev_s"] = statistics.stdev(y)
        summary["align_min_max_s"] = [min(y), max(y)]
    summary.pop("results")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
