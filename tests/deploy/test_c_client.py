"""The reference C client (clients/c/stiffrl_client.c): built with the system compiler, run against the
server; its answers equal the Python client's."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from stiffrl.deploy import protocol as proto
from stiffrl.deploy.bundle import Bundle
from stiffrl.deploy.client import PolicyClient, ServerError

SOURCE = Path(__file__).resolve().parents[2] / "clients" / "c" / "stiffrl_client.c"
CC = shutil.which("cc") or shutil.which("gcc")

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")


@pytest.fixture(scope="module")
def c_client(tmp_path_factory: pytest.TempPathFactory) -> Path:
    exe = tmp_path_factory.mktemp("c") / "stiffrl_client"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    subprocess.run(
        [CC, *flags, "-o", str(exe), str(SOURCE), "-lm"], check=True, capture_output=True, text=True
    )
    # the embeddable part alone (no demo main) compiles too
    subprocess.run(
        [CC, *flags, "-DSTIFFRL_CLIENT_NO_MAIN", "-c", "-o", str(exe) + ".o", str(SOURCE)],
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


def test_c_client_answers_equal_the_python_clients(
    c_client: Path, serve_command: int, bundle: Bundle
) -> None:
    port = serve_command  # the real `stiffrl serve` process
    with np.load(bundle.path / "verification.npz") as data:
        states = np.asarray(data["states"][:300], dtype=np.float64)
    states[::50] *= 3.0  # and some beyond the recorded range
    lines = [" ".join(repr(float(v)) for v in s) for s in states]
    lines.insert(7, "nan 0 0 0 0 0 0 0")  # refused (BAD_STATE), the connection kept
    run = subprocess.run(
        [str(c_client), "127.0.0.1", str(port)],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stderr
    out = run.stdout.strip().splitlines()
    assert len(out) == len(lines)
    assert out[7] == f"8 error {int(proto.ErrorCode.BAD_STATE)}"
    with PolicyClient("127.0.0.1", port) as py:
        for i, line in enumerate(lines):  # the same requests, in the same order, from Python
            state = [float(v) for v in line.split()]
            if i == 7:
                with pytest.raises(ServerError):
                    py.request(state)
                continue
            seq, action, *k = out[i].split()
            r = py.request(state)
            assert int(seq) == r.seq  # both clients numbered the requests the same way
            assert int(action) == r.action
            assert [float(v) for v in k] == list(r.k)  # %.17g: exact
    del out[7]
    assert len({line.split()[1] for line in out}) > 1  # the states do not all get one action


def test_c_client_refuses_a_wrong_token(c_client: Path, bundle: Bundle, tmp_path: Path) -> None:
    from stiffrl.deploy.bundle import OnnxPolicy
    from stiffrl.deploy.server import PolicyServer, ServerConfig

    server = PolicyServer(bundle, OnnxPolicy(bundle), ServerConfig(token=b"right"), log=lambda line: None)
    _, port = server.start()
    try:
        token = tmp_path / "token"
        token.write_text("wrong\n")
        run = subprocess.run(
            [str(c_client), "127.0.0.1", str(port), "--token-file", str(token)],
            input="",
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert run.returncode == 1 and "missing or wrong token" in run.stderr
        token.write_text("right\n")
        run = subprocess.run(
            [str(c_client), "127.0.0.1", str(port), "--token-file", str(token), "--bench", "0.2", "0"],
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert run.returncode == 0, run.stderr
        lat = [float(v) for v in run.stdout.split()]
        assert len(lat) >= 10 and all(v > 0 for v in lat)
    finally:
        server.stop()
