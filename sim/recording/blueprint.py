"""The recording's default layout: the 3-D scene left; the shot, the error series and the
controller's state, log and report right."""

from __future__ import annotations

import rerun.blueprint as rrb

from sim.recording.paths import (
    ANGLE_SERIES,
    DISTANCE_SERIES,
    LASER_SERIES,
    LOG,
    REPORT,
    STATE,
    WORLD,
    XRAY,
)

EYE_MM = (1700.0, -2200.0, 2000.0)  # the scene's overview camera (sim.scene.builder), world mm
LOOK_AT_MM = (150.0, -300.0, 850.0)
GRID_SPACING_MM = 100.0


def default_blueprint() -> rrb.Blueprint:
    """The default blueprint of a trial recording."""
    scene = rrb.Spatial3DView(
        name="Scene (world, mm)",
        origin=WORLD,
        line_grid=rrb.LineGrid3D(visible=True, spacing=GRID_SPACING_MM),
        eye_controls=rrb.EyeControls3D(position=EYE_MM, look_target=LOOK_AT_MM, eye_up=(0, 0, 1)),
    )
    shot = rrb.Spatial2DView(name="X-ray shot", origin=XRAY)
    series = rrb.Vertical(
        rrb.TimeSeriesView(name="Beam angle (deg)", origin=ANGLE_SERIES),
        rrb.TimeSeriesView(name="Beam distance at the hole (mm)", origin=DISTANCE_SERIES),
        rrb.TimeSeriesView(name="Laser", origin=LASER_SERIES),
    )
    status = rrb.Tabs(
        rrb.StateTimelineView(name="Controller state", origin=STATE),
        rrb.TextLogView(name="Log", origin=LOG),
        rrb.TextDocumentView(name="Report", origin=REPORT),
    )
    right = rrb.Vertical(shot, series, status, row_shares=[3, 3, 2])
    return rrb.Blueprint(rrb.Horizontal(scene, right, column_shares=[3, 2]), collapse_panels=False)
