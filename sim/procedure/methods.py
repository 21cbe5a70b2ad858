"""The recovery methods the twin runs, and the one place that turns a method's name into a
recoverer.

:data:`METHODS` is navigation's registry (:data:`navigation.recovery.METHODS`) plus the twin's
``oracle`` (``sim.procedure.oracle``); the command line, the sweep configs, the trial, the
benchmarks and the experiments all take their method from it and their recoverer from
:func:`recoverer_for`: no other sim module builds a navigation recoverer.
"""

from __future__ import annotations

import numpy as np

from models.nail import NailDesign
from models.recovery_settings import RecoverySettings
from models.scenario import Scenario
from navigation.recovery import METHODS as NAVIGATION_METHODS
from navigation.recovery import ImagingSetup, Recoverer, make_recoverer, needs_tool_curve

ORACLE = "oracle"
METHODS = (*NAVIGATION_METHODS, ORACLE)
SHOT_SIZE_PX = (1024, 1024)


def case_imaging(
    K: np.ndarray, blur_sigma_px: float | None, size_px: tuple[int, int] = SHOT_SIZE_PX
) -> ImagingSetup:
    """The imaging set-up of a recovery case: its ``K``, no distortion (the cases' image chain
    has none), the detector's size and the blur calibration measured
    (:func:`sim.procedure.setup.measured_blur_px`)."""
    return ImagingSetup.uncalibrated_pose(K, size_px, blur_sigma_px)


def recoverer_for(
    method: str,
    nail: NailDesign,
    *,
    settings: RecoverySettings | None = None,
    tool_curve=None,
    twin=None,
    shots: int = 1,
    scenario: Scenario | None = None,
) -> Recoverer:
    """The :class:`~navigation.recovery.Recoverer` of ``method`` (one of :data:`METHODS`) for
    the design ``nail`` navigation knows, with the scenario's ``settings``.

    ``toolcurve`` takes ``tool_curve``, by default the pre-operative database imaged through
    ``scenario``'s nail and X-ray chain (:func:`sim.procedure.setup.preoperative_tool_curve`;
    default: the default scenario's); ``oracle`` reads the truth of
    ``twin`` at each shot; ``shots=2`` is the method's two-view mode.
    """
    if method == ORACLE:
        if twin is None:
            raise ValueError("method 'oracle' reads the twin's truth: it needs the twin")
        if shots != 1:
            raise ValueError("method 'oracle' has no two-shot mode")
        from sim.procedure.oracle import OracleRecoverer

        return OracleRecoverer(twin)
    if method not in METHODS:
        raise ValueError(f"unknown recovery method {method!r} (known: {', '.join(METHODS)})")
    if needs_tool_curve(method) and tool_curve is None:
        from sim.procedure.setup import preoperative_tool_curve

        tool_curve = preoperative_tool_curve(scenario)
    return make_recoverer(method, nail, settings, tool_curve=tool_curve, shots=shots)
