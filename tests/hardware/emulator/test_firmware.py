"""The firmware's rules on simulated time: de-duplication, refusals, watchdog, stall, e-stop."""

from __future__ import annotations

import math

import pytest

from hardware.emulator import FirmwareConfig, FirstOrderJoints, StuckJoints
from hardware.emulator.firmware import Firmware
from hardware.protocol import (
    Ack,
    Fault,
    Frame,
    GetState,
    Heartbeat,
    Hello,
    Home,
    Laser,
    Move,
    MsgType,
    Nak,
    NakReason,
    State,
    Stop,
    Version,
    decode_frame,
    encode_message,
)


class Bench:
    """A firmware on a hand-driven clock."""

    def __init__(self, robot, joints=None, **config):
        self.t = 0.0
        self.seq = 0
        self.fw = Firmware(robot, joints or FirstOrderJoints(), FirmwareConfig(**config))

    def frame(self, message, seq=None):
        if seq is None:
            self.seq += 1
            seq = self.seq
        return decode_frame(encode_message(message, seq)[:-1])

    def send(self, message, seq=None):
        replies = self.fw.receive(self.frame(message, seq), self.t)
        return [reply for _, reply in replies]

    def run(self, seconds, dt=0.002, feed=True):
        out = []
        for _ in range(round(seconds / dt)):
            self.t += dt
            if feed:
                self.fw.receive(self.frame(Heartbeat()), self.t)
            out += [reply for _, reply in self.fw.tick(self.t)]
        return out

    def homed(self):
        assert self.send(Home()) == [Ack(MsgType.HOME)]
        for _ in range(100):
            self.run(0.02)
            if self.fw.homed:
                break
        assert self.fw.homed
        return self


def test_hello_answers_version(robot):
    bench = Bench(robot)
    assert bench.send(Hello()) == [Version(1, (0, 1, 0), 200)]
    assert bench.send(Hello(protocol_version=9)) == [Nak(MsgType.HELLO, NakReason.VERSION)]


def test_retried_move_is_executed_once(robot):
    bench = Bench(robot).homed()
    move = Move(target=(1000, 0, 0, 0))
    first = bench.send(move, seq=500)
    bench.send(Heartbeat(), seq=501)  # heartbeats in between do not break the de-duplication
    again = bench.send(move, seq=500)
    assert first == again == [Ack(MsgType.MOVE)]
    moves = [e for e in bench.fw.executed if isinstance(e.command, Move)]
    assert [e.seq for e in moves] == [500]
    assert bench.fw.duplicates == 1
    # The same seq with other contents is a new command, executed.
    bench.send(Move(target=(2000, 0, 0, 0)), seq=500)
    assert [e.command.target[0] for e in bench.fw.executed if isinstance(e.command, Move)] == [
        1000,
        2000,
    ]


def test_refusals(robot):
    bench = Bench(robot)
    assert bench.send(Move(target=(0, 0, 0, 0))) == [Nak(MsgType.MOVE, NakReason.NOT_HOMED)]
    bench.homed()
    too_far = Move(target=(0, 0, 600_000, 0))  # j3 limit 30° = 523599 µrad
    assert bench.send(too_far) == [Nak(MsgType.MOVE, NakReason.LIMIT, joint=2)]
    assert bench.send(Move(target=(0, 0, 523_599, 0))) == [Ack(MsgType.MOVE)]
    bad = Frame(MsgType.LASER, 77, b"\x05")
    assert [r for _, r in bench.fw.receive(bad, bench.t)] == [
        Nak(MsgType.LASER, NakReason.BAD_PAYLOAD)
    ]
    unknown = Frame(0x33, 78)
    assert [r for _, r in bench.fw.receive(unknown, bench.t)] == [Nak(0x33, NakReason.UNKNOWN_TYPE)]
    # a reply-only type sent to the firmware is no command: UNKNOWN_TYPE, with or without the
    # payload its reply would carry (it was BAD_PAYLOAD when the length did not match)
    for reply_type in (MsgType.STATE, MsgType.ACK, MsgType.NAK, MsgType.VERSION, MsgType.FAULT):
        for payload in (b"", b"\x00" * 3):
            frame = Frame(reply_type, 79, payload)
            assert [r for _, r in bench.fw.receive(frame, bench.t)] == [
                Nak(reply_type, NakReason.UNKNOWN_TYPE)
            ]


