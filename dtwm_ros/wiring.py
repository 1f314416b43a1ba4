"""The predictor node's ROS wiring: parameters, publishers, subscriptions and input callbacks.

Kept apart from the lifecycle in ``predictor_node.py`` so each file reads on its own. Inputs
are decoded by ``dtwm_msg_adapters`` and go into the node's ``StreamWindow``; a message that
cannot be used is dropped and reported through ``node.fault`` with the topic and field named
(malformed payload, a zero or negative ``header.stamp``). QoS choices are in the README.
"""

from __future__ import annotations

import os
from typing import Any

from geometry_msgs.msg import PoseArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import ImageMarker

from dtwm_data import keys
from dtwm_data.window import WindowConfig
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.camera_info import read_camera_info
from dtwm_msg_adapters.image import compressed_to_rgb, image_to_rgb
from dtwm_msg_adapters.joints import read_joints
from dtwm_msg_adapters.pressure import raster_to_grid
from dtwm_msg_adapters.types import MessageError, stamp_error, stamp_to_ns, stamp_to_sec

from . import params as P
from .dds_profile import FASTDDS_ENV
from .prediction_loop import ModelBundle


# ------------------------------------------------------------------------- parameters
def descriptor(spec: P.ParamSpec) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a spec (ranges, choices, read-only)."""
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if isinstance(spec.default, float) and spec.low is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                        to_value=float(spec.high))]
    elif (isinstance(spec.default, int) and not isinstance(spec.default, bool)
          and spec.low is not None):
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    if spec.choices:
        desc.additional_constraints = f"one of {', '.join(spec.choices)}"
    elif spec.pattern:
        desc.additional_constraints = f"matches {spec.pattern}"
    return desc


def coerce_overrides(node) -> None:
    """``-p guidance_scale:=6`` arrives as an integer override, and declaring a float parameter
    over it raises InvalidParameterTypeException. rclpy runs no pre-set callback at declaration,
    so the overrides (rclpy's ``_parameter_overrides``, filled from the command line and the
    params file) are converted here, before anything is declared."""
    overrides = getattr(node, "_parameter_overrides", {})
    for name, param in list(overrides.items()):
        value = P.coerce(name, param.value)
        if value is not param.value:
            overrides[name] = Parameter(name, value=value)


def coerce_parameters(parameters: list[Parameter]) -> list[Parameter]:
    """Pre-set callback: the same conversion for ``ros2 param set`` at run time."""
    out = []
    for p in parameters:
        value = P.coerce(p.name, p.value)
        out.append(p if value is p.value else Parameter(p.name, value=value))
    return out


def declare(node) -> dict[str, Any]:
    """Declare every parameter; returns ``{name: value}``."""
    ckpt = P.SPECS["checkpoint"]
    checkpoint = node.declare_parameter(ckpt.name, ckpt.default, descriptor(ckpt)).value
    # The sampler parameters default to what the checkpoint was made to be sampled with.
    defaults = P.checkpoint_defaults(checkpoint)
    for spec in P.PARAMS:
        if spec.name != "checkpoint":
            node.declare_parameter(spec.name, defaults.get(spec.name, spec.default),
                                   descriptor(spec))
    return {spec.name: node.get_parameter(spec.name).value for spec in P.PARAMS}


# --------------------------------------------------------------------------- publishers
def make_publishers(node) -> dict[str, Any]:
    """The lifecycle publishers (silent unless the node is active)."""
    # Predicted frames are consumed as a burst of 36; keep them all for a reliable reader.
    frames_qos = QoSProfile(depth=2 * keys.PREDICT_FRAMES, reliability=ReliabilityPolicy.RELIABLE)
    # several markers per frame, a burst of frames: room for all of them
    overlay_qos = QoSProfile(depth=8 * keys.PREDICT_FRAMES, reliability=ReliabilityPolicy.RELIABLE)
    return {
        "frames": node.create_lifecycle_publisher(Image, C.TOPIC_PREDICTED_FRAMES, frames_qos),
        "prediction": node.create_lifecycle_publisher(JointTrajectory, C.TOPIC_PREDICTION, 10),
        "overlay": node.create_lifecycle_publisher(ImageMarker, C.TOPIC_OVERLAY_PREDICTED,
                                                   overlay_qos),
        "camera_overlay": node.create_lifecycle_publisher(ImageMarker, C.TOPIC_OVERLAY_CAMERA,
                                                          overlay_qos),
        # one per predicted frame, same stamp (image_transport's camera convention)
        "camera_info": node.create_lifecycle_publisher(CameraInfo, C.TOPIC_PREDICTED_CAMERA_INFO,
                                                       frames_qos),
    }


# ------------------------------------------------------------------------------ inputs
def input_topics() -> tuple[str, ...]:
    """The stamped input topics whose silence is reported."""
    return (C.TOPIC_CAMERA, *C.TOPIC_PRESSURE.values(), *C.TOPIC_JOINTS.values())


def hand_of_topic(topic: str) -> str | None:
    return next((h for h in keys.HANDS
                 if topic in (C.TOPIC_PRESSURE[h], C.TOPIC_JOINTS[h])), None)


def resolved(node, topic: str) -> str:
    """The topic's name after namespace and remapping (what the user sees in ``ros2 topic``)."""
    return node.resolved_topics.get(topic, topic)


