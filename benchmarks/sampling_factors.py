"""Which cell parameters make the admittance sampling period matter: the sampling study per variant.

Runs ``stiffrl study sampling``'s library function on a base task with named setting overrides and
prints one line per (variant, period): success, unstable episodes, recognition time, max / mean force
deviation during contact (docs/study.md). Every variant's settings are printed with it.

    python benchmarks/sampling_factors.py tasks/peg.yaml --episodes 10 --periods 1,2,5,20 \\
        --variant base --variant 'grasp1e5:grasp.translational_stiffness_N_per_m=1e5' ...

A variant is ``NAME:KEY=VALUE,KEY=VALUE`` (dotted task paths, YAML values); ``NAME`` alone is the
base task. ``--jsonl FILE`` appends one JSON line per (variant, period) summary;
``python benchmarks/sampling_factors.py --markdown FILE.jsonl …`` prints those lines as the README's
Markdown table (one row per variant, one column group per period).
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import re
import sys
import time
from pathlib import Path

import yaml

from stiffrl.config import load_task
from stiffrl.experiments.study import parse_periods_ms, run_sampling_study, with_overrides


def parse_variant(text: str) -> tuple[str, dict[str, object]]:
    """``NAME:KEY=VALUE,…`` → (name, overrides)."""
    name, _, rest = text.partition(":")
    over: dict[str, object] = {}
    for item in filter(None, (s.strip() for s in re.split(r",(?=[A-Za-z_][\w.]*=)", rest))):
        key, eq, value = item.partition("=")
        if not eq:
            raise SystemExit(f"--variant {text!r}: {item!r} is not KEY=VALUE")
        over[key.strip()] = yaml.safe_load(value)
    return name, over


def _f(v: float | None, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def markdown(paths: list[Path]) -> str:
    """The README table from ``--jsonl`` files. Each cell: successes/episodes (unstable), max / mean
    deviation / ripple (N), recognition time (ms); a variant's latest line per period wins."""
    rows: dict[str, dict[float, dict]] = {}
    settings: dict[str, dict] = {}
    for path in paths:
        for line in path.read_text().splitlines():
            r = json.loads(line)
            rows.setdefault(r["variant"], {})[float(r["period_ms"])] = r
            settings[r["variant"]] = r["overrides"]
    periods = sorted({p for v in rows.values() for p in v})
    head = "| variant | settings changed from the task | " + " | ".join(f"{p:g} ms" for p in periods) + " |"
    out = [head, "|---|---|" + "---|" * len(periods)]
    for name, per in rows.items():
        over = ", ".join(f"`{k}` = {v}" for k, v in settings[name].items()) or "—"
        cells = []
        for p in periods:
            r = per.get(p)
            if r is None:
                cells.append("")
                continue
            unstable = f" ({r['unstable']} unst.)" if r["unstable"] else ""
            cells.append(
                f"{r['successes']}/{r['episodes']}{unstable} · {_f(r['max_dev_mean_N'], 1)} / "
                f"{_f(r['mean_dev_mean_N'])} / {_f(r['ripple_rms_mean_N'])} N · "
                f"{_f(r['recognition_mean_ms'], 0)} ms"
            )
        out.append(f"| {name} | {over} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "--markdown":
        print(markdown([Path(a) for a in argv[1:]]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task", type=Path)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--periods", default="1,2,5,20")
    ap.add_argument("--policy", default="oracle")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--variant", action="append", default=[])
    ap.add_argument("--jsonl", type=Path, default=None)
    args = ap.parse_args(argv)
    base = load_task(args.task)
    periods = parse_periods_ms(args.periods)
    for spec in args.variant or ["base"]:
        name, over = parse_variant(spec)
        task = with_overrides(base, over, name)
        t0 = time.perf_counter()
        study = run_sampling_study(task, periods, args.policy, args.episodes, args.seed, args.workers)
        wall = time.perf_counter() - t0
        print(f"# {name}: {json.dumps(over)}  ({args.episodes} episodes/period, {wall:.0f} s wall)")
        for s in study.summaries():
            print(
                f"{name:>14} {s['period_ms']:>4g} ms  ok {s['successes']}/{s['episodes']}"
                f"  unstable {s['unstable']}  rec {_f(s['recognition_mean_ms'], 0)} ms"
                f" ({s['recognised']})  maxdev {_f(s['max_dev_mean_N'])} N"
                f"  meandev {_f(s['mean_dev_mean_N'])} N"
                f"  contact maxdev {_f(s['max_dev_contact_mean_N'])}"
                f" / mean {_f(s['mean_dev_contact_mean_N'])} N  ripple {_f(s['ripple_rms_mean_N'], 3)} N"
                f"  t {_f(s['mean_time_s'])} s  fail {s['failures']}",
                flush=True,
            )
            if args.jsonl:
                with args.jsonl.open("a") as fh:
                    fh.write(
                        json.dumps({"variant": name, "overrides": over, "task": str(args.task), **s}) + "\n"
                    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
