"""The one shape of a hole-axis recovery method: a shot and its imaging set-up in, a
:class:`Recovery` out.

Every method is a :class:`Recoverer`: built once from the nail design and its settings (and, for
``toolcurve``, its pre-operative database), then called per shot.  :func:`run_guarded` is the
preamble they share: the shot's checks, and any :class:`RecoveryRefused` raised on the way
turned into a refusal that names the method.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from models.nail import NailDesign
from models.recovery_settings import ShotChecks
from navigation.recovery.imaging import ImagingSetup
from navigation.recovery.result import Recovery, RecoveryRefused, check_shot


@runtime_checkable
class Recoverer(Protocol):
    """A recovery method ready for shots (its design, settings and state fixed)."""

    method: str

    def recover(self, image: np.ndarray, imaging: ImagingSetup) -> Recovery:
        """Each distal hole's axis in ``xray`` from ``image`` (H, W uint16), or a refusal."""
        ...


@runtime_checkable
class PairRecoverer(Recoverer, Protocol):
    """A method that can also recover the holes from two tracked views together."""

    def recover_pair(
        self,
        image: np.ndarray,
        imaging: ImagingSetup,
        image2: np.ndarray,
        imaging2: ImagingSetup,
        xray2_from_xray1: np.ndarray,
    ) -> Recovery:
        """Each hole's axis in the first shot's ``xray`` from both shots (``xray2_from_xray1``
        (4, 4), mm: the second view's frame from the first's), or a refusal."""
        ...


def check_design(nail: object) -> None:
    """Raise ``TypeError`` unless ``nail`` is a :class:`NailDesign` (a method is built for the
    design navigation knows, never a catalogue name or a deformed nail)."""
    if not isinstance(nail, NailDesign):
        raise TypeError(f"nail: expected a NailDesign, got {type(nail).__name__}")


def run_guarded(
    method: str,
    image: np.ndarray,
    imaging: ImagingSetup,
    checks: ShotChecks,
    solve: Callable[[], Recovery],
) -> Recovery:
    """``solve()`` on a shot that passed :func:`check_shot` (the calibrated size, not blank or
    saturated); a :class:`RecoveryRefused` from either becomes ``Recovery.refused(method, ...)``.
    """
    try:
        check_shot(image, imaging.size_px, checks)
        return solve()
    except RecoveryRefused as refusal:
        return Recovery.refused(method, str(refusal))
