"""The predictor node's self-evaluation and spread wiring (called from ``predictor_node``).

Kept out of the lifecycle file: the :class:`~dtwm_ros.self_evaluation.SelfEvaluation` worker
is built from the node's parameters, fed by the input callbacks and by each published
prediction, and its figures go out as the ``self_evaluation`` status (in every
``/diagnostics`` array) and, per scored prediction, on ``dtwm/self_evaluation``. The spread
image of a multi-sample prediction goes out on ``dtwm/prediction_spread``.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Image

from dtwm_eval.online import SelfEvalConfig
from dtwm_eval.online_scores import METRICS, worse_than_held
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.diagnostics import diagnostic_array
from dtwm_msg_adapters.self_evaluation import self_evaluation_status, status_values

from .self_evaluation import SelfEvaluation, pending_from

PARAMS = ("self_evaluation", "self_evaluation_window", "self_evaluation_max_pending",
          "self_evaluation_cpu_share", "sync_tolerance")


def config(cfg: dict) -> SelfEvalConfig:
    tol = cfg["sync_tolerance"]
    return SelfEvalConfig(window_s=cfg["self_evaluation_window"],
                          max_pending=cfg["self_evaluation_max_pending"],
                          cpu_share=cfg["self_evaluation_cpu_share"],
                          sync_tolerance=tol if tol > 0 else None)


def make(node) -> SelfEvaluation:
    # the worker's publishing, behind the node's guard: a failure there is a counted fault
    on_scored = node.guard.wrap("self_evaluation/publish", lambda item: publish_scored(node, item))
    return SelfEvaluation(config(node.cfg), on_scored=on_scored,
                          on_error=lambda m: node.log_limited("self_evaluation/failed", m),
                          defer=lambda: node.loop.busy)


def make_publishers(node) -> dict:
    """The lifecycle publishers of ``dtwm/self_evaluation`` and ``dtwm/prediction_spread``."""
    return {"self_evaluation": node.create_lifecycle_publisher(
                DiagnosticArray, C.TOPIC_SELF_EVALUATION, 10),
            "spread": node.create_lifecycle_publisher(Image, C.TOPIC_PREDICTION_SPREAD, 10)}


def enabled(node) -> bool:
    return bool(node.cfg["self_evaluation"]) and node.lifecycle == "active"


def prediction_started(node, window) -> None:
    """The model thread took ``window``: the history needs no frame at or before its t_K."""
    if enabled(node):
        node.self_eval.started(float(window.t_K))


def after_publish(node, result, batch) -> None:
    """The published prediction: its spread image out, its record to the worker."""
    if batch.spread.image is not None:
        node.pub["spread"].publish(batch.spread.image)
    if enabled(node):
        node.self_eval.prediction(pending_from(
            result, batch.prediction.stamp_ns + batch.prediction.frame_offsets_ns,
            batch.spread.summary))


def status(node):
    """The ``<node>: self_evaluation`` status of the worker's current figures."""
    snap = node.self_eval.snapshot()
    values = status_values(counters=snap["counters"], last=snap["last"],
                           summary=snap["summary"], metrics=METRICS, window_s=snap["window_s"])
    if not node.cfg["self_evaluation"]:
        message = "disabled (parameter self_evaluation)"
    elif snap["last"] is None:
        message = "no prediction scored yet"
    else:
        message = snap["last_drop"] and f"ok; latest drop: {snap['last_drop']}"
    return self_evaluation_status(node.get_fully_qualified_name(), types=node.types,
                                  values=values, worse=worse_than_held(snap["summary"]),
                                  message=message)


def publish_scored(node, item) -> None:
    """Worker thread: one scored prediction, on ``dtwm/self_evaluation`` stamped its t_K."""
    pub = node.pub.get("self_evaluation")
    if pub is not None and node.lifecycle == "active":
        pub.publish(diagnostic_array([status(node)], types=node.types, stamp=item.t_k))


def after_set(node, names: set[str]) -> None:
    """Apply changed parameters (already validated)."""
    if names & {"self_evaluation_window", "self_evaluation_max_pending",
                 "self_evaluation_cpu_share", "sync_tolerance"}:
        node.self_eval.reconfigure(config(node.cfg))
    if "self_evaluation" in names and not node.cfg["self_evaluation"]:
        node.self_eval.reset()
