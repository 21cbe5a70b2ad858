"""Experiments on the twin: the recovery experiments (``recovery``, ``distalnav experiment``),
the tracking and rig-bias analyses, the benchmarks (``bench``, ``bench_loop``), the results page
(``results_doc``) and the sweep configs (``*.toml``, run by ``sim.sweep``)."""
