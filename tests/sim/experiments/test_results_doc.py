import json

import pytest

from models.config import ConfigError
from sim.experiments.results_doc import bench_section, splice, sweep_section, update

DOC = "# Results\n\nhand-written text\n"


def test_a_new_section_is_appended_and_the_rest_kept():
    out = splice(DOC, "a", "table one")
    assert out.startswith(DOC.strip()) and "table one" in out
    assert out.count("<!-- results:a -->") == 1


def test_regenerating_replaces_only_its_section():
    doc = splice(splice(DOC, "a", "old a"), "b", "b stays")
    again = splice(doc, "a", "new a")
    assert "new a" in again and "old a" not in again and "b stays" in again
    assert again.count("<!-- /results:a -->") == 1


def test_update_from_a_sweep_folder_and_a_bench_file(tmp_path):
    sweep = tmp_path / "smoke"
    sweep.mkdir()
    (sweep / "summary.md").write_text(
        "# Sweep `smoke`\n\n| a |\n| --- |\n| 1 |\n\n## Plots\n![x](x.png)\n"
    )
    config = {"name": "smoke", "trials": 4, "methods": ["model", "oracle"]}
    (sweep / "sweep.json").write_text(json.dumps({"config": config}))
    (sweep / "summary.json").write_text(json.dumps({"trials_planned": 8, "rows": 8}))
    bench = tmp_path / "bench.json"
    bench.write_text(json.dumps({"drr_1024_median_ms": 43.91, "drr_repeats": 30}))
    doc = tmp_path / "results.md"
    doc.write_text(DOC)
    text = update(doc, [sweep], [bench]).read_text()
    assert "### Sweep `smoke`" in text and "![x]" not in text
    assert "| `drr_1024_median_ms` | 43.91 |" in text and "hand-written text" in text
    assert bench_section(bench)[0] == "bench-bench"
    assert "--config sim/experiments/smoke.toml --trials 4 --out" in text  # cases, not 4 x 2
    assert "Partial" not in text


def _sweep(folder, planned: int, rows: int):
    folder.mkdir()
    (folder / "summary.md").write_text("# Sweep `smoke`\n\n| a |\n| --- |\n| 1 |\n")
    config = {"name": "smoke", "trials": planned, "methods": ["oracle"]}
    (folder / "sweep.json").write_text(json.dumps({"config": config}))
    (folder / "summary.json").write_text(json.dumps({"trials_planned": planned, "rows": rows}))
    return folder


def test_an_interrupted_sweep_is_marked_partial_with_its_resume(tmp_path):
    _, body = sweep_section(_sweep(tmp_path / "smoke", planned=8, rows=3))
    assert body.startswith("**Partial: 3 of 8 trials**")
    assert "--trials 8 --method oracle --out" in body and "--resume" in body


@pytest.mark.parametrize("what", ["missing sweep", "bad bench", "bench list"])
def test_bad_inputs_are_refused_by_name_and_the_page_is_left_alone(tmp_path, what):
    doc = tmp_path / "results.md"
    doc.write_text(DOC)
    good = _sweep(tmp_path / "good", planned=1, rows=1)
    bench = tmp_path / "bench.json"
    bench.write_text({"bad bench": "{not json", "bench list": "[1, 2]"}.get(what, "{}"))
    sweeps = [good, tmp_path / "nowhere"] if what == "missing sweep" else [good]
    with pytest.raises(ConfigError, match=r"nowhere|bench\.json"):
        update(doc, sweeps, [bench])
    assert doc.read_text() == DOC
