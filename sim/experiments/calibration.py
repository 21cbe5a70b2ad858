"""Moved to ``sim.procedure.carm_calibration``; this name stays only for the tests under
tests/navigation that import it, until they import the new one.  Do not add to it."""

from sim.procedure.carm_calibration import (
    PlateProtocol,
    calibration_data,
    opencv_baseline,
    render_plate_shot,
    score,
    take_plate_shots,
)

__all__ = [
    "PlateProtocol",
    "calibration_data",
    "opencv_baseline",
    "render_plate_shot",
    "score",
    "take_plate_shots",
]
