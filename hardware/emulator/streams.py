"""Byte streams the firmware emulator talks over: a pseudo-terminal or a listening TCP socket.

Each is a :class:`ByteStream`: ``read`` waits at most ``timeout_s`` and returns what came
(possibly nothing), ``write`` sends or silently loses bytes (as a UART does when nobody
listens), and both raise :class:`StreamClosed` once the stream is gone.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import select
import socket
import tty
from typing import Protocol

__all__ = ["ByteStream", "PtyStream", "SocketServerStream", "StreamClosed"]


class StreamClosed(Exception):
    """The stream has been closed (by us or, for a pty, by its master side going away)."""


class ByteStream(Protocol):
    def read(self, timeout_s: float) -> bytes: ...

    def write(self, data: bytes) -> None: ...

    def close(self) -> None: ...


class PtyStream:
    """The master side of a fresh pseudo-terminal; hosts open :attr:`path` as a serial port.

    The slave is put in raw mode (no echo, no newline translation) and held open here, so the
    pty survives hosts opening and closing it; :meth:`close` removes it (the cable is pulled).
    """

    def __init__(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        flags = fcntl.fcntl(self._master, fcntl.F_GETFL)
        fcntl.fcntl(self._master, fcntl.F_SETFL, flags | os.O_NONBLOCK)
        self.path = os.ttyname(self._slave)
        self._closed = False

    def read(self, timeout_s: float) -> bytes:
        if self._closed:
            raise StreamClosed("pty closed")
        ready, _, _ = select.select([self._master], [], [], max(0.0, timeout_s))
        if not ready:
            return b""
        try:
            return os.read(self._master, 4096)
        except BlockingIOError:
            return b""
        except OSError as err:
            raise StreamClosed(f"pty read failed: {err}") from None

    def write(self, data: bytes) -> None:
        if self._closed:
            raise StreamClosed("pty closed")
        try:
            os.write(self._master, data)
        except BlockingIOError:
            pass  # the host is not reading: the bytes are lost, as on a real line
        except OSError as err:
            if err.errno != errno.EAGAIN:
                raise StreamClosed(f"pty write failed: {err}") from None

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            for fd in (self._master, self._slave):
                with contextlib.suppress(OSError):
                    os.close(fd)


class SocketServerStream:
    """Listens on ``host:port`` (0: any free port, see :attr:`url`) and talks to one client at a
    time; while none is connected, reads return nothing and writes are lost."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0) -> None:
        self._listener = socket.create_server((host, port))
        self._listener.setblocking(False)
        self._client: socket.socket | None = None
        self._closed = False
        bound_host, bound_port = self._listener.getsockname()[:2]
        self.url = f"socket://{bound_host}:{bound_port}"

    @property
    def connected(self) -> bool:
        return self._client is not None

    def read(self, timeout_s: float) -> bytes:
        if self._closed:
            raise StreamClosed("socket closed")
        watched = [self._client] if self._client is not None else [self._listener]
        ready, _, _ = select.select(watched, [], [], max(0.0, timeout_s))
        if not ready:
            return b""
        if self._client is None:
            with contextlib.suppress(BlockingIOError):
                self._client, _ = self._listener.accept()
                self._client.setblocking(False)
                self._client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            return b""
        try:
            data = self._client.recv(4096)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:  # the client went away: wait for the next one
            self._drop_client()
        return data

    def write(self, data: bytes) -> None:
        if self._closed:
            raise StreamClosed("socket closed")
        if self._client is None:
            return
        try:
            self._client.sendall(data)
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            self._drop_client()

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._drop_client()
            self._listener.close()

    def _drop_client(self) -> None:
        if self._client is not None:
            with contextlib.suppress(OSError):
                self._client.close()
            self._client = None
