"""The twin's C-arm reports each shot's geometry as a C-arm's DICOM header would."""

from __future__ import annotations

import pytest

from models.scenario import load_scenario
from sim.procedure.twin import Twin


def test_a_shot_reports_the_geometry_and_the_positioner_s_angles_of_its_moment():
    """The default right femur in true lateral: the detector on the patient's right, DICOM's
    primary angle -90 (RAO 90), secondary 0; after the orbital turns 10 deg, the secondary
    follows the beam (the servo settles within a tenth of a degree)."""
    twin = Twin(load_scenario())
    carm = twin.scene.parts.carm
    before = twin.imager.acquire().exposure
    assert before["primary_angle_deg"] == pytest.approx(-90.0, abs=1e-6)
    assert before["secondary_angle_deg"] == pytest.approx(0.0, abs=1e-6)
    assert before["sid_mm"] == carm.source_to_image_mm
    assert before["sod_mm"] == carm.source_to_isocentre_mm
    assert before["pixel_spacing_mm"] == carm.pixel_pitch_mm
    assert "kvp" not in before  # the ideal physics has one energy, no tube spectrum
    twin.turn_carm(0.0, 10.0)
    after = twin.imager.technique()
    assert after["secondary_angle_deg"] == pytest.approx(10.0, abs=0.1)
    assert after["primary_angle_deg"] == pytest.approx(-90.0, abs=0.1)
