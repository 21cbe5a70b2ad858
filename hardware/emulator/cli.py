"""``distalnav emulate-robot --port URL [--faults SPEC]``: serve the emulated robot firmware.

``--port pty`` creates a pseudo-terminal and prints its path; ``--port socket://HOST:PORT``
listens there (port 0: any free one).  Either way the first line printed is
``serving robot emulator on URL``, with the URL to hand to ``--robot serial:URL``.  It runs
until interrupted, or until a ``disconnect_after`` fault pulls the cable.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from urllib.parse import urlsplit

from hardware.emulator.emulator import RobotEmulator
from hardware.emulator.faults import FaultSpec, FaultSpecError
from hardware.emulator.streams import ByteStream, PtyStream, SocketServerStream
from models.catalogue import load_part

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="distalnav emulate-robot",
        description="Play the laser robot's firmware over a pty or a TCP socket.",
    )
    parser.add_argument("--port", required=True, help="'pty' or socket://HOST:PORT to listen on")
    parser.add_argument(
        "--faults",
        default="",
        metavar="SPEC",
        help="e.g. corrupt=0.01,drop=0.05,delay_ms=5,disconnect_after=100,stuck=j2,seed=1",
    )
    parser.add_argument("--robot", default="bartlab_4dof", help="catalogue robot (its limits)")
    parser.add_argument(
        "--duration-s", type=float, default=None, help="stop after this many seconds"
    )
    return parser


def _open(port: str) -> tuple[ByteStream, str]:
    if port == "pty":
        pty = PtyStream()
        return pty, pty.path
    parts = urlsplit(port)
    if parts.scheme != "socket" or not parts.hostname or parts.port is None:
        raise ValueError(f"--port {port!r}: expected 'pty' or socket://HOST:PORT")
    server = SocketServerStream(parts.hostname, parts.port)
    return server, server.url


def main(argv: list[str]) -> int:
    """Run the emulator; returns the exit status (2 for bad arguments)."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        faults = FaultSpec.parse(args.faults)
        stream, url = _open(args.port)
    except (FaultSpecError, ValueError, OSError) as err:
        print(f"emulate-robot: {err}", file=sys.stderr)
        return 2
    emulator = RobotEmulator(stream, load_part("robots", args.robot), faults=faults)
    print(f"serving robot emulator on {url}", flush=True)
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_interrupt) if in_main else None
    emulator.start()
    deadline = None if args.duration_s is None else time.monotonic() + args.duration_s
    try:
        while not emulator.closed.wait(0.1):
            if deadline is not None and time.monotonic() > deadline:
                break
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
        if in_main:
            signal.signal(signal.SIGTERM, previous)
    stats = emulator.stats()
    print(
        f"emulate-robot: {len(emulator.executed())} commands executed, {stats.frames_in} frames "
        f"in, {stats.frames_bad} bad, {stats.duplicates} duplicates re-answered",
        flush=True,
    )
    return 0


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
