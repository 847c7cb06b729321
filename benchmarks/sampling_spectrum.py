"""Where the ripple of a held admittance output sits in frequency: one oracle episode per period.

For each admittance period, runs episode 0 of seed S (the study's pairing) and prints the three
largest spectral peaks (Hann window) and the RMS, over the study's contact window, of the F/T f_z and
of joint 2's torque, each minus its 50 ms moving mean (the study's ripple).

    python benchmarks/sampling_spectrum.py tasks/peg-fast-servo.yaml --periods 1,2,5 --seed 1
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import sys
from pathlib import Path

import numpy as np

from stiffrl.config import load_task
from stiffrl.experiments import rollout as ro
from stiffrl.experiments.study import RIPPLE_WINDOW_S, parse_periods_ms, period_task, touch_time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task", type=Path)
    ap.add_argument("--periods", default="1,2,5")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    base = load_task(args.task)
    dt = base.dt
    n = round(RIPPLE_WINDOW_S / dt)
    for period in parse_periods_ms(args.periods):
        task = period_task(base, period)
        (rec,) = ro.run_episodes(task, "oracle", ro.make_jobs(args.seed, 1), record=True)
        tr = rec.traces
        assert tr is not None
        t_c = touch_time(tr["t"], tr["contact_wrench"], task.termination.contact_threshold_N)
        t_end = rec.summary.get("t_search_end_s") or tr["t"][-1]
        sel = (tr["t"] >= t_c) & (tr["t"] <= t_end)
        for label, sig in (("F/T f_z (N)", tr["wrench"][sel, 2]), ("joint-2 torque (Nm)", tr["tau"][sel, 1])):
            r = sig - np.convolve(sig, np.ones(n) / n, mode="same")
            spec = np.abs(np.fft.rfft(r * np.hanning(len(r))))
            freq = np.fft.rfftfreq(len(r), dt)
            top = np.argsort(spec)[-3:][::-1]
            peaks = ", ".join(f"{f:.1f}" for f in freq[top])
            print(f"{period:>4g} ms  {label:<20} peaks {peaks} Hz  ripple rms {float(r.std()):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
