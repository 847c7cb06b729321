"""Fingerprints of whole episodes: sha256 of every 1 kHz trace channel and of the summary.

A refactor that claims to keep results bit-identical proves it here: record the fingerprints on
the commit before (``--write FILE``), then check the commit after against them (``--check FILE``).

    python benchmarks/trace_hashes.py --write /tmp/before.json      # on the old commit
    python benchmarks/trace_hashes.py --check /tmp/before.json      # on the new one: exit 1 on any change

The episodes: the oracle on ``tasks/peg-paper-kr50.yaml`` (0°, the default before issue 15, so the
fingerprints of eab28f3 still apply), on ``tasks/peg-tilt.yaml`` (2°) and on
``tasks/gear-selection-clock.yaml`` (the gear task before issue 18 moved K5's sine to the episode
clock; the file's key was ``tasks/gear.yaml`` before, the same episode), and a random policy on
``tasks/peg-paper-kr50.yaml`` (every action, bore and top face).
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import sys
from pathlib import Path

from stiffrl.testing.fingerprint import fingerprint

ROOT = Path(__file__).resolve().parents[1]
EPISODES = [
    ("tasks/peg-paper-kr50.yaml", "oracle", 11),
    ("tasks/peg-tilt.yaml", "oracle", 3),
    ("tasks/gear-selection-clock.yaml", "oracle", 5),
    ("tasks/peg-paper-kr50.yaml", "random", 4),
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--write", type=Path, help="write the fingerprints to this JSON file")
    g.add_argument("--check", type=Path, help="compare with fingerprints written before; exit 1 on a change")
    args = ap.parse_args()
    got = {f"{t}:{p}:{s}": fingerprint(ROOT / t, p, s) for t, p, s in EPISODES}
    for key, fp in got.items():
        print(f"{key:32s} trace {fp['trace'][:16]}  summary {fp['summary'][:16]}  success {fp['success']}")
    if args.write:
        args.write.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    if args.check:
        want = json.loads(args.check.read_text())
        bad = [k for k in sorted(set(want) | set(got)) if want.get(k) != got.get(k)]
        for k in bad:
            print(f"CHANGED: {k}", file=sys.stderr)
        print("identical" if not bad else f"{len(bad)} episode(s) changed")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
