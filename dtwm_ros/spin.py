"""The entry-point lifecycle of the executables that just spin a node (``predictor``,
``planner_listener``; ros2/demos, jazzy branch): init, try spin, finally destroy_node +
try_shutdown. ``rclpy.init`` as a context manager is rolling's idiom and breaks on Jazzy, hence
the explicit form. ``replay`` keeps its own loop: it stops when the bag is played out.

Two things a user should never see as a traceback: a node that refuses its start-up parameters
(one line naming the parameter, exit status 2), and Ctrl-C, pressed any number of times at any
point (:class:`Interrupts`): the first press tears the node down (bounded) and exits 0, a later
one exits 130 at once. No press can reach Python's default handler, whose uncaught
``KeyboardInterrupt`` ends the process by the signal (-2) with a traceback."""

from __future__ import annotations

import atexit
import os
import signal
import sys
import time
from typing import Callable

import rclpy
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node

EXIT_BAD_PARAMETERS = 2
CALLBACK_SETTLE_S = 5.0  # how long teardown waits for the callbacks in flight
STARTUP_ERRORS = (ValueError, TypeError, InvalidParameterTypeException,
                  InvalidParameterValueException, ParameterException)


EXIT_INTERRUPTED = 130  # the shell's convention for "ended by SIGINT"


def exit_interrupted(signum=None, frame=None) -> None:
    """SIGINT handler where nothing is left to tear down: exit 130 at once. ``os.write``, not
    ``print``: a handler that interrupts a ``print`` in the main thread cannot print."""
    os.write(2, b"interrupted: exiting at once\n")
    os._exit(EXIT_INTERRUPTED)


class Interrupts:
    """The SIGINT handler of an entry point, installed before ``rclpy.init`` so rclpy's own
    handler (which shuts the context down) chains to it. The first press raises
    ``KeyboardInterrupt`` in the main thread (the spin ends, teardown runs); once
    :attr:`exiting` -- teardown begun -- any press exits 130 at once. At interpreter exit
    SIGINT is ignored: CPython's finalisation restores the default action of a Python handler,
    and a press landing then would end the process by the signal."""

    def __init__(self):
        self.exiting = False
        signal.signal(signal.SIGINT, self)
        atexit.register(signal.signal, signal.SIGINT, signal.SIG_IGN)

    def __call__(self, signum, frame) -> None:
        if self.exiting:
            exit_interrupted()
        self.exiting = True
        raise KeyboardInterrupt


def spin_node(argv: list[str], make_node: Callable[[], Node],
              executor: Callable[[], Executor] | None = None) -> int:
    """Build the node after ``rclpy.init(args=argv)``, spin it (on ``executor()`` if given)
    until Ctrl-C or an external shutdown, and always tear both down. Returns the exit code."""
    interrupts = Interrupts()
    rclpy.init(args=argv)
    node = ex = None
    code = 0
    try:
        node = make_node()
        if executor is None:
            rclpy.spin(node)
        else:
            ex = executor()
            ex.add_node(node)
            ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except STARTUP_ERRORS as err:
        if node is not None:
            raise
        prog = argv[0].rsplit("/", 1)[-1] if argv else "node"
        print(f"{prog}: cannot start: {err}", file=sys.stderr, flush=True)
        code = EXIT_BAD_PARAMETERS
    finally:
        interrupts.exiting = True  # a press from here on exits 130 at once
        _teardown(node, ex)
    return code


def settle(executor: Executor, deadline: float) -> bool:
    """Wait (until ``deadline``, a ``time.monotonic()`` time) for the callbacks a multi-threaded
    executor still runs in its pool once spinning has stopped; True when all have ended.

    Jazzy's ``Executor.shutdown`` does not wait for them (it tests ``_is_shutdown`` just after
    setting it), so a ``destroy_node`` could land mid-callback: the callback then fails on a
    destroyed handle, and the failure surfaces at exit as "The following exception was never
    retrieved". What a settled callback raised is reported here, as ``spin_once`` would have
    raised it had the spinning gone on."""
    futures = list(getattr(executor, "_futures", ()))  # the handler tasks in flight
    while not all(f.done() for f in futures) and time.monotonic() < deadline:
        time.sleep(0.01)
    for f in futures:
        if f.done() and f.exception() is not None:
            err = f.exception()
            print(f"spin: a callback raised {type(err).__name__}: {err}", file=sys.stderr,
                  flush=True)
    return all(f.done() for f in futures)


def _teardown(node: Node | None, executor: Executor | None) -> None:
    """Settle the callbacks in flight, destroy the node, shut rclpy down (each bounded; a
    Ctrl-C meanwhile exits 130 at once, :class:`Interrupts`)."""
    if executor is not None:  # Ctrl-C stops the spin, not the pool's callbacks
        settle(executor, time.monotonic() + CALLBACK_SETTLE_S)
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()


class BackgroundSpin:
    """Spin ``executor`` on a daemon thread until :meth:`stop`, for the in-process graphs of the
    demo and the tests.

    ``Executor.spin`` in a thread is not safe to stop: ``Executor.shutdown`` does not wait for
    the callbacks in flight (:func:`settle`), and a thread still inside
    ``wait_for_ready_callbacks`` after its node and context are destroyed busy-loops holding
    the interpreter lock (seen as a test run hung in teardown, with the main thread starved in
    ``time.sleep``). Spinning in bounded ``spin_once`` steps, joining the thread and settling
    the callbacks *before* the executor is shut down makes the stop bounded by one step plus
    the callbacks in flight."""

    def __init__(self, executor: Executor, step: float = 0.1):
        import threading

        self.executor = executor
        self._step = step
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="background-spin", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set() and self.executor.context.ok():
            try:
                self.executor.spin_once(timeout_sec=self._step)
            except ExternalShutdownException:
                return

    def stop(self, timeout: float = 10.0) -> bool:
        """Stop spinning, let the callbacks in flight finish, and shut the executor down; True
        when all of it ended within ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        self._stop.set()
        self._thread.join(timeout=timeout)
        settled = settle(self.executor, deadline)
        self.executor.shutdown(timeout_sec=max(0.0, deadline - time.monotonic()))
        return settled and not self._thread.is_alive()
