"""``distalnav bench recovery``: the figures it writes."""

from sim.experiments.bench import BENCHES, bench_recovery


def test_recovery_bench_writes_both_medians():
    assert BENCHES["recovery"] is bench_recovery
    figures = bench_recovery(shots=1, repeats=1)
    for method in ("model", "frontoparallel"):
        assert figures[f"recovery_{method}_median_ms"] > 0.0
        assert figures[f"recovery_{method}_answered"] in (0, 1)
