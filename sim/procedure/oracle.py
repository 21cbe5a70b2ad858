"""The ``oracle`` recovery: the twin's true hole axes in the shot's ``xray`` frame.

Not a method: it isolates guidance, robot and surgeon from recovery error, for tests and for the
error budget (the recovery's share is a run's error minus the oracle run's).  It lives in
``sim/``, and reports name it, so it can never pass for a navigation result.
"""

from __future__ import annotations

import numpy as np

from navigation.geometry import Axis, invert
from navigation.recovery import HoleEstimate, ImagingSetup, Recovery
from sim.procedure.twin import Twin
from sim.xray.render import world_from_xray

METHOD = "oracle"


class OracleRecoverer:
    """A recoverer reading the truth of ``twin`` at the moment of each shot (the image and the
    calibration are not looked at)."""

    method = METHOD

    def __init__(self, twin: Twin) -> None:
        self.twin = twin

    def recover(self, image: np.ndarray, imaging: ImagingSetup) -> Recovery:
        twin = self.twin
        xray_from_world = invert(world_from_xray(twin.model, twin.data))
        holes = tuple(
            HoleEstimate(name, Axis(centre, direction).transformed(xray_from_world), {})
            for name, (centre, direction) in twin.hole_axes_world().items()
        )
        return Recovery(self.method, "ok", holes)
