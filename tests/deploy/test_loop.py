"""The controller in the loop: `--policy tcp://HOST:PORT` equals the in-process policy; the watchdog."""

from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import Task, load_task
from stiffrl.deploy import protocol as proto
from stiffrl.deploy.bundle import Bundle
from stiffrl.deploy.policy import TcpPolicy, parse_tcp_spec
from stiffrl.deploy.server import welcome_of
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.experiments import rollout as ro

TASKS = Path(__file__).resolve().parents[2] / "tasks"
SMOKE = TASKS / "peg-smoke.yaml"
runner = CliRunner()


def _variant(tmp_path: Path, deploy: str) -> Path:
    path = tmp_path / "task.yaml"
    path.write_text(f"extends: {SMOKE}\nname: peg-smoke\ndeploy:\n{deploy}")
    return path


@pytest.mark.slow
def test_tcp_policy_equals_the_in_process_policy(serve: Any, run_dir: Path, tmp_path: Path) -> None:
    """Same seed, two episodes: per-episode results of tcp:// equal those of best.pt in this process."""
    _, port = serve()
    # a generous deadline: on a loaded CI machine a 20 ms miss would be a (recorded) watchdog event
    task = _variant(tmp_path, "  reply_deadline_ms: 5000\n")
    common = ["--episodes", "2", "--seed", "5", "--workers", "1", "--json", "--no-traces"]
    res_local = runner.invoke(
        app,
        [
            "evaluate",
            str(task),
            "--policy",
            str(run_dir / "best.pt"),
            "--out",
            str(tmp_path / "a.h5"),
            *common,
        ],
    )
    assert res_local.exit_code == 0, res_local.output
    res_tcp = runner.invoke(
        app,
        [
            "evaluate",
            str(task),
            "--policy",
            f"tcp://127.0.0.1:{port}",
            "--out",
            str(tmp_path / "b.h5"),
            *common,
        ],
    )
    assert res_tcp.exit_code == 0, res_tcp.output
    local, tcp = json.loads(res_local.stdout), json.loads(res_tcp.stdout)
    assert tcp["watchdog_events"] == 0 and "watchdog_events" not in local
    assert len(local["results"]) == 2
    for a, b in zip(local["results"], tcp["results"], strict=True):
        b = {k: v for k, v in b.items() if not k.startswith("watchdog_")}
        assert a == b
    assert local["results"][0]["steps"] > 5
    from stiffrl.io.results import read_summary

    assert list(read_summary(tmp_path / "b.h5")["watchdog_events"]) == [0, 0]  # recorded in the file
    assert "watchdog_events" not in read_summary(tmp_path / "a.h5")


def test_tcp_spec_and_action_set_checks(serve: Any, bundle: Bundle) -> None:
    assert parse_tcp_spec("tcp://127.0.0.1:7000") == ("127.0.0.1", 7000, None)
    assert parse_tcp_spec("tcp://localhost:1?token_file=/x")[2] == Path("/x")
    for bad in ("tcp://127.0.0.1", "tcp://:7", "tcp://h:0", "tcp://h:70000", "tcp://h:7?x=1"):
        with pytest.raises(ValueError):
            parse_tcp_spec(bad)
    _, port = serve()
    gear = load_task(TASKS / "gear.yaml")
    with pytest.raises(ValueError, match="serves actions K1, K2, K3, K4; task 'gear' has K1, K2, K3, K4, K5"):
        TcpPolicy(gear, f"tcp://127.0.0.1:{port}")
    res = runner.invoke(app, ["rollout", str(SMOKE), "--policy", "tcp://127.0.0.1:1"])
    assert res.exit_code == 2 and "cannot connect to 127.0.0.1:1" in res.output


class FakeServer:
    """A server that speaks the protocol but misbehaves: stalls on one request, or dies after some.

    It answers request ``seq`` with action ``seq % 3`` (K1, K2, K3; never the safe K4).
    """

    def __init__(
        self,
        welcome: proto.Welcome,
        stall_at: int | None = None,
        stall_s: float = 0.0,
        die_after: int | None = None,
        drop_after: int | None = None,
    ) -> None:
        self.welcome = proto.encode_welcome(welcome)
        self.stall_at, self.stall_s, self.die_after = stall_at, stall_s, die_after
        self.drop_after = drop_after  # close the connection after that many requests, keep listening
        self.connections = 0
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.dead = threading.Event()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while not self.dead.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        self.connections += 1
        first = self.connections == 1
        buf = b""
        n = 0
        with conn:
            while True:
                try:
                    chunk = conn.recv(4096)
                except OSError:
                    return
                if not chunk:
                    return
                buf += chunk
                while isinstance(res := proto.decode_frame(buf), proto.Decoded):
                    buf = buf[res.consumed :]
                    msg = res.message
                    if isinstance(msg, proto.Hello):
                        conn.sendall(self.welcome)
                        continue
                    n += 1
                    if n == self.stall_at:
                        time.sleep(self.stall_s)
                    conn.sendall(proto.encode_reply(msg.seq, msg.seq % 3, [0.0] * 36))
                    if n == self.die_after:
                        self.close()  # no reconnect possible: connection refused
                        return
                    if first and n == self.drop_after:
                        return  # this connection closes; the next connect is served

    def close(self) -> None:
        self.dead.set()
        try:
            self.sock.shutdown(socket.SHUT_RDWR)  # wakes the blocked accept(); close alone does not
        except OSError:
            pass
        self.sock.close()


