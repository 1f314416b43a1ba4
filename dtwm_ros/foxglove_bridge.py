"""``ros2 run dtwm_ros foxglove_bridge``: a live view of the predictor in Foxglove, no ROS
tooling needed on the viewing side (optional: ``pip install -r requirements-foxglove.txt``).

Subscribes to the camera, the predicted frames and both ImageMarker overlays, the planner
message and ``/diagnostics``, and serves them with the Foxglove SDK's WebSocket server
(``foxglove.start_server``, ``ws://127.0.0.1:<port>``, the ``foxglove.sdk.v1`` protocol):

| Foxglove channel | from | schema |
| --- | --- | --- |
| ``/camera/image_raw`` | camera (raw or compressed) | foxglove.RawImage / CompressedImage |
| ``/dtwm/predicted_frames`` | predicted frames | foxglove.RawImage |
| ``/dtwm/predicted_frames/overlay``, ``/dtwm/camera_overlay`` | ImageMarkers | foxglove.ImageAnnotations |
| ``/dtwm/prediction`` | the planner message, decoded | JSON |
| ``/diagnostics`` | DiagnosticArray | JSON |

Channel names are the resolved ROS topic names. The overlays of one stamp (several ImageMarker
messages) go out as one ImageAnnotations holding all of them, re-sent as each arrives, since
Foxglove's Image panel shows one annotation message per topic and stamp. Conversions are pure
functions of the messages (tested without a server).
"""

from __future__ import annotations

import math
import os
import sys
from collections import OrderedDict
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CompressedImage, Image
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import ImageMarker

from dtwm_data import keys
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.diagnostics import read_diagnostics
from dtwm_msg_adapters.image import compressed_format
from dtwm_msg_adapters.prediction import msg_to_prediction
from dtwm_msg_adapters.types import MessageError, stamp_to_ns

from .spin import spin_node

MARKER_STAMPS_KEPT = 128  # stamps whose overlays are kept for re-sending (> 2 predictions)
CIRCLE, LINE_STRIP = 0, 1  # visualization_msgs/ImageMarker types drawn here


def _fg():
    import foxglove  # optional dependency: imported only by a running bridge

    return foxglove


def timestamp(stamp) -> Any:
    ns = stamp_to_ns(stamp)
    return _fg().messages.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def raw_image(msg) -> Any:
    """sensor_msgs/Image -> foxglove.RawImage (same encoding names, bytes unchanged)."""
    m = _fg().messages
    return m.RawImage(timestamp=timestamp(msg.header.stamp), frame_id=msg.header.frame_id,
                      width=msg.width, height=msg.height, encoding=msg.encoding,
                      step=msg.step, data=bytes(msg.data))


def compressed_image(msg) -> Any:
    """sensor_msgs/CompressedImage -> foxglove.CompressedImage (jpeg/png)."""
    m = _fg().messages
    return m.CompressedImage(timestamp=timestamp(msg.header.stamp), frame_id=msg.header.frame_id,
                             data=bytes(msg.data), format=compressed_format(msg.format))


def _color(c) -> Any:
    return _fg().messages.Color(r=float(c.r), g=float(c.g), b=float(c.b), a=float(c.a))


def annotations(markers: list) -> Any:
    """ImageMarkers (circles and line strips) of one stamp -> one foxglove.ImageAnnotations."""
    m = _fg().messages
    circles, points = [], []
    for mk in markers:
        if int(mk.type) == CIRCLE:
            circles.append(m.CircleAnnotation(
                position=m.Point2(x=mk.position.x, y=mk.position.y), diameter=2.0 * mk.scale,
                thickness=2.0, outline_color=_color(mk.outline_color),
                fill_color=_color(mk.fill_color) if int(mk.filled) else m.Color()))
        elif int(mk.type) == LINE_STRIP and len(mk.points) >= 2:
            points.append(m.PointsAnnotation(
                type=m.PointsAnnotationType.LineStrip, thickness=float(mk.scale),
                points=[m.Point2(x=p.x, y=p.y) for p in mk.points],
                outline_color=_color(mk.outline_color)))
    stamp = markers[0].header.stamp if markers else None
    return m.ImageAnnotations(timestamp=None if stamp is None else timestamp(stamp),
                              circles=circles, points=points)


def _num(x) -> float | None:
    """JSON has no NaN: an undefined value is null."""
    x = float(x)
    return x if math.isfinite(x) else None


def prediction_json(msg) -> dict:
    """The planner message as the JSON a Foxglove Raw Message / Plot panel reads."""
    pred = msg_to_prediction(msg)
    hands = {}
    for hand in keys.HANDS:
        c = pred.contact(hand)
        hands[hand] = {"in_contact": c.in_contact, "force": _num(c.force),
                       "contact_area": _num(c.contact_area),
                       "release_probability": _num(c.release_probability),
                       "release_probability_chunk2": _num(c.release_probability_chunk2)}
    return {"t_K": pred.stamp, "num_frames": int(pred.num_frames), "period": _num(pred.period),
            "hands": hands}


