"""The entry-point lifecycle of the executables that just spin a node (``predictor``,
``planner_listener``; ros2/demos, jazzy branch): init, try spin, finally destroy_node +
try_shutdown. ``rclpy.init`` as a context manager is rolling's idiom and breaks on Jazzy, hence
the explicit form. ``replay`` keeps its own loop: it stops when the bag is played out."""

from __future__ import annotations

from typing import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node


def spin_node(argv: list[str], make_node: Callable[[], Node],
              executor: Callable[[], Executor] | None = None) -> int:
    """Build the node after ``rclpy.init(args=argv)``, spin it (on ``executor()`` if given)
    until Ctrl-C or an external shutdown, and always tear both down. Returns the exit code."""
    rclpy.init(args=argv)
    node = None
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
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
