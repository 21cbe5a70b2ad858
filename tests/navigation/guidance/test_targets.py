import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from navigation.geometry import Axis, angle_between, invert, make_transform, point_to_axis_distance
from navigation.guidance import bone_marker_from_xray, targets_from_recovery
from navigation.recovery import HoleEstimate, Recovery


def _pose(seed):
    rng = np.random.default_rng(seed)
    return make_transform(Rotation.random(random_state=seed).as_matrix(), rng.normal(0, 300, 3))


def test_axis_round_trips_through_the_chain():
    tracker_from_bone, tracker_from_carm, carm_from_xray = _pose(1), _pose(2), _pose(3)
    axis_xray = Axis([10.0, -5.0, 600.0], [0.1, 0.2, 1.0])
    recovery = Recovery("model", "ok", (HoleEstimate("distal_1", axis_xray, {"chi": 1.0}),))
    pose = bone_marker_from_xray(tracker_from_bone, tracker_from_carm, carm_from_xray)
    (target,) = targets_from_recovery(recovery, pose)
    # back into the tracker frame both ways: through the bone marker, and through the C-arm
    via_bone = target.axis_bone_marker.transformed(tracker_from_bone)
    via_carm = axis_xray.transformed(tracker_from_carm @ carm_from_xray)
    assert angle_between(via_bone, via_carm) < 1e-12
    assert point_to_axis_distance(via_carm.point_mm, via_bone) < 1e-9
    assert target.quality == {"chi": 1.0}
    assert np.allclose(invert(invert(pose)), pose)


def test_a_refused_recovery_gives_no_targets():
    with pytest.raises(ValueError, match="nail not in view"):
        targets_from_recovery(Recovery.refused("model", "nail not in view"), np.eye(4))
