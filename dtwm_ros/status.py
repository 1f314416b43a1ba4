"""The three diagnostics statuses of the predictor, from its state and its fault register.

ROS-free. :class:`Reporter` builds the DiagnosticArray the node publishes from its 1 Hz timer
and after each prediction (stamped t_K), so both say the same thing:

- ``<node>: predictor``: ``state`` (loading / waiting for input / predicting / inactive / ...),
  ERROR while the model failed to load or the last prediction failed, WARN while an input
  fault is active (:mod:`dtwm_ros.health`), else OK. Values also carry every fault's running
  count (``fault/<key>``), the window's counters (``window/<key>``), the model timings, and
  ``text.disk_error`` (why the prompt cache is memory-only) for as long as it is so: the node
  reports that once as the fault ``text/disk_error`` (a WARN that clears after the clean
  period, as every fault does: prediction is unaffected), and the key stays as the record.
- ``<node>: left hand`` / ``right hand``: the latest contact record (unknown before the first
  prediction), WARN while a fault of that hand is active or its latest window lacked readings,
  had readings that were not OK (``ObservedWindow.pressure_problems``), or a release predictor
  is missing (``release_model_missing`` true, the file and the reason in the message). Values
  add ``pressure_quality`` (the window's worst ``PressureQuality`` code for the hand, as on the
  planner message) and ``release_model_missing``.
"""

from __future__ import annotations

import time
from typing import Any, Sequence

from dtwm_data import keys
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.contact import HandContact
from dtwm_msg_adapters.diagnostics import diagnostic_array, hand_status, predictor_status
from dtwm_msg_adapters.types import MessageTypes

from . import prediction_loop as L
from .health import Health

# Stages of one prediction in the order they run (``PredictionResult.timings``); each denoising
# step is reported too, as ``timing/step_<i>_ms``.
TIMINGS = ("window", "queue", "inputs", "text", "cache", "denoise", "decode", "motion", "contacts", "total",
           "outputs", "publish")


def timing_values(timings: dict[str, float]) -> dict[str, float]:
    """``{"timing/<stage>_ms": ms}`` of the stages and steps in ``timings`` (seconds)."""
    return {f"timing/{k}_ms": round(v * 1000.0, 1) for k, v in timings.items()
            if k in TIMINGS or k.startswith("step_")}


def predictor_state(lifecycle: str, phase: str, waiting: bool) -> str:
    """The ``state`` key: lifecycle ``unconfigured`` / ``inactive`` / ``active`` / ``finalized``
    combined with the loop's phase; ``waiting``: no complete window can form yet."""
    if phase == L.FAILED:
        return C.STATE_FAILED
    if phase == L.LOADING:
        return C.STATE_LOADING
    if lifecycle in ("finalized", "shutting down"):
        return C.STATE_SHUTTING_DOWN
    if lifecycle == "unconfigured":
        return C.STATE_UNCONFIGURED
    if lifecycle != "active":
        return C.STATE_INACTIVE
    if phase == L.PREDICTING:
        return C.STATE_PREDICTING
    return C.STATE_WAITING if waiting else C.STATE_PREDICTING


class Reporter:
    """Builds the statuses; holds the latest contact records between predictions."""

    def __init__(self, node_fqn: str, types: MessageTypes, health: Health):
        self.node_fqn, self.types, self.health = node_fqn, types, health
        self.contacts: tuple[HandContact, ...] = tuple(HandContact.unknown(h) for h in keys.HANDS)
        self.window_problems: dict[str, list[str]] = {h: [] for h in keys.HANDS}
        self.hand_values: dict[str, dict[str, Any]] = {h: {} for h in keys.HANDS}
        self.last_prediction_at: float | None = None
        self.latency_ms: float | None = None

    def prediction_done(self, result, latency_ms: float) -> None:
        """Keep the contact record and the window's data gaps of a published prediction."""
        w = result.window
        n = len(w.stamps)
        missing_model = bool(result.release_errors)
        for i, hand in enumerate(keys.HANDS):
            problems = list(result.contact_problems.get(hand, []))
            # the window's per-hand pressure-quality flag (clipped, repaired, rejected, dead glove)
            problems += list(w.pressure_problems(i))
            self.hand_values[hand] = {"pressure_quality": int(w.hand_quality(i)),
                                      "release_model_missing": missing_model}
            n_p, n_j = int(w.pressure_missing[:, i].sum()), int(w.joints_missing[:, i].sum())
            if n_p:
                problems.append(f"no pressure reading for {n_p} of {n} frames")
            if n_j:
                problems.append(f"no joints message for {n_j} of {n} frames")
            self.window_problems[hand] = problems
        self.contacts = tuple(result.contacts)
        self.last_prediction_at = time.monotonic()
        self.latency_ms = latency_ms

    def forget(self) -> None:
        """Back to unknown contact (the model was unloaded)."""
        self.__init__(self.node_fqn, self.types, self.health)

    def _hand_statuses(self) -> list:
        out = []
        age = (None if self.last_prediction_at is None
               else round(time.monotonic() - self.last_prediction_at, 3))
        for hand, contact in zip(keys.HANDS, self.contacts):
            problems = [f.message for f in self.health.active(hand)] + self.window_problems[hand]
            out.append(hand_status(self.node_fqn, contact, types=self.types, problems=problems,
                                   extra={**self.hand_values[hand], "prediction_age_s": age}))
        return out

    def _predictor_status(self, state: str, loop: dict[str, Any], device: str,
                          errors: Sequence[str], extra: dict[str, Any]):
        errors = [e for e in (loop["load_error"], loop["last_error"], *errors) if e]
        warnings = [f.message for f in self.health.active(any_hand=True)]
        values = {"predictions": loop["predictions"],
                  "predictions_cancelled": loop["predictions_cancelled"],
                  "clean_for_s": round(min(self.health.clean_for(), 1e9), 3), **extra}
        if loop.get("text_disk_error"):
            values["text.disk_error"] = loop["text_disk_error"]
        values.update({f"fault/{k}": n for k, n in self.health.counts().items()})
        values.update(timing_values(loop["timings"]))
        return predictor_status(self.node_fqn, types=self.types, state=state,
                                latency_ms=self.latency_ms,
                                windows_dropped=loop["windows_dropped"],
                                model=loop["model"] or "", device=device, errors=errors,
                                warnings=warnings, extra=values)

    def array(self, stamp: Any, *, state: str, loop: dict[str, Any], device: str,
              counters: dict[str, int], errors: Sequence[str] = (),
              extra: dict[str, Any] | None = None):
        """The DiagnosticArray of all three statuses, stamped ``stamp``."""
        values = {f"window/{k}": v for k, v in sorted(counters.items())}
        values.update(extra or {})
        statuses = self._hand_statuses() + [
            self._predictor_status(state, loop, device, errors, values)]
        return diagnostic_array(statuses, types=self.types, stamp=stamp)
