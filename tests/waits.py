"""``wait_for`` and ``resend_until``: the bounded waits of the tests that talk to real ROS graphs."""

from __future__ import annotations

import time


def wait_for(pred, timeout: float, step: float = 0.05) -> bool:
    """Poll ``pred`` until it is true or ``timeout`` seconds pass; returns its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def resend_until(send, pred, timeout: float = 20.0, every: float = 2.0) -> bool:
    """Call ``send()``, then again each ``every`` s until ``pred()`` or ``timeout``.

    For fault injections whose every repeat is one more of the same fault: on a starved
    2-core CI machine one burst was once not delivered within 5 s (the node reported the
    topic silent), and a repeat cannot make a fault appear that the node does not report.
    """
    deadline = time.monotonic() + timeout
    while True:
        send()
        if wait_for(pred, min(every, max(0.0, deadline - time.monotonic()))):
            return True
        if time.monotonic() >= deadline:
            return bool(pred())
