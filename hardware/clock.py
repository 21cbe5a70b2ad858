"""The session clock of real hardware: ``time.monotonic`` (s)."""

from __future__ import annotations

import time

__all__ = ["MonotonicClock"]


class MonotonicClock:
    """``hardware.interface.Clock`` on ``time.monotonic`` (seconds, arbitrary origin)."""

    def now_s(self) -> float:
        return time.monotonic()
