"""Real predictor processes and an in-test injector for the fault-injection tests.

:class:`NodeProcess` runs ``python -m dtwm_ros.predictor_node`` (what ``ros2 run dtwm_ros
predictor`` runs) with ``--ros-args``; its output is collected for the assertions. The
:class:`Injector` is one rclpy node in the test process: it streams clean 30 Hz input into a
namespace (camera first, then the side streams: Fast DDS may drop a small message published
just before a large one from the same process), publishes faulty messages on request, records
every DiagnosticArray, and calls the lifecycle and parameter services. Every wait is bounded.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from waits import resend_until, wait_for  # noqa: F401 - re-exported for the tests

from dtwm_data import keys
from dtwm_msg_adapters import contract as C

ROOT = Path(__file__).resolve().parents[2]


class NodeProcess:
    """A node executable in its own process, output collected line by line."""

    def __init__(self, module: str, *ros_args: str, args: tuple[str, ...] = (),
                 env: dict[str, str] | None = None):
        # faulthandler: a node that hangs is sent SIGABRT (``wait_exit``), so the failure shows
        # every thread's stack instead of a bare timeout
        env = dict(os.environ, PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1", PYTHONFAULTHANDLER="1",
                   **(env or {}))
        cmd = [sys.executable, "-m", module, *args]
        if ros_args:
            cmd += ["--ros-args", *ros_args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, env=env, cwd=ROOT)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def saw(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def wait_exit(self, timeout: float) -> int:
        """The exit status within ``timeout``; else every thread's stack is dumped (SIGABRT,
        faulthandler), the process killed and the test failed with its output."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGABRT)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
            self._reader.join(timeout=5)
            raise AssertionError(f"still running {timeout:g} s later; stacks:\n{self.output}") from None

    def interrupt(self, timeout: float = 20.0) -> int:
        """SIGINT, as Ctrl-C; returns the exit status (kills after ``timeout``)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)
            return -9
        finally:
            self._reader.join(timeout=5)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.interrupt()


# ---------------------------------------------------------------------------- messages
def camera_msg(types, stamp: float, value: int = 80):
    from dtwm_msg_adapters.image import rgb_to_image

    rgb = np.full((48, 64, 3), value, np.uint8)
    return rgb_to_image(rgb, "rgb8", types=types, stamp=stamp, frame_id=C.CAMERA_FRAME_ID)


def pressure_msg(types, hand: str, stamp: float, level: float = 0.0):
    from dtwm_data.channels import onhand_mask
    from dtwm_msg_adapters.pressure import grid_to_raster

    mask = onhand_mask()[keys.HANDS.index(hand)]
    grid = np.where(mask, level, np.nan).astype(np.float32)
    return grid_to_raster(grid, hand, types=types, stamp=stamp)


def joints_msg(types, stamp: float):
    from dtwm_msg_adapters.joints import joints_to_pose_array

    return joints_to_pose_array(None, types=types, stamp=stamp)  # hand not detected


class Injector:
    """Publishers into namespaces, a diagnostics recorder, lifecycle/parameter clients."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import MultiThreadedExecutor

        from dtwm_msg_adapters.types import ros_types
        from dtwm_ros.spin import BackgroundSpin

        self.types = ros_types()
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("reliability_injector", context=self.context)
        self.lock = threading.Lock()
        self.diagnostics: list[tuple[float, dict]] = []  # (arrival, {name: StatusReading})
        self.received: dict[str, list] = defaultdict(list)
        self.arrived: dict[str, list[float]] = defaultdict(list)  # monotonic, per message
        self._pubs: dict[str, object] = {}
        self._clients: dict[str, object] = {}
        self._streams: dict[str, threading.Event] = {}
        self._kept: list = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.context)
        self.executor.add_node(self.node)
        self._spin = BackgroundSpin(self.executor)

    # ------------------------------------------------------------------- recording
    def _on_diag(self, msg) -> None:
        from dtwm_msg_adapters.diagnostics import read_diagnostics

        with self.lock:
            self.diagnostics.append((time.monotonic(), read_diagnostics(msg)))

    def record(self, topic: str, msg_type) -> None:
        """Keep every message arriving on ``topic`` in ``received[topic]``."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        def keep(msg, t=topic):
            self.arrived[t].append(time.monotonic())
            self.received[t].append(msg)

        self.node.create_subscription(msg_type, topic, keep, qos)

    def status(self, name: str, since: float = 0.0):
        """The latest status ``name`` received after monotonic time ``since`` (or None)."""
        with self.lock:
            for t, statuses in reversed(self.diagnostics):
                if t < since:
                    return None
                if name in statuses:
                    return statuses[name]
        return None

    def arrivals(self, name: str, since: float) -> list[float]:
        with self.lock:
            return [t for t, st in self.diagnostics if t >= since and name in st]

    # ------------------------------------------------------------------- publishing
    def publisher(self, topic: str, msg_type):
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        if topic not in self._pubs:
            qos = QoSProfile(depth=30, reliability=ReliabilityPolicy.RELIABLE)
            self._pubs[topic] = self.node.create_publisher(msg_type, topic, qos)
        return self._pubs[topic]

    def publish(self, topic: str, msg) -> None:
        self.publisher(topic, type(msg)).publish(msg)

    def keep(self, entity) -> None:
        """Hold ``entity`` (a publisher made for one test) until the injector's node goes,
        instead of destroying it while the executor spins."""
        self._kept.append(entity)

    def stream(self, ns: str, camera_topic: str = C.TOPIC_CAMERA, rate: float = 30.0,
               t0: float = 1.7e9, stamps=None) -> None:
        """Publish clean input into ``ns`` at ``rate`` Hz on a thread until :meth:`pause`.
        ``stamps(i)`` overrides the camera stamp of frame i (jitter, other rates)."""
        stop = self._streams[ns] = threading.Event()

        def run():
            i, start = 0, time.monotonic()
            while not stop.is_set():
                t = stamps(i) if stamps else t0 + i / rate
                self.publish(f"{ns}/{camera_topic}", camera_msg(self.types, t))
                for hand in keys.HANDS:
                    self.publish(f"{ns}/{C.TOPIC_PRESSURE[hand]}",
                                 pressure_msg(self.types, hand, t))
                    self.publish(f"{ns}/{C.TOPIC_JOINTS[hand]}", joints_msg(self.types, t))
                i += 1
                stop.wait(max(0.0, start + i / rate - time.monotonic()))

        threading.Thread(target=run, daemon=True).start()

    def pause(self, ns: str) -> None:
        stop = self._streams.pop(ns, None)
        if stop is not None:
            stop.set()

    # ---------------------------------------------------------------------- services
    def call(self, srv_type, name: str, request, timeout: float = 60.0):
        # one client per service, kept: each new client waits for discovery again
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=min(timeout, 30.0)):
            raise TimeoutError(f"service {name} not available")
        future = client.call_async(request)
        if not wait_for(future.done, timeout):
            raise TimeoutError(f"service {name} did not answer in {timeout} s")
        return future.result()

    def change_state(self, node: str, transition: str, timeout: float = 120.0) -> bool:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        ids = {"configure": Transition.TRANSITION_CONFIGURE,
               "activate": Transition.TRANSITION_ACTIVATE,
               "deactivate": Transition.TRANSITION_DEACTIVATE,
               "cleanup": Transition.TRANSITION_CLEANUP,
               "shutdown": Transition.TRANSITION_UNCONFIGURED_SHUTDOWN}
        req = ChangeState.Request(transition=Transition(id=ids[transition]))
        return self.call(ChangeState, f"{node}/change_state", req, timeout).success

    def get_state(self, node: str) -> str:
        from lifecycle_msgs.srv import GetState

        return self.call(GetState, f"{node}/get_state", GetState.Request()).current_state.label

    def set_parameter(self, node: str, name: str, value):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.call(SetParameters, f"{node}/set_parameters", req).results[0]

    def get_parameter(self, node: str, name: str):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        res = self.call(GetParameters, f"{node}/get_parameters",
                        GetParameters.Request(names=[name]))
        return parameter_value_to_python(res.values[0])

    def close(self) -> None:
        import rclpy

        for ns in list(self._streams):
            self.pause(ns)
        self._spin.stop()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
