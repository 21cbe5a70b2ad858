"""Rendered shots more than one test file checks: made once per test process."""

import pytest


@pytest.fixture(scope="session")
def adversarial_shots():
    """One shot of each adversarial kind (``sim.cases.adversarial_cases``, seed 2)."""
    from sim.cases import adversarial_cases

    return adversarial_cases(seed=2, per_kind=1)
