"""The hole-axis recovery methods behind one shape: a shot in, a ``Recovery`` out."""

from __future__ import annotations

from hardware.interface import XrayShot
from models.nail import NailDesign
from navigation.guidance.controller import ImagingSetup, Recoverer
from navigation.recovery import (
    Recovery,
    ToolCurve,
    recover_frontoparallel,
    recover_model,
    recover_toolcurve,
)

METHODS = ("model", "frontoparallel", "toolcurve")


def make_recoverer(
    method: str,
    setup: ImagingSetup,
    nail: NailDesign,
    *,
    tool_curve: ToolCurve | dict[str, ToolCurve] | None = None,
) -> Recoverer:
    """The recovery function of ``method`` (one of :data:`METHODS`) for this calibration.

    ``toolcurve`` needs its pre-operative ``tool_curve`` database.
    """
    if method not in METHODS:
        raise ValueError(f"unknown recovery method {method!r} (known: {', '.join(METHODS)})")
    K, dist, size = setup.K, setup.distortion, setup.size_px
    if method == "model":
        return lambda shot: recover_model(shot.image, K, nail, distortion=dist, size_px=size)
    if method == "frontoparallel":
        return lambda shot: recover_frontoparallel(shot.image, K, dist, nail, size_px=size)
    if tool_curve is None:
        raise ValueError("method 'toolcurve' needs its tool-curve database")

    def toolcurve(shot: XrayShot) -> Recovery:
        return recover_toolcurve(
            shot.image, K, tool_curve, nail, refuse_ambiguous=True, size_px=size
        )

    return toolcurve
