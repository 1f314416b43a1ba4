"""``ros2 run dtwm_ros predictor``: the DTWM predictor, a managed node (wiring only).

Lifecycle (docs/ros-interfaces.md, revision 2): *configure* loads the model (on the model
thread of :class:`~dtwm_ros.prediction_loop.PredictionLoop`; the transition waits for it) and
creates the publishers and subscriptions; *activate* starts predicting; *deactivate* stops all
output and keeps the model; *cleanup* frees the model and its memory; *shutdown* exits. With
``autostart`` (default true) the node configures and activates itself once it spins.

Callback groups: the inputs (cheap decoding into the window), the 1 Hz diagnostics timer and
the lifecycle/parameter services each have their own, so neither a model load nor a prediction
can hold up the diagnostics. Inputs are decoded by ``dtwm_msg_adapters`` and aligned by
``dtwm_data.window.StreamWindow``; faults go to :class:`~dtwm_ros.health.Health`.
"""

from __future__ import annotations

if __name__ == "__main__":  # a Ctrl-C during the imports below (seconds): exit 130, no traceback
    import os as _os
    import signal as _signal
    _signal.signal(_signal.SIGINT, lambda *_: _os._exit(130))

import os
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import MultiThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from dtwm_data.window import StreamWindow, WindowConfig
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters import types as msg_types
from dtwm_msg_adapters.types import sec_to_ns

from . import params as P
from . import qos_check
from . import self_eval_node as SE
from . import wiring as W
from .allocator import tune_allocator
from .dds_profile import FASTDDS_ENV, apply_default
from .guard import Guard
from .health import Health
from .outputs import FramePacer, build_outputs
from .prediction_loop import LoopOptions, PredictionLoop
from .process_exit import leave
from .spin import spin_node
from .status import Reporter, predictor_state

DIAGNOSTICS_PERIOD_S = 1.0
LOG_PERIOD_S = 10.0  # a fault that stays active is logged again at most this often


