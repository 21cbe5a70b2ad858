"""Figures of a sweep from its rows: per method and tracker profile (and error-budget variant).

Errors are over the holes that got guidance (a refused trial has none); the rates are over
every hole of the trials that ran (a refused trial's holes count as neither hit nor passed);
``guided_miss_rate`` is the share of holes of *guided* trials whose drill does not pass (wrong
guidance, which a refusal should have prevented); ``refusal_rate`` is over the trials that ran
and ``error`` counts the trials that raised.  ``sd`` is the sample standard deviation, ``p95``
the linear-interpolated 95th percentile; ``clearance_mm`` (the drill's smallest margin to the
nail, over the holes drilled) is the one figure the surgeon's hand changes, as the errors are
the guided laser axis's.  Units: degrees and millimetres as in the names.
"""

from __future__ import annotations

import re
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from sim.sweep.config import METRICS, SweepConfig
from sim.sweep.store import param_column
from sim.sweep.trials import ALL_OFF, ALL_ON, ONLY

GROUP_KEYS = ("method", "variant", "tracker_profile")


def stats(values: Sequence[float]) -> dict[str, float | int | None]:
    """n, mean, sd, p5, p95, min and max of ``values`` (None where there are none)."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    if x.size == 0:
        return dict.fromkeys(("mean", "sd", "p5", "p95", "min", "max"), None) | {"n": 0}
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "sd": float(x.std(ddof=1)) if x.size > 1 else 0.0,
        "p5": float(np.percentile(x, 5)),
        "p95": float(np.percentile(x, 95)),
        "min": float(x.min()),
        "max": float(x.max()),
    }


def group_figures(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The figures of one group of rows (see the module docstring)."""
    ran = [r for r in rows if r["error"] is None]
    holes = [h for r in ran for h in r["holes"] or []]
    guided_holes = [h for r in ran if r["status"] == "guided" for h in r["holes"] or []]
    refused = [r for r in ran if r["status"] != "guided"]
    shots = [r["fluoro_shots"] for r in ran if r["fluoro_shots"] is not None]
    out: dict[str, Any] = {
        "trials": len(rows),
        "errors": len(rows) - len(ran),
        "refused": len(refused),
        "refusal_rate": _rate(len(refused), len(ran)),
        "holes": len(holes),
        "sensor_hit_rate": _rate(sum(bool(h["sensor_hit"]) for h in holes), len(holes)),
        "drill_passes_rate": _rate(sum(bool(h["drill_passes"]) for h in holes), len(holes)),
        "guided_miss_rate": _rate(
            sum(not h["drill_passes"] for h in guided_holes), len(guided_holes)
        ),
        "shots_per_case_mean": float(np.mean(shots)) if shots else None,
        "shots_per_case_max": int(max(shots)) if shots else None,
    }
    for metric in METRICS:
        out[metric] = stats([h[metric] for h in holes])
    # The drill's margin to the nail (negative: it hits), set by the surgeon's hand as well.
    out["clearance_mm"] = stats([h["clearance_mm"] for h in holes if h["sensor_hit"]])
    out["refusal_reasons"] = _top(_shape(r["refusal_reason"]) for r in refused)
    out["error_messages"] = _top(_shape(r["error"]) for r in rows if r["error"] is not None)
    return out


def summarize(rows: Sequence[dict[str, Any]], config: SweepConfig, planned: int) -> dict:
    """``summary.json``: the config, counts, per-group figures, per-grid-value figures and, in
    error-budget mode, the ranking of the error sources."""
    groups = []
    for key, members in _grouped(rows, GROUP_KEYS).items():
        groups.append({**dict(zip(GROUP_KEYS, key, strict=True)), **group_figures(members)})
    by_parameter = {}
    for axis in config.grid:
        column = param_column(axis.key)
        table = []
        for key, members in _grouped(rows, (column, *GROUP_KEYS)).items():
            figures = group_figures(members)
            table.append(
                {
                    "value": key[0],
                    **dict(zip(GROUP_KEYS, key[1:], strict=True)),
                    "trials": figures["trials"],
                    "refusal_rate": figures["refusal_rate"],
                    "drill_passes_rate": figures["drill_passes_rate"],
                    **{m: figures[m]["mean"] for m in METRICS},
                }
            )
        by_parameter[axis.key] = table
    summary = {
        "sweep": config.name,
        "config": config.describe(),
        "trials_planned": planned,
        "rows": len(rows),
        "errors": sum(r["error"] is not None for r in rows),
        "groups": groups,
        "by_parameter": by_parameter,
    }
    if config.error_budget.enabled:
        summary["error_budget"] = error_budget(groups, config)
    return summary


def error_budget(groups: Sequence[dict[str, Any]], config: SweepConfig) -> dict[str, Any]:
    """Rank the error sources per method and tracker profile by how much each alone adds to the
    mean of ``rank_by`` over the all-off variant; ``share`` is of the sum of the positive
    increases, ``all_on`` the mean with every source on (for comparison with that sum)."""
    metric = config.error_budget.rank_by
    by_case: dict[tuple[str, str], dict[str, dict]] = defaultdict(dict)
    for g in groups:
        by_case[(g["method"], g["tracker_profile"])][g["variant"]] = g
    rankings = []
    for (method, profile), variants in sorted(by_case.items()):
        base = _mean(variants.get(ALL_OFF), metric)
        sources = []
        for source in config.error_budget.sources:
            g = variants.get(ONLY + source)
            mean = _mean(g, metric)
            increase = None if mean is None or base is None else mean - base
            sources.append(
                {
                    "source": source,
                    "mean": mean,
                    "increase": increase,
                    "refusal_rate": g["refusal_rate"] if g else None,
                    "drill_passes_rate": g["drill_passes_rate"] if g else None,
                    **{f"{m}_mean": _mean(g, m) for m in (*METRICS, "clearance_mm")},
                }
            )
        positive = sum(s["increase"] for s in sources if s["increase"] and s["increase"] > 0)
        for s in sources:
            inc = s["increase"]
            s["share"] = inc / positive if inc is not None and inc > 0 and positive else 0.0
        sources.sort(
            key=lambda s: -np.inf if s["increase"] is None else s["increase"], reverse=True
        )
        for rank, s in enumerate(sources, 1):
            s["rank"] = rank
        rankings.append(
            {
                "method": method,
                "tracker_profile": profile,
                "all_off": base,
                "all_on": _mean(variants.get(ALL_ON), metric),
                "sources": sources,
            }
        )
    return {"rank_by": metric, "rankings": rankings}


def _mean(group: dict | None, metric: str) -> float | None:
    return None if group is None else group[metric]["mean"]


def _grouped(rows: Iterable[dict], keys: Sequence[str]) -> dict[tuple, list[dict]]:
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        groups[tuple(row.get(k) for k in keys)].append(row)
    return dict(sorted(groups.items(), key=lambda kv: tuple(map(_sortable, kv[0]))))


def _sortable(value: Any) -> tuple:
    return (isinstance(value, str), value if isinstance(value, int | float) else str(value))


def _rate(count: int, total: int) -> float | None:
    return count / total if total else None


_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def _shape(text: str | None) -> str:
    """A message with its numbers blanked, so the same reason counts once."""
    return _NUMBER.sub("#", text or "(none)")


def _top(messages: Iterable[str], n: int = 5) -> dict[str, int]:
    return dict(Counter(messages).most_common(n))