def _episode(task: Task, policy: TcpPolicy) -> Any:
    env = InsertionEnv(task)
    try:
        return ro.run_episode(env, policy, ro.make_jobs(0, 1)[0], record=False)
    finally:
        env.close()


@pytest.mark.parametrize("rule", ["keep_last", "safe"])
def test_watchdog_on_a_stalling_server(bundle: Bundle, tmp_path: Path, rule: str) -> None:
    task = load_task(_variant(tmp_path, f"  reply_deadline_ms: 100\n  on_late_reply: {rule}\n"))
    fake = FakeServer(welcome_of(bundle), stall_at=5, stall_s=0.4)
    try:
        policy = TcpPolicy(task, f"tcp://127.0.0.1:{fake.port}")
        rec = _episode(task, policy)
    finally:
        fake.close()
    actions = [int(a) for a in rec.actions]
    s = rec.summary
    assert len(actions) >= 10
    assert s["watchdog_lost"] == 0
    late = s["watchdog_late"]
    assert 1 <= late == s["watchdog_events"] <= 6  # seq 5 (and the ones queued behind it)
    assert actions[:4] == [1, 2, 0, 1]  # seq % 3
    held = actions[3] if rule == "keep_last" else 3  # the last K, or K4 (deploy.safe_action)
    assert actions[4 : 4 + late] == [held] * late  # the late replies were discarded
    # after the stall every reply is matched to its own request again
    assert actions[4 + late :] == [(i + 1) % 3 for i in range(4 + late, len(actions))]


def test_watchdog_on_a_server_that_dies_switches_to_the_safe_k(bundle: Bundle, tmp_path: Path) -> None:
    task = load_task(_variant(tmp_path, "  reply_deadline_ms: 200\n"))
    fake = FakeServer(welcome_of(bundle), die_after=6)
    policy = TcpPolicy(task, f"tcp://127.0.0.1:{fake.port}")  # connection 1 of the fake server
    rec = _episode(task, policy)
    actions = [int(a) for a in rec.actions]
    s = rec.summary
    assert len(actions) > 8
    assert actions[:6] == [1, 2, 0, 1, 2, 0]
    assert actions[6:] == [3] * (len(actions) - 6)  # K4, the task's deploy.safe_action
    assert s["watchdog_lost"] == s["watchdog_events"] == len(actions) - 6
    assert s["watchdog_late"] == 0


@pytest.mark.parametrize("reconnect", [True, False])
def test_watchdog_reconnects_after_a_dropped_connection(
    bundle: Bundle, tmp_path: Path, reconnect: bool
) -> None:
    task = load_task(_variant(tmp_path, f"  reply_deadline_ms: 200\n  reconnect: {str(reconnect).lower()}\n"))
    fake = FakeServer(welcome_of(bundle), drop_after=6)
    try:
        policy = TcpPolicy(task, f"tcp://127.0.0.1:{fake.port}")
        rec = _episode(task, policy)
    finally:
        fake.close()
    actions = [int(a) for a in rec.actions]
    assert len(actions) > 10
    assert actions[:7] == [1, 2, 0, 1, 2, 0, 3]  # step 7 finds the connection gone: K4
    if reconnect:  # step 8 reconnects; the new connection's requests are numbered from 1 again
        assert rec.summary["watchdog_lost"] == 1
        assert actions[7:] == [(i + 1) % 3 for i in range(len(actions) - 7)]
        assert fake.connections == 2
    else:
        assert rec.summary["watchdog_lost"] == len(actions) - 6
        assert actions[7:] == [3] * (len(actions) - 7)


def test_tcp_policy_sends_the_token_file(bundle: Bundle, smoke_task: Task, tmp_path: Path) -> None:
    from stiffrl.deploy.bundle import OnnxPolicy
    from stiffrl.deploy.server import PolicyServer, ServerConfig

    server = PolicyServer(bundle, OnnxPolicy(bundle), ServerConfig(token=b"t0ken"), log=lambda line: None)
    _, port = server.start()
    try:
        with pytest.raises(ValueError, match="missing or wrong token"):
            TcpPolicy(smoke_task, f"tcp://127.0.0.1:{port}")
        token = tmp_path / "token"
        token.write_text("t0ken\n")
        policy = TcpPolicy(smoke_task, f"tcp://127.0.0.1:{port}?token_file={token}")
        assert policy.act(np.zeros(8, dtype=np.float32)) in range(4)
        policy.close()
    finally:
        server.stop()
