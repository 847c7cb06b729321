"""The ``stiffrl serve`` wire protocol: pure encoders and a pure frame parser (bytes in → message out).

Nothing here touches a socket, a clock or a file, so the parser can be fuzzed on its own
(docs/protocol.md is the specification; this module is its reference implementation).

Every frame is an 8-byte header followed by a payload, all little-endian::

    offset  size  field
    0       2     magic b"SK"
    2       1     protocol version (PROTOCOL_VERSION)
    3       1     message type (MsgType)
    4       4     payload length, bytes (uint32)

:func:`decode_frame` checks the header as soon as its 8 bytes are there (a 2 GB length prefix is
refused before any payload is awaited) and returns :class:`Incomplete`, a decoded message with the
number of bytes it used, or raises :class:`ProtocolError` with a code from :class:`ErrorCode`.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from enum import IntEnum

MAGIC = b"SK"
PROTOCOL_VERSION = 1
HEADER = struct.Struct("<2sBBI")
HEADER_SIZE = HEADER.size  # 8
STATE_DIM = 8
#: largest payload any peer accepts (the WELCOME of a 255-action set with names and terms fits)
MAX_PAYLOAD = 1 << 20
#: largest payload a server accepts from a client (HELLO with a token, REQUEST): 1 KiB
MAX_CLIENT_PAYLOAD = 1024
MAX_TOKEN = 512
MAX_NAME = 64
MAX_TERMS = 36
MAX_ACTIONS = 255

_REQUEST = struct.Struct("<I8d")  # seq, state
_REPLY = struct.Struct("<IB3x36d")  # seq, action index, pad, K (row-major)
_ERROR_HEAD = struct.Struct("<IHH")  # seq (0: none), code, message length
_WELCOME_HEAD = struct.Struct("<BBH3d32s")  # n_actions, clock, flags, 3 periods (s), task sha256
_TERM = struct.Struct("<BB3d")  # row, col, amplitude, omega (rad/s), phase (rad)
_K = struct.Struct("<36d")


class MsgType(IntEnum):
    """The message types (header byte 3)."""

    HELLO = 1
    WELCOME = 2
    REQUEST = 3
    REPLY = 4
    ERROR = 127


class ErrorCode(IntEnum):
    """Codes of an ERROR frame; docs/protocol.md says which ones close the connection."""

    MALFORMED = 1  # bad magic, unknown type, wrong payload length, bad field: connection closed
    VERSION = 2  # another protocol version: connection closed
    TOO_LARGE = 3  # payload length above the receiver's limit: connection closed
    BAD_STATE = 4  # NaN or inf in a request's state: that request refused, connection kept
    UNAUTHORISED = 5  # missing or wrong token: connection closed
    UNEXPECTED = 6  # a valid message at the wrong time (REQUEST before HELLO …): connection closed
    BUSY = 7  # the server has its maximum number of connections: connection closed
    TIMEOUT = 8  # a frame not completed within the server's frame deadline: connection closed
    INTERNAL = 9  # the server failed to answer this request: connection kept


class ProtocolError(ValueError):
    """A frame that cannot be accepted; ``code`` says why, ``str()`` is one line."""

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.code = ErrorCode(code)


# ------------------------------------------------------------------------------ messages
@dataclass(frozen=True)
class Hello:
    """Client → server, first frame: the shared token (empty when the server needs none)."""

    token: bytes = b""


@dataclass(frozen=True)
class ActionSpec:
    """One action of the WELCOME: its name, K0 (36 floats, row-major, SI) and K(t)'s sine terms.

    ``terms``: (row, col, amplitude, omega_rad_s, phase_rad) each; K(t)[row, col] += a·sin(ωt + φ).
    """

    name: str
    k: tuple[float, ...]
    terms: tuple[tuple[int, int, float, float, float], ...] = ()


@dataclass(frozen=True)
class Welcome:
    """Server → client, answer to HELLO: the bundle's action set, periods (s) and task hash.

    ``clock``: 0 — K(t)'s t is the time since that action was selected; 1 — episode time.
    """

    actions: tuple[ActionSpec, ...]
    controller_period_s: float
    admittance_period_s: float
    agent_period_s: float
    task_sha256: bytes = bytes(32)
    clock: int = 0


@dataclass(frozen=True)
class Request:
    """Client → server: sequence number (uint32) and the 8 normalised state numbers."""

    seq: int
    state: tuple[float, ...]


@dataclass(frozen=True)
class Reply:
    """Server → client: the request's sequence number, the greedy action index and its K0 (36)."""

    seq: int
    action: int
    k: tuple[float, ...]


@dataclass(frozen=True)
class Error:
    """Either way: an error code, the sequence number it answers (0: none) and a one-line message."""

    code: int
    message: str
    seq: int = 0


Message = Hello | Welcome | Request | Reply | Error


