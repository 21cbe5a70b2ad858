"""Kinematics of the 4-DOF laser robot (``models.robot``): forward, inverse and the beam residual.

Joints are ``(j1_along_mm, j2_across_mm, j3_tilt_rad, j4_arc_rad)``; every pose and axis is in
``robot_base`` (mm).  The ``laser`` frame has its origin at the emitter and +z along the beam.
"""

from navigation.kinematics.forward import (
    beam_axis,
    beam_direction,
    rcm_point_mm,
    robot_base_from_laser,
)
from navigation.kinematics.inverse import UnreachableError, check_limits, inverse_kinematics
from navigation.kinematics.residual import BeamResidual, beam_residual

__all__ = [
    "BeamResidual",
    "UnreachableError",
    "beam_axis",
    "beam_direction",
    "beam_residual",
    "check_limits",
    "inverse_kinematics",
    "rcm_point_mm",
    "robot_base_from_laser",
]
