"""The recovery methods by name: the one list the CLI, the sweeps and guidance read.

``make_recoverer(name, nail, settings)`` builds the method's :class:`Recoverer` from the nail
design and the scenario's ``[recovery]`` settings; ``toolcurve`` also needs its pre-operative
database (``tool_curve``), the state that method keeps.  ``shots=2`` asks for the method's
two-view mode (a :class:`PairRecoverer`), which ``model`` alone has.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from models.nail import NailDesign
from models.recovery_settings import RecoverySettings
from navigation.recovery.frontoparallel import FrontoparallelRecoverer
from navigation.recovery.model import ModelRecoverer
from navigation.recovery.recoverer import Recoverer
from navigation.recovery.toolcurve import ToolCurve, ToolcurveRecoverer
from navigation.recovery.twoshot import TwoShotRecoverer

__all__ = ["METHODS", "TWO_SHOT_METHODS", "make_recoverer", "needs_tool_curve"]

ToolCurves = ToolCurve | Mapping[str, ToolCurve]


@dataclass(frozen=True)
class _Entry:
    """How to build one method: from the nail, every method's settings and its state."""

    build: Callable[[NailDesign, RecoverySettings, ToolCurves | None], Recoverer]
    needs_tool_curve: bool = False
    pair: Callable[[Recoverer], Recoverer] | None = None  # its two-view mode, if it has one


def _toolcurve(nail: NailDesign, s: RecoverySettings, curve: ToolCurves | None) -> Recoverer:
    if curve is None:
        raise ValueError("method 'toolcurve' needs its pre-operative tool-curve database")
    return ToolcurveRecoverer(nail, curve, s.toolcurve, s.shot)


_REGISTRY: dict[str, _Entry] = {
    "model": _Entry(
        lambda nail, s, _: ModelRecoverer(nail, s.model, s.shot), pair=TwoShotRecoverer
    ),
    "frontoparallel": _Entry(
        lambda nail, s, _: FrontoparallelRecoverer(nail, s.frontoparallel, s.shot)
    ),
    "toolcurve": _Entry(_toolcurve, needs_tool_curve=True),
}
METHODS: tuple[str, ...] = tuple(_REGISTRY)
TWO_SHOT_METHODS: tuple[str, ...] = tuple(m for m, e in _REGISTRY.items() if e.pair is not None)


def needs_tool_curve(method: str) -> bool:
    """Whether ``method`` needs the pre-operative tool-curve database."""
    return _entry(method).needs_tool_curve


def make_recoverer(
    method: str,
    nail: NailDesign,
    settings: RecoverySettings | None = None,
    *,
    tool_curve: ToolCurves | None = None,
    shots: int = 1,
) -> Recoverer:
    """The :class:`Recoverer` of ``method`` (one of :data:`METHODS`) for ``nail``; with
    ``shots=2`` its two-view :class:`PairRecoverer`.

    Raises ``ValueError`` for an unknown method, for ``toolcurve`` without its database, or for
    two shots with a method that has no two-view mode.
    """
    entry = _entry(method)
    recoverer = entry.build(nail, settings or RecoverySettings(), tool_curve)
    if shots == 1:
        return recoverer
    if shots != 2:
        raise ValueError(f"shots must be 1 or 2, got {shots}")
    if entry.pair is None:
        two = ", ".join(TWO_SHOT_METHODS)
        raise ValueError(f"method {method!r} has no two-shot mode (two-shot: {two})")
    return entry.pair(recoverer)


def _entry(method: str) -> _Entry:
    try:
        return _REGISTRY[method]
    except KeyError:
        known = ", ".join(METHODS)
        raise ValueError(f"unknown recovery method {method!r} (known: {known})") from None
