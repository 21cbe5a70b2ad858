"""``docs/results.md`` regenerated from what the commands wrote: sweep summaries and bench JSON.

Each generated section sits between ``<!-- results:NAME -->`` and ``<!-- /results:NAME -->``
lines; regenerating replaces the text between them and leaves the hand-written text around them
alone (a section seen for the first time is appended).  ``distalnav results DIR... [--bench
FILE...]`` does it: a sweep folder contributes its ``summary.md`` (without its plots), a bench
JSON file its figures as a table; both with the command that produced them.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

DEFAULT_DOC = Path("docs/results.md")


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- results:{name} -->", f"<!-- /results:{name} -->"


def splice(doc: str, name: str, body: str) -> str:
    """``doc`` with section ``name`` set to ``body`` (replaced in place, or appended)."""
    begin, end = _markers(name)
    block = f"{begin}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    if pattern.search(doc):
        return pattern.sub(lambda _: block, doc, count=1)
    return doc.rstrip("\n") + "\n\n" + block + "\n"


def sweep_section(folder: Path) -> tuple[str, str]:
    """(name, markdown) of a finished sweep folder: its summary tables and the command."""
    summary = (folder / "summary.md").read_text()
    meta = json.loads((folder / "sweep.json").read_text())
    name = meta["config"]["name"]
    tables = summary.split("## Plots")[0].strip()
    tables = re.sub(r"^# Sweep", "### Sweep", tables, count=1, flags=re.MULTILINE)
    command = f"distalnav sweep --config sim/experiments/{name}.toml --out {folder}"
    return f"sweep-{name}", f"{tables}\n\nCommand: `{command}`"


def bench_section(path: Path) -> tuple[str, str]:
    """(name, markdown) of a ``distalnav bench ... --json FILE`` output."""
    figures = json.loads(path.read_text())
    rows = ["| figure | value |", "| --- | --- |"]
    for key, value in figures.items():
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        rows.append(f"| `{key}` | {shown} |")
    body = "\n".join(rows) + f"\n\nCommand: `distalnav bench ... --json {path}`"
    return f"bench-{path.stem}", f"### Bench `{path.stem}`\n\n{body}"


def update(doc_path: Path, sweeps: list[Path], benches: list[Path]) -> Path:
    """Regenerate the sections of ``sweeps`` and ``benches`` in ``doc_path``."""
    doc = doc_path.read_text() if doc_path.exists() else "# Results\n"
    for name, body in [*map(sweep_section, sweeps), *map(bench_section, benches)]:
        doc = splice(doc, name, body)
    doc_path.write_text(doc)
    return doc_path
