"""Sweep configs for the tests: the oracle method and the exact calibration (no plate shots), so
a trial takes about a second."""

from __future__ import annotations

from pathlib import Path

import pytest

FAST = """
name = "{name}"
scenario = "default"
methods = ["oracle"]
trials = {trials}
seed = 7

[overrides]
"errors.calibration" = false
{extra}
"""


def write_config(folder: Path, name: str = "fast", trials: int = 4, extra: str = "") -> Path:
    """A fast sweep config file in ``folder``."""
    path = folder / f"{name}.toml"
    path.write_text(FAST.format(name=name, trials=trials, extra=extra))
    return path


DEFORMED = '[distributions]\n"nail.deformation.lateral_mm" = { normal = [-4.5, 3.5] }\n'


@pytest.fixture
def make_config(tmp_path: Path):
    """``make_config(name=..., trials=..., extra=...)``: a fast config file in ``tmp_path``."""

    def make(name: str = "fast", trials: int = 4, extra: str = DEFORMED) -> Path:
        return write_config(tmp_path, name, trials, extra)

    return make
