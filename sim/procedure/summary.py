"""A run's report as the short table ``distalnav run`` prints."""

from __future__ import annotations


def _fmt(value, spec: str) -> str:
    width = int(spec.split(".")[0])
    return f"{'-':>{width}}" if value is None else format(value, spec)


def hole_table(report: dict) -> str:
    """Status line and one row per hole: errors (deg, mm), sensor hit, drill passes, clearance."""
    head = f"status: {report['status']}"
    if report.get("refusal_reason"):
        head += f" ({report['refusal_reason']})"
    head += f"; method {report['method']}, seed {report['seed']}, {report['fluoro_shots']} shot(s)"
    rows = [
        head,
        f"{'hole':<10} {'angle deg':>9} {'entry mm':>9} {'exit mm':>8} {'sensor':>7} "
        f"{'passes':>7} {'clear mm':>9}",
    ]
    for h in report["holes"]:
        rows.append(
            f"{h['name']:<10} {_fmt(h['angular_error_deg'], '9.3f')} "
            f"{_fmt(h['entry_error_mm'], '9.3f')} {_fmt(h['exit_error_mm'], '8.3f')} "
            f"{'hit' if h['sensor_hit'] else 'no':>7} {'yes' if h['drill_passes'] else 'no':>7} "
            f"{_fmt(h['clearance_mm'], '9.3f')}"
        )
    return "\n".join(rows)
