"""Where a command writes, checked before the work: a path that cannot take the output fails at
once with one line naming the option (``ConfigError``: the command exits 2), not with a traceback
after a whole trial or sweep.  (Run as root, permission bits do not stop a write; the checks then
catch only what is not a directory or cannot be created.)
"""

from __future__ import annotations

import os
from pathlib import Path

from models.config import ConfigError

__all__ = ["check_out_dir", "check_out_file", "remove_stale"]


def check_out_dir(path: Path, option: str = "--out") -> Path:
    """Create the folder ``path`` (and its parents) or raise ``ConfigError`` naming ``option``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{option} {path}: cannot be created ({exc.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ConfigError(f"{option} {path}: is not writable")
    return path


def check_out_file(path: Path, option: str) -> Path:
    """Check that the file ``path`` can be written (its folder created), or raise
    ``ConfigError`` naming ``option``."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {path}: is a directory, not a file")
    check_out_dir(path.parent, f"{option} {path}: its folder")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(f"{option} {path}: is not writable")
    return path


def remove_stale(*paths: Path) -> None:
    """Remove earlier outputs, so that a run that fails leaves none of a previous run's."""
    for path in paths:
        Path(path).unlink(missing_ok=True)
