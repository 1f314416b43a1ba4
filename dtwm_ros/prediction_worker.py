"""The predictor node's model thread: newest window in, frames + planner message + diagnostics out.

Runs the model off the executor so the input callbacks never wait on it (yolo_ros's lesson:
no inference in the image callback). It holds at most one pending window: a newer window
replaces an older one that was not started, and the replaced one is counted in
``windows_dropped``. The model is loaded on this thread too, so the node is up and reporting
(``dtwm/predictor`` WARN "loading") while a large checkpoint loads. A failing prediction is
reported as ERROR and the next window is tried; nothing here raises into rclpy.
"""

from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from typing import TYPE_CHECKING

import numpy as np

from dtwm_data import keys
from dtwm_data.hand_track import track_hands
from dtwm_data.skeleton import Pinhole, hand_centroids, render_skeletons
from dtwm_msg_adapters.diagnostics import diagnostic_array, hand_status, predictor_status
from dtwm_msg_adapters.image import rgb_to_image
from dtwm_msg_adapters.prediction import PlannerPrediction, frame_offsets_ns, prediction_to_msg
from dtwm_msg_adapters.types import ns_to_stamp, sec_to_ns

from .params import SAMPLER_PARAMS as SAMPLER_OPTIONS

if TYPE_CHECKING:
    from .predictor_node import PredictorNode

STATUS_PERIOD_S = 1.0  # status-only diagnostics (loading, bad input) at most this often
SWITCH_INTERVAL_S = 0.0002


class TactileSummary:
    """Per-hand contact state and release probabilities of one observed window."""

    def __init__(self, window, release_models: dict):
        from dtwm_data.contact_stats import release_features

        feats = release_features(window.pressure)  # (2, 4): force, area, trend, in_contact
        self.force, self.area, self.trend = feats[:, 0], feats[:, 1], feats[:, 2]
        self.in_contact = feats[:, 3] > 0
        self.prob = {}
        for chunk in (1, 2):
            model = release_models.get(chunk)
            if model is None:
                self.prob[chunk] = np.full(2, np.nan)
                continue
            p = model.predict_proba(feats)
            # A hand not in contact at t_K holds nothing it could release: probability 0.
            self.prob[chunk] = np.where(self.in_contact, p, 0.0)


