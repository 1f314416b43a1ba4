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


def test_leave_flushes_and_ends_with_a_daemon_thread_still_in_torch():
    # the exit path of the predictor after its teardown (process_exit.leave): what was printed but still
    # buffered (stdout is a pipe, so Python buffers it) arrives, and a daemon thread busy in a
    # torch kernel cannot turn the exit into an abort
    code = (
        "import sys, threading, torch\n"
        "from dtwm_ros.process_exit import leave\n"
        "def busy():\n"
        "    a = torch.ones(256, 256)\n"
        "    while True:\n"
        "        a = torch.mm(a, a).clamp_(0, 1)\n"
        "threading.Thread(target=busy, daemon=True).start()\n"
        "print('buffered line')\n"
        "leave(3)\n"
        "print('not reached')\n")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env.pop("PYTHONUNBUFFERED", None)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, env=env)
    assert out.returncode == 3, out.stderr
    assert out.stdout == "buffered line\n"
    assert "terminate" not in out.stderr and "Traceback" not in out.stderr, out.stderr
