"""The serial driver against the firmware emulator over real pseudo-terminals."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from hardware.emulator import FaultSpec, FirstOrderJoints, PtyStream, RobotEmulator
from hardware.interface import DeviceError, Robot
from hardware.protocol import (
    Ack,
    Fault,
    GetState,
    Hello,
    Home,
    Laser,
    Move,
    MsgType,
    State,
    Version,
    joints_to_counts,
)
from hardware.serial_robot import Link, SerialRobot

FAST = {"reply_timeout_s": 0.02, "retries": 6}


def wait_for(predicate, timeout_s=2.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.002)
    return predicate()


def executed_moves(emulator):
    return [e.command.target for e in emulator.executed() if isinstance(e.command, Move)]


def test_is_a_robot(robot):
    assert isinstance(SerialRobot("/dev/null", robot), Robot)


def test_session(emulator_factory, robot):
    emulator, path = emulator_factory()
    with SerialRobot(path, robot, **FAST) as arm:
        arm.home()
        target = (12.5, -30.0, math.radians(10.0), math.radians(-5.0))
        arm.move_to(target)
        assert wait_for(lambda: not arm.state().moving)
        arm.set_laser(True)
        state = arm.state()
        assert state.ok and state.laser_on and not state.moving
        # Settled: within the firmware's 5 counts (5 µm, 5 µrad) of the target.
        errors = np.abs(np.subtract(state.joints, target))
        assert np.all(errors <= [5.5e-3, 5.5e-3, 5.5e-6, 5.5e-6]), errors
        assert state.target == pytest.approx(target, abs=0.5e-6)  # one count of rounding
        assert state.timestamp_s == pytest.approx(time.monotonic(), abs=0.5)
    # Leaving the context stopped the robot and turned the laser off.
    assert not emulator.firmware.laser_on
    assert type(emulator.executed()[-1].command).__name__ == "Stop"


def test_limits_checked_before_sending(emulator_factory, robot):
    emulator, path = emulator_factory()
    with SerialRobot(path, robot, **FAST) as arm:
        arm.home()
        with pytest.raises(ValueError, match="j3_tilt"):
            arm.move_to((0.0, 0.0, math.radians(31.0), 0.0))
        with pytest.raises(ValueError, match="j1_along"):
            arm.move_to((250.001, 0.0, 0.0, 0.0))
        with pytest.raises(ValueError, match=r"j4_arc.*not finite"):
            arm.move_to((0.0, 0.0, 0.0, float("nan")))
        with pytest.raises(ValueError, match="4 joint targets"):
            arm.move_to((0.0, 0.0, 0.0))
        arm.move_to((250.0, -120.0, math.radians(30.0), math.radians(-30.0)))  # the limits
    assert executed_moves(emulator) == [(250_000, -120_000, 523_599, -523_599)]


def test_noisy_line_never_executes_a_wrong_move(emulator_factory, robot):
    """1 % byte corruption and 5 % dropped frames, both ways: every command completes or fails
    with a DeviceError, and the firmware executes exactly the accepted moves, once each, in
    order (a failed one at most once, at its place), with exactly the commanded values."""
    fast_servos = FirstOrderJoints(max_speed=(2000.0, 2000.0, 20.0, 20.0))
    emulator, path = emulator_factory("corrupt=0.01,drop=0.05,seed=11", joint_model=fast_servos)
    rng = np.random.default_rng(5)
    limits = np.array(list(robot.joint_limits().values()))
    outcomes: list[tuple[tuple[int, ...], bool]] = []
    failures: list[str] = []
    with SerialRobot(path, robot, **FAST) as arm:
        arm.home()
        for _ in range(60):
            target = tuple(float(v) for v in rng.uniform(limits[:, 0], limits[:, 1]))
            try:
                arm.move_to(target)
                outcomes.append((joints_to_counts(target), True))
            except DeviceError as err:
                failures.append(str(err))
                outcomes.append((joints_to_counts(target), False))
        final = None
        for _ in range(50):  # state reports can fail on this line too, but only with DeviceError
            try:
                final = arm.state()
            except DeviceError as err:
                failures.append(str(err))
                continue
            if not final.moving:
                break
            time.sleep(0.02)
    assert final is not None and not final.moving
    executed = executed_moves(emulator)
    assert joints_to_counts(final.target) == executed[-1]
    position = 0
    for counts, ok in outcomes:
        if position < len(executed) and executed[position] == counts:
            position += 1
        else:
            assert not ok, f"accepted move {counts} not executed in its place"
    assert position == len(executed), f"unexpected moves executed: {executed[position:]}"
    assert all("no valid reply" in text for text in failures)
    assert sum(ok for _, ok in outcomes) >= 57  # nearly all get through
    stats = emulator.stats()
    assert stats.bytes_corrupted > 0 and stats.frames_dropped_in + stats.frames_dropped_out > 0
    assert stats.duplicates > 0  # retries reached firmware that had executed: de-duplicated
    assert not [e for e in emulator.events() if "watchdog" in e.detail]


def test_watchdog_turns_laser_off_within_250_ms(emulator_factory, robot):
    """The host falls silent after its last command: laser off 200-250 ms after it was sent."""
    emulator, path = emulator_factory()
    link = Link(path, reply_timeout_s=0.02)  # the bare link: no heartbeat
    link.open()
    try:
        link.transact(Hello(), Version)
        link.transact(Home(), Ack)
        assert wait_for(lambda: link.transact(GetState(), State).homed)
        sent = time.monotonic()
        assert link.transact(Laser(on=True), Ack) == Ack(MsgType.LASER)
        assert emulator.firmware.laser_on
        assert wait_for(lambda: not emulator.firmware.laser_on, timeout_s=1.0)
    finally:
        link.close()
    (event,) = [e for e in emulator.events() if e.kind == "fault"]
    latency_s = event.time_s - sent
    assert 0.200 <= latency_s <= 0.250, latency_s
    assert event.detail.startswith("watchdog")


def test_disconnect_lets_the_watchdog_stop_the_robot(emulator_factory, robot):
    emulator, path = emulator_factory()
    arm = SerialRobot(path, robot, **FAST)
    arm.connect()
    arm.home()
    arm.set_laser(True)
    arm.disconnect()
    left = time.monotonic()
    assert wait_for(lambda: not emulator.firmware.laser_on, timeout_s=1.0)
    assert time.monotonic() - left <= 0.25
    assert emulator.firmware.fault is Fault.WATCHDOG


def test_cable_pulled_mid_session_is_reported(emulator_factory, robot):
    _, path = emulator_factory("disconnect_after=20")
    arm = SerialRobot(path, robot, **FAST)
    arm.connect()
    started = time.monotonic()
    with pytest.raises(DeviceError, match="disconnected"):
        for _ in range(100):
            arm.state()
    assert time.monotonic() - started < 1.0
    t = time.monotonic()
    with pytest.raises(DeviceError, match="disconnected"):
        arm.move_to((0.0, 0.0, 0.0, 0.0))
    assert time.monotonic() - t < 0.1
    arm.disconnect()


def test_unplugged_while_idle_is_reported(emulator_factory, robot):
    emulator, path = emulator_factory()
    arm = SerialRobot(path, robot, **FAST)
    arm.connect()
    emulator.stop()  # the pty is gone
    time.sleep(0.1)  # the heartbeat notices
    t = time.monotonic()
    with pytest.raises(DeviceError, match="disconnected"):
        arm.state()
    assert time.monotonic() - t < 0.5
    arm.disconnect()


def test_reconnect_after_the_cable_is_back(robot):
    from hardware.emulator import SocketServerStream

    server = SocketServerStream()
    url = server.url
    first = RobotEmulator(server, robot, faults=FaultSpec(disconnect_after=5)).start()
    arm = SerialRobot(url, robot, **FAST)
    arm.connect()
    with pytest.raises(DeviceError, match="disconnected"):
        for _ in range(20):
            arm.state()
    first.stop()
    host, port = url.removeprefix("socket://").split(":")
    with RobotEmulator(SocketServerStream(host, int(port)), robot):
        arm.connect()  # opens the port anew
        arm.home()
        assert arm.state().ok
    arm.disconnect()


def test_a_socket_link_sends_without_nagle_s_delay(robot):
    """On ``socket://`` the host's socket has TCP_NODELAY set, so a request never waits behind
    the heartbeat's unacknowledged segment."""
    import socket

    from hardware.emulator import SocketServerStream

    server = SocketServerStream()
    with RobotEmulator(server, robot):
        link = Link(server.url)
        link.open()
        try:
            sock = link._port._socket
            assert sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY) != 0
        finally:
            link.close()


