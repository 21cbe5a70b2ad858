"""``DIR/trials.parquet``: one Parquet part file per finished trial, and the sweep's manifest.

``trials.parquet`` is a folder (a Parquet dataset: ``pyarrow.parquet.read_table`` reads it
whole).  Trial ``i`` lands in ``part-<i:06d>.parquet``, written to a hidden temporary name and
renamed, so a killed sweep leaves only whole rows and never the same trial twice; the indices
already there are what ``--resume`` skips.  ``DIR/sweep.json`` records the config's fingerprint,
so a resume with a different config is refused.

Columns: ``trial``, ``case``, ``method``, ``variant``, ``seed`` (the trial's), ``scenario_seed``
(the set-up's), ``tracker_profile``, one ``param.<dotted key>`` per swept key, the report's
``status``, ``refusal_reason``, ``fluoro_shots``, ``sim_time_s`` and ``holes`` (a list of
structs with the report's hole fields), ``error`` (the exception of a trial that raised),
``wall_s``, ``worker`` and ``report_json`` (the whole report.json of the trial).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from models.config import ConfigError
from sim.sweep.config import SweepConfig
from sim.sweep.overrides import leaf_hint

TRIALS = "trials.parquet"
MANIFEST = "sweep.json"
PART = re.compile(r"^part-(\d+)\.parquet$")

HOLE_FIELDS = (
    ("name", pa.string()),
    ("angular_error_deg", pa.float64()),
    ("entry_error_mm", pa.float64()),
    ("exit_error_mm", pa.float64()),
    ("sensor_hit", pa.bool_()),
    ("drill_passes", pa.bool_()),
    ("clearance_mm", pa.float64()),
    ("align_s", pa.float64()),
)
HOLE = pa.struct(list(HOLE_FIELDS))
FIXED = [
    ("trial", pa.int64()),
    ("case", pa.int64()),
    ("method", pa.string()),
    ("variant", pa.string()),
    ("seed", pa.int64()),
    ("scenario_seed", pa.int64()),
    ("tracker_profile", pa.string()),
]
REPORT = [
    ("status", pa.string()),
    ("refusal_reason", pa.string()),
    ("fluoro_shots", pa.int64()),
    ("sim_time_s", pa.float64()),
    ("holes", pa.list_(HOLE)),
    ("error", pa.string()),
    ("wall_s", pa.float64()),
    ("worker", pa.string()),
    ("report_json", pa.string()),
]
_ARROW = {float: pa.float64(), int: pa.int64(), bool: pa.bool_(), str: pa.string()}


def param_column(key: str) -> str:
    """The column of swept key ``key``."""
    return f"param.{key}"


def param_value(key: str, value: Any) -> Any:
    """A swept value as stored: numbers and strings as they are, arrays as JSON text."""
    return value if leaf_hint(key) in _ARROW else json.dumps(value)


def schema(config: SweepConfig) -> pa.Schema:
    """The row schema of ``config``'s sweep (the same in every part file)."""
    params = [(param_column(k), _ARROW.get(leaf_hint(k), pa.string())) for k in config.swept_keys]
    return pa.schema(FIXED + params + REPORT)


class TrialStore:
    """The part files of one sweep folder."""

    def __init__(self, out: Path, config: SweepConfig) -> None:
        self.out = Path(out)
        self.folder = self.out / TRIALS
        self.config = config
        self.schema = schema(config)

    def done(self) -> frozenset[int]:
        """Indices of the trials already written."""
        if not self.folder.is_dir():
            return frozenset()
        found = (PART.match(p.name) for p in self.folder.iterdir())
        return frozenset(int(m.group(1)) for m in found if m)

    def write(self, row: dict[str, Any]) -> Path:
        """Write one trial's row, atomically; a trial written again replaces its file."""
        self.folder.mkdir(parents=True, exist_ok=True)
        table = pa.Table.from_pylist([row], schema=self.schema)
        path = self.folder / f"part-{row['trial']:06d}.parquet"
        tmp = self.folder / f".{path.name}.{os.getpid()}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        return path

    def rows(self, indices: frozenset[int] | None = None) -> list[dict[str, Any]]:
        """Every written row (or those with trial index in ``indices``), in index order."""
        if not self.done():
            return []
        table = pq.read_table(self.folder, schema=self.schema)
        rows = sorted(table.to_pylist(), key=lambda r: r["trial"])
        return rows if indices is None else [r for r in rows if r["trial"] in indices]

    def open(self, resume: bool) -> frozenset[int]:
        """Check the folder against the config and write the manifest; the indices to skip.

        Without ``resume`` a folder that already holds trials is an error (nothing is
        overwritten); with it, a folder of another config's sweep is."""
        done = self.done()
        manifest = self.out / MANIFEST
        if done and not resume:
            raise ConfigError(
                f"{self.folder} already holds {len(done)} trial(s): pass --resume to carry on, "
                "or choose another --out"
            )
        if done and manifest.is_file():
            old = json.loads(manifest.read_text())
            if old.get("fingerprint") != self.config.fingerprint():
                name = old.get("config", {}).get("name")
                raise ConfigError(
                    f"{self.out} holds a sweep of another config ({name}, fingerprint "
                    f"{old.get('fingerprint')}): --resume needs the same config, scenario and "
                    "methods"
                )
        self.out.mkdir(parents=True, exist_ok=True)
        if self.folder.is_dir():
            for stale in self.folder.glob(".part-*.tmp"):  # a write cut short by a kill
                stale.unlink()
        record = {"fingerprint": self.config.fingerprint(), "config": self.config.describe()}
        manifest.write_text(json.dumps(record, indent=2, default=str) + "\n")
        return done if resume else frozenset()
