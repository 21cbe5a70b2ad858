"""The default run's per-hole errors pinned to 1e-6, per numeric fingerprint of the machine.

A seeded run repeats bit for bit on one machine; on another CPU navigation's BLAS kernels and
OpenCV's SIMD path round differently and the ``model`` fit's answer moves by a few hundredths of
a degree (``sim.experiments.reproducibility``; docs/results.md).  So the figures are pinned per
fingerprint, and a machine whose fingerprint has no pins fails with the row to add: a
CPU-dependent answer is never silent.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim.experiments.reproducibility import default_run_figures, numeric_fingerprint

PINS = json.loads((Path(__file__).parent / "default_run_pins.json").read_text())
TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def figures():
    return default_run_figures()


def test_the_default_run_gives_its_pinned_errors_on_this_machine(figures):
    fingerprint = numeric_fingerprint()
    row = json.dumps({fingerprint: figures}, indent=1)
    assert fingerprint in PINS, (
        f"no pinned figures for this machine's arithmetic ({fingerprint}); known: "
        f"{', '.join(PINS)}.  If the spread against them is what docs/results.md says, add to "
        f"tests/sim/procedure/default_run_pins.json the row that "
        f"`python -m sim.experiments.reproducibility` prints:\n{row}"
    )
    pinned = PINS[fingerprint]
    assert set(figures) == set(pinned)
    for hole, errors in pinned.items():
        for name, value in errors.items():
            assert figures[hole][name] == pytest.approx(value, abs=TOLERANCE), (hole, name, row)


def test_the_pins_of_other_machines_lie_within_the_documented_spread():
    """The known machines' answers differ, but only by the fit's path dependence: within
    0.1 deg and 0.1 mm of each other, all well inside the run's accuracy goals."""
    for hole in ("distal_1", "distal_2"):
        for name in ("angular_error_deg", "entry_error_mm", "exit_error_mm"):
            values = [pins[hole][name] for pins in PINS.values()]
            assert max(values) - min(values) < 0.1, (hole, name, values)
            assert max(values) < 0.3, (hole, name, values)
