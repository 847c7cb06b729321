"""Fixtures of the deployment tests: a real (tiny) training run, its bundle, a server on loopback."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from stiffrl.config import Task, load_task
from stiffrl.deploy.bundle import Bundle, OnnxPolicy, load_bundle
from stiffrl.deploy.server import PolicyServer, ServerConfig

TASKS = Path(__file__).resolve().parents[2] / "tasks"
SMOKE = TASKS / "peg-smoke.yaml"


@pytest.fixture(scope="session")
def smoke_task() -> Task:
    return load_task(SMOKE)


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory: pytest.TempPathFactory, smoke_task: Task) -> Path:
    """``stiffrl train`` on peg-smoke for 2 episodes: a real best.pt and latest.pt (≈ 5 s)."""
    from stiffrl.experiments.train import new_run_dir, train_task

    run = new_run_dir(smoke_task, 3, tmp_path_factory.mktemp("runs"))
    train_task(smoke_task, 3, run, 2)
    assert (run / "best.pt").is_file()
    return run


@pytest.fixture(scope="session")
def bundle_dir(run_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from stiffrl.experiments.export import export_bundle

    out = tmp_path_factory.mktemp("bundles") / "policy-bundle"
    export_bundle(run_dir / "best.pt", out)
    return out


@pytest.fixture(scope="session")
def bundle(bundle_dir: Path) -> Bundle:
    return load_bundle(bundle_dir)


@pytest.fixture
def serve(bundle: Bundle) -> Iterator[object]:
    """``serve(**config)`` → (server, port), started on 127.0.0.1; stopped at the end of the test."""
    started: list[PolicyServer] = []
    logs: list[str] = []

    def start(**cfg: object) -> tuple[PolicyServer, int]:
        server = PolicyServer(bundle, OnnxPolicy(bundle), ServerConfig(**cfg), log=logs.append)  # type: ignore[arg-type]
        _, port = server.start()
        server.logs = logs  # type: ignore[attr-defined]
        started.append(server)
        return server, port

    yield start
    for s in started:
        s.stop()


@pytest.fixture
def serve_command(bundle_dir: Path) -> Iterator[int]:
    """The real command, ``stiffrl serve BUNDLE --port 0``, in its own process; yields its port."""
    import re
    import signal
    import subprocess
    import sys
    import threading

    proc = subprocess.Popen(
        [sys.executable, "-m", "stiffrl", "serve", str(bundle_dir), "--port", "0"],
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    line = proc.stderr.readline()  # "HH:MM:SS serving … on 127.0.0.1:PORT"
    match = re.search(r" on 127\.0\.0\.1:(\d+)", line)
    if match is None:
        proc.kill()
        pytest.fail(f"stiffrl serve did not start: {line}{proc.stderr.read()}")
    rest: list[str] = []
    drain = threading.Thread(target=lambda: rest.extend(proc.stderr), daemon=True)  # never a full pipe
    drain.start()
    try:
        yield int(match.group(1))
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
        drain.join(5)
