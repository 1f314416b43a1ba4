"""One prediction's messages are all built before any is published; the frame pacer."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_msg_adapters.contact import HandContact
from dtwm_msg_adapters.types import ros_types, stamp_to_ns
from dtwm_ros.outputs import FramePacer, build_outputs


def _result(t_k: float, n: int = keys.PREDICT_FRAMES):
    window = SimpleNamespace(
        t_K=t_k, period=1 / 30, frames=np.zeros((13, 48, 64, 3), np.uint8),
        joints=np.full((13, 2, 21, 3), np.nan), joints_valid=np.zeros((13, 2), bool),
        pressure_missing=np.zeros((13, 2), bool), joints_missing=np.zeros((13, 2), bool),
        pressure_quality=np.zeros((13, 2), np.uint8), stamps=np.arange(13) / 30)
    contacts = (HandContact("left", True, 3.0, 0.1, 0.2, 0.5, 0.25), HandContact.unknown("right"))
    return SimpleNamespace(window=window, frames=np.zeros((n, 32, 32, 3), np.uint8),
                           contacts=contacts, release_errors={})


def test_every_message_of_a_prediction_is_built():
    batch = build_outputs(_result(1700000000.0), ros_types())
    assert len(batch.frames) == len(batch.frame_overlays) == keys.PREDICT_FRAMES
    t_k = stamp_to_ns(batch.planner.header.stamp)
    assert t_k == 1_700_000_000_000_000_000
    assert [stamp_to_ns(f.header.stamp) - t_k for f in batch.frames[:2]] == [33333333, 66666667]
    assert batch.prediction.contact("left").release_probability == 0.5
    assert batch.prediction.contact("right").in_contact is False  # unknown reads as no contact
    assert np.isnan(batch.prediction.contact("right").force)


def test_a_stamp_past_2038_fails_before_anything_is_published():
    # t_K fits int32 seconds, frame 36 does not: the old node had sent 25 frames by then.
    with pytest.raises(ValueError, match="does not fit builtin_interfaces/Time"):
        build_outputs(_result(2**31 - 1.0), ros_types())


def test_pacer_releases_one_period_apart_and_a_newer_schedule_wins():
    pacer = FramePacer()
    got, done = [], threading.Event()
    try:
        pacer.schedule(lambda i: got.append(("old", i, time.monotonic())), 100, 0.05)
        assert _until(lambda: len(got) >= 2, 3)
        pacer.schedule(lambda i: (got.append(("new", i, time.monotonic())),
                                  i == 3 and done.set()), 4, 0.05)
        assert done.wait(5)
    finally:
        pacer.stop()
    kinds = [g[0] for g in got]
    first_new = kinds.index("new")
    assert kinds[first_new:] == ["new"] * 4  # nothing of the old schedule after the new one
    assert kinds.count("old") < 100
    new = [g for g in got if g[0] == "new"]
    assert [g[1] for g in new] == [0, 1, 2, 3]
    assert (np.diff([g[2] for g in new]) > 0.03).all()  # paced, not a burst


def _until(pred, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not pred():
        time.sleep(0.01)
    return pred()


def test_outputs_carry_the_camera_frame_and_a_scaled_camera_info():
    from dtwm_msg_adapters import contract as C
    from dtwm_msg_adapters.camera_info import Intrinsics

    types = ros_types()
    assert build_outputs(_result(5.0), types).camera_infos == []  # no CameraInfo received
    assert {f.header.frame_id for f in build_outputs(_result(5.0), types).frames} == {
        C.CAMERA_FRAME_ID}  # the fallback
    cam = Intrinsics(height=480, width=640, distortion_model="plumb_bob",
                     d=np.array([0.1, 0.0, 0.0, 0.0, 0.2]),
                     k=np.array([[500.0, 0, 320], [0, 400.0, 240], [0, 0, 1]]), r=np.eye(3),
                     p=np.array([[500.0, 0, 320, 10], [0, 400.0, 240, 0], [0, 0, 1, 0]]),
                     frame_id="cam_optical")
    batch = build_outputs(_result(5.0), types, frame_id="cam_optical", intrinsics=cam)
    frames = [*batch.frames, *(m for ms in batch.frame_overlays for m in ms),
              *batch.camera_overlay, batch.planner]
    assert {m.header.frame_id for m in frames} == {"cam_optical"}
    assert len(batch.camera_infos) == len(batch.frames)
    for info, frame in zip(batch.camera_infos, batch.frames):
        assert info.header.stamp == frame.header.stamp
        assert (info.height, info.width) == (32, 32)  # the predicted frames' size
    k = np.asarray(batch.camera_infos[0].k).reshape(3, 3)
    np.testing.assert_allclose(k, [[25.0, 0, 16.0], [0, 80 / 3, 16.0], [0, 0, 1]])
    p = np.asarray(batch.camera_infos[0].p).reshape(3, 4)
    np.testing.assert_allclose(p[0], [25.0, 0, 16.0, 0.5])  # Tx scales with x
    np.testing.assert_allclose(np.asarray(batch.camera_infos[0].d), cam.d)