def _stamp(node, topic: str, msg, hand: str | None) -> float | None:
    """``header.stamp`` in seconds, or None (reported) when it is zero or negative: an unset
    stamp would align the message with nothing, or with the wrong frames. A ``nanosec`` outside
    [0, 1e9) is no time at all (dropped and reported here, before ``stamp_to_ns`` would raise)."""
    why = stamp_error(msg.header.stamp)
    if why:
        node.fault(f"stamp/{topic}", f"{resolved(node, topic)}: header.stamp.nanosec: {why}; "
                   "message dropped", hand)
        return None
    ns = stamp_to_ns(msg.header.stamp)
    if ns > 0:
        # stamp_to_sec, not ns / 1e9: a stamp written from float seconds (every bag of
        # `dtwm bag`) then comes back as that float, so t_K -> sec_to_ns is the camera's stamp
        # exactly; ns / 1e9 is one ulp (238 ns) off for some stamps.
        return stamp_to_sec(msg.header.stamp)
    what = "zero (unset)" if ns == 0 else f"negative ({ns / 1e9:.3f} s)"
    node.fault(f"stamp/{topic}", f"{resolved(node, topic)}: header.stamp is {what}; message "
               "dropped", hand)
    return None


def camera_qos(cfg: dict) -> QoSProfile:
    """The camera subscription's QoS (``camera_qos``, ``camera_reliability``, ``camera_depth``)."""
    if cfg["camera_qos"] == "sensor_data":
        return qos_profile_sensor_data  # best effort, keep last 5, volatile
    reliability = (ReliabilityPolicy.BEST_EFFORT if cfg["camera_reliability"] ==
                   "best_effort" else ReliabilityPolicy.RELIABLE)
    # Keep-last, volatile (sensor-data style) with a short depth: the newest frames win, but a
    # late executor does not break the 13 consecutive frames a window needs.
    return QoSProfile(depth=cfg["camera_depth"], history=HistoryPolicy.KEEP_LAST,
                      reliability=reliability, durability=DurabilityPolicy.VOLATILE)


def warn_without_profile(node, qos: QoSProfile) -> None:
    """Say so at start-up when the camera meets Fast DDS's stock transports (the user opted
    out of the package's profile, ``dtwm_ros.dds_profile``): best effort drops most 640x480
    frames, reliable lost ~40 % of them for minutes at a time (README, "Cameras")."""
    from rclpy.utilities import get_rmw_implementation_identifier

    if ("fastrtps" in get_rmw_implementation_identifier()
            and not os.environ.get(FASTDDS_ENV)):
        how = ("large frames lose fragments and are dropped" if qos.reliability ==
               ReliabilityPolicy.BEST_EFFORT else "a 30 Hz 640x480 camera lost ~40 % of its "
               "frames from 3 to 8 minutes in (measured)")
        node.get_logger().warning(
            f"camera without a Fast DDS profile: {how}; unset DTWM_DDS_PROFILE for the "
            "package's share/dtwm_ros/config/fastdds_camera.xml (the default)")


