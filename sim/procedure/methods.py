"""The recovery methods the twin runs, and the one place that turns a method's name into a
recoverer.

:data:`METHODS` is navigation's methods plus the twin's ``oracle`` (``sim.procedure.oracle``);
the command line, the sweep configs, the trial, the benchmarks and the experiments all take
their method from it and their recoverer from :func:`recoverer_for` (and two-shot recovery from
:func:`two_shot_recoverer`): no other sim module calls navigation's recovery functions.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hardware.interface import XrayShot
from models.nail import NailDesign
from navigation.guidance import METHODS as NAVIGATION_METHODS
from navigation.guidance import ImagingSetup, Recoverer, make_recoverer
from navigation.recovery import Recovery

ORACLE = "oracle"
METHODS = (*NAVIGATION_METHODS, ORACLE)
SHOT_SIZE_PX = (1024, 1024)


def case_imaging(K: np.ndarray, size_px: tuple[int, int] | None = SHOT_SIZE_PX) -> ImagingSetup:
    """The imaging set-up of a recovery case: its exact ``K``, no distortion (the cases' image
    chain has none), the detector's size (``None``: the shot's own)."""
    return ImagingSetup(np.asarray(K), None, np.eye(4), size_px)  # type: ignore[arg-type]


def as_shot(image: np.ndarray) -> XrayShot:
    """A case's image as the shot a recoverer takes."""
    return XrayShot(image=image, timestamp_s=0.0, source="sim")


def recoverer_for(
    method: str,
    imaging: ImagingSetup | np.ndarray,
    nail: NailDesign,
    *,
    tool_curve=None,
    twin=None,
    size_px: tuple[int, int] | None = SHOT_SIZE_PX,
) -> Recoverer:
    """``recover(shot) -> Recovery`` of ``method`` (one of :data:`METHODS`).

    ``imaging`` is the run's calibration, or a case's ``K`` (3, 3) (then see
    :func:`case_imaging`, with ``size_px``); ``nail`` the design navigation knows.
    ``toolcurve`` takes ``tool_curve``, by default the pre-operative database
    (:func:`sim.procedure.setup.preoperative_tool_curve`); ``oracle`` reads the truth of
    ``twin`` at each shot.
    """
    if method == ORACLE:
        if twin is None:
            raise ValueError("method 'oracle' reads the twin's truth: it needs the twin")
        from sim.procedure.oracle import oracle_recoverer

        return oracle_recoverer(twin)
    if method not in METHODS:
        raise ValueError(f"unknown recovery method {method!r} (known: {', '.join(METHODS)})")
    if not isinstance(imaging, ImagingSetup):
        imaging = case_imaging(imaging, size_px)
    if method == "toolcurve" and tool_curve is None:
        from sim.procedure.setup import preoperative_tool_curve

        tool_curve = preoperative_tool_curve()
    return make_recoverer(method, imaging, nail, tool_curve=tool_curve)


def two_shot_recoverer(
    imaging: ImagingSetup | np.ndarray,
    nail: NailDesign,
    size_px: tuple[int, int] | None = SHOT_SIZE_PX,
) -> Callable[[XrayShot, XrayShot, np.ndarray], Recovery]:
    """``recover(first, second, xray2_from_xray1) -> Recovery``: the ``model`` method on two
    shots of one C-arm (both taken with ``imaging``), the answer in the first shot's frame."""
    from navigation.recovery.twoshot import recover_model_two_shots

    if not isinstance(imaging, ImagingSetup):
        imaging = case_imaging(imaging, size_px)
    K, dist, size = imaging.K, imaging.distortion, imaging.size_px

    def recover(first: XrayShot, second: XrayShot, xray2_from_xray1: np.ndarray) -> Recovery:
        return recover_model_two_shots(
            first.image,
            K,
            nail,
            second.image,
            K,
            xray2_from_xray1,
            distortion=dist,
            distortion2=dist,
            size_px=size,
        )

    return recover
