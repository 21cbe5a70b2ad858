"""What the recovery tests share: the blur the C-arm calibration measures on the twin whose
shots they recover (the default scenario's C-arm and image chain, no distortion, as the cases)."""

import pytest


@pytest.fixture(scope="session")
def blur_px() -> float:
    from models.scenario import load_scenario
    from sim.cases import no_distortion
    from sim.procedure.setup import measured_blur_px

    return measured_blur_px(no_distortion(load_scenario()))
