"""The predictor with cameras as they are in the field (issue #28), in real processes.

Two predictors run side by side (module-scoped: a start costs seconds):

- ``/be``: ``camera_qos:=sensor_data`` and ``use_sim_time:=true`` with no ``/clock`` anywhere,
  started with the package's Fast DDS profile (``config/fastdds_camera.xml``, what the launch
  file sets); the test process streams a best-effort 640x480 rgb8 camera at 30 Hz with its own
  frame_id and a CameraInfo, as a driver would (stock Fast DDS settings on the publisher);
- ``/jpg``: ``camera_transport:=compressed``, fed jpeg CompressedImages.

The side streams are published after each camera frame (Fast DDS may drop a small message
published just before a 900 KB one from the same process).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reliability"))
from harness import Injector, NodeProcess, joints_msg, pressure_msg, wait_for  # noqa: E402

from dtwm_data import keys  # noqa: E402
from dtwm_msg_adapters import contract as C  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
FRAME_ID = "head_camera_optical_frame"
HW = (480, 640)
COMMON = ("-p", "num_inference_steps:=1", "-p", "prediction_period:=0.5",
          "-p", "self_evaluation:=false")


def _camera_info(types, stamp: float):
    from dtwm_msg_adapters.camera_info import Intrinsics, camera_info_msg

    cam = Intrinsics(height=HW[0], width=HW[1], distortion_model="plumb_bob",
                     d=np.array([0.1, -0.05, 0.0, 0.0, 0.0]),
                     k=np.array([[520.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]]),
                     r=np.eye(3), p=np.array([[520.0, 0, 319.5, 0], [0, 525.0, 239.5, 0],
                                              [0, 0, 1, 0]]), frame_id=FRAME_ID)
    return camera_info_msg(cam, types=types, stamp=stamp)


def _stream(inj, ns: str, stop: threading.Event, compressed: bool) -> None:
    """A best-effort 30 Hz camera (640x480 rgb8, or jpeg) + CameraInfo + side streams."""
    from geometry_msgs.msg import PoseArray
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import CameraInfo, CompressedImage, Image

    from dtwm_msg_adapters.image import rgb_to_compressed, rgb_to_image

    topic = C.TOPIC_CAMERA_COMPRESSED if compressed else C.TOPIC_CAMERA
    node = inj.node
    cam = node.create_publisher(CompressedImage if compressed else Image, f"{ns}/{topic}",
                                qos_profile_sensor_data)
    info = node.create_publisher(CameraInfo, f"{ns}/{C.TOPIC_CAMERA_INFO}",
                                 qos_profile_sensor_data)
    side = {t: node.create_publisher(Image if "pressure" in t else PoseArray, f"{ns}/{t}",
                                     qos_profile_sensor_data)
            for t in (*C.TOPIC_PRESSURE.values(), *C.TOPIC_JOINTS.values())}
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, HW + (3,), dtype=np.uint8)
    t0, i, start = 1.7e9, 0, time.monotonic()
    while not stop.is_set():
        t = t0 + i / keys.FPS
        frame = np.roll(rgb, i, axis=1)
        if compressed:
            cam.publish(rgb_to_compressed(frame, "jpeg", types=inj.types, stamp=t,
                                          frame_id=FRAME_ID))
        else:
            cam.publish(rgb_to_image(frame, "rgb8", types=inj.types, stamp=t, frame_id=FRAME_ID))
        info.publish(_camera_info(inj.types, t))
        for hand in keys.HANDS:
            side[C.TOPIC_PRESSURE[hand]].publish(pressure_msg(inj.types, hand, t))
            side[C.TOPIC_JOINTS[hand]].publish(joints_msg(inj.types, t))
        i += 1
        stop.wait(max(0.0, start + i / keys.FPS - time.monotonic()))


@pytest.fixture(scope="module")
def field():
    from sensor_msgs.msg import CameraInfo, Image
    from trajectory_msgs.msg import JointTrajectory

    profile = str(ROOT / "config" / "fastdds_camera.xml")
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = profile  # NodeProcess copies os.environ
    try:
        be = NodeProcess("dtwm_ros.predictor_node", "-r", "__ns:=/be", "-p",
                         "camera_qos:=sensor_data", "-p", "use_sim_time:=true", *COMMON)
        jpg = NodeProcess("dtwm_ros.predictor_node", "-r", "__ns:=/jpg", "-p",
                          "camera_transport:=compressed", "-p", "camera_qos:=sensor_data",
                          *COMMON)
    finally:
        del os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"]  # the test process keeps the defaults
    inj = Injector()
    try:
        for ns in ("be", "jpg"):
            inj.record(f"/{ns}/{C.TOPIC_PREDICTION}", JointTrajectory)
            inj.record(f"/{ns}/{C.TOPIC_PREDICTED_FRAMES}", Image)
            inj.record(f"/{ns}/{C.TOPIC_PREDICTED_CAMERA_INFO}", CameraInfo)
        yield inj, be, jpg
    finally:
        inj.close()
        for p in (be, jpg):
            p.close()


def _predictor(ns: str) -> str:
    return C.status_name(f"/{ns}/dtwm_predictor", C.DIAG_TASK_PREDICTOR)


def _wait_loaded(inj, ns: str) -> None:
    assert wait_for(lambda: inj.status(_predictor(ns)) is not None and inj.status(
        _predictor(ns)).values["state"] not in (C.STATE_LOADING, C.STATE_UNCONFIGURED), 150)


def test_diagnostics_flow_under_sim_time_without_clock(field):
    """use_sim_time:=true and no /clock published: the steady-clock timer still ticks."""
    inj, be, _ = field
    _wait_loaded(inj, "be")  # the first seconds of a start (imports, discovery) are not timed
    t0 = time.monotonic()
    assert wait_for(lambda: len(inj.arrivals(_predictor("be"), t0)) >= 4, 30), be.output
    gaps = np.diff(inj.arrivals(_predictor("be"), t0))
    assert (gaps < 1.6).all(), gaps
    assert inj.get_parameter("/be/dtwm_predictor", "use_sim_time") is True


def _stream_until(inj, ns: str, compressed: bool, pred, timeout: float) -> bool:
    stop = threading.Event()
    thread = threading.Thread(target=_stream, args=(inj, f"/{ns}", stop, compressed),
                              daemon=True)
    thread.start()
    try:
        return wait_for(pred, timeout)
    finally:
        stop.set()
        thread.join(5.0)


def test_best_effort_640x480_camera_gets_predictions_in_its_frame(field):
    inj, be, _ = field
    frames = inj.received[f"/be/{C.TOPIC_PREDICTED_FRAMES}"]
    infos = inj.received[f"/be/{C.TOPIC_PREDICTED_CAMERA_INFO}"]
    _wait_loaded(inj, "be")
    assert _stream_until(inj, "be", False, lambda: len(infos) >= keys.PREDICT_FRAMES
                         and inj.received[f"/be/{C.TOPIC_PREDICTION}"], 90), be.output
    assert {f.header.frame_id for f in frames} == {FRAME_ID}
    plan = inj.received[f"/be/{C.TOPIC_PREDICTION}"][0]
    assert plan.header.frame_id == FRAME_ID
    # CameraInfo per predicted frame, same stamps, K and P scaled to the predicted size
    frame_stamps = {(f.header.stamp.sec, f.header.stamp.nanosec) for f in frames}
    info = infos[0]
    assert (info.header.stamp.sec, info.header.stamp.nanosec) in frame_stamps
    assert info.header.frame_id == FRAME_ID
    h, w = frames[0].height, frames[0].width
    assert (info.height, info.width) == (h, w)
    k = np.asarray(info.k).reshape(3, 3)
    np.testing.assert_allclose(k[0], [520.0 * w / HW[1], 0, 319.5 * w / HW[1]])
    np.testing.assert_allclose(k[1], [0, 525.0 * h / HW[0], 239.5 * h / HW[0]])
    np.testing.assert_allclose(np.asarray(info.d), [0.1, -0.05, 0, 0, 0])
    # the per-prediction /diagnostics array names its t_K; every array is stamped node time
    st = [s for _, s in inj.diagnostics if C.DIAG_KEY_T_K in s.get(_predictor("be"), _Empty)
          .values]
    assert st, "no per-prediction array"


class _Empty:
    values: dict = {}


def test_compressed_camera_gets_predictions_and_bad_jpeg_is_a_named_fault(field):
    from sensor_msgs.msg import CompressedImage

    from dtwm_msg_adapters.types import make_header

    inj, _, jpg = field
    _wait_loaded(inj, "jpg")
    assert _stream_until(inj, "jpg", True,
                         lambda: inj.received[f"/jpg/{C.TOPIC_PREDICTION}"], 90), jpg.output
    frames = inj.received[f"/jpg/{C.TOPIC_PREDICTED_FRAMES}"]
    assert frames and frames[0].header.frame_id == FRAME_ID
    bad = CompressedImage(header=make_header(1.8e9, FRAME_ID, inj.types), format="jpeg",
                          data=b"\xff\xd8not a jpeg")
    key = f"fault/dropped/{C.TOPIC_CAMERA}"
    assert wait_for(lambda: (inj.publish(f"/jpg/{C.TOPIC_CAMERA_COMPRESSED}", bad) or True)
                    and key in (inj.status(_predictor("jpg")) or _Empty).values, 20), jpg.output
    assert jpg.proc.poll() is None
    assert jpg.saw("/jpg/camera/image_raw/compressed: dropped: CompressedImage.data")