def test_missing_port_is_reported(robot, tmp_path):
    with pytest.raises(DeviceError, match="cannot open"):
        SerialRobot(str(tmp_path / "ttyUSB9"), robot).connect()


def test_silent_port_times_out(robot):
    pty = PtyStream()  # a port with nothing behind it
    try:
        arm = SerialRobot(pty.path, robot, reply_timeout_s=0.02, retries=3)
        t = time.monotonic()
        with pytest.raises(DeviceError, match="no valid reply to Hello"):
            arm.connect()
        assert time.monotonic() - t < 0.5
        assert not arm.link.is_open
    finally:
        pty.close()


def test_resync_after_garbage_both_ways(emulator_factory, robot):
    import serial

    emulator, path = emulator_factory()
    rng = np.random.default_rng(0)
    with SerialRobot(path, robot, **FAST) as arm:
        arm.home()
        emulator.stream.write(rng.integers(0, 256, 300, dtype=np.uint8).tobytes())
        assert arm.state().ok
        other = serial.serial_for_url(path, timeout=0.01)  # a second writer on the host side
        other.write(rng.integers(1, 256, 500, dtype=np.uint8).tobytes())  # no delimiter
        other.close()
        arm.move_to((1.0, 2.0, 0.0, 0.0))
        assert arm.state().target == pytest.approx((1.0, 2.0, 0.0, 0.0))
    assert emulator.stats().frames_bad >= 1
    assert arm.link_stats().frames_bad >= 1