class PredictionWorker(threading.Thread):
    """Model thread of :class:`PredictorNode`."""

    def __init__(self, node: "PredictorNode"):
        super().__init__(name="dtwm-model", daemon=True)
        self.node = node
        self.predictor = None
        self.release_models: dict = {}
        self.load_error: str | None = None
        self.model_name = ""
        self.windows_dropped = 0
        self.predictions = 0
        self.last_latency_ms: float | None = None
        self.last_error: str | None = None
        self.last_timings: dict[str, float] = {}
        self._pending = None
        self._cond = threading.Condition()
        self._stop_event = threading.Event()
        self._options_dirty = False
        self._bad_input = False
        self._last_status = 0.0
        self.busy = False  # a prediction is running

    # --------------------------------------------------------------- interface
    @property
    def has_pending(self) -> bool:
        return self._pending is not None

    def submit(self, window) -> None:
        with self._cond:
            if self._pending is not None:
                self.windows_dropped += 1
            self._pending = (window, time.monotonic())
            self._cond.notify()

    def options_changed(self) -> None:
        self._options_dirty = True

    def report_bad_input(self) -> None:
        self._bad_input = True

    def stop(self, timeout: float = 10.0) -> None:
        self._stop_event.set()
        with self._cond:
            self._cond.notify_all()
        if self.is_alive() and threading.current_thread() is not self:
            self.join(timeout)

    # -------------------------------------------------------------------- loop
    def start(self) -> None:
        # The model issues thousands of short torch ops per prediction, each re-taking the GIL;
        # with Python's default 5 ms switch interval a busy input thread makes every op wait up
        # to 5 ms (a convoy: measured 28.8 s instead of 1.7 s for 30 tiny-model steps under a
        # looping 30 Hz replay). A short interval, for the whole process, avoids it.
        if sys.getswitchinterval() > SWITCH_INTERVAL_S:
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        super().start()

    def run(self) -> None:
        self._load()
        while not self._stop_event.is_set():
            with self._cond:
                if self._pending is None:
                    self._cond.wait(timeout=STATUS_PERIOD_S / 2)
                item, self._pending = self._pending, None
                self.busy = item is not None
            if self._stop_event.is_set():
                break
            if item is None:
                self._maybe_status()
                continue
            try:
                self._predict_and_publish(*item)
            finally:
                self.busy = False

    def _load(self) -> None:
        from dtwm_data.contact_stats import ReleasePredictor
        from dtwm_model.predictor import Predictor, default_checkpoint

        cfg = self.node.cfg
        path = cfg["checkpoint"] or None
        self.model_name = cfg["checkpoint"] or "bundled-default"
        try:
            import torch

            if not cfg["device"].startswith("cuda") and (os.cpu_count() or 1) > 1:
                # Leave a core to the executor: on a small CPU a model using every core starves
                # the input callbacks and depth-1 camera frames are lost.
                torch.set_num_threads(max(1, (os.cpu_count() or 1) - 1))
            kwargs = {k: cfg[k] for k in SAMPLER_OPTIONS}
            for key in ("transformer_path", "vae_path", "text_encoder_path"):
                if cfg[key]:
                    kwargs[key] = cfg[key]
            self.predictor = Predictor.from_checkpoint(path, device=cfg["device"], **kwargs)
            folder = default_checkpoint() if path is None else path
            for chunk, name in keys.RELEASE_PREDICTOR_FILES.items():
                try:
                    self.release_models[chunk] = ReleasePredictor.load(f"{folder}/{name}")
                except (OSError, ValueError) as err:
                    self.node.get_logger().warning(f"release predictor chunk {chunk}: {err}")
            self.node.get_logger().info(f"model loaded ({self.model_name} on {cfg['device']})")
        except Exception as err:  # noqa: BLE001 - reported on /diagnostics, node stays up
            self.load_error = f"model failed to load: {err}"
            self.node.get_logger().error(self.load_error)

    def _apply_options(self) -> None:
        if self._options_dirty and self.predictor is not None:
            self._options_dirty = False
            self.predictor.configure(**{k: self.node.cfg[k] for k in SAMPLER_OPTIONS})

    def _predict_and_publish(self, window, t_ready: float) -> None:
        if self.predictor is None:
            self._publish_diagnostics(window, None, errors=[self.load_error or "model not loaded"])
            return
        try:
            import torch

            self._apply_options()
            gen = torch.Generator().manual_seed(int(self.node.cfg["seed"]))
            prediction = self.predictor.predict(window, generator=gen, cancel=self._stop_event)
            self.last_timings = dict(prediction.timings)
            frames = prediction.frames[: self.node.cfg["predict_frames"]]
            self._publish_frames(window, frames)
            summary = TactileSummary(window, self.release_models)
            self._publish_planner(window, frames, summary)
            self.last_latency_ms = (time.monotonic() - t_ready) * 1000.0
            self.predictions += 1
            self.last_error = None
            self._publish_diagnostics(window, summary)
        except Exception as err:  # noqa: BLE001 - one bad window must not stop the node
            if self._stop_event.is_set() or not self.node.context.ok():
                return  # shutting down: a cancelled prediction or a closed context is no error
            self.last_error = f"prediction failed: {type(err).__name__}: {err}"
            self.node.get_logger().error(self.last_error + "\n" + traceback.format_exc(limit=3))
            self._publish_diagnostics(window, None, errors=[self.last_error])

    # ---------------------------------------------------------------- publish
    def _publish_frames(self, window, frames: np.ndarray) -> None:
        t_k_ns = sec_to_ns(window.t_K)
        offsets = frame_offsets_ns(window.period, len(frames))
        types = self.node.types
        for frame, off in zip(frames, offsets):
            msg = rgb_to_image(np.ascontiguousarray(frame), "rgb8", types=types,
                               stamp=ns_to_stamp(t_k_ns + int(off), types),
                               frame_id=keys.CAMERA_FRAME_ID)
            self.node.pub_frames.publish(msg)

    def _publish_planner(self, window, frames: np.ndarray, s: TactileSummary) -> None:
        h, w = frames.shape[1:3]
        render = render_skeletons(window.joints[-1:], window.joints_valid[-1:],
                                  Pinhole.wilor_default(window.frames.shape[2],
                                                        window.frames.shape[1]), out_hw=(h, w))
        start, start_valid = hand_centroids(render)  # (1, 2, 2), (1, 2)
        centroids, visible = track_hands(frames, start[0], start_valid[0])
        pred = PlannerPrediction(
            stamp=window.t_K, period=window.period, release_probability=s.prob[1],
            release_probability_chunk2=s.prob[2], in_contact=s.in_contact, force=s.force,
            force_trend=s.trend, contact_area=s.area, num_frames=len(frames), visible=visible,
            centroids=centroids, observed_visible=start_valid[0], observed_centroids=start[0],
            pressure_missing=window.pressure_missing.sum(axis=0),
            joints_missing=window.joints_missing.sum(axis=0),
        )
        self.node.pub_prediction.publish(prediction_to_msg(pred, types=self.node.types))

    def _input_warnings(self) -> list[str]:
        node = self.node
        out = [f"dropped {n} message(s) on {topic}: {node.last_bad.get(topic, '')}"
               for topic, n in sorted(node.bad_inputs.items())]
        silent = [s for s, age in node.window.silence().items() if age is None or age > 1.0]
        if silent:
            out.append("no recent input on " + ", ".join(sorted(silent)))
        return out

    def _predictor_status(self, errors: list[str]):
        node = self.node
        extra = {f"dropped/{topic}": n for topic, n in sorted(node.bad_inputs.items())}
        extra.update({"predictions": self.predictions,
                      "windows_emitted": node.window.counters().get("windows_emitted", 0),
                      "window_restarts": node.window.counters().get("restarts", 0)})
        extra.update({f"timing/{k}_ms": round(v * 1000.0, 1) for k, v in self.last_timings.items()
                      if k in ("text", "inputs", "cache", "denoise", "decode", "total")})
        warnings = self._input_warnings()
        if self.predictor is None and not errors and self.load_error is None:
            warnings.insert(0, "model loading")
        return predictor_status(types=node.types, latency_ms=self.last_latency_ms,
                                windows_dropped=self.windows_dropped, model=self.model_name,
                                device=node.cfg["device"], errors=errors, warnings=warnings,
                                extra=extra)

    def _hand_statuses(self, window, s: TactileSummary | None) -> list:
        statuses = []
        for i, hand in enumerate(keys.HANDS):
            problems = []
            n_p, n_j = int(window.pressure_missing[:, i].sum()), int(window.joints_missing[:, i].sum())
            if n_p:
                problems.append(f"no pressure reading for {n_p} of {len(window.stamps)} frames")
            if n_j:
                problems.append(f"no joints message for {n_j} of {len(window.stamps)} frames")
            if s is None:
                problems.append("no prediction")
            statuses.append(hand_status(
                hand, types=self.node.types,
                release_probability=None if s is None else float(s.prob[1][i]),
                release_probability_chunk2=None if s is None else float(s.prob[2][i]),
                in_contact=None if s is None else bool(s.in_contact[i]),
                force=None if s is None else float(s.force[i]),
                force_trend=None if s is None else float(s.trend[i]),
                contact_area=None if s is None else float(s.area[i]), problems=problems))
        return statuses

    def _publish_diagnostics(self, window, summary: TactileSummary | None,
                             errors: list[str] | None = None) -> None:
        statuses = self._hand_statuses(window, summary) + [self._predictor_status(errors or [])]
        self.node.pub_diag.publish(diagnostic_array(statuses, types=self.node.types,
                                                    stamp=window.t_K))
        self._bad_input = False
        self._last_status = time.monotonic()

    def _maybe_status(self) -> None:
        """Between predictions: say so when the model is loading/failed or input was dropped."""
        due = time.monotonic() - self._last_status >= STATUS_PERIOD_S
        if not due or not (self._bad_input or self.predictor is None):
            return
        errors = [self.load_error] if self.load_error else []
        stamp = self.node.get_clock().now().nanoseconds / 1e9
        self.node.pub_diag.publish(diagnostic_array([self._predictor_status(errors)],
                                                    types=self.node.types, stamp=stamp))
        self._bad_input = False
        self._last_status = time.monotonic()
