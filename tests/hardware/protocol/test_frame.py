"""Framing: round trips, the documented check values, resync, and a fuzz of the decoder."""

from __future__ import annotations

import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware.protocol.frame import (
    MAX_ENCODED_BYTES,
    MAX_PAYLOAD_BYTES,
    Deframer,
    Frame,
    FrameError,
    decode_frame,
    encode_frame,
)

frames = st.builds(
    Frame,
    type=st.integers(0, 255),
    seq=st.integers(0, 0xFFFF),
    payload=st.binary(max_size=MAX_PAYLOAD_BYTES),
)


def test_crc_check_value_is_crc32_ieee():
    assert zlib.crc32(b"123456789") == 0xCBF43926


def test_documented_heartbeat_frame():
    # docs/serial-protocol.md, "Worked examples".
    wire = encode_frame(Frame(type=0x07, seq=1))
    assert wire == bytes.fromhex("03 07 01 05 d6 fe 15 e3 00")


@given(frames)
def test_round_trip(frame):
    wire = encode_frame(frame)
    assert wire.endswith(b"\x00") and wire.count(0) == 1
    assert len(wire) - 1 <= MAX_ENCODED_BYTES
    assert decode_frame(wire[:-1]) == frame


@settings(max_examples=400)
@given(st.binary(max_size=3 * MAX_ENCODED_BYTES))
def test_decoder_raises_only_frame_error(data):
    try:
        frame = decode_frame(data)
    except FrameError:
        return
    # Whatever it accepts re-encodes to exactly the input.
    assert encode_frame(frame)[:-1] == data


@settings(max_examples=400)
@given(
    frames,
    st.lists(st.tuples(st.integers(0, 10_000), st.integers(1, 255)), min_size=1, max_size=4),
)
def test_flipped_bytes_are_never_accepted(frame, flips):
    encoded = bytearray(encode_frame(frame)[:-1])
    for position, mask in flips:
        encoded[position % len(encoded)] ^= mask
    if bytes(encoded) == encode_frame(frame)[:-1]:
        return  # the flips cancelled out
    # As a stream receiver sees it: a flip to 0x00 splits the run, so no piece may pass either.
    accepted = [f for f in Deframer().feed(bytes(encoded) + b"\x00") if isinstance(f, Frame)]
    assert accepted == []
    with pytest.raises(FrameError):
        decode_frame(bytes(encoded))


def test_deframer_resyncs_after_garbage_and_overrun():
    good = [Frame(0x07, seq) for seq in range(3)]
    garbage = bytes(range(1, 200))  # no delimiter: an over-long run
    stream = encode_frame(good[0]) + garbage + b"\x00" + b"\x13\x37\x00" + encode_frame(good[1])
    stream += b"\x00\x00" + encode_frame(good[2])
    deframer = Deframer()
    out = []
    for i in range(0, len(stream), 7):  # arbitrary chunking
        out.extend(deframer.feed(stream[i : i + 7]))
    assert [f for f in out if isinstance(f, Frame)] == good
    assert sum(isinstance(f, FrameError) for f in out) == 2
    assert (deframer.frames_ok, deframer.frames_bad) == (3, 2)


@pytest.mark.parametrize(
    "kwargs", [{"type": 256, "seq": 0}, {"type": 1, "seq": -1}, {"type": 1, "seq": 0x10000}]
)
def test_frame_fields_are_range_checked(kwargs):
    with pytest.raises(ValueError):
        Frame(**kwargs)


def test_payload_size_is_checked():
    with pytest.raises(ValueError, match="exceeds"):
        Frame(1, 0, bytes(MAX_PAYLOAD_BYTES + 1))