def test_stuck_joint_is_reported_as_stall(emulator_factory, robot):
    _, path = emulator_factory("stuck=j2")
    with SerialRobot(path, robot, **FAST) as arm:
        arm.home()  # at zero already: nothing to move
        arm.move_to((0.0, 10.0, 0.0, 0.0))
        assert wait_for(lambda: arm.state().fault == "stall", timeout_s=1.5)
        assert arm.state().fault_detail == "stall on j2_across"
        with pytest.raises(DeviceError, match="refused Move: fault"):
            arm.move_to((1.0, 0.0, 0.0, 0.0))


def test_estop_refuses_the_laser(emulator_factory, robot):
    emulator, path = emulator_factory()
    with SerialRobot(path, robot, **FAST) as arm:
        arm.home()
        emulator.press_estop()
        assert wait_for(lambda: arm.state().fault == "estop")
        assert arm.last_fault_report is not None  # the unsolicited report came in too
        with pytest.raises(DeviceError, match="refused Laser: estop"):
            arm.set_laser(True)
        state = arm.state()
        assert state.fault == "estop" and "e-stop pressed" in state.fault_detail


def test_socket_url(robot):
    from hardware.emulator import SocketServerStream

    server = SocketServerStream()
    with RobotEmulator(server, robot, faults=FaultSpec(delay_ms=5.0)):
        for _ in range(2):  # a second session on the same emulator
            with SerialRobot(server.url, robot) as arm:
                arm.home()
                arm.move_to((3.0, 0.0, 0.0, 0.0))
                assert arm.state().target == pytest.approx((3.0, 0.0, 0.0, 0.0))


def test_not_connected_is_an_error(robot):
    arm = SerialRobot("/dev/null", robot)
    with pytest.raises(DeviceError, match="not open"):
        arm.state()
