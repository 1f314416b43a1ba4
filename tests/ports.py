"""A free TCP port on the loopback interface, for a test that starts a server or a launcher."""

from __future__ import annotations

import socket


def free_port() -> int:
    """A port the kernel just handed out and released (another process may take it in between;
    good enough for one test's launcher)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
