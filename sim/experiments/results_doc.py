"""``docs/results.md`` regenerated from what the commands wrote: sweep summaries and bench JSON.

Each generated section sits between ``<!-- results:NAME -->`` and ``<!-- /results:NAME -->``
lines; regenerating replaces the text between them and leaves the hand-written text around them
alone (a section seen for the first time is appended).  ``distalnav results DIR... [--bench
FILE...]`` does it: a sweep folder contributes its ``summary.md`` (without its plots), a bench
JSON file its figures as a table; both with the command that produced them.  A folder that is
not a finished sweep, or a file that is not a bench's JSON, is refused by name (``ConfigError``,
exit 2) before the page is touched; a sweep with fewer rows than it planned (interrupted) is
marked partial in its section, with the ``--resume`` that finishes it.
"""

from __future__ import annotations

import re
from pathlib import Path

from models.config import ConfigError
from sim.reports import read_json_object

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
    """(name, markdown) of a sweep folder: its summary tables and the command; a sweep whose rows
    fall short of its plan is marked partial."""
    if not (folder / "summary.md").is_file():
        raise ConfigError(f"{folder}: not a finished sweep folder (no summary.md)")
    summary_md = (folder / "summary.md").read_text()
    meta = read_json_object(folder / "sweep.json", "the sweep's manifest")
    summary = read_json_object(folder / "summary.json", "the sweep's summary")
    config = meta["config"]
    name = config["name"]
    planned, rows = summary.get("trials_planned"), summary.get("rows")
    tables = summary_md.split("## Plots")[0].strip()
    tables = re.sub(r"^# Sweep", "### Sweep", tables, count=1, flags=re.MULTILINE)
    command = f"distalnav sweep --config sim/experiments/{name}.toml"
    if config.get("trials") is not None:  # cases, as --trials counts them
        command += f" --trials {config['trials']}"
    if len(config.get("methods", ())) == 1:
        command += f" --method {config['methods'][0]}"
    command += f" --out {folder}"
    if planned is not None and rows is not None and rows < planned:
        tables = (
            f"**Partial: {rows} of {planned} trials** (interrupted; `{command} --resume` "
            f"finishes it).\n\n{tables}"
        )
    return f"sweep-{name}", f"{tables}\n\nCommand: `{command}`"


def bench_section(path: Path) -> tuple[str, str]:
    """(name, markdown) of a ``distalnav bench ... --json FILE`` output."""
    figures = read_json_object(path, "a bench's figures")
    rows = ["| figure | value |", "| --- | --- |"]
    for key, value in figures.items():
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        rows.append(f"| `{key}` | {shown} |")
    body = "\n".join(rows) + f"\n\nCommand: `distalnav bench ... --json {path}`"
    return f"bench-{path.stem}", f"### Bench `{path.stem}`\n\n{body}"


def update(doc_path: Path, sweeps: list[Path], benches: list[Path]) -> Path:
    """Regenerate the sections of ``sweeps`` and ``benches`` in ``doc_path``."""
    sections = [*map(sweep_section, sweeps), *map(bench_section, benches)]  # all read first
    doc = doc_path.read_text() if doc_path.exists() else "# Results\n"
    for name, body in sections:
        doc = splice(doc, name, body)
    doc_path.write_text(doc)
    return doc_path
