"""The predictor's online self-evaluation off the prediction path (ROS-free wiring).

:class:`SelfEvaluation` wraps :class:`dtwm_eval.online.OnlineEvaluator` in a worker thread:

- the input callbacks hand it every camera frame and joints message (``frame``: reduced to the
  scoring size at once, outside the lock, then stored and matched to the waiting predictions
  under it; ``joints``: the same, without the reduction), and the model thread every published
  prediction (``prediction``: a few references and frame K at the model's resolution,
  ``pending_from``, after the messages are out; matched to the frames already in);
- the worker takes complete predictions one at a time, scores each outside the lock, and hands
  each :class:`~dtwm_eval.online_scores.Scored` to ``on_scored`` (the node publishes it);
- its thread runs at the lowest CPU priority (``nice`` 19, Linux), so on a loaded CPU the
  model and the input callbacks go first, and it waits to score while ``defer()`` says a
  prediction is running (at most ``MAX_DEFER_S`` each time): priority does not share the
  interpreter lock, and its Python-heavy scoring made every torch op of a running prediction
  wait for it (the reduction of new frames is not the worker's: handed to it at camera size,
  0.9 MB each at 480x640, they waited until it came to them, and while it scored on a busy CPU
  they piled up, 54 MiB of them after ``benchmarks/node_memory.py``'s replay);
  ``benchmarks/self_eval_latency.py`` measures the node's latency with it switched on and off.

``snapshot`` gives the counters, the newest scores and the running figures for the 1 Hz status.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Callable

import numpy as np

from dtwm_eval.online import OnlineEvaluator, PendingPrediction, SelfEvalConfig
from dtwm_eval.online_scores import Scored

POLL_S = 0.1
DEFER_POLL_S = 0.01
MAX_DEFER_S = 2.0
"""The longest the worker waits for a prediction to end before it scores anyway (a node that
predicts back to back still gets its self-evaluation)."""


def held_frame(frame_k: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """Frame K as the model sees it at its resolution ``hw``: what an anchored model that
    predicts no change publishes, i.e. the held-frame forecast."""
    # the model's resize (``frames_to_tensor``) in uint8: its float round trip is exact, and
    # the node's process need not import torch
    from dtwm_data.video_io import resize_frames

    return resize_frames(np.asarray(frame_k)[None], hw, "model")[0]


def pending_from(result, stamps_ns: np.ndarray, extra: dict[str, float]) -> PendingPrediction:
    """The record of a published prediction (``PredictionResult``), frame K reduced to the
    model's resolution at once (``held_frame``, ~1 ms: a camera-size copy waited with each
    prediction, 0.9 MB at 480x640, eight with a backlog); its ``extra`` also names the world
    model that predicted (``world_model``: full, motion or held), reported as
    ``last/world_model``. Frame K is copied: a view would keep the whole window (13 camera
    frames, ~12 MB) alive for as long as the prediction waits to be scored."""
    w = result.window
    extra = {**extra, "world_model": getattr(result, "world_model", "full")}
    return PendingPrediction(t_k=float(w.t_K), stamps_ns=np.asarray(stamps_ns, np.int64),
                             frames=result.frames,
                             held=np.array(held_frame(w.frames[-1], result.frames.shape[1:3])),
                             start_joints=np.asarray(w.joints[-1]),
                             start_valid=np.asarray(w.joints_valid[-1], bool),
                             period=float(w.period), camera_hw=tuple(w.frames.shape[1:3]),
                             extra=dict(extra))


class SelfEvaluation:
    """See the module docstring."""

    def __init__(self, cfg: SelfEvalConfig, on_scored: Callable[[Scored], None],
                 on_error: Callable[[str], None] = print,
                 defer: Callable[[], bool] = lambda: False):
        self.evaluator = OnlineEvaluator(cfg)
        self.on_scored, self.on_error, self.defer = on_scored, on_error, defer
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._in_hand: list[PendingPrediction] = []  # taken from the evaluator, not yet recorded

    # ------------------------------------------------------------------ inputs
    def frame(self, stamp: float, rgb: np.ndarray) -> None:
        """A camera frame, reduced here outside the lock (``cv2.resize`` lets the interpreter
        lock go), then stored under it: ``OnlineEvaluator.add_frame`` would reduce under it."""
        evaluator = self.evaluator
        reduced = evaluator.reduce(rgb)
        with self._lock:
            if self.evaluator is evaluator:  # not reconfigured meanwhile
                evaluator.store(stamp, reduced)

    def joints(self, hand: str, stamp: float, joints: np.ndarray | None) -> None:
        with self._lock:
            self.evaluator.add_joints(hand, stamp, joints)

    def started(self, t_k: float) -> None:
        """A prediction from ``t_k`` began (``OnlineEvaluator.started``)."""
        with self._lock:
            self.evaluator.started(t_k)

    def prediction(self, pending: PendingPrediction) -> None:
        with self._lock:
            self.evaluator.add_prediction(pending)
        self._wake.set()

    # ----------------------------------------------------------------- control
    def start(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="dtwm-self-eval", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
        self._thread = None

    def reset(self) -> None:
        with self._lock:
            self.evaluator.reset()

    def reconfigure(self, cfg: SelfEvalConfig) -> None:
        """New settings; the running figures start over (their window may have changed)."""
        with self._lock:
            old = self.evaluator
            self.evaluator = OnlineEvaluator(cfg, old.clock)
            self.evaluator.dropped, self.evaluator.scored = old.dropped, old.scored
            self.evaluator.cost_s = old.cost_s  # the machine did not change

    @property
    def idle(self) -> bool:
        """Nothing waiting for frames and nothing being scored."""
        with self._lock:
            return not self.evaluator.pending and not self._in_hand

    def snapshot(self) -> dict[str, Any]:
        """Counters, newest scores, running figures and the latest drop (any thread)."""
        with self._lock:
            ev = self.evaluator
            return {"counters": ev.counters(taken=self._in_hand), "last": ev.last,
                    "summary": ev.running.summary(), "window_s": ev.cfg.window_s,
                    "last_drop": ev.last_drop}

    # ------------------------------------------------------------------ worker
    def _wait_for_model(self) -> None:
        """Wait while ``defer()`` (a prediction runs), at most ``MAX_DEFER_S``, or until stopped."""
        deadline = time.monotonic() + MAX_DEFER_S
        while self.defer() and time.monotonic() < deadline and not self._stop.wait(DEFER_POLL_S):
            pass

    def _run(self) -> None:
        try:  # the lowest priority for this thread only (Linux: a thread is a task)
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
        except (AttributeError, OSError):
            pass
        busy = False
        while not self._stop.is_set():
            if not busy:  # behind: the next one at once
                self._wake.wait(POLL_S)
                self._wake.clear()
            with self._lock:  # one at a time: the rest wait under max_pending (oldest first)
                evaluator = self.evaluator
                self._in_hand = evaluator.take_ready(limit=1)
            busy = bool(self._in_hand)
            if busy:
                self._wait_for_model()
                if self._stop.is_set():
                    return
                self._score(evaluator, self._in_hand[0])

    def _score(self, evaluator: OnlineEvaluator, p: PendingPrediction) -> None:
        """Score the oldest prediction in hand, ``p``, record it and hand it to ``on_scored``."""
        cpu = time.thread_time()
        try:
            item = evaluator.score_or_count(p)
        except Exception as err:  # noqa: BLE001 - the worker must outlive a bad record
            item = None
            evaluator.count_drop("failed", f"scoring t_K={p.t_k:.3f} failed: {err}")
        with self._lock:
            evaluator.note_cost(time.thread_time() - cpu)  # what the CPU share is measured in
            del self._in_hand[0]  # p
            if item is not None:
                evaluator.record(item)
        if item is None:
            self.on_error(evaluator.last_drop)
            return
        try:
            self.on_scored(item)
        except Exception as err:  # noqa: BLE001 - publishing must not kill the worker
            self.on_error(f"self-evaluation: publishing t_K={item.t_k:.3f} failed: {err}")
