"""``stiffrl serve``: the bundle's policy behind a TCP port (docs/protocol.md), without torch or pybullet.

One thread per connection, at most ``max_connections`` at once (one more is answered BUSY and
closed); each connection holds at most one partial frame of at most
:data:`~stiffrl.deploy.protocol.MAX_CLIENT_PAYLOAD` bytes plus one read, so memory is bounded.
A frame must complete within ``frame_timeout_s`` of its first byte (a client that sends one byte
a second is cut off), the HELLO within ``handshake_timeout_s`` of the connect, and a connection
idle for ``idle_timeout_s`` is closed. A bad frame is answered with an ERROR frame and closes that
connection only; a NaN or inf state is refused with BAD_STATE and the connection stays open. One
log line per connection, when it ends.
"""

from __future__ import annotations

import contextlib
import hmac
import ipaddress
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stiffrl.deploy import protocol as proto
from stiffrl.deploy.bundle import Bundle, OnnxPolicy


class ServeError(ValueError):
    """A server that cannot start as asked; ``str()`` is the one line shown to the user."""


@dataclass(frozen=True)
class ServerConfig:
    """Where and how the server listens (times in seconds)."""

    host: str = "127.0.0.1"
    port: int = 0
    token: bytes | None = None
    max_connections: int = 128
    frame_timeout_s: float = 2.0
    handshake_timeout_s: float = 5.0
    idle_timeout_s: float = 300.0


def is_loopback(host: str) -> bool:
    """True if every address ``host`` resolves to is a loopback address (127.0.0.0/8, ::1)."""
    try:
        infos = socket.getaddrinfo(host, None, proto=socket.IPPROTO_TCP)
    except socket.gaierror:
        return False
    addrs = {info[4][0] for info in infos}
    return bool(addrs) and all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addrs)


def read_token_file(path: str | Path) -> bytes:
    """The shared token: the file's bytes without surrounding whitespace.

    Raises:
        ServeError: a missing or unreadable file, or an empty or too long token.
    """
    p = Path(path)
    try:
        token = p.read_bytes().strip()
    except OSError as exc:
        raise ServeError(f"--token-file {p}: cannot read it ({exc.strerror})") from None
    if not token:
        raise ServeError(f"--token-file {p}: the file is empty")
    if len(token) > proto.MAX_TOKEN:
        raise ServeError(f"--token-file {p}: the token is longer than {proto.MAX_TOKEN} bytes")
    return token


def welcome_of(bundle: Bundle) -> proto.Welcome:
    """The WELCOME the server sends: the bundle's actions (K0 and K(t) terms), periods, task hash."""
    p = bundle.periods
    return proto.Welcome(
        actions=tuple(
            proto.ActionSpec(a.name, tuple(float(v) for v in a.k.ravel()), a.terms) for a in bundle.actions
        ),
        controller_period_s=p["controller_s"],
        admittance_period_s=p["admittance_s"],
        agent_period_s=p["agent_s"],
        task_sha256=bytes.fromhex(bundle.task_sha256),
        clock=0 if bundle.manifest["time_varying_clock"] == "selection" else 1,
    )


