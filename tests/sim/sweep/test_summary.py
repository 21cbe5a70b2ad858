"""The summary's figures and the error budget's ranking, from rows made up for the test."""

from __future__ import annotations

import json

import pytest

from sim.sweep.config import load_sweep_config
from sim.sweep.markdown import render
from sim.sweep.plots import write_plots
from sim.sweep.summary import stats, summarize
from sim.sweep.trials import plan


def _hole(angle: float | None, passes: bool = True) -> dict:
    return {
        "name": "distal_1",
        "angular_error_deg": angle,
        "entry_error_mm": None if angle is None else 2 * angle,
        "exit_error_mm": None if angle is None else 3 * angle,
        "sensor_hit": angle is not None,
        "drill_passes": passes,
        "clearance_mm": 0.1,
        "align_s": 1.0,
    }


def _row(spec, angle: float | None, status: str = "guided", error: str | None = None) -> dict:
    return {
        "trial": spec.index,
        "case": spec.case,
        "method": spec.method,
        "variant": spec.variant,
        "tracker_profile": "polaris_vega",
        "status": None if error else status,
        "refusal_reason": "chi 1.7 > 1.6" if status == "refused" else None,
        "fluoro_shots": None if error else 1,
        "holes": None if error else [_hole(angle, passes=angle is not None and angle < 0.5)],
        "error": error,
        **{f"param.{k}": v for k, v in spec.params},
    }


def test_stats():
    s = stats([1.0, 2.0, 3.0, None])
    assert s["n"] == 3 and s["mean"] == 2.0 and s["sd"] == 1.0 and s["max"] == 3.0
    assert s["p95"] == pytest.approx(2.9)
    assert stats([])["mean"] is None


def test_group_figures_and_rates(make_config):
    config = load_sweep_config(make_config(trials=5))
    specs = list(plan(config))
    rows = [
        _row(specs[0], 0.2),
        _row(specs[1], 0.4),
        _row(specs[2], 0.9),  # guided, but the drill misses
        _row(specs[3], None, status="refused"),
        _row(specs[4], None, error="RuntimeError: boom"),
    ]
    summary = summarize(rows, config, planned=5)
    (g,) = summary["groups"]
    assert (g["trials"], g["errors"], g["refused"]) == (5, 1, 1)
    assert g["refusal_rate"] == 0.25
    assert g["angular_error_deg"]["n"] == 3
    assert g["angular_error_deg"]["mean"] == pytest.approx(0.5)
    assert g["exit_error_mm"]["mean"] == pytest.approx(1.5)
    assert g["drill_passes_rate"] == 0.5  # 2 of the 4 holes of trials that ran
    assert g["sensor_hit_rate"] == 0.75
    assert g["guided_miss_rate"] == pytest.approx(1 / 3)
    assert g["refusal_reasons"] == {"chi # > #": 1}
    assert g["error_messages"] == {"RuntimeError: boom": 1}
    json.dumps(summary)
    text = render(summary)
    assert "| oracle | - | polaris_vega | 5 | 25 % | 1 |" in text
    assert "chi # > #" in text


def test_the_error_budget_ranks_the_sources(make_config, tmp_path):
    extra = '[error_budget]\nenabled = true\n[distributions]\n"nail.deformation.lateral_mm" = '
    extra += "{ uniform = [-6.0, -3.0] }\n"
    config = load_sweep_config(make_config(trials=2, extra=extra))
    added = {"tracking": 0.3, "calibration": 0.1, "deformation": 0.05, "surgeon": 0.0}
    rows = []
    for spec in plan(config):
        source = spec.variant.removeprefix("only_")
        angle = 0.1 + added.get(source, 0.02)
        if spec.variant == "all_off":
            angle = 0.1
        elif spec.variant == "all_on":
            angle = 0.6
        rows.append(_row(spec, angle))
    summary = summarize(rows, config, planned=len(rows))
    budget = summary["error_budget"]
    assert budget["rank_by"] == "exit_error_mm"
    (ranking,) = budget["rankings"]
    order = [s["source"] for s in ranking["sources"]]
    assert order[:3] == ["tracking", "calibration", "deformation"]
    assert order[-1] == "surgeon"
    top = ranking["sources"][0]
    assert top["rank"] == 1 and top["increase"] == pytest.approx(0.9)  # 3 x the angle's 0.3
    assert sum(s["share"] for s in ranking["sources"]) == pytest.approx(1.0)
    assert ranking["all_off"] == pytest.approx(0.3) and ranking["all_on"] == pytest.approx(1.8)
    assert "## Error budget (ranked by mean exit_error_mm)" in render(summary)
    plots = write_plots(rows, config, summary, tmp_path)
    assert {p.name for p in plots} == {
        "errors_histogram.png",
        "errors_vs_nail_deformation_lateral_mm.png",
        "error_budget.png",
    }
