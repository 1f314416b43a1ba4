"""``ros2 run dtwm_ros predictor``: the DTWM predictor node (wiring only).

Inputs are decoded by ``dtwm_msg_adapters`` and aligned by ``dtwm_data.window.StreamWindow``
in the input callbacks (cheap, one mutually exclusive callback group). The model runs on its own
thread (:class:`~dtwm_ros.prediction_worker.PredictionWorker`), which always takes the newest
complete window and counts the ones it skipped, so a slow model never blocks the subscriptions
and memory stays bounded. Topics, types, stamps and parameters follow
``shared/spec/ros-interfaces.md``; see the README for the QoS choices.
"""

from __future__ import annotations

import sys
import time
from collections import Counter

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import Image
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from dtwm_data import keys
from dtwm_data.window import StreamWindow, WindowConfig
from dtwm_msg_adapters import types as msg_types
from dtwm_msg_adapters.image import image_to_rgb
from dtwm_msg_adapters.joints import read_joints
from dtwm_msg_adapters.pressure import raster_to_grid
from dtwm_msg_adapters.types import MessageError, stamp_to_sec

from . import params as P
from .prediction_worker import PredictionWorker
from .spin import spin_node

BAD_INPUT_LOG_PERIOD_S = 2.0


def _descriptor(spec: P.ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if isinstance(spec.default, float) and spec.low is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                        to_value=float(spec.high))]
    elif isinstance(spec.default, int) and spec.low is not None:
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    if spec.choices:
        desc.additional_constraints = f"one of {', '.join(spec.choices)}"
    elif spec.pattern:
        desc.additional_constraints = f"matches {spec.pattern}"
    return desc