def make_camera_subscriptions(node, group, side_qos) -> list:
    """The camera (raw Image or CompressedImage, ``camera_transport``) and its CameraInfo.
    Faults and silence of either camera transport are keyed ``C.TOPIC_CAMERA``; the messages
    name the topic actually subscribed."""
    qos = camera_qos(node.cfg)
    warn_without_profile(node, qos)
    # the camera's alone: each handler is in the executor's wait set on every wake
    events = SubscriptionEventCallbacks(
        message_lost=node.guard.wrap(f"{C.TOPIC_CAMERA}/message_lost",
                                     lambda info: on_camera_lost(node, info)),
        use_default_callbacks=False)
    if node.cfg["camera_transport"] == "compressed":
        camera = node.create_subscription(
            CompressedImage, C.TOPIC_CAMERA_COMPRESSED,
            lambda m: on_camera(node, m, compressed_to_rgb), qos, callback_group=group,
            event_callbacks=events)
    else:
        camera = node.create_subscription(Image, C.TOPIC_CAMERA, lambda m: on_camera(node, m),
                                          qos, callback_group=group, event_callbacks=events)
    # best effort: connects to a reliable or a best-effort CameraInfo publisher
    info = node.create_subscription(CameraInfo, C.TOPIC_CAMERA_INFO,
                                    lambda m: on_camera_info(node, m), side_qos,
                                    callback_group=group)
    return [camera, info]


