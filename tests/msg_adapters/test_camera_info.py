"""CameraInfo <-> Intrinsics and the scaling rule of a resized image; both backends."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_msg_adapters.camera_info import Intrinsics, camera_info_msg, read_camera_info, scaled
from dtwm_msg_adapters.types import MessageError, ros_types, rosbags_types

CAM = Intrinsics(height=480, width=640, distortion_model="plumb_bob", d=np.arange(5) / 10,
                 k=np.array([[500.0, 0, 319.5], [0, 510.0, 239.5], [0, 0, 1]]), r=np.eye(3),
                 p=np.array([[500.0, 0, 319.5, 0], [0, 510.0, 239.5, 0], [0, 0, 1, 0]]),
                 frame_id="cam")


@pytest.fixture(params=["rclpy", "rosbags"])
def types(request):
    if request.param == "rclpy":
        pytest.importorskip("rclpy")
        return ros_types()
    return rosbags_types()


def test_round_trip_and_scaling(types):
    msg = camera_info_msg(CAM, types=types, stamp=12.25)
    back = read_camera_info(msg)
    assert (back.height, back.width, back.frame_id, back.distortion_model) == (
        480, 640, "cam", "plumb_bob")
    np.testing.assert_array_equal(back.k, CAM.k)
    np.testing.assert_array_equal(back.d, CAM.d)
    half = scaled(back, (240, 320))
    np.testing.assert_allclose(half.k, [[250.0, 0, 159.75], [0, 255.0, 119.75], [0, 0, 1]])
    np.testing.assert_array_equal(half.r, CAM.r)
    small = camera_info_msg(scaled(back, (144, 192)), types=types, stamp=1.0, frame_id="other")
    assert (small.height, small.width, small.header.frame_id) == (144, 192, "other")
    assert (small.binning_x, small.binning_y, small.roi.width) == (0, 0, 0)


def test_a_zero_size_takes_the_image_size_and_bad_fields_are_named(types):
    msg = camera_info_msg(CAM, types=types, stamp=1.0)
    msg.height = msg.width = 0
    with pytest.raises(MessageError, match="CameraInfo.height"):
        read_camera_info(msg)
    assert read_camera_info(msg, image_hw=(480, 640)).width == 640
    uncalibrated = camera_info_msg(
        Intrinsics(**{**CAM.__dict__, "k": np.zeros((3, 3))}), types=types, stamp=1.0)
    with pytest.raises(MessageError, match="CameraInfo.k"):
        read_camera_info(uncalibrated)
