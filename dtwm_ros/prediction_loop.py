"""The ROS-free prediction loop: windows in, model on its own thread, results through a callback.

:class:`PredictionLoop` owns the model thread of the predictor node, with no rclpy in sight, so
it is tested without DDS. The node feeds it windows (``submit``) and turns each
:class:`PredictionResult` into messages (``on_result``); everything the node needs to report
(state, counts, errors) is read from :meth:`PredictionLoop.snapshot`.

- **Newest window wins.** At most one window is pending; a newer one replaces it and the
  replaced one is counted in ``windows_dropped``, so a slow model never queues stale work.
- **Loading.** ``start_loading`` runs the ``load`` factory on the model thread. It is a daemon
  thread: a Ctrl-C during a long load does not wait for it (the interpreter exits and the thread
  with it), and ``wait_loaded`` returns as soon as ``stop`` is called.
- **Sampler changes cancel.** A change to a sampler parameter (``set_options``) cancels the
  running prediction between two denoising steps and runs the same window again with the new
  values (unless a newer one is pending). A user who lowers ``num_inference_steps`` from 300 gets
  a prediction at once instead of waiting out the old one; the cancelled run
  is counted in ``predictions_cancelled``.
- **Failures.** A failing prediction (or a failing ``on_result``) is reported through
  ``on_error`` and the next window is tried; nothing raises out of the thread.
- **Unloading.** ``unload`` stops the thread and drops every reference to the model, then
  returns the freed heap to the OS (``malloc_trim``) and empties the CUDA cache.
"""

from __future__ import annotations

import gc
import math
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from dtwm_data import keys
from dtwm_msg_adapters.contact import HandContact

from .allocator import release_memory
from .model_process import seeding

SWITCH_INTERVAL_S = 0.0002
IDLE, LOADING, READY, PREDICTING, FAILED, STOPPED = (
    "idle", "loading", "ready", "predicting", "failed", "stopped")


ABANDON_POLL_S = 0.1
"""How often a configure waiting for the load asks whether to give up (the node: its context
was shut down)."""
IDLE_WAIT_S = 0.5
"""How long the idle loop waits for a window before it looks at its stop flag again."""


@dataclass
class ModelBundle:
    """What ``load`` returns: the predictor facade and the release models by chunk."""

    predictor: Any
    """``dtwm_model.inference.predictor.Predictor`` (or anything with ``predict`` and ``configure``)."""
    release_models: dict = field(default_factory=dict)
    """``{1: ReleasePredictor, 2: ReleasePredictor}``; a missing chunk's probability is unknown."""
    release_errors: dict = field(default_factory=dict)
    """``{chunk: why its predictor did not load}`` (names the file), from
    ``dtwm_data.contact_stats.load_release_predictors``; each is a WARN on both hands."""
    name: str = ""
    """Model name for the diagnostics."""
    slip_warning: Any = None
    """``dtwm_data.slip_warning.SlipWarning`` of the checkpoint; None: the warning is unknown."""


@dataclass
class PredictionResult:
    """One finished prediction, ready to be turned into messages."""

    window: Any
    """The ``ObservedWindow`` predicted from."""
    frames: np.ndarray
    """(N, H, W, 3) uint8 predicted frames (N = ``predict_frames``)."""
    contacts: tuple[HandContact, HandContact]
    """Per-hand contact record at t_K (left, right)."""
    contact_problems: dict[str, list[str]]
    """Per hand: why its contact record is unknown (e.g. non-finite pressure features)."""
    timings: dict[str, float]
    """Seconds per stage: ``window`` (camera frame arrival -> window submitted, from the node),
    ``queue`` (submitted -> model started), the model's (``Prediction.timings``: inputs, text,
    cache, step_<i>, denoise, decode, total) and ``contacts``; the node adds ``outputs``
    (messages built) and ``publish``."""
    t_ready: float
    """``time.monotonic()`` when the window was complete (for ``latency_ms``)."""
    release_errors: dict = field(default_factory=dict)
    """``ModelBundle.release_errors``: chunks whose release probability is unknown, and why."""
    samples: np.ndarray | None = None
    """(S, N, H, W, 3) uint8 every sample when ``num_samples`` S > 1 (``frames`` = the first)."""
    world_model: str = "full"
    """Which parts of the world model predicted (``Prediction.world_model``)."""


