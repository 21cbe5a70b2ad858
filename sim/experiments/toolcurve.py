"""Moved to ``sim.procedure.tool_curve``; this name stays only for the tests under
tests/navigation that import it, until they import the new one.  Do not add to it."""

from sim.procedure.tool_curve import (
    PROTOCOL_DEG,
    TEST_DEG,
    build_tool_curve,
    ray_tilt_deg,
    render_tilts,
)

__all__ = ["PROTOCOL_DEG", "TEST_DEG", "build_tool_curve", "ray_tilt_deg", "render_tilts"]
