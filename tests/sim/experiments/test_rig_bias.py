"""The rendered rig's static bias (slow: renders some 100 stereo frames).

Before the supersampled LED windows and the carrier fix (docs/results.md) the LED centres carried
0.067 px of bias against 0.009 px of noise and the bone-frame target was 2.1-2.2 mm off.
"""

import pytest

from sim.experiments.rig_bias import led_centre_bias, marker_biases


@pytest.mark.slow
def test_the_led_centres_carry_no_more_bias_than_noise():
    figures = led_centre_bias(poses=6, renders=4)
    assert figures["led_views"] >= 12
    assert figures["bias_rms_px"] < 0.015
    assert figures["bias_rms_px"] < 2 * figures["noise_rms_px"]


@pytest.mark.slow
def test_the_markers_biases_leave_the_target_within_half_a_millimetre():
    figures = marker_biases(frames=6)
    for owner in ("bone", "carm", "robot"):
        assert figures[owner]["frames"] == 6
    # the C-arm marker's lever to the nail is 531 mm: 0.05 deg there is 0.5 mm at the holes
    assert max(figures["carm"]["holes_moved_mm"].values()) < 0.5
    assert set(figures["target_in_bone_frame_mm"]) == {"distal_1", "distal_2"}
    assert max(figures["target_in_bone_frame_mm"].values()) < 0.5
