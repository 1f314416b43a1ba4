"""Every message of one prediction, built and validated before any is published; the pacer.

ROS-free (messages are built through a ``MessageTypes`` namespace). :func:`build_outputs` turns
a :class:`~dtwm_ros.prediction_loop.PredictionResult` into an :class:`OutputBatch`: the
predicted frames, the planner message, and the ImageMarker overlays of the predicted frames and
of the camera. Any failure (a stamp that does not fit ``builtin_interfaces/Time``, an invalid
value, a defined planner value that is not finite -- ``prediction_to_msg`` checks the assembled
table) raises here, before the first message goes out, so a prediction is published whole or
not at all, and nothing non-finite reaches a planner.

The hand positions come from the prediction: the observed skeleton is rendered once at t_K (the
same render the input builder conditions the model on) to start the colour tracker on the
predicted frames (``dtwm_data.hand_track``).

:class:`FramePacer` releases a batch's frames one camera period apart (``frames_mode: paced``,
for image viewers that show only the newest image); a newer prediction replaces the frames of
an older one not yet released.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from dtwm_data.hand_track import track_hands
from dtwm_data.skeleton import skeleton_centroids
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.camera_info import Intrinsics, camera_info_msg, scaled
from dtwm_msg_adapters.image import rgb_to_image
from dtwm_msg_adapters.overlay import hand_markers
from dtwm_msg_adapters.prediction import (
    PlannerPrediction,
    contact_fields,
    frame_offsets_ns,
    prediction_to_msg,
)
from dtwm_msg_adapters.types import MessageTypes, ns_to_stamp, sec_to_ns

from .spread_outputs import SpreadOutputs, spread_outputs


@dataclass
class OutputBatch:
    """The messages of one prediction, in publishing order per topic."""

    frames: list
    """sensor_msgs/Image per predicted frame, stamped t_K + i * period."""
    frame_overlays: list[list]
    """ImageMarkers per predicted frame (same stamps)."""
    planner: Any
    """trajectory_msgs/JointTrajectory, stamped t_K."""
    camera_overlay: list
    """ImageMarkers on the camera image at t_K (observed position, predicted path)."""
    prediction: PlannerPrediction
    """What the planner message says, decoded (for the log and the tests)."""
    period: float
    """Observed camera frame period, seconds (the pacer's interval)."""
    spread: SpreadOutputs = field(default_factory=SpreadOutputs)
    """Spread image and summary of a multi-sample prediction (``dtwm_ros.spread_outputs``)."""
    camera_infos: list = field(default_factory=list)
    """sensor_msgs/CameraInfo per predicted frame (same stamps), the camera's scaled to the
    predicted size; empty while no CameraInfo was received."""


def _observed_centroids(window, hw: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(2, 2) normalised centroids and (2,) visibility of the observed skeleton at t_K."""
    start, start_valid = skeleton_centroids(window.joints[-1:], window.joints_valid[-1:],
                                            window.frames.shape[1:3], hw)  # (1, 2, 2), (1, 2)
    return start[0], start_valid[0]


def build_outputs(result, types: MessageTypes, frame_id: str = C.CAMERA_FRAME_ID,
                  intrinsics: Intrinsics | None = None) -> OutputBatch:
    """All messages of ``result`` in ``frame_id`` (the input camera's); raises (ValueError ...)
    before anything is published. ``intrinsics``: the camera's, for the CameraInfo."""
    window, frames = result.window, result.frames
    hw = frames.shape[1:3]
    start, start_valid = _observed_centroids(window, hw)
    centroids, visible = track_hands(frames, start, start_valid)
    t_k_ns = sec_to_ns(window.t_K)
    spread = spread_outputs(getattr(result, "samples", None), start, start_valid,
                            ns_to_stamp(t_k_ns, types), types, frame_id)
    pred = PlannerPrediction(
        stamp=window.t_K, period=window.period, num_frames=len(frames), visible=visible,
        centroids=centroids, observed_visible=start_valid, observed_centroids=start,
        pressure_missing=window.pressure_missing.sum(axis=0),
        joints_missing=window.joints_missing.sum(axis=0),
        pressure_quality=window.pressure_quality.max(axis=0),  # = ObservedWindow.hand_quality
        release_model_missing=np.full(2, bool(result.release_errors)), frame_id=frame_id,
        extra=spread.channels, **contact_fields(result.contacts))
    offsets = frame_offsets_ns(window.period, len(frames))
    period_ns = int(round(window.period * 1e9))
    in_contact = [c.in_contact for c in result.contacts]
    predicted_cam = None if intrinsics is None else scaled(intrinsics, hw)
    frame_msgs, overlays, infos = [], [], []
    for i, (frame, off) in enumerate(zip(frames, offsets)):
        stamp = ns_to_stamp(t_k_ns + int(off), types)
        frame_msgs.append(rgb_to_image(np.ascontiguousarray(frame), "rgb8", types=types,
                                       stamp=stamp, frame_id=frame_id))
        if predicted_cam is not None:
            infos.append(camera_info_msg(predicted_cam, types=types, stamp=stamp,
                                         frame_id=frame_id))
        overlays.append(hand_markers(types=types, stamp=stamp, frame_id=frame_id,
                                     hw=hw, centroids=pred.centroids[i], visible=visible[i],
                                     in_contact=in_contact, lifetime_ns=period_ns))
    camera = hand_markers(types=types, stamp=ns_to_stamp(t_k_ns, types),
                          frame_id=frame_id, hw=window.frames.shape[1:3],
                          centroids=pred.observed_centroids, visible=start_valid,
                          in_contact=in_contact, lifetime_ns=period_ns * max(len(frames), 1),
                          trails=pred.centroids, trails_visible=visible)
    return OutputBatch(frames=frame_msgs, frame_overlays=overlays,
                       planner=prediction_to_msg(pred, types=types), camera_overlay=camera,
                       prediction=pred, period=window.period, spread=spread,
                       camera_infos=infos)


class FramePacer:
    """Calls ``release(i)`` for i = 0..n-1 of the newest schedule, ``period`` seconds apart."""

    def __init__(self):
        self._cond = threading.Condition()
        self._job: tuple[Callable[[int], None], int, float] | None = None
        self._generation = 0
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name="dtwm-pacer", daemon=True)
        self._thread.start()

    def schedule(self, release: Callable[[int], None], n: int, period: float) -> None:
        """Replace whatever is left of the previous schedule."""
        with self._cond:
            self._job = (release, int(n), float(period))
            self._generation += 1
            self._cond.notify()

    def cancel(self) -> None:
        """Drop the frames not yet released."""
        with self._cond:
            self._job = None
            self._generation += 1

    def stop(self) -> None:
        with self._cond:
            self._stopped, self._job = True, None
            self._cond.notify()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._job is None and not self._stopped:
                    self._cond.wait()
                if self._stopped:
                    return
                (release, n, period), gen = self._job, self._generation
                self._job = None
            start = time.monotonic()
            for i in range(n):
                with self._cond:
                    # sleep until frame i is due, waking early for a newer schedule or a stop
                    while not self._stopped and self._generation == gen:
                        left = start + i * period - time.monotonic()
                        if left <= 0:
                            break
                        self._cond.wait(left)
                    if self._stopped or self._generation != gen:
                        break
                release(i)