def contact_records(window, release_models: dict, release_errors: dict | None = None,
                    slip_warning=None) -> tuple[tuple[HandContact, ...], dict]:
    """Per-hand :class:`HandContact` of an observed window, and per-hand problems. A hand whose
    features are not all finite gets an unknown record, so nothing non-finite reaches a planner;
    a chunk without a release model (``release_errors`` says why) leaves a hand in contact with
    an unknown probability, and is a problem of both hands whether or not they touch."""
    from dtwm_data.contact_stats import release_features

    feats = release_features(window.pressure)  # (2, 4): force, area, trend, in_contact
    probs = {}
    for chunk in (1, 2):
        model = release_models.get(chunk)
        probs[chunk] = (np.full(2, np.nan) if model is None
                        else np.asarray(model.predict_proba(np.nan_to_num(feats)), np.float64))
    errors = release_errors or {}
    missing = [f"release probability chunk {c} unknown: {errors[c]}"
               for c in (1, 2) if c not in release_models and c in errors]
    records, problems = [], {hand: list(missing) for hand in keys.HANDS}
    for h, hand in enumerate(keys.HANDS):
        force, area, trend, touching = feats[h]
        if not np.isfinite(feats[h]).all():
            problems[hand].append("non-finite pressure features: contact unknown")
            records.append(HandContact.unknown(hand))
            continue
        # A hand not in contact at t_K holds nothing it could release: probability 0.
        p1, p2 = ((float(probs[c][h]) if touching else 0.0) for c in (1, 2))
        if not all(math.isnan(p) or 0.0 <= p <= 1.0 for p in (p1, p2)):
            problems[hand].append(f"release predictor gave {p1}, {p2}: probability unknown")
            p1 = p2 = math.nan
        records.append(HandContact(hand=hand, in_contact=bool(touching), force=force,
                                   force_trend=trend, contact_area=area,
                                   release_probability=p1, release_probability_chunk2=p2))
    if slip_warning is not None:  # the slip and release warning; unknown hands stay NaN
        from dtwm_data.slip_warning import window_warning

        warn = window_warning(slip_warning, window.pressure, window.joints, window.joints_valid,
                              window.pressure_missing)
        records = [r if r.in_contact is None else r.with_warning(w) for r, w in zip(records, warn)]
    return tuple(records), problems


class _Cancel:
    """``is_set()`` of either event: the loop stopping or this prediction cancelled."""

    def __init__(self, *events: threading.Event):
        self.events = events

    def is_set(self) -> bool:
        return any(e.is_set() for e in self.events)


@dataclass
class LoopOptions:
    """What each prediction is run with (the node's sampler parameters and output size)."""

    sampler: dict[str, Any]
    """``Predictor.configure`` keyword arguments (num_inference_steps, guidance_scale, ...)."""
    seed: int = 0
    """Seed of the sampler's initial noise, per prediction."""
    predict_frames: int = keys.PREDICT_FRAMES
    """How many of the predicted frames are kept."""
    num_samples: int = 1
    """Samples drawn per window in one batched forward (the spread is published above 1)."""
    frames_size: str = "checkpoint"
    """"checkpoint" (the checkpoint's publish size), "model" (the model resolution), "camera"
    (the observed frames' size) or "HxW"."""


