"""The rendered rig's static bias (slow: renders some 100 stereo frames)."""

import pytest

from sim.experiments.rig_bias import led_centre_bias, marker_biases


@pytest.mark.slow
def test_the_led_centres_bias_is_what_frames_cannot_average():
    figures = led_centre_bias(poses=6, renders=4)
    assert figures["led_views"] >= 12
    assert figures["bias_rms_px"] > 3 * figures["noise_rms_px"]


@pytest.mark.slow
def test_marker_biases_reach_the_holes():
    figures = marker_biases(frames=6)
    for owner in ("bone", "carm", "robot"):
        assert figures[owner]["frames"] == 6
    # the C-arm marker's bias, over its lever to the nail, moves the holes by millimetres
    assert min(figures["carm"]["holes_moved_mm"].values()) > 0.5
    assert set(figures["target_in_bone_frame_mm"]) == {"distal_1", "distal_2"}
