"""``summary.md``: the summary's tables as Markdown, for a person and for ``docs/results.md``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sim.sweep.config import METRICS

_HEADS = {
    "angular_error_deg": "angle deg",
    "entry_error_mm": "entry mm",
    "exit_error_mm": "exit mm",
}


def _num(value: Any, spec: str = ".3f") -> str:
    return "-" if value is None else format(value, spec)


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.0f} %"


def _stat(s: dict[str, Any]) -> str:
    if not s["n"]:
        return "-"
    return f"{s['mean']:.3f} ± {s['sd']:.3f} ({s['p95']:.3f})"


def _clearance(s: dict[str, Any]) -> str:
    return "-" if not s["n"] else f"{s['mean']:.3f} ({s['p5']:.3f})"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(" --- " for _ in head) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _who(g: dict[str, Any]) -> list[str]:
    return [g["method"], g["variant"] or "-", g["tracker_profile"] or "-"]


def render(summary: dict[str, Any], plots: Sequence[str] = ()) -> str:
    """The Markdown page of a sweep summary (``plots``: PNG names beside it)."""
    config = summary["config"]
    lines = [
        f"# Sweep `{summary['sweep']}`",
        "",
        f"Scenario `{config['scenario']}`, methods {', '.join(config['methods'])}, "
        f"{config['trials']} case(s), seed {config['seed']}: {summary['rows']} of "
        f"{summary['trials_planned']} trial(s) written, {summary['errors']} raised.",
    ]
    for name in ("overrides", "grid", "distributions"):
        if config[name]:
            items = ", ".join(f"`{k}` = {v}" for k, v in config[name].items())
            lines.append(f"{name.capitalize()}: {items}.")
    lines += [
        "",
        "Errors of the guided laser axis over the guided holes: mean ± sd (p95). Clearance: the "
        "drill's smallest margin to the nail, mean (p5), negative when it hits. Rates over the "
        "holes of the trials that ran; *miss* is a guided hole whose drill does not pass.",
        "",
    ]
    head = ["method", "variant", "tracker", "trials", "refused", "raised"]
    head += [_HEADS[m] for m in METRICS]
    head += ["clearance mm (p5)", "passes", "sensor hit", "miss", "shots/case"]
    rows = []
    for g in summary["groups"]:
        rows.append(
            [
                *_who(g),
                str(g["trials"]),
                _pct(g["refusal_rate"]),
                str(g["errors"]),
                *(_stat(g[m]) for m in METRICS),
                _clearance(g["clearance_mm"]),
                _pct(g["drill_passes_rate"]),
                _pct(g["sensor_hit_rate"]),
                _pct(g["guided_miss_rate"]),
                _num(g["shots_per_case_mean"], ".2f"),
            ]
        )
    lines += _table(head, rows)
    reasons = [(g, r, n) for g in summary["groups"] for r, n in g["refusal_reasons"].items()]
    if reasons:
        lines += ["", "Refusals (numbers blanked):", ""]
        lines += _table(
            ["method", "variant", "tracker", "count", "reason"],
            [[*_who(g), str(n), r] for g, r, n in reasons],
        )
    raised = [(g, r, n) for g in summary["groups"] for r, n in g["error_messages"].items()]
    if raised:
        lines += ["", "Trials that raised:", ""]
        lines += _table(
            ["method", "variant", "tracker", "count", "error"],
            [[*_who(g), str(n), r.replace("|", "/")] for g, r, n in raised],
        )
    for key, table in summary["by_parameter"].items():
        lines += ["", f"## By `{key}`", ""]
        lines += _table(
            [key, "method", "variant", "tracker", "trials", "refused", "passes"]
            + [f"{_HEADS[m]} mean" for m in METRICS],
            [
                [str(t["value"]), *_who(t), str(t["trials"]), _pct(t["refusal_rate"])]
                + [_pct(t["drill_passes_rate"])]
                + [_num(t[m]) for m in METRICS]
                for t in table
            ],
        )
    if "error_budget" in summary:
        lines += _budget(summary["error_budget"])
    if plots:
        lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def _budget(budget: dict[str, Any]) -> list[str]:
    metric = budget["rank_by"]
    lines = ["", f"## Error budget (ranked by mean {metric})", ""]
    for r in budget["rankings"]:
        lines += [
            f"Method {r['method']}, tracker {r['tracker_profile']}: all sources off "
            f"{_num(r['all_off'])}, all on {_num(r['all_on'])}.",
            "",
        ]
        head = ["rank", "source alone", f"{metric} mean", "increase", "share", "passes"]
        head += ["clearance mm", "refused"]
        rows = [
            [
                str(s["rank"]),
                s["source"],
                _num(s["mean"]),
                _num(s["increase"], "+.3f"),
                _pct(s["share"]),
                _pct(s["drill_passes_rate"]),
                _num(s["clearance_mm_mean"]),
                _pct(s["refusal_rate"]),
            ]
            for s in r["sources"]
        ]
        lines += _table(head, rows) + [""]
    return lines
