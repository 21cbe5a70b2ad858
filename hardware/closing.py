"""``with device:`` for the capture devices: leaving the block closes the device, whatever
happened inside."""

from __future__ import annotations

from types import TracebackType
from typing import Self


class ClosesOnExit:
    """Mixin for a class with a ``close()``: ``__enter__`` gives the device, ``__exit__`` closes
    it."""

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()  # type: ignore[attr-defined]