def make_subscriptions(node, group) -> list:
    """Subscriptions of the camera (and its CameraInfo), the four side streams and the task."""
    # Side streams are small (no fragmentation): best effort connects to any publisher.
    side_qos = QoSProfile(depth=30, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    task_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    camera, info = make_camera_subscriptions(node, group, side_qos)
    subs = [camera]
    for hand in keys.HANDS:
        subs.append(node.create_subscription(
            Image, C.TOPIC_PRESSURE[hand], lambda m, h=hand: on_pressure(node, h, m),
            side_qos, callback_group=group))
        subs.append(node.create_subscription(
            PoseArray, C.TOPIC_JOINTS[hand], lambda m, h=hand: on_joints(node, h, m),
            side_qos, callback_group=group))
    subs.append(node.create_subscription(String, C.TOPIC_TASK, lambda m: on_task(node, m),
                                         task_qos, callback_group=group))
    node.input_subs = dict(zip(
        (C.TOPIC_CAMERA, C.TOPIC_PRESSURE["left"], C.TOPIC_JOINTS["left"],
         C.TOPIC_PRESSURE["right"], C.TOPIC_JOINTS["right"], C.TOPIC_TASK), subs))
    node.resolved_topics = {t: s.topic_name for t, s in node.input_subs.items()}
    node.resolved_topics[C.TOPIC_CAMERA_INFO] = info.topic_name
    return subs + [info]


def _decoded(node, topic: str, msg, hand: str | None, decode):
    """``decode(msg)``, or None: while the node ignores input, or when the message does not
    decode (reported as dropped)."""
    if not node.accepting(topic):
        return None
    try:
        return decode(msg)
    except (MessageError, ValueError) as err:
        node.fault(f"dropped/{topic}", f"{resolved(node, topic)}: dropped: {err}", hand)
        return None


def window_config(cfg: dict, context_frames: int = 0) -> WindowConfig:
    """The stream window of the node's parameters ``cfg``, keeping ``context_frames`` camera
    frames before each window for a model that reads them (``Predictor.context_frames``)."""
    tol = cfg["sync_tolerance"]
    return WindowConfig(observe_frames=cfg["observe_frames"], prediction_period=cfg["prediction_period"],
                        sync_tolerance=tol if tol > 0 else None, task=cfg["task"],
                        context_frames=context_frames)  # the camera buffer sizes itself to them


def on_camera(node, msg, decode=None) -> None:
    """A camera frame (Image, or CompressedImage with ``decode=compressed_to_rgb``)."""
    topic = C.TOPIC_CAMERA
    rgb = _decoded(node, topic, msg, None, decode or (lambda m: image_to_rgb(m, copy=True)))
    if rgb is None:
        return
    stamp = _stamp(node, topic, msg, None)
    if stamp is None:
        return
    # the outputs' frame: the camera's own, chest_camera only while it names none
    node.camera_frame_id = msg.header.frame_id or C.CAMERA_FRAME_ID
    node.camera_hw = rgb.shape[:2]
    node.window.add_frame(stamp, rgb)
    if node.cfg["self_evaluation"]:
        node.self_eval.frame(stamp, rgb)  # reduced to the scoring size; scored on its own thread
    window = node.window.poll()
    if window is not None:
        node.window_ready(window)


def on_camera_lost(node, info) -> None:
    """The middleware's message-lost event on the camera (``QoSMessageLostInfo``): frames it
    knows never reached the subscription (a reliable writer that moved on before the repair, a
    best-effort gap). Frames overwritten in the subscription's own keep-last queue are not in
    it; the window counts every gap in the stamps (``camera/missed_frames``)."""
    topic = C.TOPIC_CAMERA
    node.health.report(f"lost/{topic}", f"{resolved(node, topic)}: the middleware lost "
                       f"{info.total_count} camera message(s) so far", n=info.total_count_change)
    node.log_limited(f"lost/{topic}", node.health.message(f"lost/{topic}"))


def on_camera_info(node, msg: CameraInfo) -> None:
    """Keep the newest usable CameraInfo (the predicted frames' is scaled from it)."""
    topic = C.TOPIC_CAMERA_INFO
    intrinsics = _decoded(node, topic, msg, None,
                          lambda m: read_camera_info(m, getattr(node, "camera_hw", None)))
    if intrinsics is not None:
        node.camera_intrinsics = intrinsics


def on_pressure(node, hand: str, msg: Image) -> None:
    topic = C.TOPIC_PRESSURE[hand]
    grid = _decoded(node, topic, msg, hand, raster_to_grid)
    if grid is None:
        return
    stamp = _stamp(node, topic, msg, hand)
    if stamp is not None:
        node.window.add_pressure(hand, stamp, grid)


def on_joints(node, hand: str, msg: PoseArray) -> None:
    topic = C.TOPIC_JOINTS[hand]
    reading = _decoded(node, topic, msg, hand, read_joints)
    if reading is None:
        return
    if reading.joints is None and reading.reason not in ("", "empty"):
        # NaN / out-of-range joints: kept as "not detected", but reported.
        node.fault(f"invalid/{topic}", f"{resolved(node, topic)}: PoseArray.poses: "
                   f"{reading.reason}; read as not detected", hand)
    stamp = _stamp(node, topic, msg, hand)
    if stamp is not None:
        node.window.add_joints(hand, stamp, reading.joints)
        if node.cfg["self_evaluation"]:
            node.self_eval.joints(hand, stamp, reading.joints)


def on_task(node, msg: String) -> None:
    topic = C.TOPIC_TASK
    if node.window.set_task(msg.data):
        node.task_from_topic = True
        return
    # counted by the window (task/too_long), reported from its counters at the next tick
    node.log_limited(f"refused/{topic}", f"{resolved(node, topic)}: {task_refusal(msg.data)}")


def task_refusal(task: str) -> str:
    """The log line of a refused task."""
    return (f"task of {len(task)} characters refused (at most {keys.MAX_TASK_CHARS}); the "
            "previous task is kept")


# ---------------------------------------------------------------------------- the model
def load_bundle(cfg: dict[str, Any], logger) -> ModelBundle:
    """Load the predictor and its release models (runs on the model thread); the predictor in a
    process of its own (``dtwm_ros.model_process``) unless ``model_process`` is false."""
    from dtwm_data.contact_stats import load_release_predictors
    from dtwm_model.checkpoint import bundled_checkpoint

    from .model_process import RemotePredictor, load_predictor

    threads = 0
    if not cfg["device"].startswith("cuda") and (os.cpu_count() or 1) > 1:
        # Leave a core to the executor: on a small CPU a model using every core starves the
        # input callbacks and depth-1 camera frames are lost.
        threads = max(1, (os.cpu_count() or 1) - 1)
    kwargs = P.predictor_settings(cfg)
    kwargs.update({k: cfg[k] for k in ("transformer_path", "vae_path", "text_encoder_path")
                   if cfg[k]})
    path = cfg["checkpoint"] or None
    if cfg["model_process"]:
        predictor = RemotePredictor({"path": path, "device": cfg["device"], "threads": threads,
                                     "lean": True, **kwargs}, log=logger.warning)
    else:
        predictor = load_predictor(path, cfg["device"], threads, **kwargs)
    folder = bundled_checkpoint() if path is None else path
    release, errors = load_release_predictors(folder)
    for chunk, err in errors.items():
        logger.warning(f"release predictor chunk {chunk}: {err}; its probability is published "
                       "as unknown (-1, release_model_missing)")
    from dtwm_data.slip_warning import load_slip_warning

    warning, warning_error = load_slip_warning(folder)
    if warning_error:
        logger.warning(f"slip warning: {warning_error}; it is published as unknown (-1)")
    return ModelBundle(predictor=predictor, release_models=release, release_errors=errors,
                       name=cfg["checkpoint"] or "bundled-default", slip_warning=warning)


def rss_mib(pid: int | str = "self") -> float:
    """Resident set size of this process (or ``pid``), MiB (Linux /proc; NaN elsewhere)."""
    try:
        with open(f"/proc/{pid}/statm") as f:
            pages = int(f.read().split()[1])
        return round(pages * os.sysconf("SC_PAGE_SIZE") / 2**20, 1)
    except (OSError, ValueError):
        return float("nan")