class PredictionLoop:
    """The model thread; see the module docstring."""

    def __init__(self, load: Callable[[], ModelBundle], options: LoopOptions,
                 on_result: Callable[[PredictionResult], None],
                 on_error: Callable[[str], None], log: Callable[[str], None] = print,
                 on_start: Callable[[Any], None] | None = None):
        self._load_fn, self.on_result, self.on_error, self.log = load, on_result, on_error, log
        self.on_start = on_start  # the window a prediction begins with (before the model runs)
        self._options, self._applied = options, None
        self.bundle: ModelBundle | None = None
        self.phase = IDLE
        self.load_error: str | None = None
        self.last_error: str | None = None
        self.predictions = self.windows_dropped = self.predictions_cancelled = 0
        self.last_timings: dict[str, float] = {}
        self._pending = None
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._loaded = threading.Event()
        self._cancel_current = threading.Event()
        self._running_sampler: dict | None = None
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ control
    def start_loading(self) -> None:
        """Load the model on a new model thread, then serve windows on it."""
        if self._thread is not None and self._thread.is_alive():
            raise RuntimeError("the prediction loop is already running")
        # The model issues thousands of short torch ops per prediction, each re-taking the GIL;
        # with Python's default 5 ms switch interval a busy input thread makes every op wait up
        # to 5 ms (measured 28.8 s instead of 1.7 s for 30 tiny-model steps under a looping
        # 30 Hz replay). A short interval, for the whole process, avoids it.
        if sys.getswitchinterval() > SWITCH_INTERVAL_S:
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._stop.clear()
        self._loaded.clear()
        self.load_error, self.phase = None, LOADING
        self._thread = threading.Thread(target=self._run, name="dtwm-model", daemon=True)
        self._thread.start()

    def wait_loaded(self, timeout: float | None = None,
                    abandon: Callable[[], bool] | None = None) -> bool:
        """Block until the model is loaded (True), failed to load, the loop stopped, or
        ``abandon()`` (polled every ABANDON_POLL_S) turned true (False)."""
        deadline = math.inf if timeout is None else time.monotonic() + timeout
        while not self._loaded.is_set():
            left = deadline - time.monotonic()
            if left <= 0 or (abandon is not None and abandon()):
                return False
            self._loaded.wait(min(left, ABANDON_POLL_S))
        return self.bundle is not None and not self._stop.is_set()

    def submit(self, window, t_ready: float | None = None, timings: dict | None = None) -> None:
        """Queue ``window`` (replacing a pending one, counted as dropped); ``timings``: stages
        before the loop (seconds), carried into the result's."""
        with self._cond:
            if self._pending is not None:
                self.windows_dropped += 1
            self._pending = (window, time.monotonic() if t_ready is None else t_ready,
                             dict(timings or {}))
            self._cond.notify()

    def set_options(self, options: LoopOptions) -> None:
        """New options for the next prediction; a sampler change cancels the running one."""
        with self._cond:
            self._options = options
            if self._running_sampler is not None and self._running_sampler != options.sampler:
                self._cancel_current.set()
            self._cond.notify()

    def pause(self) -> None:
        """Drop the pending window and cancel the running prediction (the model stays)."""
        with self._cond:
            self._pending = None
            if self._running_sampler is not None:
                self._cancel_current.set()

    def request_stop(self) -> None:
        """Ask the loop to stop, without waiting or taking the loop's lock (the node registers
        it on its context's shutdown, which ``Context.shutdown()`` runs). A configure blocked
        in :meth:`wait_loaded` returns at once. :meth:`stop` still joins the thread."""
        self._stop.set()
        self._loaded.set()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the thread. A thread still loading is not waited for (it cannot be interrupted
        and is a daemon); a prediction is cancelled at its next denoising step."""
        self._stop.set()
        self._loaded.set()
        with self._cond:
            self._cond.notify_all()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(0.2 if self.phase == LOADING else timeout)
        if self.phase != LOADING:
            self.phase = STOPPED

    def unload(self) -> None:
        """Stop and free the model and its memory (a model process is closed)."""
        self.stop()
        with self._cond:
            bundle, self.bundle, self._pending, self._applied = self.bundle, None, None, None
        close = getattr(bundle.predictor, "close", None) if bundle is not None else None
        if close is not None:
            close()
        self.phase, self.load_error = IDLE, None
        gc.collect()
        release_memory()

    @property
    def busy(self) -> bool:
        """A prediction is running or a window is pending."""
        return self.phase == PREDICTING or self._pending is not None

    def snapshot(self) -> dict[str, Any]:
        """Counts and state for the diagnostics (read from any thread)."""
        return {"phase": self.phase, "predictions": self.predictions,
                "windows_dropped": self.windows_dropped,
                "predictions_cancelled": self.predictions_cancelled,
                "load_error": self.load_error, "last_error": self.last_error,
                "timings": dict(self.last_timings),
                "model": self.bundle.name if self.bundle else "",
                "model_pid": getattr(self.bundle.predictor, "pid", None) if self.bundle else None,
                "text_disk_error": self.text_disk_error}

    @property
    def text_disk_error(self) -> str | None:
        """Why the model's prompt cache is memory-only (``PromptEncoder.disk_error``), or None."""
        text = getattr(self.bundle.predictor, "text", None) if self.bundle else None
        return getattr(text, "disk_error", None)

    # --------------------------------------------------------------------- thread
    def _run(self) -> None:
        try:
            bundle = self._load_fn()
        except Exception as err:  # noqa: BLE001 - reported, the node stays up
            self.load_error, self.phase = f"model failed to load: {err}", FAILED
            self._loaded.set()
            return
        if self._stop.is_set():  # stopped while loading: nobody will unload this one
            close = getattr(bundle.predictor, "close", None)
            if close is not None:
                close()
            return
        self.bundle, self.phase = bundle, READY
        self._loaded.set()
        while not self._stop.is_set():
            with self._cond:
                if self._pending is None:
                    self._cond.wait(timeout=IDLE_WAIT_S)
                item, self._pending = self._pending, None
                options = self._options
                if item is not None:
                    self._running_sampler = dict(options.sampler)
                    self._cancel_current.clear()
            if item is None or self._stop.is_set():
                continue
            try:
                self._predict(*item, options)
            finally:
                with self._cond:
                    self._running_sampler = None
                if self.phase == PREDICTING:
                    self.phase = READY
            # let the window go now, not when a window comes or the wait ends: its 13 camera
            # frames are one 11.4 MiB array at 480x640, held through the wait otherwise
            item = None

    def _predict(self, window, t_ready: float, before: dict, options: LoopOptions) -> None:
        from dtwm_model.inference.cancel import SamplingCancelled
        from dtwm_model.inference.frames_size import output_hw

        self.phase = PREDICTING
        predictor = self.bundle.predictor
        started = time.monotonic()
        try:
            if self.on_start is not None:
                self.on_start(window)
            if self._applied != options.sampler:
                predictor.configure(**options.sampler)
                self._applied = dict(options.sampler)
            # num_samples only when asked for: a predictor without samples still serves S = 1
            extra = {"num_samples": options.num_samples} if options.num_samples > 1 else {}
            extra.update(seeding(predictor, int(options.seed)))
            out_hw = output_hw(predictor, options.frames_size, np.asarray(window.frames).shape[1:3])
            if out_hw is not None:
                extra["out_hw"] = out_hw
            prediction = predictor.predict(window, cancel=_Cancel(self._stop, self._cancel_current),
                                           **extra)
            bundle = self.bundle
            t_contacts = time.perf_counter()
            contacts, problems = contact_records(window, bundle.release_models,
                                                 bundle.release_errors, bundle.slip_warning)
            timings = {**before, "queue": started - t_ready, **prediction.timings,
                       "contacts": time.perf_counter() - t_contacts}
            result = PredictionResult(window=window,
                                      frames=prediction.frames[: options.predict_frames],
                                      contacts=contacts, contact_problems=problems,
                                      timings=timings, t_ready=t_ready,
                                      release_errors=dict(bundle.release_errors),
                                      samples=_samples(prediction, options.predict_frames),
                                      world_model=getattr(prediction, "world_model", "full"))
            self.last_timings = result.timings
            self.on_result(result)
            self.predictions += 1
            self.last_error = None
        except SamplingCancelled:
            if self._stop.is_set():
                return
            self.predictions_cancelled += 1
            self.log("sampler parameters changed: running prediction cancelled, restarted")
            with self._cond:
                if self._pending is None:  # nothing newer: predict this window again
                    self._pending = (window, t_ready, before)
        except Exception as err:  # noqa: BLE001 - one bad window must not stop the loop
            if self._stop.is_set():
                return
            kind = getattr(err, "remote_type", type(err).__name__)  # the model process's class
            self.last_error = f"prediction failed: {kind}: {err}"
            self.on_error(self.last_error)


def _samples(prediction, n: int) -> np.ndarray | None:
    samples = getattr(prediction, "samples", None)
    return None if samples is None else samples[:, :n]
