"""Write a sweep's ``summary.json``, ``summary.md`` and PNG plots from the rows on disk."""

from __future__ import annotations

import json
from pathlib import Path

from sim.reports import to_jsonable
from sim.sweep.config import SweepConfig
from sim.sweep.markdown import render
from sim.sweep.plots import write_plots
from sim.sweep.store import TrialStore
from sim.sweep.summary import summarize
from sim.sweep.trials import n_trials


def write_reports(store: TrialStore, config: SweepConfig, pool_label: str = "") -> tuple[Path, ...]:
    """Summarize the sweep's trials (those of ``config``'s indices) into ``store.out``."""
    planned = n_trials(config)
    rows = store.rows(frozenset(range(planned)))
    summary = summarize(rows, config, planned)
    if pool_label:
        summary["workers"] = pool_label
    plots = write_plots(rows, config, summary, store.out)
    summary["plots"] = [p.name for p in plots]
    out = store.out
    (out / "summary.json").write_text(json.dumps(to_jsonable(summary), indent=2) + "\n")
    (out / "summary.md").write_text(render(summary, summary["plots"]))
    return (out / "summary.json", out / "summary.md", *plots)
