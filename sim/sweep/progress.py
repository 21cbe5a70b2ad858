"""The progress line of a sweep on stderr: trials done of planned, rate, ETA, and how they went."""

from __future__ import annotations

from collections import Counter
from typing import Any, TextIO

from tqdm import tqdm


class Progress:
    """A tqdm bar counting trials (``done`` already on disk when resuming); silent without
    a stream."""

    def __init__(self, total: int, done: int, name: str, stream: TextIO | None) -> None:
        self.counts: Counter[str] = Counter()
        self.stream = stream
        self.bar = tqdm(
            total=total,
            initial=done,
            desc=f"sweep {name}",
            unit="trial",
            file=stream,
            disable=stream is None,
            dynamic_ncols=True,
            smoothing=0.1,
        )

    def note(self, text: str) -> None:
        """A line above the bar."""
        if self.stream is not None:
            self.bar.write(text, file=self.stream)

    def advance(self, row: dict[str, Any]) -> None:
        """One more trial: count its outcome (guided, refused or error) and move the bar."""
        outcome = "error" if row.get("error") else row.get("status") or "?"
        self.counts[outcome] += 1
        self.bar.set_postfix(dict(sorted(self.counts.items())), refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()
