"""Reports as JSON: arrays become lists, files land where they are asked for (atomically), and
JSON objects are read back with an error that names the file."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from models.config import ConfigError


def to_jsonable(value: Any) -> Any:
    """Numbers, arrays, dataclasses and mappings as plain JSON values."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def read_json_object(path: str | Path, what: str | None = None) -> dict:
    """The JSON object in ``path``, or ``ConfigError`` naming the file (and ``what`` it should
    have been) when it is missing, unreadable or not an object."""
    path = Path(path)
    of = f" ({what})" if what else ""
    try:
        value = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file{of}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not readable JSON{of}: {exc}") from None
    if not isinstance(value, dict):
        raise ConfigError(f"{path}: expected a JSON object{of}")
    return value


def write_json(path: str | Path, report: dict) -> Path:
    """Write ``report`` as JSON, atomically: a reader (or a killed run) never sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(json.dumps(to_jsonable(report), indent=2) + "\n")
    os.replace(partial, path)
    return path


def calibration_report(result, scores: dict, image_size_px: tuple[int, int]) -> dict:
    """``calibration.json``: what navigation estimated (read back by
    :func:`sim.procedure.setup_files.load_imaging`), and (sim only) its errors against truth.
    ``image_size_px``: the shots' (width, height)."""
    cal = result.calibration
    return {
        "K": cal.K,
        "image_size_px": list(image_size_px),
        "distortion": cal.distortion,
        "carm_marker_from_xray": result.carm_marker.carm_marker_from_xray,
        "tracker_from_xray": cal.tracker_from_xray,
        "reprojection_rms_px": cal.reprojection_rms_px,
        "n_points": cal.n_points,
        "blur_sigma_px": result.blur.sigma_px,
        "blur_sd_px": result.blur.sd_px,
        "blur_n_beads": result.blur.n_beads,
        "per_pose": [_pose_entry(p) for p in result.poses],
        "carm_marker_spread_mm": result.carm_marker.translation_rms_mm,
        "truth_comparison": scores,
    }


def _pose_entry(pose) -> dict:
    return {
        "pose": pose.index,
        "n_points": pose.n_points,
        "rms_px": pose.rms_px,
        "skipped_reason": pose.skipped_reason,
    }
