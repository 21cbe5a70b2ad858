"""Message codec: every record round-trips, layouts match the doc, bad payloads are refused."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hardware.protocol import (
    NO_JOINT,
    Ack,
    Fault,
    FaultReport,
    Frame,
    GetState,
    Heartbeat,
    Hello,
    Home,
    Laser,
    MessageError,
    Move,
    MsgType,
    Nak,
    NakReason,
    State,
    Stop,
    Version,
    counts_to_joints,
    decode_frame,
    decode_message,
    encode_message,
    joints_to_counts,
)

i32 = st.integers(-(2**31), 2**31 - 1)
counts = st.tuples(i32, i32, i32, i32)
joint = st.sampled_from([0, 1, 2, 3, NO_JOINT])
u32 = st.integers(0, 2**32 - 1)

messages = st.one_of(
    st.builds(Hello, protocol_version=st.integers(0, 255)),
    st.just(Home()),
    st.builds(Move, target=counts),
    st.just(GetState()),
    st.builds(Laser, on=st.booleans()),
    st.just(Stop()),
    st.just(Heartbeat()),
    st.builds(Ack, command=st.sampled_from(MsgType)),
    st.builds(Nak, command=st.integers(0, 255), reason=st.sampled_from(NakReason), joint=joint),
    st.builds(
        Version,
        protocol_version=st.integers(0, 255),
        firmware=st.tuples(*[st.integers(0, 255)] * 3),
        watchdog_ms=st.integers(0, 0xFFFF),
    ),
    st.builds(
        State,
        joints=counts,
        target=st.none() | counts,
        moving=st.booleans(),
        laser_on=st.booleans(),
        homed=st.booleans(),
        estop_pressed=st.booleans(),
        fault=st.sampled_from(Fault),
        fault_joint=joint,
        uptime_ms=u32,
    ),
    st.builds(FaultReport, fault=st.sampled_from(Fault), joint=joint, uptime_ms=u32),
)


@given(messages, st.integers(0, 0xFFFF))
def test_round_trip(message, seq):
    frame = decode_frame(encode_message(message, seq)[:-1])
    assert frame.seq == seq
    assert decode_message(frame) == message


def test_documented_move_frame():
    # docs/serial-protocol.md, "Worked examples": MOVE seq 0x0102 to (1 mm, -2 mm, 0.523599 rad,
    # -1 µrad).
    wire = encode_message(Move(target=(1000, -2000, 523599, -1)), 0x0102)
    expected = "06 03 02 01 e8 03 01 08 30 f8 ff ff 4f fd 07 09 ff ff ff ff 32 8a 75 45 00"
    assert wire == bytes.fromhex(expected)


def test_state_without_target_sends_zeros_and_clears_flag():
    state = State((1, 2, 3, 4), None, False, True, True, False, Fault.NONE, NO_JOINT, 7)
    payload = decode_frame(encode_message(state, 0)[:-1]).payload
    assert payload[16:32] == bytes(16)
    assert payload[32] == State.FLAG_LASER | State.FLAG_HOMED


@pytest.mark.parametrize(
    ("frame", "reason"),
    [
        (Frame(0x42, 0), NakReason.UNKNOWN_TYPE),
        (Frame(MsgType.MOVE, 0, bytes(15)), NakReason.BAD_PAYLOAD),
        (Frame(MsgType.HOME, 0, b"\x01"), NakReason.BAD_PAYLOAD),
        (Frame(MsgType.LASER, 0, b"\x02"), NakReason.BAD_PAYLOAD),
        (Frame(MsgType.FAULT, 0, b"\x09\xff\0\0\0\0"), NakReason.BAD_PAYLOAD),
        (Frame(MsgType.NAK, 0, b"\x03\x03\x07"), NakReason.BAD_PAYLOAD),
    ],
)
def test_bad_messages_raise_message_error(frame, reason):
    with pytest.raises(MessageError) as info:
        decode_message(frame)
    assert info.value.reason == reason


def test_out_of_range_field_cannot_be_encoded():
    with pytest.raises(ValueError, match="Move"):
        encode_message(Move(target=(2**31, 0, 0, 0)), 0)


def test_joint_units():
    c = joints_to_counts((12.3456, -0.0004, 0.5235987755982988, -1e-7))
    assert c == (12346, 0, 523599, 0)
    back = counts_to_joints(c)
    assert back == pytest.approx((12.346, 0.0, 0.523599, 0.0), abs=1e-12)
    with pytest.raises(ValueError, match="joint 3"):
        joints_to_counts((0.0, 0.0, float("nan"), 0.0))
    with pytest.raises(ValueError, match="joint 1"):
        joints_to_counts((3e6, 0.0, 0.0, 0.0))