class PredictorNode(Node):
    """Subscribes to camera, gloves, joints and task; publishes predictions and diagnostics."""

    def __init__(self, **node_kwargs):
        super().__init__("dtwm_predictor", **node_kwargs)
        ckpt_spec = P.SPECS["checkpoint"]
        checkpoint = self.declare_parameter(ckpt_spec.name, ckpt_spec.default,
                                            _descriptor(ckpt_spec)).value
        # The sampler parameters default to what the checkpoint was made to be sampled with.
        defaults = P.checkpoint_defaults(checkpoint)
        for spec in P.PARAMS:
            if spec.name != "checkpoint":
                self.declare_parameter(spec.name, defaults.get(spec.name, spec.default),
                                       _descriptor(spec))
        self.cfg = {spec.name: self.get_parameter(spec.name).value for spec in P.PARAMS}
        bad = [r for r in (P.check(k, v) for k, v in self.cfg.items()) if r]
        if bad:
            raise ValueError("invalid parameters: " + "; ".join(bad))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.types = msg_types.ros_types()
        self.window = StreamWindow(self._window_config())
        self.task_from_topic = False
        self.bad_inputs: Counter[str] = Counter()
        self.last_bad: dict[str, str] = {}
        self._bad_log_time: dict[str, float] = {}

        self._make_publishers()
        self.worker = PredictionWorker(self)
        self._make_subscriptions()
        self.worker.start()
        self.get_logger().info(
            f"dtwm predictor up: checkpoint={self.cfg['checkpoint'] or '<bundled default>'} "
            f"device={self.cfg['device']}; model loading in the background")

    # ---------------------------------------------------------------- set-up
    def _window_config(self) -> WindowConfig:
        tol = self.cfg["sync_tolerance"]
        return WindowConfig(observe_frames=self.cfg["observe_frames"],
                            prediction_period=self.cfg["prediction_period"],
                            sync_tolerance=tol if tol > 0 else None, task=self.cfg["task"])

    def _make_publishers(self) -> None:
        # Predicted frames are consumed as a burst of 36; keep them all for a reliable reader.
        frames_qos = QoSProfile(depth=2 * keys.PREDICT_FRAMES,
                                reliability=ReliabilityPolicy.RELIABLE)
        self.pub_frames = self.create_publisher(Image, keys.TOPIC_PREDICTED_FRAMES, frames_qos)
        self.pub_prediction = self.create_publisher(JointTrajectory, keys.TOPIC_PREDICTION, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, keys.TOPIC_DIAGNOSTICS, 10)

    def _make_subscriptions(self) -> None:
        group = MutuallyExclusiveCallbackGroup()
        reliability = (ReliabilityPolicy.BEST_EFFORT if self.cfg["camera_reliability"] ==
                       "best_effort" else ReliabilityPolicy.RELIABLE)
        # Keep-last camera queue, volatile (sensor-data style) with a short depth: the newest
        # frames win, but a late executor does not break the 13 consecutive frames a window needs.
        camera_qos = QoSProfile(depth=self.cfg["camera_depth"], history=HistoryPolicy.KEEP_LAST,
                                reliability=reliability, durability=DurabilityPolicy.VOLATILE)
        # Side streams are small (no fragmentation): best effort connects to any publisher.
        side_qos = QoSProfile(depth=30, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE)
        task_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(Image, keys.TOPIC_CAMERA, self._on_camera, camera_qos,
                                 callback_group=group)
        for hand in keys.HANDS:
            self.create_subscription(Image, keys.TOPIC_PRESSURE[hand],
                                     lambda m, h=hand: self._on_pressure(h, m), side_qos,
                                     callback_group=group)
            self.create_subscription(PoseArray, keys.TOPIC_JOINTS[hand],
                                     lambda m, h=hand: self._on_joints(h, m), side_qos,
                                     callback_group=group)
        self.create_subscription(String, keys.TOPIC_TASK, self._on_task, task_qos,
                                 callback_group=group)

    # ------------------------------------------------------------- parameters
    def _on_set_parameters(self, parameters) -> SetParametersResult:
        reasons = [r for r in (P.check(p.name, p.value) for p in parameters) if r]
        if reasons:
            return SetParametersResult(successful=False, reason="; ".join(reasons))
        for p in parameters:
            if p.name in self.cfg:
                self.cfg[p.name] = p.value
        if any(p.name in ("prediction_period", "sync_tolerance") for p in parameters):
            self.window.config = self._window_config()
        if any(p.name == "task" for p in parameters) and not self.task_from_topic:
            self.window.set_task(self.cfg["task"])  # the fallback, until `task` is published
        self.worker.options_changed()
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- inputs
    def _bad(self, topic: str, err: Exception) -> None:
        """Count and (rate-limited) log a message the node dropped; never raise."""
        self.bad_inputs[topic] += 1
        self.last_bad[topic] = str(err)
        now = time.monotonic()
        if now - self._bad_log_time.get(topic, -1e9) >= BAD_INPUT_LOG_PERIOD_S:
            self._bad_log_time[topic] = now
            self.get_logger().warning(
                f"dropped message on {topic} ({self.bad_inputs[topic]} so far): {err}")
        self.worker.report_bad_input()

    def _on_camera(self, msg: Image) -> None:
        try:
            stamp = stamp_to_sec(msg.header.stamp)
            rgb = image_to_rgb(msg, copy=True)
        except (MessageError, ValueError) as err:
            return self._bad(keys.TOPIC_CAMERA, err)
        if not self.window.add_frame(stamp, rgb):
            self._note_refused(keys.TOPIC_CAMERA, stamp)
        window = self.window.poll()
        if window is not None:
            self.worker.submit(window)

    def _on_pressure(self, hand: str, msg: Image) -> None:
        topic = keys.TOPIC_PRESSURE[hand]
        try:
            grid = raster_to_grid(msg)
        except (MessageError, ValueError) as err:
            return self._bad(topic, err)
        stamp = stamp_to_sec(msg.header.stamp)
        if not self.window.add_pressure(hand, stamp, grid):
            self._note_refused(topic, stamp)

    def _on_joints(self, hand: str, msg: PoseArray) -> None:
        topic = keys.TOPIC_JOINTS[hand]
        try:
            reading = read_joints(msg)
        except (MessageError, ValueError) as err:
            return self._bad(topic, err)
        if reading.joints is None and reading.reason not in ("", "empty"):
            # NaN / out-of-range joints: kept as "not detected", but reported.
            self._bad(topic, MessageError("PoseArray.poses", reading.reason))
        stamp = stamp_to_sec(msg.header.stamp)
        if not self.window.add_joints(hand, stamp, reading.joints):
            self._note_refused(topic, stamp)

    def _on_task(self, msg: String) -> None:
        self.task_from_topic = True
        self.window.set_task(msg.data)

    def _note_refused(self, topic: str, stamp: float) -> None:
        # The window refuses duplicates and stale stamps itself and counts them; a line in the
        # log (rate-limited) makes a misbehaving publisher visible.
        now = time.monotonic()
        key = f"refused:{topic}"
        if now - self._bad_log_time.get(key, -1e9) >= BAD_INPUT_LOG_PERIOD_S:
            self._bad_log_time[key] = now
            self.get_logger().info(f"{topic}: message stamped {stamp:.6f} not used "
                                   "(duplicate or older than the buffer)")

    def destroy_node(self):
        self.worker.stop()
        return super().destroy_node()


USAGE = f"""usage: ros2 run dtwm_ros predictor [--ros-args -p NAME:=VALUE ... | --params-file FILE]

The DTWM predictor node. Subscribes to {keys.TOPIC_CAMERA}, {keys.TOPIC_PRESSURE['left']},
{keys.TOPIC_PRESSURE['right']}, {keys.TOPIC_JOINTS['left']}, {keys.TOPIC_JOINTS['right']} and
{keys.TOPIC_TASK}; publishes {keys.TOPIC_PREDICTED_FRAMES}, {keys.TOPIC_PREDICTION} and
{keys.TOPIC_DIAGNOSTICS}.

parameters:
{P.help_text()}
"""


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if "-h" in argv[1:] or "--help" in argv[1:]:
        print(USAGE)
        return 0
    # two threads: the model runs on its own thread, the callbacks must not wait for it
    return spin_node(argv, PredictorNode, lambda: MultiThreadedExecutor(num_threads=2))


if __name__ == "__main__":
    sys.exit(main())
