"""`stiffrl serve` under bad input and faults: it answers an error frame or closes that one connection,
never crashes and never blocks the other clients. Every client here talks to 127.0.0.1 only."""

from __future__ import annotations

import socket
import struct
import threading
import time
from typing import Any

import numpy as np
import pytest

from stiffrl.deploy import protocol as proto
from stiffrl.deploy.bundle import Bundle, OnnxPolicy
from stiffrl.deploy.client import PolicyClient, ServerError
from stiffrl.deploy.server import PolicyServer, ServeError, ServerConfig, sigterm_as_interrupt


def _raw(port: int, hello: bool = True) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=5.0)
    if hello:
        s.sendall(proto.encode_hello())
        msg = _next(s)
        assert isinstance(msg, proto.Welcome)
    return s


def _next(s: socket.socket, timeout: float = 5.0) -> Any:
    """The next frame from the server, or None when it closed the connection."""
    s.settimeout(timeout)
    buf = b""
    while True:
        res = proto.decode_frame(buf)
        if isinstance(res, proto.Decoded):
            return res.message
        chunk = s.recv(65536)
        if not chunk:
            return None
        buf += chunk


def _closed(s: socket.socket, timeout: float = 5.0) -> bool:
    s.settimeout(timeout)
    try:
        return s.recv(1) == b""
    except ConnectionResetError:
        return True


def _logged(server: Any, text: str) -> bool:
    """True once a connection's log line containing ``text`` is written (it follows the close)."""
    for _ in range(40):
        if any(text in line for line in server.logs):
            return True
        time.sleep(0.05)
    return False


def _still_serving(port: int) -> None:
    with PolicyClient("127.0.0.1", port) as c:
        assert c.request(np.zeros(8)).action in range(4)


def test_answers_equal_the_bundle_network(serve: Any, bundle: Bundle) -> None:
    _, port = serve()
    engine = OnnxPolicy(bundle)
    rng = np.random.default_rng(1)
    with PolicyClient("127.0.0.1", port) as c:
        assert [a.name for a in c.welcome.actions] == ["K1", "K2", "K3", "K4"]
        assert c.welcome.agent_period_s == 0.02
        assert c.welcome.task_sha256.hex() == bundle.task_sha256
        for _ in range(200):
            s = rng.normal(size=8)
            r = c.request(s)
            a = engine.act(s)
            assert r.action == a
            assert np.array_equal(np.array(r.k).reshape(6, 6), bundle.actions[a].k)
        assert r.seq == 200


@pytest.mark.parametrize(
    ("data", "code"),
    [
        (b"GET / HTTP/1.1\r\n\r\n", proto.ErrorCode.MALFORMED),
        (b"SK\x02\x03" + struct.pack("<I", 68) + bytes(68), proto.ErrorCode.VERSION),
        (b"SK\x01\x03" + struct.pack("<I", 2**31), proto.ErrorCode.TOO_LARGE),  # 2 GB length prefix
        (b"SK\x01\x03" + struct.pack("<I", 60) + bytes(60), proto.ErrorCode.MALFORMED),  # short REQUEST
        (b"SK\x01\x63" + struct.pack("<I", 0), proto.ErrorCode.MALFORMED),  # unknown type
        (proto.encode_hello(), proto.ErrorCode.UNEXPECTED),  # a second HELLO
        (proto.encode_reply(1, 0, [0.0] * 36), proto.ErrorCode.UNEXPECTED),
    ],
)
def test_bad_frames_get_an_error_frame_and_that_connection_closed(serve: Any, data: bytes, code: int) -> None:
    _, port = serve()
    other = _raw(port)
    s = _raw(port)
    t0 = time.monotonic()
    s.sendall(data)
    msg = _next(s)
    assert isinstance(msg, proto.Error) and msg.code == code, msg
    assert _closed(s)
    assert time.monotonic() - t0 < 1.0  # at once: the 2 GB payload is never awaited
    # the other client is unaffected
    other.sendall(proto.encode_request(9, [0.1] * 8))
    assert isinstance(_next(other), proto.Reply)
    _still_serving(port)


def test_request_before_hello_is_refused(serve: Any) -> None:
    _, port = serve()
    s = _raw(port, hello=False)
    s.sendall(proto.encode_request(1, [0.0] * 8))
    msg = _next(s)
    assert isinstance(msg, proto.Error) and msg.code == proto.ErrorCode.UNEXPECTED
    assert _closed(s)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), 1e39])
def test_nan_or_inf_state_is_refused_and_the_connection_kept(serve: Any, bad: float) -> None:
    _, port = serve()
    with PolicyClient("127.0.0.1", port) as c:
        with pytest.raises(ServerError) as e:
            c.request([0.0, bad, 0, 0, 0, 0, 0, 0])
        assert e.value.code == proto.ErrorCode.BAD_STATE
        assert c.request(np.zeros(8)).seq == 2  # same connection, next request answered