class PredictorNode(LifecycleNode):
    """Subscribes to camera, gloves, joints and task; publishes predictions and diagnostics."""

    def __init__(self, **node_kwargs):
        super().__init__("dtwm_predictor", **node_kwargs)
        self.input_subs: dict = {}  # contract topic -> its subscription (qos_check)
        W.coerce_overrides(self)
        self.cfg = W.declare(self)
        bad = [r for r in (P.check(k, v) for k, v in self.cfg.items()) if r]
        if bad:
            raise ValueError("invalid parameters: " + "; ".join(bad))
        self.health = Health(self.cfg["clean_period"])
        self._log_times: dict[str, float] = {}
        # every callback below runs behind the guard: an exception is a counted fault, not the end
        self.guard = Guard(lambda key, message: self.fault(key, message), self.context.ok)
        self._guard_transitions()
        self.add_pre_set_parameters_callback(
            self.guard.wrap("parameters/pre_set", W.coerce_parameters, lambda params: params))
        self.add_on_set_parameters_callback(self.guard.wrap(
            "parameters/on_set", self._on_set_parameters, lambda params: SetParametersResult(
                successful=False, reason="internal error (see /diagnostics)")))
        self.add_post_set_parameters_callback(
            self.guard.wrap("parameters/post_set", self._after_set_parameters))

        self.types = msg_types.ros_types()
        self.reporter = Reporter(self.get_fully_qualified_name(), self.types, self.health)
        self.window = StreamWindow(self._window_config())
        self.task_from_topic = False
        self.lifecycle = "unconfigured"
        self.arrivals: dict[str, float] = {}
        self.last_window_at: float | None = None
        self.pub = {}
        self.subs: list = []
        self.resolved_topics: dict[str, str] = {}
        self.pacer: FramePacer | None = None
        self.camera_frame_id = C.CAMERA_FRAME_ID  # the input camera's, once a frame names one
        self.camera_hw: tuple[int, int] | None = None
        self.camera_intrinsics = None  # dtwm_msg_adapters.camera_info.Intrinsics
        self.loop = PredictionLoop(self._load_model, self._loop_options(), self._publish_result,
                                   self._prediction_failed, self.get_logger().info,
                                   on_start=self.guard.wrap(  # a fault here spares the prediction
                                       "self_evaluation/started",
                                       lambda window: SE.prediction_started(self, window)))
        # Ctrl-C shuts the context down before teardown begins: stop the loop then, not only
        # in destroy_node, which a second Ctrl-C may skip.
        self.context.on_shutdown(self.loop.request_stop)
        self.self_eval = SE.make(self)
        self.inputs_group = MutuallyExclusiveCallbackGroup()
        # Published in every lifecycle state, so a plain publisher, not a lifecycle one.
        self.pub_diag = self.create_publisher(DiagnosticArray, C.TOPIC_DIAGNOSTICS, 10)
        # A steady clock: under use_sim_time a ROS-time timer stops while no /clock is published
        # (before a bag starts, after it ends), and the contract wants 1 Hz at all times.
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._tick,
                          callback_group=MutuallyExclusiveCallbackGroup(),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.cfg["autostart"]:
            # its own group: ~/get_state (default group) answers "configuring" during the load
            self._autostart = self.create_timer(0.0, self._start,
                                                callback_group=MutuallyExclusiveCallbackGroup())
        self.guard.entities(self)  # the timers and the lifecycle/parameter services
        self.get_logger().info(
            f"dtwm predictor up: checkpoint={self.cfg['checkpoint'] or '<bundled default>'} "
            f"device={self.cfg['device']} autostart={self.cfg['autostart']}")

    # ---------------------------------------------------------------- lifecycle
    def _guard_transitions(self) -> None:
        """rclpy turns an exception in a transition callback into ERROR without a word; behind
        the guard it is reported too. (``_callbacks``: rclpy's state-id -> callback table.)"""
        for state_id, cb in list(self._callbacks.items()):
            self._callbacks[state_id] = self.guard.wrap(
                f"transition/{cb.__name__}", cb, lambda state: TransitionCallbackReturn.ERROR)

    # No default QoS event handlers (rclpy's incompatible-QoS log line): the executor re-adds
    # every handler to its wait set on each wake, which cost more than the rest of the wake
    # (dtwm_ros.qos_check, which reports the same incompatibility in the diagnostics instead).
    def create_publisher(self, *args, **kwargs):
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_lifecycle_publisher(self, *args, **kwargs):  # rclpy calls Node's, not ours
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_lifecycle_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        kwargs.setdefault("event_callbacks",
                          SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)

    def _start(self) -> None:
        self._autostart.cancel()
        if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.lifecycle = "configuring"
        self.loop.start_loading()
        # Ctrl-C shuts the context down in rclpy's C++ handler without running the Python
        # on_shutdown callbacks (Jazzy), and a second Ctrl-C may cut the teardown that stops
        # the loop: polling the context is what lets this executor thread (which the
        # interpreter joins at exit) return in every case.
        if not self.loop.wait_loaded(abandon=lambda: not self.context.ok()):
            if self.loop.load_error:
                self.get_logger().error(self.loop.load_error)
            else:
                self.get_logger().info("configure abandoned: the node is shutting down")
            self.lifecycle = "unconfigured"
            return TransitionCallbackReturn.FAILURE
        self.window.config = self._window_config()  # the model decides how much past a window keeps
        self.pub = {**W.make_publishers(self), **SE.make_publishers(self)}
        self.self_eval.start()
        if not self.subs:
            # Created once and kept: destroying a subscription while another executor thread
            # waits on it raises InvalidHandle there; unconfigured, the callbacks ignore input.
            self.subs = W.make_subscriptions(self, self.inputs_group)
            self.guard.entities(self)
        self.pacer = FramePacer()
        self.lifecycle = "inactive"
        self.get_logger().info(f"model loaded ({self.loop.bundle.name} on {self.cfg['device']})")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.lifecycle = "active"
        self.arrivals.clear()
        self.window.reset()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.lifecycle = "inactive"
        self.loop.pause()
        if self.pacer is not None:
            self.pacer.cancel()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        self.lifecycle = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.lifecycle = "shutting down"
        self._teardown()
        self.lifecycle = "finalized"
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
        if self.pacer is not None:
            self.pacer.stop()
            self.pacer = None
        self.loop.unload()
        self.self_eval.stop()
        self.self_eval.reset()
        self.reporter.forget()
        self.window.reset()
        for pub in self.pub.values():
            self.destroy_lifecycle_publisher(pub)
        self.pub = {}

    def _load_model(self):
        return W.load_bundle(self.cfg, self.get_logger())

    def destroy_node(self):
        self.loop.stop(timeout=5.0)
        self.self_eval.stop()
        if self.pacer is not None:
            self.pacer.stop()
        return super().destroy_node()

    # --------------------------------------------------------------- parameters
    def _window_config(self) -> WindowConfig:
        bundle = self.loop.bundle if hasattr(self, "loop") else None
        return W.window_config(self.cfg, bundle.predictor.context_frames if bundle is not None else 0)

    def _loop_options(self) -> LoopOptions:
        return LoopOptions(sampler=P.predictor_settings(self.cfg),
                           seed=self.cfg["seed"], predict_frames=self.cfg["predict_frames"],
                           num_samples=self.cfg["num_samples"], frames_size=self.cfg["frames_size"])

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate only: nothing is applied until every parameter of the call is accepted."""
        reasons = [r for r in (P.check(p.name, p.value) for p in parameters) if r]
        return SetParametersResult(successful=not reasons, reason="; ".join(reasons))

    def _after_set_parameters(self, parameters: list[Parameter]) -> None:
        names = {p.name for p in parameters}
        self.cfg.update({p.name: p.value for p in parameters if p.name in self.cfg})
        if names & {"prediction_period", "sync_tolerance"}:
            self.window.config = self._window_config()
        if "task" in names and not self.task_from_topic:
            self.window.set_task(self.cfg["task"])  # the fallback, until `task` is published
        if "clean_period" in names:
            self.health.clean_s = self.cfg["clean_period"]
        if names & set(P.SAMPLER_PARAMS + ("sampler", "seed", "predict_frames", "num_samples", "frames_size")):
            self.loop.set_options(self._loop_options())
        SE.after_set(self, names)

    # ------------------------------------------------------------------- inputs
    def fault(self, key: str, message: str, hand: str | None = None) -> None:
        """Count a fault (never raises); log it when it is new, then at most every 10 s."""
        fresh = self.health.report(key, message, hand=hand)
        self.log_limited(key, f"{message} ({self.health.counts()[key]} so far)", fresh)

    def log_limited(self, key: str, message: str, force: bool = False) -> None:
        """Log a warning about ``key`` at most every 10 s (at once when ``force``)."""
        now = time.monotonic()
        if force or now - self._log_times.get(key, -1e9) >= LOG_PERIOD_S:
            self._log_times[key] = now
            self.get_logger().warning(message)

    def accepting(self, topic: str) -> bool:
        """Note the arrival; False when the node is not configured (input ignored)."""
        self.arrivals[topic] = time.monotonic()
        return self.lifecycle in ("inactive", "active")

    def window_ready(self, window) -> None:
        self.last_window_at = now = time.monotonic()
        if self.lifecycle == "active":
            # the t_K camera frame arrived at the start of this callback (``accepting``)
            arrived = self.arrivals.get(C.TOPIC_CAMERA, now)
            self.loop.submit(window, t_ready=now, timings={"window": now - arrived})

    # ------------------------------------------------------------------ outputs
    def _publish_result(self, result) -> None:
        """Build every message first (raises before anything is out), then publish."""
        if self.lifecycle != "active":
            return
        t0 = time.perf_counter()
        batch = build_outputs(result, self.types, self.camera_frame_id, self.camera_intrinsics)
        t1 = time.perf_counter()
        result.timings["outputs"] = t1 - t0
        pub = self.pub
        if self.cfg["frames_mode"] == "paced":
            def release(i: int) -> None:
                pub["frames"].publish(batch.frames[i])
                if batch.camera_infos:
                    pub["camera_info"].publish(batch.camera_infos[i])
                for m in batch.frame_overlays[i]:
                    pub["overlay"].publish(m)
            self.pacer.schedule(self.guard.wrap("publish/paced_frames", release),
                                len(batch.frames), batch.period)
        else:
            for i, (frame, markers) in enumerate(zip(batch.frames, batch.frame_overlays)):
                pub["frames"].publish(frame)
                if batch.camera_infos:
                    pub["camera_info"].publish(batch.camera_infos[i])
                for m in markers:
                    pub["overlay"].publish(m)
        pub["prediction"].publish(batch.planner)
        for m in batch.camera_overlay:
            pub["camera_overlay"].publish(m)
        result.timings["publish"] = time.perf_counter() - t1
        # burst: the last frame is out now (the contract's latency); paced: frames follow
        latency_ms = (time.monotonic() - result.t_ready) * 1000.0
        self.reporter.prediction_done(result, latency_ms)
        self.pub_diag.publish(self._diagnostics(t_k=result.window.t_K))
        SE.after_publish(self, result, batch)

    def _prediction_failed(self, message: str) -> None:
        if not self.context.ok():
            return  # Ctrl-C: the publishers died under the prediction; nothing to report
        self.get_logger().error(message)
        self.pub_diag.publish(self._diagnostics())

    def _tick(self) -> None:
        """The 1 Hz diagnostics: silence, window counters, state. Never touches the model."""
        if self.lifecycle == "active":
            now = time.monotonic()
            for topic in W.input_topics():
                seen = self.arrivals.get(topic)
                if seen is None or now - seen > self.cfg["input_timeout"]:
                    what = "no message yet" if seen is None else f"silent for {now - seen:.1f} s"
                    self.fault(f"silence/{topic}", f"{W.resolved(self, topic)}: {what}"
                               + self._qos_hint(topic), hand=W.hand_of_topic(topic))
        for key in self.health.observe_counters(self.window.counters()):
            # what the window dropped or repaired, and why (duplicate, invalid stamp, outlier ...)
            self.log_limited(f"window/{key}", self.health.message(f"window/{key}"))
        disk_error = self.loop.text_disk_error
        if disk_error and self.health.report_once("text/disk_error", disk_error):
            self.get_logger().warning(disk_error)
        for f in self.health.newly_cleared():
            self.get_logger().info(f"clean again for {self.health.clean_s:g} s: {f.key} "
                                   f"({f.count} in all)")
        self.pub_diag.publish(self._diagnostics())

    def _qos_hint(self, topic: str) -> str:
        """``"; incompatible QoS: <publisher> offers ..."`` when a publisher on a silent input
        cannot reach its subscription, else ""."""
        sub = self.input_subs.get(topic)
        found = qos_check.incompatible_publishers(self, sub) if sub is not None else []
        return f"; incompatible QoS: {'; '.join(found)}" if found else ""

    def _diagnostics(self, t_k: float | None = None):
        """One /diagnostics array, stamped with the node's clock now (the one stamp rule,
        docs/ros-interfaces.md); a per-prediction array names its prediction by ``t_K``."""
        stamp = self.get_clock().now().nanoseconds / 1e9
        loop = self.loop.snapshot()
        recent = max(2.0 * self.cfg["prediction_period"], 2.0)
        waiting = not self.loop.busy and (self.last_window_at is None
                                          or time.monotonic() - self.last_window_at > recent)
        array = self.reporter.array(
            stamp, state=predictor_state(self.lifecycle, loop["phase"], waiting), loop=loop,
            device=self.cfg["device"], counters=self.window.counters(),
            extra={"lifecycle": self.lifecycle, "rss_mib": W.rss_mib(),
                   **({} if loop["model_pid"] is None else  # the model's own process
                      {"model_pid": str(loop["model_pid"]),
                       "model_rss_mib": W.rss_mib(loop["model_pid"])}),
                   "frames_mode": self.cfg["frames_mode"],
                   # the Fast DDS profile in effect (dtwm_ros.dds_profile); "": its defaults
                   "dds_profile": os.environ.get(FASTDDS_ENV, ""),
                   **({} if t_k is None else {C.DIAG_KEY_T_K: str(sec_to_ns(t_k))})})
        array.status.append(SE.status(self))
        return array


USAGE = f"""usage: ros2 run dtwm_ros predictor [--ros-args -p NAME:=VALUE ... | --params-file FILE]