@dataclass(frozen=True)
class Incomplete:
    """More bytes are needed: at least ``needed`` in all (header, then header + payload)."""

    needed: int


@dataclass(frozen=True)
class Decoded:
    """A complete frame: its message and how many bytes of the buffer it used."""

    message: Message
    consumed: int = field(default=0)


# ------------------------------------------------------------------------------ encoding
def _frame(kind: MsgType, payload: bytes) -> bytes:
    return HEADER.pack(MAGIC, PROTOCOL_VERSION, int(kind), len(payload)) + payload


def encode_hello(token: bytes = b"") -> bytes:
    """A HELLO frame (``token``: at most :data:`MAX_TOKEN` bytes)."""
    if len(token) > MAX_TOKEN:
        raise ValueError(f"token longer than {MAX_TOKEN} bytes")
    return _frame(MsgType.HELLO, struct.pack("<H", len(token)) + token)


def encode_request(seq: int, state: object) -> bytes:
    """A REQUEST frame: ``seq`` (0 … 2³²−1) and 8 state numbers (sent as float64)."""
    values = tuple(float(v) for v in state)  # type: ignore[attr-defined]
    if len(values) != STATE_DIM:
        raise ValueError(f"state has {len(values)} numbers, the protocol carries {STATE_DIM}")
    return _frame(MsgType.REQUEST, _REQUEST.pack(seq, *values))


def encode_reply(seq: int, action: int, k: object) -> bytes:
    """A REPLY frame: ``seq``, the action index (0 … 254) and its 6×6 K0 (36 floats, row-major)."""
    flat = tuple(float(v) for v in k)  # type: ignore[attr-defined]
    return _frame(MsgType.REPLY, _REPLY.pack(seq, action, *flat))


def encode_error(code: ErrorCode | int, message: str, seq: int = 0) -> bytes:
    """An ERROR frame; the message is cut to 200 bytes of UTF-8."""
    text = message.encode("utf-8")[:200].decode("utf-8", "ignore").encode("utf-8")
    return _frame(MsgType.ERROR, _ERROR_HEAD.pack(seq, int(code), len(text)) + text)


def encode_welcome(w: Welcome) -> bytes:
    """A WELCOME frame."""
    if not 1 <= len(w.actions) <= MAX_ACTIONS:
        raise ValueError(f"a WELCOME carries 1 … {MAX_ACTIONS} actions, not {len(w.actions)}")
    parts = [
        _WELCOME_HEAD.pack(
            len(w.actions),
            w.clock,
            0,
            w.controller_period_s,
            w.admittance_period_s,
            w.agent_period_s,
            bytes(w.task_sha256),
        )
    ]
    for a in w.actions:
        name = a.name.encode("utf-8")
        if not 1 <= len(name) <= MAX_NAME or len(a.terms) > MAX_TERMS or len(a.k) != 36:
            raise ValueError(f"action {a.name!r}: name of 1 … {MAX_NAME} bytes, 36 K entries, ≤ 36 terms")
        parts.append(struct.pack("<B", len(name)) + name + _K.pack(*a.k) + struct.pack("<B", len(a.terms)))
        parts.extend(_TERM.pack(*t) for t in a.terms)
    return _frame(MsgType.WELCOME, b"".join(parts))


# ------------------------------------------------------------------------------ decoding
def check_header(buf: bytes | bytearray | memoryview, max_payload: int = MAX_PAYLOAD) -> int | None:
    """Validate the header at the start of ``buf``; the payload length, or None if under 8 bytes.

    Checks as much as the bytes present allow: a wrong magic is refused from its first byte.

    Raises:
        ProtocolError: bad magic, another version, an unknown type, or a payload above ``max_payload``.
    """
    n = len(buf)
    head = bytes(buf[: min(n, HEADER_SIZE)])
    if head[:2] != MAGIC[: len(head[:2])]:
        raise ProtocolError(ErrorCode.MALFORMED, "bad magic: not a stiffrl protocol frame")
    if n >= 3 and head[2] != PROTOCOL_VERSION:
        raise ProtocolError(
            ErrorCode.VERSION, f"protocol version {head[2]}; this peer speaks version {PROTOCOL_VERSION}"
        )
    if n >= 4 and head[3] not in _KINDS:
        raise ProtocolError(ErrorCode.MALFORMED, f"unknown message type {head[3]}")
    if n < HEADER_SIZE:
        return None
    _, _, _, length = HEADER.unpack(head)
    if length > max_payload:
        raise ProtocolError(
            ErrorCode.TOO_LARGE, f"payload of {length} bytes announced; the limit is {max_payload}"
        )
    return int(length)


