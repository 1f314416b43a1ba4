"""The node's input callbacks on a stand-in node (no DDS): a refused task is logged at most
every 10 s and counted in the diagnostics."""

from __future__ import annotations

from types import SimpleNamespace

from dtwm_data import keys
from dtwm_data.window import StreamWindow, WindowConfig
from dtwm_msg_adapters import contract as C
from dtwm_ros import wiring as W
from dtwm_ros.health import Health
from dtwm_ros.predictor_node import PredictorNode


class StandIn:
    """What ``on_task`` touches of a PredictorNode, with PredictorNode's own ``log_limited``."""

    log_limited = PredictorNode.log_limited

    def __init__(self):
        self.window = StreamWindow(WindowConfig(task="pick up the cup"))
        self.task_from_topic = False
        self.resolved_topics = {C.TOPIC_TASK: "/robot1/task"}
        self._log_times: dict[str, float] = {}
        self.logged: list[str] = []

    def get_logger(self):
        return SimpleNamespace(warning=self.logged.append)


def test_an_over_long_task_is_refused_logged_once_per_10_s_and_counted():
    node = StandIn()
    too_long = "x" * (keys.MAX_TASK_CHARS + 1)
    for _ in range(3):
        W.on_task(node, SimpleNamespace(data=too_long))
    assert len(node.logged) == 1  # rate-limited
    line = node.logged[0]
    assert line.startswith("/robot1/task: task of 2049 characters refused (at most 2048)")
    assert "previous task is kept" in line
    assert node.window.counters()["task/too_long"] == 3
    assert not node.task_from_topic  # the `task` parameter still applies
    health = Health(clean_s=5.0)
    assert health.observe_counters(node.window.counters()) == ["task/too_long"]
    assert health.counts() == {"window/task/too_long": 3}  # -> fault/window/task/too_long
    W.on_task(node, SimpleNamespace(data="wipe the table"))
    assert node.task_from_topic and len(node.logged) == 1


def test_the_node_loads_a_checkpoint_whose_release_predictor_is_corrupt(tmp_path):
    import shutil

    import torch

    from dtwm_ros import params as P

    ckpt = tmp_path / "ckpt"
    from dtwm_model.checkpoint import bundled_checkpoint

    shutil.copytree(bundled_checkpoint(), ckpt)
    bad = ckpt / keys.RELEASE_PREDICTOR_FILES[2]
    bad.write_text(bad.read_text()[:40])  # truncated
    cfg = {**P.defaults(), **P.checkpoint_defaults(str(ckpt)), "checkpoint": str(ckpt),
           "model_process": False}  # the release files are read in this process either way
    warned: list[str] = []
    threads = torch.get_num_threads()
    try:
        bundle = W.load_bundle(cfg, SimpleNamespace(warning=warned.append))
    finally:
        torch.set_num_threads(threads)  # load_bundle leaves a core to the executor
    assert set(bundle.release_models) == {1} and set(bundle.release_errors) == {2}
    assert str(bad) in bundle.release_errors[2]
    assert len(warned) == 1 and str(bad) in warned[0] and "release_model_missing" in warned[0]


def test_a_bag_written_stamp_comes_back_as_t_k_to_the_nanosecond(synth_episode):
    """Every frame stamp of a synthetic episode, written the way ``dtwm bag`` writes it and
    decoded by the camera callback, maps back (``sec_to_ns``, as the outputs stamp t_K) to the
    same integer nanoseconds. ``ns / 1e9`` failed this for about one stamp in ten."""
    from dtwm_data.episode import read_episode
    from dtwm_msg_adapters.types import ns_to_stamp, ros_types, sec_to_ns

    types = ros_types()
    node = SimpleNamespace(fault=lambda *a: None)
    ts = read_episode(synth_episode).ts
    for t in ts:
        ns = sec_to_ns(float(t))
        msg = SimpleNamespace(header=SimpleNamespace(stamp=ns_to_stamp(ns, types)))
        assert sec_to_ns(W._stamp(node, C.TOPIC_CAMERA, msg, None)) == ns


class InputStandIn:
    """What the stamped-input callbacks touch: the arrival gate, the fault register, the window."""

    def __init__(self, accepting: bool = True):
        self.is_accepting, self.faults, self.added = accepting, [], []
        self.resolved_topics = {}
        self.window = SimpleNamespace(add_pressure=lambda *a: self.added.append(a))

    def accepting(self, topic: str) -> bool:
        return self.is_accepting

    def fault(self, key: str, message: str, hand: str | None = None) -> None:
        self.faults.append((key, message, hand))