The DTWM predictor, a managed (lifecycle) node. Subscribes to {C.TOPIC_CAMERA},
{C.TOPIC_PRESSURE['left']}, {C.TOPIC_PRESSURE['right']}, {C.TOPIC_JOINTS['left']},
{C.TOPIC_JOINTS['right']} and {C.TOPIC_TASK}; publishes {C.TOPIC_PREDICTED_FRAMES},
{C.TOPIC_PREDICTION}, {C.TOPIC_OVERLAY_PREDICTED}, {C.TOPIC_OVERLAY_CAMERA},
{C.TOPIC_SELF_EVALUATION}, {C.TOPIC_PREDICTION_SPREAD} and {C.TOPIC_DIAGNOSTICS}.

parameters:
{P.help_text()}
"""


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if "-h" in argv[1:] or "--help" in argv[1:]:
        print(USAGE)
        return 0
    tune_allocator()  # before any thread: a resident size that holds over hours
    apply_default()  # the package's Fast DDS profile, as the launch file sets it (dds_profile)
    # The lifecycle/parameter services, the inputs, the diagnostics timer and the autostart:
    # one thread each, so a configure that waits for the model never stops the diagnostics.
    # no interpreter finalisation with daemon threads in C++ (process_exit.leave)
    leave(spin_node(argv, PredictorNode, lambda: MultiThreadedExecutor(num_threads=4)))


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
