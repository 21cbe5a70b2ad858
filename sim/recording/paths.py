"""Entity paths and the timeline of a trial's recording, shared by the loggers and the blueprint.

Everything spatial lives under :data:`WORLD` (the twin's ``world`` frame, millimetres, +z up).
"""

from __future__ import annotations

TIMELINE = "sim_time"  # duration timeline, seconds of simulated time

WORLD = "world"
SCENE = f"{WORLD}/scene"  # the MuJoCo body tree, one entity per body
XRAY = f"{WORLD}/xray"  # the shot's pinhole, at the C-arm's pose when it was taken
XRAY_IMAGE = f"{XRAY}/image"
LASER = f"{WORLD}/laser"
DRILLED = f"{WORLD}/drilled"

SERIES = "series"
ANGLE_SERIES = f"{SERIES}/angle_deg"
DISTANCE_SERIES = f"{SERIES}/distance_mm"
LASER_SERIES = f"{SERIES}/laser_on"
COMPUTE_SERIES = f"{SERIES}/compute_ms"

STATE = "state/controller"
LOG = "log"
REPORT = "report"


def body_part(body_name: str) -> str:
    """One entity-path part for a MuJoCo body or geom name (``carm/c`` -> ``carm_c``)."""
    return body_name.replace("/", "_") or "unnamed"