def decode_frame(buf: bytes | bytearray | memoryview, max_payload: int = MAX_PAYLOAD) -> Decoded | Incomplete:
    """Decode the first frame of ``buf``.

    Returns:
        :class:`Incomplete` (more bytes are needed; nothing wrong so far) or :class:`Decoded`
        (the message and the bytes it used; the rest of ``buf`` is the next frame).

    Raises:
        ProtocolError: the bytes are not a valid frame (its ``code`` says how).
    """
    length = check_header(buf, max_payload)
    if length is None:
        return Incomplete(HEADER_SIZE)
    total = HEADER_SIZE + length
    if len(buf) < total:
        return Incomplete(total)
    kind = MsgType(buf[3])
    payload = bytes(buf[HEADER_SIZE:total])
    return Decoded(_DECODERS[kind](payload), total)


def _need(payload: bytes, size: int, what: str) -> None:
    if len(payload) != size:
        raise ProtocolError(ErrorCode.MALFORMED, f"{what} payload of {len(payload)} bytes, expected {size}")


def _hello(p: bytes) -> Hello:
    if len(p) < 2:
        raise ProtocolError(ErrorCode.MALFORMED, "HELLO payload shorter than 2 bytes")
    (n,) = struct.unpack_from("<H", p)
    if n > MAX_TOKEN:
        raise ProtocolError(ErrorCode.MALFORMED, f"HELLO token of {n} bytes; the limit is {MAX_TOKEN}")
    _need(p, 2 + n, "HELLO")
    return Hello(p[2:])


def _request(p: bytes) -> Request:
    _need(p, _REQUEST.size, "REQUEST")
    seq, *state = _REQUEST.unpack(p)
    return Request(seq, tuple(state))


def _reply(p: bytes) -> Reply:
    _need(p, _REPLY.size, "REPLY")
    seq, action, *k = _REPLY.unpack(p)
    return Reply(seq, action, tuple(k))


def _error(p: bytes) -> Error:
    if len(p) < _ERROR_HEAD.size:
        raise ProtocolError(ErrorCode.MALFORMED, "ERROR payload shorter than 8 bytes")
    seq, code, n = _ERROR_HEAD.unpack_from(p)
    _need(p, _ERROR_HEAD.size + n, "ERROR")
    return Error(code, p[_ERROR_HEAD.size :].decode("utf-8", "replace"), seq)


def _welcome(p: bytes) -> Welcome:
    if len(p) < _WELCOME_HEAD.size:
        raise ProtocolError(ErrorCode.MALFORMED, "WELCOME payload too short")
    n, clock, _flags, t_c, t_a, t_g, sha = _WELCOME_HEAD.unpack_from(p)
    if n < 1 or clock not in (0, 1) or not all(math.isfinite(t) and t > 0 for t in (t_c, t_a, t_g)):
        raise ProtocolError(ErrorCode.MALFORMED, "WELCOME with no actions, an unknown clock or bad periods")
    off = _WELCOME_HEAD.size
    actions = []
    try:
        for _ in range(n):
            (ln,) = struct.unpack_from("<B", p, off)
            off += 1
            if ln < 1:
                raise ProtocolError(ErrorCode.MALFORMED, "WELCOME action with an empty name")
            if len(p) < off + ln:
                raise ProtocolError(ErrorCode.MALFORMED, "WELCOME truncated in an action name")
            name = p[off : off + ln].decode("utf-8")
            off += ln
            k = _K.unpack_from(p, off)
            off += _K.size
            (nt,) = struct.unpack_from("<B", p, off)
            off += 1
            if nt > MAX_TERMS:
                raise ProtocolError(ErrorCode.MALFORMED, f"WELCOME action {name!r} with {nt} terms")
            terms = []
            for _ in range(nt):
                row, col, amp, om, ph = _TERM.unpack_from(p, off)
                off += _TERM.size
                if row > 5 or col > 5:
                    raise ProtocolError(ErrorCode.MALFORMED, f"WELCOME term index ({row}, {col}) outside 6×6")
                terms.append((row, col, amp, om, ph))
            actions.append(ActionSpec(name, k, tuple(terms)))
    except (struct.error, UnicodeDecodeError):
        raise ProtocolError(
            ErrorCode.MALFORMED, "WELCOME truncated or with a name that is not UTF-8"
        ) from None
    if off != len(p):
        raise ProtocolError(ErrorCode.MALFORMED, f"WELCOME with {len(p) - off} trailing bytes")
    return Welcome(tuple(actions), t_c, t_a, t_g, sha, clock)


_DECODERS = {
    MsgType.HELLO: _hello,
    MsgType.WELCOME: _welcome,
    MsgType.REQUEST: _request,
    MsgType.REPLY: _reply,
    MsgType.ERROR: _error,
}
_KINDS = frozenset(int(k) for k in MsgType)


FLOAT32_MAX = 3.4028234663852886e38


def state_is_finite(state: tuple[float, ...]) -> bool:
    """True if every state number is finite as float32, the network's type (else BAD_STATE)."""
    return all(math.isfinite(v) and abs(v) <= FLOAT32_MAX for v in state)
