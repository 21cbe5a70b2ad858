"""Rendered shots and scenarios more than one test file uses: made once per test process."""

import pytest


@pytest.fixture(scope="session")
def with_nail():
    """``with_nail(name)``: the default scenario with nail design ``name`` and the catalogue's
    drill that carries the nail's bit."""
    from dataclasses import replace

    from models import catalogue
    from models.scenario import load_scenario

    drill_for_bit = {
        catalogue.load_part("drills", d).bit_diameter_mm: d for d in catalogue.names("drills")
    }

    def scenario(name: str):
        base = load_scenario()
        bit = catalogue.load_part("nails", name).drill_diameter_mm
        return replace(
            base,
            nail=replace(base.nail, design=name),
            drill=replace(base.drill, model=drill_for_bit[bit]),
        )

    return scenario
