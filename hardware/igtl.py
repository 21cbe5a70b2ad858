"""An OpenIGTLink server (pyigtl): how PLUS and 3D Slicer exchange poses, images and text.

:class:`IgtlServer` listens on ``host:port`` (18944, OpenIGTLink's registered port, by default)
and queues each message for the client that connects (3D Slicer's OpenIGTLinkIF, or any
OpenIGTLink client).  With no client connected, pyigtl keeps the latest 100 messages and drops
older ones.  Transforms are named ``FromToTo`` as PLUS names them
(``BoneMarkerToTracker`` maps bone-marker coordinates to the tracker's), in mm.  Poses come every
cycle and each supersedes the last, so while the client is behind (a backlog of
:data:`POSE_BACKLOG`) new ones are skipped; a shot or a state is sent whatever the backlog.
"""

from __future__ import annotations

import signal
import time
from typing import Any

import numpy as np

from hardware.closing import ClosesOnExit

DEFAULT_PORT = 18944
DRAIN_S = 2.0  # at close, how long queued messages may take to reach a connected client
# pyigtl queues at most 100 messages and drops the oldest: past this backlog a pose update is
# skipped (the next cycle's supersedes it), so that a shot or a state is never pushed out
POSE_BACKLOG = 50
ROOM_WAIT_S = 1.0  # how long a shot or a state waits for a connected client to make room

__all__ = ["DEFAULT_PORT", "IgtlServer", "plus_name"]


def plus_name(from_frame: str, to_frame: str) -> str:
    """PLUS's name of the transform that maps ``from_frame`` to ``to_frame`` coordinates:
    ``plus_name("bone_marker", "tracker") == "BoneMarkerToTracker"``."""
    return f"{_camel(from_frame)}To{_camel(to_frame)}"


def _camel(frame: str) -> str:
    return "".join(part[:1].upper() + part[1:] for part in frame.replace("-", "_").split("_"))


class IgtlServer(ClosesOnExit):
    """OpenIGTLink messages to whichever client connects to ``host:port``.

    pyigtl's server takes SIGINT and SIGTERM while it runs (to close its socket); the previous
    handlers are put back at :meth:`close`.  Use as a context manager.
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1") -> None:
        import pyigtl

        self._igtl = pyigtl
        self.port, self.host = port, host
        handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            self._server = pyigtl.OpenIGTLinkServer(port=port, local_server=host == "127.0.0.1")
        except OSError as exc:
            raise OSError(f"OpenIGTLink port {host}:{port}: {exc.strerror or exc}") from None
        finally:
            self._handlers = handlers
        self.sent = self.skipped = 0

    @property
    def connected(self) -> bool:
        """Whether a client is connected now."""
        return bool(self._server.is_connected())

    def send_transform(self, name: str, matrix_mm: np.ndarray) -> None:
        """A TRANSFORM message ``name`` of the (4, 4) rigid transform (mm)."""
        matrix = np.asarray(matrix_mm, dtype=float)
        if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
            raise ValueError(f"{name}: a transform is a finite (4, 4) matrix, got {matrix.shape}")
        if self._backlog() >= POSE_BACKLOG:
            self.skipped += 1
            return
        self._send(self._igtl.TransformMessage(matrix, device_name=name))

    def send_image(self, name: str, image: np.ndarray, ijk_to_world: np.ndarray) -> None:
        """An IMAGE message ``name`` of the (H, W) ``image``; ``ijk_to_world`` (4, 4) maps
        (column, row, slice) indices to the receiver's world (mm)."""
        if image.ndim != 2:
            raise ValueError(f"{name}: an image is (H, W), got {image.shape}")
        # pyigtl's axes are (k, j, i): one slice of rows of columns
        message = self._igtl.ImageMessage(
            image[np.newaxis], ijk_to_world_matrix=ijk_to_world, device_name=name
        )
        self._send_kept(message)

    def send_string(self, name: str, text: str) -> None:
        """A STRING message ``name``."""
        self._send_kept(self._igtl.StringMessage(text, device_name=name))

    def _backlog(self) -> int:
        return len(self._server.outgoing_messages)

    def _send_kept(self, message: Any) -> None:
        """Send ``message`` once a connected client has left room for it (at most
        :data:`ROOM_WAIT_S`), so that it is not dropped from a full queue."""
        room = (self._server.outgoing_messages.maxlen or 100) - 1
        deadline = time.monotonic() + ROOM_WAIT_S
        while self.connected and self._backlog() >= room and time.monotonic() < deadline:
            time.sleep(0.001)
        self._send(message)

    def _send(self, message: Any) -> None:
        if not self._server.send_message(message, wait=False):
            raise ValueError(f"{message.device_name}: pyigtl refused the message")
        self.sent += 1

    def close(self, drain_s: float = DRAIN_S) -> None:
        """Give a connected client up to ``drain_s`` for the queued messages, then stop."""
        deadline = time.monotonic() + drain_s
        while self.connected and self._server.outgoing_messages and time.monotonic() < deadline:
            time.sleep(0.01)
        self._server.stop()
        for sig, handler in self._handlers.items():
            signal.signal(sig, handler)