def diagnostics_json(msg) -> dict:
    """A DiagnosticArray as JSON: {status name: {level, message, hardware_id, values}}."""
    return {"stamp_ns": stamp_to_ns(msg.header.stamp), "status": {
        name: {"level": s.level_name, "message": s.message, "hardware_id": s.hardware_id,
               "values": dict(s.values)} for name, s in read_diagnostics(msg).items()}}


class FoxgloveBridge(Node):
    """The ROS side: subscriptions, each logging to its Foxglove channel."""

    def __init__(self, **node_kwargs):
        super().__init__("dtwm_foxglove_bridge", **node_kwargs)
        port = self.declare_parameter("port", 8765, ParameterDescriptor(
            description="WebSocket port (0: any free port, logged)", read_only=True)).value
        host = self.declare_parameter("host", "127.0.0.1", ParameterDescriptor(
            description="address to bind; 127.0.0.1 keeps the view on this machine",
            read_only=True)).value
        transport = self.declare_parameter("camera_transport", "raw", ParameterDescriptor(
            description="raw or compressed, as the predictor's", read_only=True)).value
        if transport not in ("raw", "compressed"):
            raise ValueError(f"camera_transport must be raw or compressed, got {transport!r}")
        fg = _fg()
        self.markers: dict[str, OrderedDict] = {}
        self.channels: dict[str, Any] = {}
        ch = fg.channels
        if transport == "compressed":
            self._sub(CompressedImage, C.TOPIC_CAMERA_COMPRESSED, ch.CompressedImageChannel,
                      compressed_image, qos_profile_sensor_data)
        else:
            self._sub(Image, C.TOPIC_CAMERA, ch.RawImageChannel, raw_image,
                      qos_profile_sensor_data)
        self._sub(Image, C.TOPIC_PREDICTED_FRAMES, ch.RawImageChannel, raw_image, 80)
        for topic in (C.TOPIC_OVERLAY_PREDICTED, C.TOPIC_OVERLAY_CAMERA):
            self._sub(ImageMarker, topic, ch.ImageAnnotationsChannel, None, 300)
        self._sub(JointTrajectory, C.TOPIC_PREDICTION, fg.Channel, prediction_json, 10)
        self._sub(DiagnosticArray, C.TOPIC_DIAGNOSTICS, fg.Channel, diagnostics_json, 10)
        self.server = fg.start_server(name="dtwm", host=host, port=port)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.server.port} "
                               f"(channels: {', '.join(sorted(self.channels))})")

    def _sub(self, msg_type, topic: str, channel_type, convert, qos) -> None:
        name = self.resolve_topic_name(topic)  # namespace and remaps applied
        self.channels[name] = channel_type(name)
        self.create_subscription(msg_type, topic, lambda m: self._on(name, convert, m), qos)

    def _on(self, channel: str, convert, msg) -> None:
        try:
            out = self._overlay(channel, msg) if convert is None else convert(msg)
        except (MessageError, ValueError, TypeError) as err:  # a bad message, not a crash
            self.get_logger().warning(f"{channel}: not forwarded: {err}", throttle_duration_sec=10.0)
            return
        self.channels[channel].log(out, log_time=stamp_to_ns(msg.header.stamp) or None)

    def _overlay(self, channel: str, msg) -> Any:
        per_stamp = self.markers.setdefault(channel, OrderedDict())
        stamp = stamp_to_ns(msg.header.stamp)
        per_stamp.setdefault(stamp, []).append(msg)
        while len(per_stamp) > MARKER_STAMPS_KEPT:
            per_stamp.popitem(last=False)
        return annotations(per_stamp[stamp])

    def destroy_node(self):
        server = getattr(self, "server", None)
        if server is not None:
            server.stop()
        return super().destroy_node()


USAGE = """usage: ros2 run dtwm_ros foxglove_bridge [--ros-args -p port:=8765 -p host:=127.0.0.1]

Serves the camera, the predicted frames and overlays, the planner message and /diagnostics to
Foxglove (open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765). Needs foxglove-sdk
(pip install -r requirements-foxglove.txt)."""


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if "-h" in argv[1:] or "--help" in argv[1:]:
        print(USAGE)
        return 0
    try:
        _fg()
    except ImportError:
        print("foxglove_bridge: foxglove-sdk is not installed (pip install -r "
              "requirements-foxglove.txt)", file=sys.stderr)
        return 2
    return spin_node(argv, FoxgloveBridge)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
