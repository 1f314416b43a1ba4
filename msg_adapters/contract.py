"""The ROS contract's names (docs/ros-interfaces.md, revision 2): topics, frame ids, encodings,
diagnostics. Only the ROS side (``dtwm_msg_adapters``, ``dtwm_bags``, ``dtwm_ros``) uses them.

Diagnostics: status names are ``<fully qualified node name>: <task>`` (diagnostic_updater's
convention), so two predictors in two namespaces never share a name on the global
``/diagnostics``; the tasks, keys and ``state`` values are below. The overlay topics carry
``visualization_msgs/ImageMarker`` for the predicted frames and for the camera.
"""

from __future__ import annotations

from dtwm_data.keys import per_hand

# --------------------------------------------------------------------- streams and frames
TOPIC_CAMERA = "camera/image_raw"
TOPIC_CAMERA_COMPRESSED = "camera/image_raw/compressed"  # image_transport's compressed topic
TOPIC_CAMERA_INFO = "camera/camera_info"
TOPIC_PRESSURE = per_hand("glove/{}/pressure")
TOPIC_JOINTS = per_hand("hands/{}/joints")
TOPIC_TASK = "task"
TOPIC_PREDICTED_FRAMES = "dtwm/predicted_frames"
TOPIC_PREDICTION = "dtwm/prediction"
TOPIC_PREDICTED_CAMERA_INFO = "dtwm/predicted_frames/camera_info"
"""CameraInfo per predicted frame (same stamp), the camera's scaled to the predicted size."""
TOPIC_DIAGNOSTICS = "/diagnostics"
CAMERA_FRAME_ID = "chest_camera"
"""Fallback frame id of the outputs, used only while the camera's frames carry none (the
outputs carry the input camera's ``header.frame_id``; REP 103 optical axes)."""
PRESSURE_FRAME_ID = per_hand("{}_glove")
PRESSURE_ENCODING = "32FC1"

# ----------------------------------------------------------------------- overlay topics
TOPIC_OVERLAY_PREDICTED = "dtwm/predicted_frames/overlay"
"""ImageMarkers of the predicted hand positions, one set per predicted frame (same stamp)."""
TOPIC_OVERLAY_CAMERA = "dtwm/camera_overlay"
"""ImageMarkers on the camera image at t_K: where each hand is and where it is predicted to go."""

# ------------------------------------------------ self-evaluation and spread (extension)
TOPIC_SELF_EVALUATION = "dtwm/self_evaluation"
"""DiagnosticArray stamped t_K of each scored prediction: its ``self_evaluation`` status."""
TOPIC_PREDICTION_SPREAD = "dtwm/prediction_spread"
"""mono8 Image stamped t_K: per-pixel spread of the samples (``num_samples`` > 1)."""

# -------------------------------------------------------------------------- diagnostics
DIAG_TASK_HAND = per_hand("{} hand")
DIAG_TASK_PREDICTOR = "predictor"
DIAG_TASK_SELF_EVAL = "self_evaluation"  # an extension of the contract (docs/ros-interfaces.md)
DIAG_TASKS = (DIAG_TASK_HAND["left"], DIAG_TASK_HAND["right"], DIAG_TASK_PREDICTOR,
              DIAG_TASK_SELF_EVAL)
PREDICTOR_HARDWARE_ID = "dtwm"
"""``hardware_id`` of the predictor status; the hand statuses use the glove frame ids."""

DIAG_KEY_RELEASE = "release_probability"  # release within predicted frames 1-16
DIAG_KEY_RELEASE_CHUNK2 = "release_probability_chunk2"  # release within frames 17-32
DIAG_KEY_IN_CONTACT = "in_contact"  # 'true' / 'false'
DIAG_KEY_FORCE = "force"
DIAG_KEY_FORCE_TREND = "force_trend"
DIAG_KEY_CONTACT_AREA = "contact_area"
# Slip and release warning (extension; docs/ros-interfaces.md): the same names as
# the planner message's ``<hand>/<name>`` channels, ``dtwm_data.slip_warning.OUTPUTS``.
DIAG_KEY_SLIP_05 = "slip_p_0.5s"  # P(the object slips within 0.5 s of t_K)
DIAG_KEY_SLIP_10 = "slip_p_1.0s"
DIAG_KEY_RELEASE_05 = "release_p_0.5s"  # P(the hand lets go within 0.5 s), a slip included
DIAG_KEY_RELEASE_10 = "release_p_1.0s"
DIAG_KEY_TIME_TO_EVENT = "time_to_event_s"  # expected s to the next let-go, given one within 2 s
DIAG_WARNING_KEYS = (DIAG_KEY_SLIP_05, DIAG_KEY_SLIP_10, DIAG_KEY_RELEASE_05, DIAG_KEY_RELEASE_10,
                     DIAG_KEY_TIME_TO_EVENT)
DIAG_HAND_KEYS = (DIAG_KEY_RELEASE, DIAG_KEY_RELEASE_CHUNK2, DIAG_KEY_IN_CONTACT, DIAG_KEY_FORCE,
                  DIAG_KEY_FORCE_TREND, DIAG_KEY_CONTACT_AREA, *DIAG_WARNING_KEYS)
DIAG_KEY_LATENCY = "latency_ms"  # window complete -> last predicted frame published
DIAG_KEY_WINDOWS_DROPPED = "windows_dropped"
DIAG_KEY_MODEL = "model"
DIAG_KEY_DEVICE = "device"
DIAG_KEY_STATE = "state"
DIAG_KEY_T_K = "t_K"
"""On the predictor status of a per-prediction array: that prediction's t_K, integer ns as
text (every /diagnostics array is stamped with the node's clock; docs/ros-interfaces.md)."""
DIAG_PREDICTOR_KEYS = (DIAG_KEY_LATENCY, DIAG_KEY_WINDOWS_DROPPED, DIAG_KEY_MODEL, DIAG_KEY_DEVICE,
                       DIAG_KEY_STATE)

# values of the predictor's `state` key
STATE_UNCONFIGURED = "unconfigured"
STATE_LOADING = "loading"
STATE_WAITING = "waiting for input"
STATE_PREDICTING = "predicting"
STATE_INACTIVE = "inactive"
STATE_FAILED = "failed"
STATE_SHUTTING_DOWN = "shutting down"
STATES = (STATE_UNCONFIGURED, STATE_LOADING, STATE_WAITING, STATE_PREDICTING, STATE_INACTIVE,
          STATE_FAILED, STATE_SHUTTING_DOWN)

NAME_SEPARATOR = ": "


def status_name(node_fqn: str, task: str) -> str:
    """``"/robot1/dtwm_predictor: left hand"`` from the node's fully qualified name and a task."""
    if not node_fqn.startswith("/"):
        raise ValueError(f"node name must be fully qualified (start with '/'), got {node_fqn!r}")
    if task not in DIAG_TASKS:
        raise ValueError(f"diagnostics task must be one of {DIAG_TASKS}, got {task!r}")
    return f"{node_fqn}{NAME_SEPARATOR}{task}"


def split_status_name(name: str) -> tuple[str, str]:
    """``(node fqn, task)`` of a status name; ``("", name)`` for a name without a node."""
    node, sep, task = name.rpartition(NAME_SEPARATOR)
    return (node, task) if sep else ("", name)


def hand_hardware_id(hand: str) -> str:
    """``hardware_id`` of a hand's status: its glove's frame id."""
    return PRESSURE_FRAME_ID[hand]
