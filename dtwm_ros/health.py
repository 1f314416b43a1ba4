"""Input faults as the diagnostics report them: named, counted, and cleared once input is clean.

ROS-free. Every fault has a key (``dropped/<topic>``, a window counter such as
``camera/duplicate``, ``silence/<stream>``), a message and a running count. A fault is *active*
-- it makes its status WARN -- from its last occurrence until ``clean_s`` seconds later; after
that the status returns to OK while the count stays in the diagnostics' values, so a WARN always
means "recently", never "once in the life of the process".

Window counters are read generically (:meth:`Health.observe_counters`): any key that grew since
the last look is a fault, except the informational ones (:data:`INFO_COUNTERS`,
:data:`INFO_SUFFIXES`), so counters the data layer adds later (``camera/outlier_stamp``,
``glove/<hand>/pressure_clipped``, ...) are reported without a change here. A key with a path
segment ``left`` or ``right`` is also that hand's fault.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable

from dtwm_data import keys

INFO_COUNTERS = frozenset({"windows_emitted", "frames_held"})
"""Window counters that count normal operation, never a fault."""
INFO_SUFFIXES = ("/received", "/evicted", "/filled_slots")
"""Suffixes of such counters: messages received, buffer turnover, joint gaps filled as designed."""


COUNTER_MEANINGS = {
    "duplicate": "a message with a stamp already held (dropped)",
    "too_old": "a message older than everything in the full buffer (dropped)",
    "invalid_stamp": "a non-finite stamp or a nanosec outside [0, 1e9) (dropped)",
    "outlier_stamp": "a stamp far off the stream's timeline (dropped, the window kept)",
    "jump_forward": "the stream's stamps jumped ahead (kept: a pause ended)",
    "restart": "the stream's stamps jumped back (its buffer restarted)",
    "restarts": "the camera's stamps jumped back (the window restarted)",
    "missed_frames": ("camera frames missing between consecutive stamps (lost before the "
                      "node: transport, or a reader queue that overflowed)"),
    "shape_change": "the camera's image size changed (the window restarted)",
    "too_long": "a task longer than the cap (refused, the previous task kept)",
    "missing_slots": "window frames without a usable reading",
    "clipped": "readings slightly outside [0, 1] (clipped, used)",
    "nan_cells": "readings with NaN on some on-hand cells (set to 0, used)",
    "nonfinite": "readings with +-inf cells (rejected)",
    "out_of_range": "readings outside [-0.05, 1.5] (rejected)",
    "dead": "readings with every on-hand cell NaN: a dead glove (no reading)",
}
"""What a window counter's last path segment counts, for the log and the diagnostics (the
window's documentation, ``dtwm_data.window``, is the reference)."""


def describe_counter(key: str) -> str:
    """``"camera/outlier_stamp: a stamp far off ..."``; the key alone when not known."""
    meaning = COUNTER_MEANINGS.get(key.rsplit("/", 1)[-1])
    return f"{key}: {meaning}" if meaning else key


def is_fault_counter(key: str) -> bool:
    """Whether a growing window counter ``key`` is a fault."""
    return key not in INFO_COUNTERS and not key.endswith(INFO_SUFFIXES)


def hand_of(key: str) -> str | None:
    """``left`` / ``right`` when a path segment of ``key`` names the hand, else None."""
    parts = key.split("/")
    return next((h for h in keys.HANDS if h in parts), None)


@dataclass
class Fault:
    """One kind of fault and its history."""

    key: str
    message: str
    """The latest occurrence's description (names the topic or field)."""
    count: int
    last: float
    """Monotonic time of the latest occurrence."""
    hand: str | None


class Health:
    """Thread-safe fault register (see the module docstring)."""

    def __init__(self, clean_s: float, clock: Callable[[], float] = time.monotonic):
        self.clean_s = float(clean_s)
        self.clock = clock
        self._faults: dict[str, Fault] = {}
        self._seen_counters: dict[str, int] = {}
        self._was_active: set[str] = set()
        self._lock = threading.Lock()

    def report(self, key: str, message: str, n: int = 1, hand: str | None = None) -> bool:
        """Record ``n`` occurrences; True when the fault was not active before (worth a log)."""
        now = self.clock()
        with self._lock:
            old = self._faults.get(key)
            fresh = old is None or now - old.last > self.clean_s
            count = (old.count if old else 0) + int(n)
            self._faults[key] = Fault(key, message, count, now, hand if hand else hand_of(key))
            return fresh

    def report_once(self, key: str, message: str) -> bool:
        """Report ``key`` only if it was never reported (a lasting condition, such as a prompt
        cache gone memory-only, is one occurrence: it WARNs for ``clean_s``, then stays as a
        count); True when it was reported now."""
        with self._lock:
            if key in self._faults:
                return False
        return self.report(key, message)

    def observe_counters(self, counters: dict[str, int]) -> list[str]:
        """Report every fault counter that grew since the last call; returns their keys."""
        grown = []
        for key, value in sorted(counters.items()):
            before = self._seen_counters.get(key, 0)
            self._seen_counters[key] = value
            if value > before and is_fault_counter(key):
                grown.append(key)
                self.report(f"window/{key}", f"{describe_counter(key)}, {value} so far "
                            f"(+{value - before})", n=value - before, hand=hand_of(key))
        return grown

    def message(self, key: str) -> str:
        """The latest message of fault ``key`` ("" when never reported)."""
        with self._lock:
            fault = self._faults.get(key)
            return fault.message if fault else ""

    def active(self, hand: str | None = None, *, any_hand: bool = False) -> list[Fault]:
        """Active faults of ``hand`` (None: those of no hand; ``any_hand``: all), oldest key
        first."""
        now = self.clock()
        with self._lock:
            return [f for _, f in sorted(self._faults.items())
                    if now - f.last <= self.clean_s and (any_hand or f.hand == hand)]

    def newly_cleared(self) -> list[Fault]:
        """Faults that were active at the previous call and are not any more (for the log)."""
        active = {f.key for f in self.active(any_hand=True)}
        with self._lock:
            cleared = [self._faults[k] for k in sorted(self._was_active - active)]
            self._was_active = active
        return cleared

    def counts(self) -> dict[str, int]:
        """``{key: count}`` of every fault ever seen (kept after it clears)."""
        with self._lock:
            return {k: f.count for k, f in sorted(self._faults.items())}

    def clean_for(self) -> float:
        """Seconds since the latest fault of any kind (inf when none yet)."""
        with self._lock:
            last = max((f.last for f in self._faults.values()), default=None)
        return float("inf") if last is None else self.clock() - last

    def reset_counters(self) -> None:
        """Forget the window counters seen (a new window starts from zero)."""
        self._seen_counters.clear()
