import json

from sim.experiments.results_doc import bench_section, splice, update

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
    (sweep / "sweep.json").write_text(json.dumps({"config": {"name": "smoke"}}))
    bench = tmp_path / "bench.json"
    bench.write_text(json.dumps({"drr_1024_median_ms": 43.91, "drr_repeats": 30}))
    doc = tmp_path / "results.md"
    doc.write_text(DOC)
    text = update(doc, [sweep], [bench]).read_text()
    assert "### Sweep `smoke`" in text and "![x]" not in text
    assert "| `drr_1024_median_ms` | 43.91 |" in text and "hand-written text" in text
    assert bench_section(bench)[0] == "bench-bench"
