"""The twin's session clock: simulated time of the MuJoCo data every sim backend shares."""

from __future__ import annotations

import mujoco


class SimClock:
    """``hardware.interface.Clock`` reading ``data.time`` (s)."""

    def __init__(self, data: mujoco.MjData) -> None:
        self.data = data

    def now_s(self) -> float:
        return float(self.data.time)
