"""The host side of the robot's serial protocol: stop-and-wait transactions over pyserial.

One command is in flight at a time.  A command is sent with a new sequence number and, when no
matching reply arrives within ``reply_timeout_s``, sent again *with the same sequence number*
up to ``retries`` times, so that firmware that executed it but lost the reply re-answers
instead of executing twice.  Frames that fail their CRC, stale replies and garbage are skipped
(the deframer resynchronises on the next ``0x00``).  Any port error makes the link *lost*: every
later call raises :class:`~hardware.interface.DeviceError` at once.

On a ``socket://`` link Nagle's algorithm is switched off (``TCP_NODELAY``): with the heartbeat
running, Nagle holds each small request until the previous segment is acknowledged, and a
GET_STATE reply took a median 24-41 ms instead of about a millisecond.
"""

from __future__ import annotations

import logging
import random
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial

from hardware.interface import DeviceError
from hardware.protocol import (
    DELIMITER,
    Command,
    Deframer,
    FaultReport,
    Frame,
    MessageError,
    Nak,
    Reply,
    decode_message,
    encode_message,
)

__all__ = ["Link", "LinkStats"]

log = logging.getLogger(__name__)

_PORT_ERRORS = (serial.SerialException, OSError, ValueError, TypeError, AttributeError)
# pyserial raises SerialException for most failures, but a port closed under a blocked read
# surfaces as OSError / TypeError from its internals; all of them mean the port is gone.


def _no_delay(port: serial.SerialBase) -> None:
    """``TCP_NODELAY`` on a ``socket://`` port.  pyserial's socket handler offers no public
    access to its socket: it is the handler's ``_socket`` (pyserial 3.x), read here only."""
    sock = getattr(port, "_socket", None)
    if isinstance(sock, socket.socket):
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


@dataclass(frozen=True)
class LinkStats:
    """What the link has seen: transactions, resends, failed transactions and bad frames."""

    transactions: int
    resends: int
    failures: int
    frames_bad: int
    frames_ignored: int


class Link:
    """Transactions with the robot firmware at ``url`` (any ``serial.serial_for_url`` URL: a
    device path, a pty path, ``socket://HOST:PORT``)."""

    def __init__(
        self,
        url: str,
        *,
        baudrate: int = 115200,
        reply_timeout_s: float = 0.05,
        retries: int = 5,
        write_timeout_s: float = 0.5,
        on_fault: Callable[[FaultReport], None] | None = None,
    ) -> None:
        if reply_timeout_s <= 0.0 or retries < 0:
            raise ValueError("reply_timeout_s must be positive and retries non-negative")
        self.url = url
        self.baudrate = baudrate
        self.reply_timeout_s = reply_timeout_s
        self.retries = retries
        self.write_timeout_s = write_timeout_s
        self.on_fault = on_fault
        self._port: serial.SerialBase | None = None
        self._deframer = Deframer()
        self._transaction_lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._seq_lock = threading.Lock()
        self._seq = random.randrange(0x10000)
        self.lost: str | None = None
        self._transactions = self._resends = self._failures = self._ignored = 0

    # ---- port -----------------------------------------------------------------------------
    def open(self) -> None:
        """Open the port and flush both directions.  Raises DeviceError if it cannot be opened."""
        try:
            port = serial.serial_for_url(
                self.url,
                baudrate=self.baudrate,
                timeout=0.005,
                write_timeout=self.write_timeout_s,
            )
            port.reset_input_buffer()
        except _PORT_ERRORS as err:
            raise DeviceError(f"robot port {self.url}: cannot open: {err}") from None
        try:
            _no_delay(port)
        except OSError as err:
            port.close()
            raise DeviceError(f"robot port {self.url}: cannot set TCP_NODELAY: {err}") from None
        self._port, self.lost = port, None
        self._deframer = Deframer()
        self._write(DELIMITER)  # ends whatever partial frame the firmware holds

    def close(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except _PORT_ERRORS as err:
                log.debug("closing %s: %s", self.url, err)

    @property
    def is_open(self) -> bool:
        return self._port is not None

    # ---- traffic --------------------------------------------------------------------------
    def transact(self, command: Command, expect: type) -> Reply:
        """Send ``command`` and return its reply: an ``expect`` instance or a :class:`Nak`.

        Raises
        ------
        DeviceError
            When no valid reply came after ``1 + retries`` attempts, or the port is gone.
        """
        with self._transaction_lock:
            self._check()
            seq = self._next_seq()
            wire = encode_message(command, seq)
            self._transactions += 1
            for attempt in range(1 + self.retries):
                if attempt:
                    self._resends += 1
                self._write(wire)
                reply = self._await(seq, expect, time.monotonic() + self.reply_timeout_s)
                if reply is not None:
                    return reply
            self._failures += 1
            raise DeviceError(
                f"robot at {self.url}: no valid reply to {type(command).__name__} (seq {seq}) "
                f"after {1 + self.retries} attempts of {self.reply_timeout_s * 1e3:.0f} ms"
            )

    def send(self, command: Command) -> None:
        """Send ``command`` once, expecting no reply (the heartbeat)."""
        self._check()
        self._write(encode_message(command, self._next_seq()))

    def stats(self) -> LinkStats:
        return LinkStats(
            self._transactions,
            self._resends,
            self._failures,
            self._deframer.frames_bad,
            self._ignored,
        )

    # ---- inside ---------------------------------------------------------------------------
    def _next_seq(self) -> int:
        with self._seq_lock:
            self._seq = (self._seq + 1) & 0xFFFF
            return self._seq

    def _check(self) -> None:
        if self.lost is not None:
            raise DeviceError(f"robot at {self.url} disconnected: {self.lost}")
        if self._port is None:
            raise DeviceError(f"robot port {self.url} is not open")

    def _lose(self, reason: str) -> DeviceError:
        if self.lost is None:
            self.lost = reason
            log.warning("robot at %s disconnected: %s", self.url, reason)
        return DeviceError(f"robot at {self.url} disconnected: {self.lost}")

    def _write(self, data: bytes) -> None:
        port = self._port
        if port is None:
            raise DeviceError(f"robot port {self.url} is not open")
        with self._write_lock:
            try:
                port.write(data)
            except serial.SerialTimeoutException:
                raise self._lose(f"write blocked for {self.write_timeout_s} s") from None
            except _PORT_ERRORS as err:
                raise self._lose(f"write failed: {err}") from None

    def _await(self, seq: int, expect: type, deadline: float) -> Reply | None:
        port = self._port
        assert port is not None
        while time.monotonic() < deadline:
            if self.lost is not None:
                raise DeviceError(f"robot at {self.url} disconnected: {self.lost}")
            try:
                chunk = port.read(max(1, port.in_waiting))
            except _PORT_ERRORS as err:
                raise self._lose(f"read failed: {err}") from None
            for item in self._deframer.feed(chunk):
                if not isinstance(item, Frame):
                    continue
                reply = self._accept(item, seq, expect)
                if reply is not None:
                    return reply
        return None

    def _accept(self, frame: Frame, seq: int, expect: type) -> Reply | None:
        try:
            message = decode_message(frame)
        except MessageError as err:
            self._ignored += 1
            log.debug("ignoring frame: %s", err)
            return None
        if isinstance(message, FaultReport):
            if self.on_fault is not None:
                self.on_fault(message)
            return None
        if frame.seq == seq and isinstance(message, expect | Nak):
            return message
        self._ignored += 1  # a stale reply (to an earlier attempt) or a stray frame
        return None
