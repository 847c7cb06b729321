"""What a training run's episodes did, window by window: how far they got, what they chose, what they earned.

    python benchmarks/train_outcomes.py runs/gear/gear__8__<time> [more run folders] --window 25

Reads each run's ``train.h5`` and prints one markdown table per run: per window of episodes the
training successes, where the others ended (``reached``: 1 = touching but the search not done —
on the top face; 2 = the search done but not inserted; 3 = inserted, i.e. for the gear on the tooth
face, not meshed), the mean return, ε, each action's share of the steps, the greedy evaluations
that fell in the window, and (gear) the median |yaw error| left to mesh of the episodes that timed
out on the tooth face. Logs written before the ``reached`` column existed print ``-`` there.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
from pathlib import Path

import numpy as np

from stiffrl.io.trainlog import read_trainlog


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--window", type=int, default=25)
    args = ap.parse_args()
    for run in args.runs:
        log = read_trainlog(run / "train.h5")
        e, v = log.episodes(), log.evals()
        names = json.loads(log.attrs.get("actions", "[]"))
        names = names or [f"a{i}" for i in range(e["action_counts"].shape[1])]
        print(f"\n### {run.name}\n")
        print(
            "| episodes | successes | ended touching / searched / on the tooth face | mean return | ε | "
            + " / ".join(names)
            + " share | greedy evaluations | median \\|mesh error\\| of tooth-face timeouts |"
        )
        print("|---|---|---|---|---|---|---|---|")
        n = len(e["episode"])
        for lo in range(0, n, args.window):
            sl = slice(lo, min(n, lo + args.window))
            ok = e["success"][sl].astype(bool)
            if "reached" in e:
                r = e["reached"][sl][~ok].astype(int)
                ended = " / ".join(str(int((r == k).sum())) for k in (1, 2, 3))
            else:
                ended = "-"
            share = e["action_counts"][sl].sum(0) / max(1, e["action_counts"][sl].sum())
            ev = [
                f"{int(ep)}: {100 * s:.0f} %"
                for ep, s in zip(v["episode"], v["success_rate"], strict=True)
                if lo < ep <= sl.stop
            ]
            mesh = "-"
            if "mesh_error_deg" in e and "reached" in e:
                m = e["mesh_error_deg"][sl][(~ok) & (e["reached"][sl] == 3)]
                m = m[np.isfinite(m)]
                mesh = f"{np.median(np.abs(m)):.1f}°" if len(m) else "-"
            print(
                f"| {lo + 1}–{sl.stop} | {int(ok.sum())}/{len(ok)} | {ended} | "
                f"{np.mean(e['return'][sl]):.2f} | "
                f"{e['epsilon'][sl][0]:.2f}–{e['epsilon'][sl][-1]:.2f} | "
                + " / ".join(f"{x:.2f}" for x in share)
                + f" | {', '.join(ev) or '-'} | {mesh} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
