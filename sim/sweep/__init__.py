"""Accuracy sweeps over a base scenario (``distalnav sweep``).

``config`` parses the TOML sweep file, ``overrides`` applies dotted scenario keys, ``trials``
derives each trial's case, method, variant and seeds, ``executors`` runs them on a process pool
or a Dask cluster, ``worker`` turns one into a row, ``store`` writes the rows to
``DIR/trials.parquet``, ``runner`` ties these together, ``summary``, ``markdown``, ``plots`` and
``report`` write ``summary.json``, ``summary.md`` and the PNGs, and ``cli`` adds the subcommand.
"""
