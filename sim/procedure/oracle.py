"""The ``oracle`` recovery: the twin's true hole axes in the shot's ``xray`` frame.

Not a method: it isolates guidance, robot and surgeon from recovery error, for tests and for the
error budget (the recovery's share is a run's error minus the oracle run's).  It lives in
``sim/``, and reports name it, so it can never pass for a navigation result.
"""

from __future__ import annotations

from hardware.interface import XrayShot
from navigation.geometry import Axis, invert
from navigation.recovery import HoleEstimate, Recovery
from sim.procedure.methods import ORACLE
from sim.procedure.twin import Twin
from sim.xray.render import world_from_xray

METHOD = ORACLE


def oracle_recoverer(twin: Twin):
    """A recoverer reading the truth of ``twin`` at the moment of each shot."""

    def recover(shot: XrayShot) -> Recovery:
        xray_from_world = invert(world_from_xray(twin.model, twin.data))
        holes = tuple(
            HoleEstimate(name, Axis(centre, direction).transformed(xray_from_world), {})
            for name, (centre, direction) in twin.hole_axes_world().items()
        )
        return Recovery(METHOD, "ok", holes)

    return recover