def test_a_joint_beyond_its_limit_is_homed_back_not_faulted_at_every_home(robot):
    """j3 starts 35 deg (limit 30): the first tick latches LIMIT; one HOME then brings it home
    (its limit unchecked until it is back inside), and a MOVE is accepted after."""
    bench = Bench(robot, FirstOrderJoints((0.0, 0.0, math.radians(35.0), 0.0)))
    bench.send(GetState())  # arms the watchdog
    (report,) = bench.run(0.002)
    assert report.fault == Fault.LIMIT and report.joint == 2
    assert bench.send(Home()) == [Ack(MsgType.HOME)]
    assert bench.run(1.0) == []  # no fault on the way back
    (state,) = bench.send(GetState())
    assert state.homed and state.fault == Fault.NONE and abs(state.joints[2]) <= 5
    assert bench.send(Move(target=(1_000, 0, 0, 0))) == [Ack(MsgType.MOVE)]


def test_a_joint_that_leaves_its_limits_while_homing_is_still_faulted(robot):
    """Only a joint found beyond its limit at HOME is let back: one that was inside and is
    pushed out while homing latches LIMIT."""
    bench = Bench(robot)
    bench.send(GetState())
    assert bench.send(Home()) == [Ack(MsgType.HOME)]
    bench.fw.joints._q[2] = math.radians(40.0)  # a runaway tilt joint, limit 30 deg
    (report,) = bench.run(0.002)
    assert report.fault == Fault.LIMIT and report.joint == 2


def test_move_settles_and_reports(robot):
    bench = Bench(robot).homed()
    bench.send(Move(target=(10_000, -5_000, 100_000, -50_000)))
    (state,) = bench.send(GetState())
    assert isinstance(state, State) and state.moving
    bench.run(0.5)
    (state,) = bench.send(GetState())
    assert state.joints == state.target == (10_000, -5_000, 100_000, -50_000)
    assert not state.moving and state.fault is Fault.NONE


def test_watchdog_after_200_ms_of_silence(robot):
    bench = Bench(robot).homed()
    bench.send(Laser(on=True))
    bench.send(Move(target=(100_000, 0, 0, 0)))
    assert bench.run(0.198, dt=0.001, feed=False) == []
    assert bench.fw.laser_on
    reports = bench.run(0.004, dt=0.001, feed=False)
    assert len(reports) == 1 and reports[0].fault is Fault.WATCHDOG
    assert not bench.fw.laser_on
    (state,) = bench.send(GetState())
    assert state.fault is Fault.WATCHDOG and not state.moving
    assert 0 < state.joints[0] < 100_000  # stopped on the way
    assert bench.send(Laser(on=True)) == [Nak(MsgType.LASER, NakReason.FAULT)]
    bench.homed()  # HOME clears it
    assert bench.send(Laser(on=True)) == [Ack(MsgType.LASER)]


def test_stuck_joint_stalls(robot):
    joints = StuckJoints(FirstOrderJoints(), [1])
    bench = Bench(robot, joints).homed()
    bench.send(Laser(on=True))
    bench.send(Move(target=(5_000, 5_000, 0, 0)))
    reports = bench.run(0.25)
    assert reports == []
    reports = bench.run(0.1)
    assert [(r.fault, r.joint) for r in reports] == [(Fault.STALL, 1)]
    assert not bench.fw.laser_on


def test_estop_latches_until_home(robot):
    bench = Bench(robot).homed()
    bench.send(Laser(on=True))
    bench.fw.press_estop(bench.t)
    assert not bench.fw.laser_on
    assert bench.send(Move(target=(0, 0, 0, 0))) == [Nak(MsgType.MOVE, NakReason.ESTOP)]
    assert bench.send(Home()) == [Nak(MsgType.HOME, NakReason.ESTOP)]
    bench.fw.release_estop()
    assert bench.send(Laser(on=True)) == [Nak(MsgType.LASER, NakReason.FAULT)]
    bench.homed()
    assert bench.fw.fault is Fault.NONE


def test_stop_halts_and_turns_laser_off(robot):
    bench = Bench(robot).homed()
    bench.send(Laser(on=True))
    bench.send(Move(target=(200_000, 0, 0, 0)))
    bench.run(0.1)
    assert bench.send(Stop()) == [Ack(MsgType.STOP)]
    (state,) = bench.send(GetState())
    assert state.target == state.joints and not state.laser_on
    assert 0 < state.joints[0] < 200_000
    bench.run(0.2)
    (later,) = bench.send(GetState())
    assert later.joints == state.joints


@pytest.mark.parametrize("fault", ["watchdog"])
def test_fault_reports_carry_their_own_sequence(robot, fault):
    bench = Bench(robot).homed()
    bench.run(0.3, feed=False)
    bench.send(Heartbeat())
    bench.run(0.3, feed=False)
    assert [e.detail.split(":")[0] for e in bench.fw.events if e.kind == "fault"] == [fault] * 2