def test_slowloris_is_cut_off_by_the_frame_deadline_without_blocking_others(serve: Any) -> None:
    server, port = serve(frame_timeout_s=0.6)
    s = _raw(port)
    frame = proto.encode_request(1, [0.0] * 8)
    t0 = time.monotonic()
    closed_after = None
    with PolicyClient("127.0.0.1", port) as fast:
        for i, byte in enumerate(frame):  # one byte every 0.25 s (the test's "1 byte/s", 4× faster)
            try:
                s.sendall(bytes([byte]))
            except OSError:
                closed_after = time.monotonic() - t0
                break
            assert fast.request(np.zeros(8), timeout_s=0.5).action in range(4)  # served meanwhile
            s.settimeout(0.25)
            try:
                data = s.recv(65536)
            except TimeoutError:
                continue
            res = proto.decode_frame(data)
            assert isinstance(res, proto.Decoded) and res.message.code == proto.ErrorCode.TIMEOUT
            closed_after = time.monotonic() - t0
            assert i < 5
            break
    assert closed_after is not None and closed_after < 2.0
    assert _logged(server, "frame not completed in time")


def test_disconnect_mid_frame_and_idle_timeout(serve: Any) -> None:
    server, port = serve(idle_timeout_s=0.5)
    s = _raw(port)
    s.sendall(proto.encode_request(1, [0.0] * 8)[:30])
    s.close()
    idle = _raw(port)
    assert isinstance(_next(idle, timeout=3.0), proto.Error)  # TIMEOUT after 0.5 s idle
    assert _closed(idle)
    _still_serving(port)
    assert _logged(server, "disconnected in the middle of a frame")
    assert _logged(server, "timeout: idle")


def test_a_hundred_clients_at_once(serve: Any) -> None:
    server, port = serve()
    clients = [PolicyClient("127.0.0.1", port) for _ in range(100)]
    errors: list[BaseException] = []
    answers: dict[int, list[int]] = {}

    def run(i: int, c: PolicyClient) -> None:
        try:
            answers[i] = [c.request(np.full(8, 0.01 * j), timeout_s=10.0).action for j in range(20)]
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i, c)) for i, c in enumerate(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert not errors
    assert server.active_connections == 100
    assert len(answers) == 100 and all(a == answers[0] for a in answers.values())
    for c in clients:
        c.close()
    for _ in range(50):
        if server.active_connections == 0:
            break
        time.sleep(0.05)
    assert server.active_connections == 0


def test_connections_beyond_the_maximum_are_answered_busy(serve: Any) -> None:
    _, port = serve(max_connections=3)
    held = [PolicyClient("127.0.0.1", port) for _ in range(3)]
    with pytest.raises(ServerError, match="busy") as e:
        PolicyClient("127.0.0.1", port)
    assert e.value.code == proto.ErrorCode.BUSY
    held[0].close()
    time.sleep(0.5)
    _still_serving(port)  # a slot came free
    for c in held:
        c.close()


def test_token(bundle: Bundle) -> None:
    with pytest.raises(ServeError, match="needs a shared token"):
        PolicyServer(bundle, OnnxPolicy(bundle), ServerConfig(host="0.0.0.0"))
    server = PolicyServer(bundle, OnnxPolicy(bundle), ServerConfig(token=b"s3cret"), log=lambda line: None)
    _, port = server.start()
    try:
        for wrong in (b"", b"s3cre", b"s3cret!"):
            with pytest.raises(ServerError) as e:
                PolicyClient("127.0.0.1", port, token=wrong)
            assert e.value.code == proto.ErrorCode.UNAUTHORISED
        with PolicyClient("127.0.0.1", port, token=b"s3cret") as c:
            assert c.request(np.zeros(8)).action in range(4)
    finally:
        server.stop()


def test_random_bytes_never_take_the_server_down(serve: Any) -> None:
    """200 connections of random bytes (some starting with a valid header): each gets an ERROR frame,
    or is closed; the server keeps answering a well-behaved client throughout."""
    server, port = serve(frame_timeout_s=0.3)
    rng = np.random.default_rng(7)
    good = PolicyClient("127.0.0.1", port)
    for i in range(200):
        junk = rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
        if i % 3 == 0:
            junk = b"SK\x01" + bytes([int(rng.choice([1, 3]))]) + junk
        with socket.create_connection(("127.0.0.1", port), timeout=5.0) as s:
            s.sendall(junk)
            s.shutdown(socket.SHUT_WR)  # then the server sees the end of the stream
            try:
                msg = _next(s)
            except ConnectionResetError:  # closed with unread bytes: a reset instead of a FIN
                msg = None
            assert msg is None or isinstance(msg, proto.Error | proto.Welcome)
        if i % 20 == 0:
            assert good.request(rng.normal(size=8), timeout_s=2.0).action in range(4)
    good.close()
    _still_serving(port)
    assert _logged(server, "requests")


def test_sigterm_in_the_block_is_a_keyboard_interrupt_and_the_handler_is_put_back() -> None:
    """What `stiffrl serve` enters before it listens: a SIGTERM then stops it as Ctrl-C does."""
    import os
    import signal

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt), sigterm_as_interrupt():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises at the next bytecode: never reached in full
    assert signal.getsignal(signal.SIGTERM) is before
