"""The Python client of ``stiffrl serve`` (docs/protocol.md); clients/c/stiffrl_client.c is the C one.

:class:`PolicyClient` connects, sends HELLO, reads the WELCOME, then answers :meth:`request` calls
with the server's REPLY: the greedy action index and its K0. A reply that misses the caller's
deadline raises :class:`DeadlineMissed`; it is discarded when it arrives later (replies carry the
request's sequence number). Needs neither torch nor pybullet.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Sequence
from typing import Any

from stiffrl.deploy import protocol as proto


class ClientError(ConnectionError):
    """The connection failed or the server refused us; ``str()`` is one line."""


class ServerError(ClientError):
    """The server answered an ERROR frame; ``code`` is its :class:`~stiffrl.deploy.protocol.ErrorCode`."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


class DeadlineMissed(TimeoutError):
    """No reply within the deadline (the connection is still usable)."""


class PolicyClient:
    """A connection to a policy server.

    :param host: server address.
    :param port: server port.
    :param token: the shared token (``b""`` for a loopback server without one).
    :param timeout_s: connect and handshake timeout, s.

    Raises:
        ClientError: the server cannot be reached, refuses the HELLO, or answers no WELCOME in time.
    """

    def __init__(self, host: str, port: int, token: bytes = b"", timeout_s: float = 5.0) -> None:
        self.address = f"{host}:{port}"
        self.seq = 0
        self._buf = bytearray()
        try:
            self.sock = socket.create_connection((host, port), timeout=timeout_s)
        except OSError as exc:
            raise ClientError(f"cannot connect to {self.address} ({exc.strerror or exc})") from None
        try:
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.sock.sendall(proto.encode_hello(token))
            msg = self._read(time.monotonic() + timeout_s)
        except (OSError, DeadlineMissed) as exc:
            self.close()
            raise ClientError(f"{self.address}: no WELCOME ({exc})") from None
        except ClientError:
            self.close()
            raise
        if isinstance(msg, proto.Error):
            self.close()
            raise ServerError(msg.code, f"{self.address} refused the connection: {msg.message}")
        if not isinstance(msg, proto.Welcome):
            self.close()
            raise ClientError(f"{self.address}: answered HELLO with {type(msg).__name__}, not WELCOME")
        self.welcome: proto.Welcome = msg

    def close(self) -> None:
        """Close the connection (idempotent)."""
        sock = getattr(self, "sock", None)
        if sock is not None:
            sock.close()
            self.sock = None  # type: ignore[assignment]

    def __enter__(self) -> PolicyClient:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()

    def _read(self, deadline: float) -> proto.Message:
        """The next complete frame; raises DeadlineMissed past ``deadline`` (monotonic s)."""
        while True:
            try:
                res = proto.decode_frame(self._buf)
            except proto.ProtocolError as exc:
                raise ClientError(f"{self.address}: bad frame from the server ({exc})") from None
            if isinstance(res, proto.Decoded):
                del self._buf[: res.consumed]
                return res.message
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DeadlineMissed(f"no reply from {self.address} in time")
            self.sock.settimeout(remaining)
            try:
                chunk = self.sock.recv(65536)
            except TimeoutError:
                raise DeadlineMissed(f"no reply from {self.address} in time") from None
            if not chunk:
                raise ClientError(f"{self.address} closed the connection")
            self._buf += chunk

    def request(self, state: Sequence[float] | Any, timeout_s: float | None = None) -> proto.Reply:
        """Send one state (8 numbers), return the server's reply to it.

        Args:
            state: the normalised state (docs/bundle.md).
            timeout_s: wall-clock deadline for the reply (None: 10 s).

        Raises:
            DeadlineMissed: no reply in time (a late reply is skipped by the next request).
            ServerError: the server refused this state (e.g. NaN: code BAD_STATE) or the connection.
            ClientError: the connection is lost.
        """
        if self.sock is None:
            raise ClientError(f"{self.address}: the connection is closed")
        self.seq = (self.seq + 1) & 0xFFFF_FFFF
        seq = self.seq
        deadline = time.monotonic() + (10.0 if timeout_s is None else timeout_s)
        try:
            self.sock.sendall(proto.encode_request(seq, state))
            while True:
                msg = self._read(deadline)
                if isinstance(msg, proto.Reply) and msg.seq == seq:
                    return msg
                if isinstance(msg, proto.Error) and (msg.seq in (0, seq)):
                    raise ServerError(msg.code, f"{self.address}: {msg.message}")
                # a late reply to an earlier request: skip it
        except OSError as exc:
            if isinstance(exc, (ClientError, DeadlineMissed)):
                raise
            raise ClientError(f"{self.address}: connection lost ({exc.strerror or exc})") from None