def test_a_message_that_does_not_decode_is_dropped_and_reported_per_hand(monkeypatch):
    msg = SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=2, nanosec=0)))
    topic = C.TOPIC_PRESSURE["right"]

    def bad(m):
        raise ValueError("Image.encoding: 8UC1, expected 32FC1")

    monkeypatch.setattr(W, "raster_to_grid", bad)
    node = InputStandIn()
    W.on_pressure(node, "right", msg)
    assert node.faults == [(f"dropped/{topic}", f"{topic}: dropped: Image.encoding: 8UC1, expected 32FC1",
                            "right")] and not node.added
    monkeypatch.setattr(W, "raster_to_grid", lambda m: "grid")
    W.on_pressure(node, "right", msg)
    assert node.added == [("right", 2.0, "grid")] and len(node.faults) == 1
    idle = InputStandIn(accepting=False)  # unconfigured: ignored, nothing reported
    W.on_pressure(idle, "right", msg)
    assert not idle.faults and not idle.added


def test_the_window_keeps_the_camera_past_the_model_reads():
    from dtwm_ros import params as P

    cfg = P.defaults()
    plain, longer = W.window_config(cfg), W.window_config(cfg, 36)
    assert plain.context_frames == 0 and longer.context_frames == 36
    from dtwm_data.window import StreamWindow

    # 13 + 36 frames and the lag fit: the buffer sizes itself from the config
    assert StreamWindow(longer)._camera_capacity() == StreamWindow(plain)._camera_capacity() + 36
    assert longer.prediction_period == plain.prediction_period == cfg["prediction_period"]
    assert W.window_config({**cfg, "sync_tolerance": 0.02}).sync_tolerance == 0.02


def test_camera_qos_sensor_data_is_rclpys_profile_and_parameters_are_honoured():
    from rclpy.qos import HistoryPolicy, ReliabilityPolicy, qos_profile_sensor_data

    from dtwm_ros import params as P

    cfg = P.defaults()
    default = W.camera_qos(cfg)
    assert default.reliability == ReliabilityPolicy.RELIABLE and default.depth == 5
    assert W.camera_qos({**cfg, "camera_reliability": "best_effort", "camera_depth": 1}) \
        .reliability == ReliabilityPolicy.BEST_EFFORT
    sensor = W.camera_qos({**cfg, "camera_qos": "sensor_data"})
    assert sensor == qos_profile_sensor_data
    assert (sensor.reliability, sensor.history, sensor.depth) == (
        ReliabilityPolicy.BEST_EFFORT, HistoryPolicy.KEEP_LAST, 5)
    for name in ("camera_qos", "camera_reliability", "camera_depth", "camera_transport"):
        assert P.SPECS[name].read_only, name  # start-up parameters
    assert P.check("camera_transport", "h264") is not None


def test_a_compressed_frame_that_does_not_decode_is_a_named_fault():
    from dtwm_msg_adapters.image import compressed_to_rgb
    from dtwm_msg_adapters.types import MessageError, make_header, ros_types

    types = ros_types()
    bad = types.CompressedImage(header=make_header(1.0, "cam", types), format="jpeg",
                                data=b"\xff\xd8 not a jpeg")
    faults = []
    node = SimpleNamespace(accepting=lambda topic: True,
                           fault=lambda key, msg, hand=None: faults.append((key, msg)),
                           resolved_topics={C.TOPIC_CAMERA: "/r/camera/image_raw/compressed"})
    W.on_camera(node, bad, compressed_to_rgb)
    ((key, msg),) = faults
    assert key == f"dropped/{C.TOPIC_CAMERA}"
    assert msg.startswith("/r/camera/image_raw/compressed: dropped: CompressedImage.data")
    import pytest

    for fmt in ("16UC1; compressedDepth png", "h264", ""):
        bad.format = fmt
        with pytest.raises(MessageError, match="CompressedImage.format"):
            compressed_to_rgb(bad)


def test_camera_frames_the_middleware_lost_are_a_counted_fault_logged_at_most_every_10_s():
    node = StandIn()
    node.health = Health(clean_s=5.0)
    node.resolved_topics = {C.TOPIC_CAMERA: "/robot1/camera/image_raw"}
    for total, change in ((3, 3), (5, 2)):
        W.on_camera_lost(node, SimpleNamespace(total_count=total, total_count_change=change))
    assert node.health.counts() == {f"lost/{C.TOPIC_CAMERA}": 5}  # -> fault/lost/<topic>
    assert node.logged == ["/robot1/camera/image_raw: the middleware lost 3 camera message(s) "
                           "so far"]  # the second within 10 s of the first: counted, not logged
    assert node.health.message(f"lost/{C.TOPIC_CAMERA}").endswith("lost 5 camera message(s) so far")
