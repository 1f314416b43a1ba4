"""The shared entry-point lifecycle: a real executable stops cleanly on Ctrl-C; the in-process
spinner stops only once its callbacks have."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time


def test_entry_point_exits_cleanly_on_sigint(ros_domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "dtwm_ros.planner_listener"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(4.0)  # imports + rclpy.init + node creation
        assert proc.poll() is None, proc.stdout.read()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out


def _spinning_node(callback):
    """A node whose 50 ms timer calls ``callback``, spun by a BackgroundSpin in its own context."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node

    from dtwm_ros.spin import BackgroundSpin

    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("spin_probe", context=ctx)
    node.create_timer(0.05, callback)
    executor = MultiThreadedExecutor(num_threads=2, context=ctx)
    executor.add_node(node)
    return ctx, node, BackgroundSpin(executor)


def _close(ctx, node):
    import rclpy

    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def test_stop_lets_the_callback_in_flight_finish_before_the_node_is_destroyed():
    started, finished = threading.Event(), threading.Event()

    def slow():
        if not started.is_set():
            started.set()
            time.sleep(0.5)
            finished.set()

    ctx, node, spinner = _spinning_node(slow)
    try:
        assert started.wait(10)
        assert spinner.stop(timeout=10)
        assert finished.is_set()  # Jazzy's Executor.shutdown alone returns mid-callback
    finally:
        _close(ctx, node)


def test_stop_reports_what_a_settling_callback_raised(capsys):
    started = threading.Event()

    def failing():
        if not started.is_set():
            started.set()
            time.sleep(0.3)
            raise RuntimeError("probe failure")

    ctx, node, spinner = _spinning_node(failing)
    try:
        assert started.wait(10)
        assert spinner.stop(timeout=10)
    finally:
        _close(ctx, node)
    assert "spin: a callback raised RuntimeError: probe failure" in capsys.readouterr().err
