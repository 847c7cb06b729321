"""Request → reply latency of ``stiffrl serve`` on loopback: p50 / p99 / max, Python and C client.

The server runs as the real command (``stiffrl serve``, its own process); each client sends the
8-number state and waits for the reply, at the agent's 50 Hz and flat out (the next request as soon
as the reply is in). Target: p99 < 1 ms at 50 Hz (the paper's NN computer has a 20 ms budget).

    python benchmarks/serve_latency.py                    # 60 s per run (4 runs)
    python benchmarks/serve_latency.py --duration 10      # a first look
    python benchmarks/serve_latency.py --bundle policy-bundle --clients c --rates 50

Without ``--bundle`` a bundle of an untrained network of tasks/peg.yaml's size (8 → 64 → 64 → 4)
is exported to a temporary folder (inference time does not depend on the weights). Prints the
machine's load average, which the figures depend on.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
C_SOURCE = ROOT / "clients" / "c" / "stiffrl_client.c"


def _make_bundle(tmp: Path) -> Path:
    from stiffrl.agents.dqn import DQNAgent, save_policy
    from stiffrl.config import load_task
    from stiffrl.experiments.export import export_bundle

    task = load_task(ROOT / "tasks" / "peg.yaml")
    agent = DQNAgent(8, task.n_actions, task.dqn, seed=0)
    save_policy(tmp / "best.pt", agent, {"task_name": task.name, "task_yaml": task.to_yaml()})
    export_bundle(tmp / "best.pt", tmp / "bundle")
    return tmp / "bundle"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _python_client(port: int, seconds: float, hz: float) -> np.ndarray:
    from stiffrl.deploy.client import PolicyClient

    lat = []
    period = 1.0 / hz if hz > 0 else 0.0
    with PolicyClient("127.0.0.1", port) as c:
        t_next = time.perf_counter()
        end = t_next + seconds
        i = 0
        state = np.zeros(8)
        while time.perf_counter() < end:
            state[:] = np.sin(0.37 * i + np.arange(8))
            if period:
                t_next += period
                wait = t_next - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            t0 = time.perf_counter_ns()
            c.request(state, timeout_s=1.0)
            lat.append((time.perf_counter_ns() - t0) / 1e3)
            i += 1
    return np.array(lat)


def _c_client(exe: Path, port: int, seconds: float, hz: float) -> np.ndarray:
    run = subprocess.run(
        [str(exe), "127.0.0.1", str(port), "--bench", str(seconds), str(hz)],
        capture_output=True,
        text=True,
        timeout=seconds + 30,
        check=True,
    )
    return np.array([float(v) for v in run.stdout.split()])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bundle", type=Path, help="bundle folder (default: export a peg-sized one)")
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per run (default 60)")
    ap.add_argument("--rates", default="50,0", help="request rates, Hz; 0 = flat out (default 50,0)")
    ap.add_argument("--clients", default="python,c", help="python, c or both (default python,c)")
    ap.add_argument("--json-out", type=Path, help="also write the figures as JSON")
    args = ap.parse_args()
    rates = [float(r) for r in args.rates.split(",")]
    clients = [c.strip() for c in args.clients.split(",")]
    tmp = Path(tempfile.mkdtemp(prefix="serve-latency-"))
    results = []
    server = None
    try:
        bundle = args.bundle or _make_bundle(tmp)
        exe = None
        if "c" in clients:
            cc = shutil.which("cc") or shutil.which("gcc")
            if cc is None:
                print("no C compiler: skipping the C client", file=sys.stderr)
                clients.remove("c")
            else:
                exe = tmp / "stiffrl_client"
                subprocess.run([cc, "-O2", "-std=c99", "-o", str(exe), str(C_SOURCE), "-lm"], check=True)
        port = _free_port()
        server = subprocess.Popen(
            [sys.executable, "-m", "stiffrl", "serve", str(bundle), "--port", str(port)],
            stderr=(tmp / "server.log").open("w"),
        )
        for _ in range(100):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                time.sleep(0.1)
        load_before = os.getloadavg()
        for client in clients:
            for hz in rates:
                t0 = time.perf_counter()
                if client == "python":
                    lat = _python_client(port, args.duration, hz)
                else:
                    assert exe is not None
                    lat = _c_client(exe, port, args.duration, hz)
                row = {
                    "client": client,
                    "rate": "flat out" if hz == 0 else f"{hz:g} Hz",
                    "seconds": round(time.perf_counter() - t0, 1),
                    "requests": len(lat),
                    "p50_us": float(np.percentile(lat, 50)),
                    "p99_us": float(np.percentile(lat, 99)),
                    "max_us": float(lat.max()),
                    "load_avg_1min": os.getloadavg()[0],
                }
                results.append(row)
                print(
                    f"{client:>6} {row['rate']:>9}: {row['requests']:7d} requests in {row['seconds']:5.1f} s "
                    f"p50 {row['p50_us']:7.1f} µs  p99 {row['p99_us']:7.1f} µs  max {row['max_us']:8.1f} µs  "
                    f"(load {row['load_avg_1min']:.2f})",
                    flush=True,
                )
        print(
            f"loopback, server = `stiffrl serve` (onnxruntime, 1 thread); {os.cpu_count()} CPUs, "
            f"load average at start {load_before[0]:.2f} / {load_before[1]:.2f} / {load_before[2]:.2f}; "
            f"p99 target at 50 Hz: < 1000 µs"
        )
        server.terminate()
        server.wait(10)
        server = None
        print("server log (per connection: the time from the read that completed a request to its reply):")
        print((tmp / "server.log").read_text().rstrip())
        if args.json_out:
            args.json_out.write_text(json.dumps(results, indent=1) + "\n")
    finally:
        if server is not None:
            server.terminate()
            server.wait(10)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
