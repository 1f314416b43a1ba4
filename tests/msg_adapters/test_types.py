"""Stamps, levels, the error type and the backend namespaces."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from dtwm_msg_adapters import types as T


def test_ns_stamps_are_exact(types):
    for ns in (0, 1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789, -1, -1_500_000_000):
        stamp = T.ns_to_stamp(ns, types)
        assert 0 <= stamp.nanosec < T.NS_PER_S
        assert T.stamp_to_ns(stamp) == ns


def test_sec_to_stamp_rounds_to_the_nearest_nanosecond(types):
    s = T.sec_to_stamp(12.000000001, types)
    assert (s.sec, s.nanosec) == (12, 1)
    s = T.sec_to_stamp(0.9999999999, types)  # carries into the seconds
    assert (s.sec, s.nanosec) == (1, 0)
    s = T.sec_to_stamp(-0.25, types)
    assert (s.sec, s.nanosec) == (-1, 750_000_000)
    with pytest.raises(ValueError, match="finite"):
        T.sec_to_stamp(float("nan"), types)
    with pytest.raises(ValueError, match="int32"):
        T.ns_to_stamp(2**31 * T.NS_PER_S, types)


def test_float_stamp_float_is_identity_at_epoch_scale(types):
    rng = np.random.default_rng(3)
    for x in 1.6e9 + rng.random(2000) * 1e8:
        assert T.stamp_to_sec(T.sec_to_stamp(float(x), types)) == float(x)
    frame = 1700000000.0 + 17 / 30  # a corpus ts
    assert T.stamp_to_sec(T.sec_to_stamp(frame, types)) == frame


def test_header_accepts_time_like_and_float(types):
    h = T.make_header(T.ns_to_stamp(5, types), "x", types)
    assert T.stamp_to_ns(h) == 5 and h.frame_id == "x"
    assert T.stamp_to_sec(T.make_header(2.5, "y", types)) == 2.5


def test_levels_per_backend():
    assert T.ros_types().level("warn") == b"\x01"
    assert T.rosbags_types().level("error") == 2
    from diagnostic_msgs.msg import DiagnosticStatus
    assert T.ros_types().level("ok") == DiagnosticStatus.OK
    assert T.level_value(b"\x02") == 2 and T.level_value(3) == 3
    with pytest.raises(T.MessageError, match="DiagnosticStatus.level"):
        T.level_value(b"\x01\x02")


def test_message_error():
    err = T.MessageError("Image.step", "too small")
    assert isinstance(err, ValueError) and str(err) == "Image.step: too small"
    assert (err.field, err.reason) == ("Image.step", "too small")


def test_make_sets_float64_arrays(types):
    pt = types.make(types.JointTrajectoryPoint,
                    arrays={"positions": np.array([1.0, np.nan]), "velocities": np.empty(0),
                            "accelerations": np.empty(0), "effort": np.empty(0)},
                    time_from_start=T.ns_to_duration(7, types))
    got = T.as_float64(pt.positions)
    assert got.shape == (2,) and got[0] == 1.0 and np.isnan(got[1])


def test_importing_the_adapters_does_not_import_rclpy():
    code = ("import sys; import dtwm_msg_adapters.image, dtwm_msg_adapters.pressure, "
            "dtwm_msg_adapters.joints, dtwm_msg_adapters.diagnostics, "
            "dtwm_msg_adapters.prediction, dtwm_msg_adapters.types, dtwm_data.window; "
            "assert 'rclpy' not in sys.modules, 'rclpy imported'; "
            "assert 'sensor_msgs' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