class _Closed(Exception):
    """End this connection; ``str()`` is the reason logged."""


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt while in the block (the main thread only; elsewhere a
    no-op), so a server told to stop by its supervisor stops as on Ctrl-C: its connections ended,
    its last lines logged, exit 0. A server process enters it before it listens, so that a SIGTERM
    right after the port opens is no kill."""
    import signal

    def on_term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


class PolicyServer:
    """Serve one bundle's policy.

    :param bundle: a verified bundle (:func:`~stiffrl.deploy.bundle.load_bundle`).
    :param policy: its network (:class:`~stiffrl.deploy.bundle.OnnxPolicy`).
    :param config: address, token and limits.
    :param log: receives one line per connection (and the start line).
    """

    def __init__(
        self,
        bundle: Bundle,
        policy: OnnxPolicy,
        config: ServerConfig = ServerConfig(),
        log: Callable[[str], None] = print,
    ) -> None:
        if config.token is None and not is_loopback(config.host):
            raise ServeError(
                f"--host {config.host}: not a loopback address; a server reachable from other machines "
                "needs a shared token (--token-file FILE)"
            )
        self.bundle = bundle
        self.policy = policy
        self.config = config
        self.log = log
        self._welcome = proto.encode_welcome(welcome_of(bundle))
        self._k = [tuple(float(v) for v in a.k.ravel()) for a in bundle.actions]
        self._lock = threading.Lock()
        self._active = 0
        self._stop = threading.Event()
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self.connections_total = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> tuple[str, int]:
        """Bind and listen; accept in a background thread. Returns the (host, port) bound.

        Raises:
            ServeError: the address cannot be bound (in use, not local …).
        """
        family = socket.AF_INET6 if ":" in self.config.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.config.host, self.config.port))
        except OSError as exc:
            sock.close()
            raise ServeError(
                f"cannot listen on {self.config.host}:{self.config.port} ({exc.strerror})"
            ) from None
        sock.listen(min(self.config.max_connections, 512))
        sock.settimeout(0.2)
        self._sock = sock
        self._thread = threading.Thread(target=self._accept_loop, name="stiffrl-serve", daemon=True)
        self._thread.start()
        host, port = sock.getsockname()[:2]
        return str(host), int(port)

    def stop(self) -> None:
        """Stop accepting and end every connection (within about 0.2 s)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._sock is not None:
            self._sock.close()

    def wait(self) -> None:
        """Block until :meth:`stop`, Ctrl-C or SIGTERM (KeyboardInterrupt; SIGTERM in the main
        thread only, see :func:`sigterm_as_interrupt`)."""
        with sigterm_as_interrupt():
            while not self._stop.wait(0.5):
                pass

    @property
    def active_connections(self) -> int:
        """Connections being served now."""
        with self._lock:
            return self._active

    def _accept_loop(self) -> None:
        assert self._sock is not None
        while not self._stop.is_set():
            try:
                conn, addr = self._sock.accept()
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.05)  # e.g. out of file descriptors: back off, keep serving the others
                continue
            with self._lock:
                full = self._active >= self.config.max_connections
                if not full:
                    self._active += 1
                self.connections_total += 1
            peer = f"{addr[0]}:{addr[1]}"
            if full:
                try:
                    conn.settimeout(0.2)
                    conn.sendall(
                        proto.encode_error(proto.ErrorCode.BUSY, "server busy: too many connections")
                    )
                except OSError:
                    pass
                conn.close()
                self.log(f"{peer}: refused (busy: {self.config.max_connections} connections)")
                continue
            threading.Thread(target=self._serve_conn, args=(conn, peer), daemon=True).start()

    # ------------------------------------------------------------------ one connection
    def _serve_conn(self, conn: socket.socket, peer: str) -> None:
        t0 = time.monotonic()
        stats = {"requests": 0, "bad_states": 0, "service_ns": 0, "max_service_ns": 0}
        reason = "closed by the client"
        try:
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._session(conn, stats)
        except _Closed as exc:
            reason = str(exc)
        except OSError as exc:
            reason = f"connection error ({exc.strerror or type(exc).__name__})"
        except Exception as exc:  # never let one connection take the server down
            reason = f"internal error ({type(exc).__name__}: {exc})"
        finally:
            conn.close()
            with self._lock:
                self._active -= 1
            n = stats["requests"] + stats["bad_states"]
            mean_us, max_us = stats["service_ns"] / max(n, 1) / 1e3, stats["max_service_ns"] / 1e3
            service = f" (service mean {mean_us:.0f} µs, max {max_us:.0f} µs)" if n else ""
            self.log(
                f"{peer}: {stats['requests']} requests, {stats['bad_states']} refused states{service}, "
                f"{time.monotonic() - t0:.1f} s; {reason}"
            )

    def _fail(self, conn: socket.socket, code: proto.ErrorCode, message: str, seq: int = 0) -> None:
        try:
            conn.settimeout(0.2)
            conn.sendall(proto.encode_error(code, message, seq))
        except OSError:
            pass
        raise _Closed(f"{code.name.lower()}: {message}")

    def _session(self, conn: socket.socket, stats: dict[str, int]) -> None:
        cfg = self.config
        buf = bytearray()
        greeted = False
        now = time.monotonic()
        hello_deadline = now + cfg.handshake_timeout_s
        last_frame = now
        frame_started = now
        got_ns = time.perf_counter_ns()
        while True:
            # every complete frame in the buffer
            while buf:
                try:
                    res = proto.decode_frame(buf, proto.MAX_CLIENT_PAYLOAD)
                except proto.ProtocolError as exc:
                    self._fail(conn, exc.code, str(exc))
                if isinstance(res, proto.Incomplete):
                    break
                del buf[: res.consumed]
                last_frame = frame_started = time.monotonic()
                msg = res.message
                if not greeted:
                    if not isinstance(msg, proto.Hello):
                        self._fail(conn, proto.ErrorCode.UNEXPECTED, "the first frame must be HELLO")
                    if cfg.token is not None and not hmac.compare_digest(msg.token, cfg.token):
                        self._fail(conn, proto.ErrorCode.UNAUTHORISED, "missing or wrong token")
                    conn.sendall(self._welcome)
                    greeted = True
                elif isinstance(msg, proto.Request):
                    conn.sendall(self._answer(msg, stats))
                    spent = time.perf_counter_ns() - got_ns  # from the read that completed it
                    stats["service_ns"] += spent
                    stats["max_service_ns"] = max(stats["max_service_ns"], spent)
                else:
                    self._fail(conn, proto.ErrorCode.UNEXPECTED, f"{type(msg).__name__.upper()} after HELLO")
            if self._stop.is_set():
                raise _Closed("server stopping")
            now = time.monotonic()
            if buf:
                deadline, why = frame_started + cfg.frame_timeout_s, "frame not completed in time"
            elif not greeted:
                deadline, why = hello_deadline, "no HELLO in time"
            else:
                deadline, why = last_frame + cfg.idle_timeout_s, "idle"
            if now >= deadline:
                self._fail(conn, proto.ErrorCode.TIMEOUT, why)
            conn.settimeout(min(deadline - now, 0.25))
            try:
                chunk = conn.recv(4096)
            except TimeoutError:
                continue
            if not chunk:
                raise _Closed("disconnected in the middle of a frame" if buf else "closed by the client")
            got_ns = time.perf_counter_ns()
            if not buf:
                frame_started = time.monotonic()
            buf += chunk

    def _answer(self, req: proto.Request, stats: dict[str, int]) -> bytes:
        if not proto.state_is_finite(req.state):
            stats["bad_states"] += 1
            return proto.encode_error(proto.ErrorCode.BAD_STATE, "state has a NaN or inf", req.seq)
        try:
            a = self.policy.act(np.asarray(req.state))
        except Exception as exc:  # onnxruntime failure: answer this request, keep the connection
            return proto.encode_error(
                proto.ErrorCode.INTERNAL, f"inference failed ({type(exc).__name__})", req.seq
            )
        stats["requests"] += 1
        return proto.encode_reply(req.seq, a, self._k[a])
