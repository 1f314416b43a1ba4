"""Per-stream stamp buffers and the guard that keeps one bad stamp from moving a timeline.

:class:`StampBuffer` is a bounded list of entries sorted by stamp. :class:`TimelineGuard`
decides, for each new stamp of one stream, whether it continues the stream's timeline (the
buffer's newest stamp, plus or minus ``threshold``) or starts another one. A stamp off the
timeline is *held*, not inserted: ``confirm`` consecutive held stamps that agree with each other
(each within ``threshold`` of the previous) make a new timeline -- a bag on ``--loop``, a clock
reset, a stream that resumed after a long pause -- and are then inserted, in order, nothing
lost. Held stamps followed by a stamp back on the old timeline were outliers (a frame stamped
1000 s in the future, a stray zero stamp) and are dropped. So one bad stamp never becomes the
"newest" stamp that would make every good stamp after it look like a jump back, and a genuine
restart costs ``confirm - 1`` stamps of delay. Held stamps must be distinct: a stream stuck on one
stamp (all zeros) is a run of duplicates, not a new timeline.

Pure Python; :class:`dtwm_data.window.StreamWindow` holds the lock.
"""

from __future__ import annotations

import bisect
from collections import Counter
from dataclasses import dataclass, field
from typing import Any


class StampBuffer:
    """Entries sorted by stamp, at most ``capacity`` (oldest evicted first). Counts
    ``<name>/duplicate``, ``<name>/too_old`` and ``<name>/evicted`` in ``counters``."""

    def __init__(self, name: str, capacity: int, counters: Counter, dup_tol: float):
        self.name, self.capacity, self.counters, self.dup_tol = name, capacity, counters, dup_tol
        self.stamps: list[float] = []
        self.items: list[Any] = []

    def __len__(self) -> int:
        return len(self.stamps)

    @property
    def newest(self) -> float | None:
        return self.stamps[-1] if self.stamps else None

    def insert(self, stamp: float, item: Any) -> bool:
        i = bisect.bisect_left(self.stamps, stamp)
        near = [j for j in (i - 1, i) if 0 <= j < len(self.stamps)]
        if any(abs(self.stamps[j] - stamp) <= self.dup_tol for j in near):
            self.counters[f"{self.name}/duplicate"] += 1
            return False
        if len(self.stamps) >= self.capacity:
            if i == 0:
                self.counters[f"{self.name}/too_old"] += 1
                return False
            del self.stamps[0], self.items[0]
            self.counters[f"{self.name}/evicted"] += 1
            i -= 1
        self.stamps.insert(i, stamp)
        self.items.insert(i, item)
        return True

    def nearest(self, t: float, tol: float) -> Any | None:
        i = bisect.bisect_left(self.stamps, t)
        best, best_d = None, tol
        for j in (i - 1, i):
            if 0 <= j < len(self.stamps) and abs(self.stamps[j] - t) <= best_d:
                best, best_d = self.items[j], abs(self.stamps[j] - t)
        return best

    def has_within(self, t: float, tol: float) -> bool:
        """An entry stamped within ``tol`` of ``t``."""
        i = bisect.bisect_left(self.stamps, t - tol)
        return i < len(self.stamps) and self.stamps[i] <= t + tol

    def last_matching(self, before: float, after: float, pred) -> tuple[float, Any] | None:
        """Newest entry with ``after <= stamp < before`` whose item satisfies ``pred``."""
        j = bisect.bisect_left(self.stamps, before) - 1
        while j >= 0 and self.stamps[j] >= after:
            if pred(self.items[j]):
                return self.stamps[j], self.items[j]
            j -= 1
        return None

    def clear(self) -> None:
        self.stamps.clear()
        self.items.clear()


@dataclass
class Verdict:
    """What :meth:`TimelineGuard.admit` decided for one stamp."""

    insert: list[tuple[float, Any]] = field(default_factory=list)
    """Entries to insert now, oldest first (the new stamp and/or the held ones it confirmed)."""
    new_timeline: str = ""
    """'' (same timeline), 'back' (the confirmed timeline is behind the buffer: restart it) or
    'forward' (it is ahead: the old entries stay, the gap speaks for itself)."""
    outliers: int = 0
    """Held stamps found to be outliers and dropped."""
    held: bool = False
    """The new stamp is held until later stamps confirm or refute it."""
    duplicate: bool = False
    """The new stamp repeats a held one: dropped (a stuck clock is not a timeline)."""


class TimelineGuard:
    """Holds the stamps of one stream that are off its timeline until they are confirmed."""

    def __init__(self):
        self.pending: list[tuple[float, Any]] = []

    def admit(self, newest: float | None, stamp: float, item: Any, threshold: float,
              confirm: int, dup_tol: float = 0.0) -> Verdict:
        """Judge ``stamp`` against the timeline whose newest stamp is ``newest`` (None: empty);
        ``confirm`` (>= 1) distinct, consistent off-timeline stamps make a new timeline, and a
        stamp within ``dup_tol`` of a held one is a duplicate."""
        v = Verdict()
        if newest is None or newest - threshold <= stamp <= newest + threshold:
            if newest is None and self.pending and abs(stamp - self.pending[-1][0]) <= threshold:
                v.insert = list(self.pending)  # nothing to compare with: they agree with stamp
            else:
                v.outliers = len(self.pending)
            self.pending = []
            v.insert.append((stamp, item))
            return v
        if any(abs(stamp - p[0]) <= dup_tol for p in self.pending):
            v.duplicate = True
            return v
        if self.pending and abs(stamp - self.pending[-1][0]) > threshold:
            v.outliers, self.pending = len(self.pending), []  # they agree with nothing
        self.pending.append((stamp, item))
        if len(self.pending) < confirm:
            v.held = True
            return v
        v.insert, self.pending = sorted(self.pending, key=lambda p: p[0]), []
        v.new_timeline = "back" if v.insert[0][0] < newest else "forward"
        return v

    def clear(self) -> None:
        self.pending = []
