"""One guard around every callback of a node: an exception there is reported, never fatal.

An rclpy executor re-raises what a subscription, timer or service callback raised, and that
ends ``spin`` and the process (one Image with ``header.stamp.nanosec`` = 1.5e9 once did).
:class:`Guard` wraps each callback where it is registered -- :meth:`Guard.entities` rewraps the
node's subscriptions, timers and services in place (the executor reads ``entity.callback`` at
each call), :meth:`Guard.wrap` anything else (parameter and lifecycle callbacks, the frame
pacer, the self-evaluation's publisher) -- so that an exception:

- is counted in the node's fault register (``callback/<name>``: the topic, service or timer,
  the exception, the line it came from), hence in ``/diagnostics`` with its count;
- is logged once per kind, then at most every 10 s (the node's ``fault``);
- returns the callback's fallback (a service's empty response, a refused parameter change,
  ``TransitionCallbackReturn.ERROR``), and the executor goes on.

While the node's context is shutting down, a failure is expected (publishers and handles die
under the callbacks in flight) and is dropped silently: Ctrl-C must not print an ``RCLError``.

Fault injection (tests/reliability): ``DTWM_INJECT_FAULTS=camera/image_raw,timer/_tick,get_parameters`` makes
the first call of each named callback raise :class:`InjectedFault` inside the guard. A name
matches a guard name equal to it or ending in ``/<name>``.
"""

from __future__ import annotations

import functools
import os
import threading
import traceback
from typing import Any, Callable

INJECT_ENV = "DTWM_INJECT_FAULTS"


class InjectedFault(RuntimeError):
    """Raised by a callback named in ``DTWM_INJECT_FAULTS`` (tests only)."""


def _origin(err: BaseException) -> str:
    """``file.py:LINE`` of the innermost frame that raised ``err``."""
    frames = traceback.extract_tb(err.__traceback__)
    if not frames:
        return "?"
    last = frames[-1]
    return f"{os.path.basename(last.filename)}:{last.lineno}"


class Guard:
    """Wraps callbacks; see the module docstring.

    Args:
        report: ``report(key, message)``: count and log a fault (``PredictorNode.fault``).
        alive: False once the node is shutting down (failures then pass silently).
        inject: names whose first call raises (default: ``$DTWM_INJECT_FAULTS``).
    """

    def __init__(self, report: Callable[[str, str], None], alive: Callable[[], bool],
                 inject: str | None = None):
        self.report, self.alive = report, alive
        spec = os.environ.get(INJECT_ENV, "") if inject is None else inject
        self._inject = {n.strip().strip("/") for n in spec.split(",") if n.strip()}
        self._lock = threading.Lock()

    def _injected(self, name: str) -> bool:
        """True once for each injected name that ``name`` matches."""
        if not self._inject:
            return False
        with self._lock:
            hit = next((n for n in self._inject
                        if name.strip("/") == n or name.endswith("/" + n)), None)
            if hit is not None:
                self._inject.discard(hit)
        return hit is not None

    def wrap(self, name: str, fn: Callable, fallback: Callable[..., Any] = lambda *a: None
             ) -> Callable:
        """``fn`` behind the guard; on an exception returns ``fallback(*args)``."""
        if getattr(fn, "__guarded__", False):
            return fn

        @functools.wraps(fn)
        def guarded(*args, **kwargs):
            try:
                if self._injected(name):
                    raise InjectedFault(f"fault injected into {name} ({INJECT_ENV})")
                return fn(*args, **kwargs)
            except Exception as err:  # noqa: BLE001 - the point of the guard
                if self.alive():
                    self.report(f"callback/{name.strip('/')}",
                                f"{name}: callback raised {type(err).__name__}: {err} "
                                f"(at {_origin(err)}); the node goes on")
                return fallback(*args, **kwargs)

        guarded.__guarded__ = True
        return guarded

    def entities(self, node) -> None:
        """Wrap every subscription, timer and service callback of ``node`` not yet wrapped."""
        for sub in node.subscriptions:
            sub.callback = self.wrap(sub.topic_name, sub.callback)
        for timer in node.timers:
            cb = timer.callback
            timer.callback = self.wrap(f"timer/{getattr(cb, '__name__', 'timer')}", cb)
        for srv in node.services:
            srv.callback = self.wrap(f"service{srv.service_name}", srv.callback,
                                     fallback=lambda request, response: response)
