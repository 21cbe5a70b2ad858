"""A session clock for fake devices: ``tick`` is one frame of a 60 Hz tracker."""

from __future__ import annotations

PERIOD_S = 1.0 / 60.0


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now_s(self) -> float:
        return self.t

    def tick(self) -> None:
        self.t += PERIOD_S
