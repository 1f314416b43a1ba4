"""A subscriber to the predictor's outputs that groups them per prediction (demo and tests).

Frames on ``dtwm/predicted_frames`` (and their overlay markers) carry stamps
``t_K + i * period``; the planner message is stamped ``t_K`` and the per-prediction
diagnostics array names it in its predictor status' ``t_K`` value. The recorder keys
everything by ``t_K`` (in integer nanoseconds) and matches frames to predictions through the
planner message's frame offsets, so a consumer never has to guess which frame belongs to which
prediction. Diagnostics are kept per task (``left hand``, ``right hand``,
``predictor``) of one predictor node (``node_fqn``; default: the first one heard).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import ImageMarker

from dtwm_data import keys
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.contract import split_status_name
from dtwm_msg_adapters.diagnostics import by_task, read_diagnostics
from dtwm_msg_adapters.image import image_to_rgb
from dtwm_msg_adapters.prediction import msg_to_prediction
from dtwm_msg_adapters.types import stamp_to_ns

STATUS_HISTORY = 600


@dataclass
class RecordedPrediction:
    t_k_ns: int
    planner: object | None = None
    """dtwm_msg_adapters.prediction.PlannerPrediction"""
    diagnostics: dict | None = None
    """{task: StatusReading} of the array stamped t_K"""
    frames: dict[int, np.ndarray] = field(default_factory=dict)
    """frame stamp (ns) -> (H, W, 3) uint8"""
    overlays: dict[int, list] = field(default_factory=dict)
    """frame stamp (ns) -> the ImageMarker messages stamped with it"""
    camera_overlay: list = field(default_factory=list)
    """ImageMarkers for the camera image at t_K"""
    received_at: float = field(default_factory=time.monotonic)

    def ordered_frames(self) -> list[np.ndarray]:
        return [self.frames[k] for k in sorted(self.frames)]

    @property
    def complete(self) -> bool:
        if self.planner is None or self.diagnostics is None:
            return False
        expected = {self.t_k_ns + int(o) for o in self.planner.frame_offsets_ns}
        return expected <= set(self.frames)


class PredictionRecorder(Node):
    """Collects frames, planner messages and diagnostics; thread-safe accessors."""

    def __init__(self, name: str = "dtwm_prediction_recorder", keep_frames: bool = True,
                 node_fqn: str | None = None, **node_kwargs):
        super().__init__(name, **node_kwargs)
        self.keep_frames = keep_frames
        self.node_fqn = node_fqn
        self.diag_by_stamp: dict[int, dict] = {}
        self.markers: dict[int, list] = {}
        self.lock = threading.Lock()
        self.predictions: dict[int, RecordedPrediction] = {}
        self.frame_stamps: list[int] = []
        self.status_only: deque[dict] = deque(maxlen=STATUS_HISTORY)  # every array, by task
        self._pending_frames: dict[int, tuple] = {}  # frames not yet matched to a prediction
        qos = QoSProfile(depth=2 * keys.PREDICT_FRAMES, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(Image, C.TOPIC_PREDICTED_FRAMES, self._on_frame, qos)
        self.create_subscription(JointTrajectory, C.TOPIC_PREDICTION, self._on_planner, 10)
        self.create_subscription(DiagnosticArray, C.TOPIC_DIAGNOSTICS, self._on_diag, 10)
        marker_qos = QoSProfile(depth=8 * keys.PREDICT_FRAMES,
                                reliability=ReliabilityPolicy.RELIABLE)
        for topic in (C.TOPIC_OVERLAY_PREDICTED, C.TOPIC_OVERLAY_CAMERA):
            self.create_subscription(ImageMarker, topic, self._on_marker, marker_qos)

    def _entry(self, t_k_ns: int) -> RecordedPrediction:
        return self.predictions.setdefault(t_k_ns, RecordedPrediction(t_k_ns))

    def _on_frame(self, msg: Image) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        frame = image_to_rgb(msg, copy=True) if self.keep_frames else np.zeros((1, 1, 3), np.uint8)
        with self.lock:
            self.frame_stamps.append(stamp)
            self._pending_frames[stamp] = (frame, (msg.height, msg.width, msg.encoding))
            self._match_frames()

    def _on_planner(self, msg: JointTrajectory) -> None:
        pred = msg_to_prediction(msg)
        with self.lock:
            self._entry(stamp_to_ns(msg.header.stamp)).planner = pred
            self._match_frames()

    def _on_diag(self, msg: DiagnosticArray) -> None:
        statuses = read_diagnostics(msg)
        nodes = sorted({split_status_name(name)[0] for name in statuses})
        with self.lock:
            if self.node_fqn is None and nodes:
                self.node_fqn = nodes[0]
            if self.node_fqn not in nodes:
                return
            tasks = by_task(statuses, self.node_fqn)
            self.status_only.append(tasks)
            t_k = tasks.get(C.DIAG_TASK_PREDICTOR)
            t_k = None if t_k is None else t_k.values.get(C.DIAG_KEY_T_K)
            if t_k is not None:  # a per-prediction array (the 1 Hz ones match nothing)
                self.diag_by_stamp[int(t_k)] = tasks
            while len(self.diag_by_stamp) > STATUS_HISTORY:  # the 1 Hz arrays match nothing
                self.diag_by_stamp.pop(next(iter(self.diag_by_stamp)))
            self._match_frames()

    def _on_marker(self, msg) -> None:
        with self.lock:
            self.markers.setdefault(stamp_to_ns(msg.header.stamp), []).append(msg)
            self._match_frames()

    def _match_frames(self) -> None:
        """Move frames whose stamp belongs to a known prediction into it. Lock held."""
        pending = self._pending_frames
        for rec in self.predictions.values():
            if rec.planner is None:
                continue
            if rec.diagnostics is None and rec.t_k_ns in self.diag_by_stamp:
                rec.diagnostics = self.diag_by_stamp.pop(rec.t_k_ns)
            if rec.t_k_ns in self.markers:
                rec.camera_overlay.extend(self.markers.pop(rec.t_k_ns))
            for off in rec.planner.frame_offsets_ns:
                stamp = rec.t_k_ns + int(off)
                if stamp in pending:
                    rec.frames[stamp] = pending.pop(stamp)[0]
                if stamp in self.markers:
                    rec.overlays.setdefault(stamp, []).extend(self.markers.pop(stamp))

    def complete(self) -> list[RecordedPrediction]:
        with self.lock:
            return [r for _, r in sorted(self.predictions.items()) if r.complete]
