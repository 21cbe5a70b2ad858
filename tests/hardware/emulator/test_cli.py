"""``emulate-robot``: serves the driver over a socket (in a subprocess) and over a pty."""

from __future__ import annotations

import contextlib
import io
import signal
import subprocess
import sys
import threading

import pytest

from hardware.emulator.cli import main
from hardware.serial_robot import SerialRobot

PREFIX = "serving robot emulator on "


def test_socket_in_a_subprocess(robot):
    code = "import sys; from hardware.emulator.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["--port", "socket://127.0.0.1:0", "--faults", "delay_ms=2", "--duration-s", "20"]
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        assert first.startswith(PREFIX), first
        url = first.removeprefix(PREFIX).strip()
        assert url.startswith("socket://127.0.0.1:")
        with SerialRobot(url, robot, reply_timeout_s=0.05) as arm:
            arm.home()
            arm.move_to((5.0, 0.0, 0.0, 0.0))
            assert arm.state().target == pytest.approx((5.0, 0.0, 0.0, 0.0))
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0
    assert "commands executed" in out


def test_pty_in_process(robot):
    stdout = io.StringIO()
    result: list[int] = []

    def serve():
        with contextlib.redirect_stdout(stdout):
            result.append(main(["--port", "pty", "--faults", "disconnect_after=12"]))

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    for _ in range(200):
        if PREFIX in stdout.getvalue():
            break
        thread.join(0.01)
    path = stdout.getvalue().split(PREFIX)[1].split()[0]
    assert path.startswith("/dev/")
    arm = SerialRobot(path, robot, reply_timeout_s=0.02)
    arm.connect()
    arm.home()
    # The heartbeats bring the count to 12 frames, then the cable is pulled and main returns.
    thread.join(5.0)
    arm.disconnect()
    assert result == [0]
    assert "12 frames in" in stdout.getvalue()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--port", "pty", "--faults", "jitter=3"], "unknown fault key 'jitter'"),
        (["--port", "tcp://localhost:1"], "expected 'pty' or socket://HOST:PORT"),
    ],
)
def test_bad_arguments(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err
