"""The operator at the console: each request printed, Enter when it is done.

The :class:`~navigation.calibration.acquisition.Operator` of a bench acquisition (placing the
calibration plate, fixing the temporary marker on the emitter) when a person must act.
"""

from __future__ import annotations

import sys
from typing import TextIO


class ConsoleOperator:
    """A person at the console: each request is printed and waits for Enter."""

    def __init__(self, stdin: TextIO | None = None, stdout: TextIO | None = None) -> None:
        self.stdin, self.stdout = stdin or sys.stdin, stdout or sys.stdout

    def request(self, instruction: str) -> None:
        print(f"{instruction}; then press Enter", file=self.stdout, flush=True)
        if not self.stdin.readline():
            raise EOFError("the operator's input ended before the procedure did")

    def tell(self, message: str) -> None:
        print(message, file=self.stdout, flush=True)
