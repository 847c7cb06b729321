"""Episodes per minute of each backend: the local process pool with 1 and 2 workers, Ray with 2 CPUs.

Run: ``python benchmarks/bench_backends.py [TASK] [--episodes N] [--policy SPEC] [--json]``
(default ``tasks/peg.yaml``, 8 oracle episodes; Ray rows need ``pip install "stiffrl[ray]"``).

Every configuration runs the same seeded episodes; the script checks that their records are
identical and prints, per configuration, the wall time of the whole call (process or Ray start-up
included) and episodes per minute. The local Ray instance's start-up (``ray.init``) is timed on
its own and is part of the Ray row's wall time, as it is in ``--backend ray`` without an address.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import time
from pathlib import Path

from stiffrl.config import load_task
from stiffrl.experiments import backends as be
from stiffrl.experiments import rollout as ro

ROOT = Path(__file__).resolve().parents[1]


def run(task: object, policy: str, jobs: list[ro.EpisodeJob], backend: be.Backend) -> tuple[float, list]:
    t0 = time.perf_counter()
    with backend:
        records = ro.run_episodes(task, policy, jobs, workers=backend)  # type: ignore[arg-type]
    return time.perf_counter() - t0, records


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task", nargs="?", default=str(ROOT / "tasks" / "peg.yaml"))
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--policy", default="oracle")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args()
    task = load_task(args.task)
    jobs = ro.make_jobs(args.seed, args.episodes)
    configs: list[tuple[str, object]] = [
        ("local, 1 worker", lambda: be.LocalBackend(1)),
        ("local, 2 workers", lambda: be.LocalBackend(2)),
        ("ray, local instance, 2 CPUs", lambda: be.RayBackend(workers=2)),
    ]
    rows, reference = [], None
    for label, make in configs:
        try:
            backend = make()  # type: ignore[operator]
        except be.BackendError as exc:
            print(f"{label}: skipped ({exc})")
            continue
        ray_init = None
        if isinstance(backend, be.RayBackend):
            import ray

            t0 = time.perf_counter()
            ray.init(num_cpus=backend.workers, include_dashboard=False, logging_level="warning")
            ray_init = time.perf_counter() - t0
            wall, records = run(task, args.policy, jobs, backend)
            ray.shutdown()
            wall += ray_init
        else:
            wall, records = run(task, args.policy, jobs, backend)
        rows_now = [json.dumps(r.summary, sort_keys=True) for r in records]
        if reference is None:
            reference = rows_now
        identical = rows_now == reference
        rows.append(
            {
                "backend": label,
                "episodes": len(records),
                "wall_s": round(wall, 2),
                "episodes_per_min": round(60 * len(records) / wall, 1),
                "ray_init_s": None if ray_init is None else round(ray_init, 2),
                "identical_to_first": identical,
            }
        )
        if not identical:
            raise SystemExit(f"{label}: records differ from the first configuration's")
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{task.name}: {args.episodes} {args.policy} episodes, seed {args.seed}")
    for r in rows:
        extra = f" (of which ray.init {r['ray_init_s']:.1f} s)" if r["ray_init_s"] is not None else ""
        print(f"  {r['backend']:30s} {r['wall_s']:7.1f} s{extra}  {r['episodes_per_min']:6.1f} episodes/min")
    print("  records identical across configurations")


if __name__ == "__main__":
    main()
