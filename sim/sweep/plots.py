"""The sweep's PNG plots (matplotlib, headless Agg): error histograms, error against each swept
parameter, and the error budget's ranking.  Errors are per guided hole, in degrees and mm."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt

from sim.sweep.config import METRICS, SweepConfig
from sim.sweep.store import param_column

LABELS = {
    "angular_error_deg": "angular error (deg)",
    "entry_error_mm": "entry error (mm)",
    "exit_error_mm": "exit error (mm)",
}


def _label(row: dict[str, Any]) -> str:
    parts = [row["method"], row["variant"], row["tracker_profile"]]
    return " / ".join(p for p in parts if p)


def _hole_points(rows: Sequence[dict], column: str | None = None) -> dict[str, list[tuple]]:
    """Per group label: (parameter value or None, hole) for every hole with an error."""
    points: dict[str, list[tuple]] = defaultdict(list)
    for row in rows:
        if row["error"] is not None:
            continue
        x = row.get(column) if column else None
        for hole in row["holes"] or []:
            if hole["angular_error_deg"] is not None:
                points[_label(row)].append((x, hole))
    return dict(sorted(points.items()))


def histograms(rows: Sequence[dict], path: Path) -> Path | None:
    """One panel per error metric, one step histogram per group."""
    points = _hole_points(rows)
    if not points:
        return None
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4.2 * len(METRICS), 3.4))
    for ax, metric in zip(axes, METRICS, strict=True):
        for label, pts in points.items():
            values = [h[metric] for _, h in pts if h[metric] is not None]
            if not values:
                continue
            bins = min(30, max(5, len(values) // 3))
            low, high = min(values), max(values)
            span = (low - 0.5, high + 0.5) if high - low < 1e-9 else None  # all equal: one bar
            ax.hist(values, bins=bins, range=span, histtype="step", label=label)
        ax.set_xlabel(LABELS[metric])
        ax.set_ylabel("holes")
    axes[0].legend(fontsize=7)
    return _save(fig, path)


def against(rows: Sequence[dict], key: str, path: Path) -> Path | None:
    """Each error metric against swept key ``key`` (numbers only), one colour per group."""
    column = param_column(key)
    points = _hole_points(rows, column)
    numeric = any(
        isinstance(x, int | float) and not isinstance(x, bool)
        for p in points.values()
        for x, _ in p
    )
    if not numeric:
        return None
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4.2 * len(METRICS), 3.4))
    for ax, metric in zip(axes, METRICS, strict=True):
        for label, pts in points.items():
            xy = [(x, h[metric]) for x, h in pts if h[metric] is not None and x is not None]
            if xy:
                xs, ys = zip(*xy, strict=True)
                ax.scatter(xs, ys, s=10, alpha=0.6, label=label)
        ax.set_xlabel(key)
        ax.set_ylabel(LABELS[metric])
    axes[0].legend(fontsize=7)
    return _save(fig, path)


def budget_bars(budget: dict[str, Any], path: Path) -> Path | None:
    """Horizontal bars: what each error source alone adds to the ranked metric's mean."""
    rankings = [
        r for r in budget["rankings"] if any(s["increase"] is not None for s in r["sources"])
    ]
    if not rankings:
        return None
    fig, axes = plt.subplots(1, len(rankings), figsize=(5.0 * len(rankings), 3.6), squeeze=False)
    for ax, r in zip(axes[0], rankings, strict=True):
        sources = [s for s in r["sources"] if s["increase"] is not None][::-1]
        ax.barh([s["source"] for s in sources], [s["increase"] for s in sources])
        ax.set_xlabel(f"increase of mean {budget['rank_by']} over all off")
        ax.set_title(f"{r['method']} / {r['tracker_profile']}", fontsize=9)
    return _save(fig, path)


def write_plots(rows: Sequence[dict], config: SweepConfig, summary: dict, out: Path) -> list[Path]:
    """Every plot of the sweep into ``out``; the paths written."""
    written = [histograms(rows, out / "errors_histogram.png")]
    for key in config.swept_keys:
        written.append(against(rows, key, out / f"errors_vs_{key.replace('.', '_')}.png"))
    if "error_budget" in summary:
        written.append(budget_bars(summary["error_budget"], out / "error_budget.png"))
    return [p for p in written if p is not None]


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
