"""Opening real devices from their specs: the right backend, or an error naming the flag."""

from __future__ import annotations

import pytest

from hardware.carm import DicomFolderImager
from hardware.clock import MonotonicClock
from hardware.devices import open_carm, open_robot, open_tracker
from hardware.serial_robot.driver import SerialRobot
from models.catalogue import load_part


def test_each_spec_opens_its_backend(tmp_path):
    clock = MonotonicClock()
    assert isinstance(open_carm(f"dicom:{tmp_path}", clock), DicomFolderImager)
    assert isinstance(
        open_robot("serial:/dev/null", load_part("robots", "bartlab_4dof")), SerialRobot
    )


@pytest.mark.parametrize(
    ("opener", "spec", "flag"),
    [
        (lambda s: open_carm(s, MonotonicClock()), "film:1", "--carm"),
        (lambda s: open_carm(s, MonotonicClock()), "dicom:", "--carm"),
        (lambda s: open_tracker(s, {}, MonotonicClock()), "usb:0", "--tracker"),
        (lambda s: open_robot(s, load_part("robots", "bartlab_4dof")), "usb:1", "--robot"),
    ],
)
def test_another_spec_is_refused_naming_the_flag(opener, spec, flag):
    with pytest.raises(ValueError, match=f"{flag} '{spec}': expected"):
        opener(spec)
