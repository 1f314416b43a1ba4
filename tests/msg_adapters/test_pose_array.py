"""PoseArray <-> (21, 3) joints or "not detected"."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters import joints as ja
from dtwm_msg_adapters.types import MessageError, stamp_to_sec


def _joints(seed=0):
    return np.random.default_rng(seed).uniform(-0.3, 0.8, (21, 3))


def test_round_trip_exact(types, wire):
    j = _joints()
    msg = ja.joints_to_pose_array(j, types=types, stamp=1700000000.5)
    assert msg.header.frame_id == C.CAMERA_FRAME_ID and len(msg.poses) == 21
    assert msg.poses[0].orientation.w == 1.0
    for decoded in [msg, *wire(msg)]:
        got = ja.read_joints(decoded)
        assert got.detected and got.reason == ""
        assert got.joints.dtype == np.float64
        np.testing.assert_array_equal(got.joints, j)  # wrist first, order kept
        assert stamp_to_sec(decoded.header.stamp) == 1700000000.5


def test_none_and_non_finite_build_an_empty_array(types, wire):
    for value in (None, np.full((21, 3), np.nan)):
        msg = ja.joints_to_pose_array(value, types=types)
        assert len(msg.poses) == 0
        for decoded in [msg, *wire(msg)]:
            assert ja.pose_array_to_joints(decoded) is None
            assert ja.read_joints(decoded).reason == ja.EMPTY


def _pose_array(points):
    poses = [SimpleNamespace(position=SimpleNamespace(x=x, y=y, z=z)) for x, y, z in points]
    return SimpleNamespace(poses=poses)


@pytest.mark.parametrize("value, reason", [
    (np.nan, ja.NON_FINITE), (np.inf, ja.NON_FINITE), (2000.0, ja.OUT_OF_RANGE),
])
def test_invalid_joint_values_count_as_not_detected(value, reason):
    j = _joints()
    j[7, 1] = value
    got = ja.read_joints(_pose_array(j))
    assert got.joints is None and not got.detected and got.reason == reason


def test_all_zero_is_not_detected():
    got = ja.read_joints(_pose_array(np.zeros((21, 3))))
    assert got.joints is None and got.reason == ja.ALL_ZERO


def test_wrong_pose_count_is_malformed():
    with pytest.raises(MessageError, match=r"^PoseArray\.poses: 5 poses, expected 21"):
        ja.read_joints(_pose_array(_joints()[:5]))
    with pytest.raises(MessageError, match="PoseArray.poses: 22 poses"):
        ja.pose_array_to_joints(_pose_array(np.vstack([_joints(), _joints()[:1]])))


def test_builder_rejects_wrong_shape(types):
    with pytest.raises(ValueError, match=r"joints must be \(21, 3\)"):
        ja.joints_to_pose_array(np.zeros((5, 3)), types=types)
