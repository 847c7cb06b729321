"""Re-select a run's greedy policy on a larger held-out set than its training evaluations.

    python benchmarks/reselect.py runs/peg-average__1__<time> --episodes 60 --seed 1000 \
        --from-episode 250 --workers 2

A run trained with ``dqn.keep_snapshots: true`` keeps the network of every greedy evaluation
(``snapshots/epNNNNN.pt``); ``best.pt`` is the best of those on the run's 20 held-out episodes,
which swing ±10 points at these success rates. This evaluates every snapshot after
``--from-episode`` episodes on ``--episodes`` new episodes drawn from the run's own training
distribution (its ``task.yaml``: hole error, tilt; seeds from ``--seed``, ≥ 2³¹ like every
evaluation's, so never a training episode; the same episodes for every snapshot) and prints one
markdown row per snapshot and the chosen one: the most successes, then the shortest mean execution
time. ``--tilt-deg A --tilt-deg B`` instead runs ``--episodes`` episodes at each listed initial
tilt (the hole error still drawn from the task), so the choice sees both ends of the tilt range
(the training distribution holds few episodes at its 2° end). Nothing is written; the chosen
snapshot is a policy file to evaluate or sweep as it is. Exit 2 on a folder without snapshots.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import math
import sys
from pathlib import Path

from stiffrl.config import TaskError, load_task
from stiffrl.experiments import rollout
from stiffrl.experiments.ensemble import EnsembleError, ranked_snapshot_policies


def _snapshots(run: Path, from_episode: int) -> list[tuple[int, Path, float]]:
    """(episode, file, its training evaluation's success rate) of each snapshot after
    ``from_episode`` episodes, in episode order."""
    rows = []
    for path, policy in ranked_snapshot_policies(run):
        ev = policy.meta["eval"]
        if int(ev["episode"]) > from_episode:
            rows.append((int(ev["episode"]), path, float(ev["success_rate"])))
    return sorted(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--episodes", type=int, default=60, help="held-out episodes per snapshot")
    ap.add_argument("--seed", type=int, default=1000, help="seeds the held-out episodes")
    ap.add_argument("--from-episode", type=int, default=250, help="snapshots after this many episodes")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--tilt-deg",
        type=float,
        action="append",
        default=None,
        help="run --episodes episodes at this initial tilt (repeat for several); default: the task's draw",
    )
    ap.add_argument("--json", action="store_true", help="also print one JSON object per run")
    args = ap.parse_args()
    if args.episodes < 1 or args.workers < 1:
        print("reselect.py: --episodes and --workers must be ≥ 1", file=sys.stderr)
        return 2
    for run in args.runs:
        try:
            snaps = _snapshots(run, args.from_episode)
        except EnsembleError as exc:
            print(exc, file=sys.stderr)
            return 2
        if not snaps:
            print(
                f"{run}: no snapshots after episode {args.from_episode} (train with dqn.keep_snapshots)",
                file=sys.stderr,
            )
            return 2
        try:
            task = load_task(run / "task.yaml")
        except TaskError as exc:
            print(f"{run}: {exc}", file=sys.stderr)
            return 2
        listed = args.tilt_deg is not None  # else one set drawn from the training distribution
        tilts = args.tilt_deg if listed else [None]
        jobs = []
        for tilt in tilts:  # indices run on across the tilts: a tilt added last leaves the others' episodes
            opts = {} if tilt is None else {"tilt_deg": tilt}
            jobs += rollout.make_jobs(args.seed, args.episodes, opts, start=len(jobs))
        n = args.episodes
        rows = []
        for k, path, trained in snaps:
            source = rollout.PolicySource(str(path), path.read_bytes())
            recs = rollout.run_episodes(task, source, jobs, workers=args.workers)
            per_tilt = [rollout.summarise(recs[j * n : (j + 1) * n])["successes"] for j in range(len(tilts))]
            summary = rollout.summarise(recs)
            rows.append((k, path, trained, per_tilt, summary["successes"], summary["mean_time_s"]))
        # the weakest tilt first (one listed: the total), then the total, then the shorter mean time
        best = max(rows, key=lambda r: (min(r[3]), r[4], -(r[5] if r[5] is not None else math.inf)))
        where = (
            "the training distribution"
            if not listed
            else "at " + " and ".join(f"{t:g}°" for t in tilts) + " each"
        )
        print(f"\n**{run.name}** ({n} held-out episodes a snapshot {where}, --seed {args.seed})\n")
        heads = "".join(f" {t:g}° |" for t in tilts) if listed else ""
        print(f"| snapshot (after episode) | training evaluation |{heads} held-out success | mean time |")
        print("|---|---|" + "---|" * (len(tilts) if listed else 0) + "---|---|")
        total = n * len(tilts)
        for k, _, tr, per, ok, t in rows:
            mark = " ← chosen" if k == best[0] else ""
            cols = "".join(f" {p}/{n} |" for p in per) if listed else ""
            print(
                f"| {k}{mark} | {tr:.0%} |{cols} {ok}/{total} = "
                f"{ok / total:.1%} | {'—' if t is None else f'{t:.3f} s'} |"
            )
        print(f"\nchosen: {best[1]}")
        if args.json:
            print(
                json.dumps(
                    {
                        "run": str(run),
                        "chosen": str(best[1]),
                        "tilts_deg": tilts,
                        "rows": [
                            {
                                "episode": k,
                                "successes": ok,
                                "successes_per_tilt": per,
                                "episodes": total,
                                "mean_time_s": t,
                            }
                            for k, _, _, per, ok, t in rows
                        ],
                    }
                )
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
