"""The entry-point lifecycle of the executables that just spin a node (``predictor``,
``planner_listener``; ros2/demos, jazzy branch): init, try spin, finally destroy_node +
try_shutdown. ``rclpy.init`` as a context manager is rolling's idiom and breaks on Jazzy, hence
the explicit form. ``replay`` keeps its own loop: it stops when the bag is played out.

Two things a user should never see as a traceback: a node that refuses its start-up parameters
(one line naming the parameter, exit status 2), and a second Ctrl-C while the node is tearing
down (teardown is bounded; the second interrupt only skips the rest of it)."""

from __future__ import annotations

import signal
import sys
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
STARTUP_ERRORS = (ValueError, TypeError, InvalidParameterTypeException,
                  InvalidParameterValueException, ParameterException)


def spin_node(argv: list[str], make_node: Callable[[], Node],
              executor: Callable[[], Executor] | None = None) -> int:
    """Build the node after ``rclpy.init(args=argv)``, spin it (on ``executor()`` if given)
    until Ctrl-C or an external shutdown, and always tear both down. Returns the exit code."""
    rclpy.init(args=argv)
    node = None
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
        _teardown(node)
    return code


def _teardown(node: Node | None) -> None:
    previous = signal.getsignal(signal.SIGINT)
    # rclpy's handler is gone with its context: a second Ctrl-C raises KeyboardInterrupt here
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    except KeyboardInterrupt:
        print("interrupted again: teardown skipped", file=sys.stderr, flush=True)
    finally:
        signal.signal(signal.SIGINT, previous)

