"""The wire protocol's pure codec: round trips, refusals, and a property-based fuzz of the parser."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stiffrl.deploy import protocol as proto

WELCOME = proto.Welcome(
    actions=(
        proto.ActionSpec("K1", tuple(float(i) for i in range(36))),
        proto.ActionSpec("K5", tuple(-float(i) for i in range(36)), ((5, 2, 200.0, 2 * math.pi, 0.0),)),
    ),
    controller_period_s=0.001,
    admittance_period_s=0.001,
    agent_period_s=0.02,
    task_sha256=bytes(range(32)),
    clock=1,
)

finite = st.floats(allow_nan=False, allow_infinity=False)


def _valid_frames() -> st.SearchStrategy[tuple[bytes, proto.Message]]:
    hello = st.binary(max_size=proto.MAX_TOKEN).map(lambda t: (proto.encode_hello(t), proto.Hello(t)))
    request = st.tuples(st.integers(0, 2**32 - 1), st.lists(finite, min_size=8, max_size=8)).map(
        lambda a: (proto.encode_request(a[0], a[1]), proto.Request(a[0], tuple(a[1])))
    )
    reply = st.tuples(
        st.integers(0, 2**32 - 1), st.integers(0, 254), st.lists(finite, min_size=36, max_size=36)
    ).map(lambda a: (proto.encode_reply(*a), proto.Reply(a[0], a[1], tuple(a[2]))))
    error = st.tuples(st.integers(1, 9), st.text(max_size=50), st.integers(0, 2**32 - 1)).map(
        lambda a: (proto.encode_error(a[0], a[1], a[2]), proto.Error(a[0], a[1], a[2]))
    )
    return st.one_of(hello, request, reply, error)


@given(st.binary(max_size=400))
@settings(max_examples=600, deadline=None)
def test_parser_never_fails_other_than_protocol_error(data: bytes) -> None:
    """Any bytes: Incomplete, a message with a consumed count within the buffer, or ProtocolError."""
    try:
        res = proto.decode_frame(data, proto.MAX_CLIENT_PAYLOAD)
    except proto.ProtocolError as exc:
        assert isinstance(exc.code, proto.ErrorCode)
        return
    if isinstance(res, proto.Incomplete):
        assert res.needed > len(data)
        assert res.needed <= proto.HEADER_SIZE + proto.MAX_CLIENT_PAYLOAD
    else:
        assert proto.HEADER_SIZE <= res.consumed <= len(data)


@given(st.binary(min_size=0, max_size=120), st.integers(0, 255), st.integers(0, 2**32 - 1))
@settings(max_examples=400, deadline=None)
def test_parser_on_valid_headers_with_arbitrary_payloads(payload: bytes, kind: int, length: int) -> None:
    """A well-formed header whatever its type and length, then random payload bytes."""
    data = struct.pack("<2sBBI", b"SK", 1, kind, length) + payload
    try:
        res = proto.decode_frame(data, proto.MAX_CLIENT_PAYLOAD)
    except proto.ProtocolError as exc:
        if length > proto.MAX_CLIENT_PAYLOAD:
            assert exc.code in (proto.ErrorCode.TOO_LARGE, proto.ErrorCode.MALFORMED)
        return
    if isinstance(res, proto.Incomplete):
        assert len(payload) < length
    else:
        assert res.consumed == 8 + length


@given(_valid_frames(), st.binary(max_size=40))
@settings(max_examples=300, deadline=None)
def test_round_trip_and_every_prefix_is_incomplete(frame: tuple[bytes, proto.Message], tail: bytes) -> None:
    data, msg = frame
    res = proto.decode_frame(data + tail)
    assert isinstance(res, proto.Decoded)
    assert res.consumed == len(data)
    assert res.message == msg
    for cut in range(len(data)):
        assert isinstance(proto.decode_frame(data[:cut]), proto.Incomplete)


@given(st.binary(min_size=1, max_size=60), st.integers(0, 500))
@settings(max_examples=300, deadline=None)
def test_welcome_round_trip_and_corrupted_welcomes(noise: bytes, where: int) -> None:
    data = proto.encode_welcome(WELCOME)
    res = proto.decode_frame(data)
    assert isinstance(res, proto.Decoded) and res.message == WELCOME
    # overwrite some payload bytes: the parser answers a Welcome or a ProtocolError, nothing else
    pos = proto.HEADER_SIZE + where % (len(data) - proto.HEADER_SIZE)
    bad = bytearray(data)
    bad[pos : pos + len(noise)] = noise[: len(bad) - pos]
    try:
        out = proto.decode_frame(bytes(bad))
    except proto.ProtocolError:
        return
    assert isinstance(out, proto.Incomplete | proto.Decoded)


def test_header_refusals_come_as_soon_as_the_bytes_show_them() -> None:
    with pytest.raises(proto.ProtocolError) as e:
        proto.decode_frame(b"X")
    assert e.value.code == proto.ErrorCode.MALFORMED
    with pytest.raises(proto.ProtocolError) as e:
        proto.decode_frame(b"SK\x02")
    assert e.value.code == proto.ErrorCode.VERSION
    with pytest.raises(proto.ProtocolError) as e:
        proto.decode_frame(b"SK\x01\x09")
    assert e.value.code == proto.ErrorCode.MALFORMED
    # a 2 GB length prefix is refused on its header alone, no payload awaited
    with pytest.raises(proto.ProtocolError) as e:
        proto.decode_frame(struct.pack("<2sBBI", b"SK", 1, 3, 2**31), proto.MAX_CLIENT_PAYLOAD)
    assert e.value.code == proto.ErrorCode.TOO_LARGE
    assert isinstance(proto.decode_frame(b"SK\x01\x03\x44"), proto.Incomplete)


def test_payload_size_must_match_the_type() -> None:
    good = proto.encode_request(7, [0.0] * 8)
    short = good[:4] + struct.pack("<I", 67) + good[8:-1]
    with pytest.raises(proto.ProtocolError) as e:
        proto.decode_frame(short)
    assert e.value.code == proto.ErrorCode.MALFORMED
    with pytest.raises(ValueError):
        proto.encode_request(1, [0.0] * 7)


def test_state_finiteness_includes_float32_range() -> None:
    assert proto.state_is_finite((0.0,) * 8)
    assert not proto.state_is_finite((math.nan,) + (0.0,) * 7)
    assert not proto.state_is_finite((0.0,) * 7 + (-math.inf,))
    assert not proto.state_is_finite((1e39,) + (0.0,) * 7)  # finite as float64, inf as float32
