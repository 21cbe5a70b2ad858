"""How far the beam is from a target axis: the angle between them and the miss distances."""

from __future__ import annotations

from dataclasses import dataclass

from navigation.geometry import Axis, angle_between, axis_to_axis_distance, point_to_axis_distance

__all__ = ["BeamResidual", "beam_residual"]


@dataclass(frozen=True)
class BeamResidual:
    """The beam against a target axis, both in one frame.

    Attributes
    ----------
    angle_rad : float
        Angle between the two lines (undirected unless asked), radians.
    point_distance_mm : float
        Distance from the target's point (e.g. a hole centre) to the beam, mm.
    line_distance_mm : float
        Shortest distance between the two lines, mm.
    """

    angle_rad: float
    point_distance_mm: float
    line_distance_mm: float


def beam_residual(beam: Axis, target: Axis, *, directed: bool = False) -> BeamResidual:
    """Residual of ``beam`` against ``target`` (one frame, mm); ``directed`` as `angle_between`."""
    return BeamResidual(
        angle_rad=angle_between(beam, target, directed=directed),
        point_distance_mm=float(point_to_axis_distance(target.point_mm, beam)),
        line_distance_mm=axis_to_axis_distance(beam, target),
    )
