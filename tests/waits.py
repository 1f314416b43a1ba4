"""``wait_for``: the bounded wait of the tests that talk to real ROS graphs."""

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
