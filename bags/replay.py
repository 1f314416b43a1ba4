"""Replay scheduling with the semantics of ``ros2 bag play``, without rclpy.

The player is split in two: this module decides *what* to publish *when*, as a lazy stream of
:class:`ReplayEvent` (wall-clock offsets from the start of playback, original serialized bytes,
``/clock`` ticks); ``dtwm_ros.replay_node`` only sleeps until each event is due and publishes
it. Keeping the plan pure makes rate scaling, looping, start offsets and clock ticks testable
without a ROS graph.

Semantics (as ``ros2 bag play``):

- a message recorded at bag time ``t`` is due ``(t - t_start) / rate`` wall seconds after
  playback starts, where ``t_start`` is the bag's first message time plus ``start_offset``;
- every due time is absolute (an offset from one start instant), so a player that sleeps to
  each due time never accumulates drift, and a late publish does not delay the next one;
- with ``loop`` the bag restarts at ``t_start`` right after its last message, for ever;
- ``/clock`` ticks come at a fixed wall-clock frequency, carrying the playback time (the bag
  time that corresponds to that wall instant), and jump back when a loop restarts.

One addition over ``ros2 bag play``: when a start offset skips past a message of a
transient-local topic (the one-shot ``task`` message), the last such message before the offset
is published first (``replay_latched``), so a late start still gets the task, as a late joiner
would from the original publisher.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Protocol

from dtwm_data.config_base import ConfigBase

NS_PER_S = 1_000_000_000


class ReplayError(ValueError):
    """A replay that cannot be planned (nothing to play, bad options)."""


class Record(Protocol):
    """What the scheduler needs from a bag message (``dtwm_bags.reader.BagRecord`` fits)."""

    topic: str
    bag_time_ns: int
    data: bytes


@dataclass
class ReplayConfig(ConfigBase):
    """Options of one playback, as ``ros2 bag play`` names them."""

    rate: float = 1.0
    """Playback speed factor: 2.0 plays twice as fast (every gap halved), 0.5 half as fast."""
    loop: bool = False
    """Restart from the start point after the last message, until stopped."""
    start_offset: float = 0.0
    """Seconds after the bag's first message at which playback starts (earlier ones are skipped)."""
    clock_hz: float = 0.0
    """Publish ``/clock`` (the playback time) at this wall-clock frequency in Hz; 0 disables."""
    topics: tuple[str, ...] = ()
    """Play only these topics (names with or without the leading slash); empty plays all."""
    delay: float = 0.0
    """Wall seconds to wait before the first message (``ros2 bag play --delay``)."""
    replay_latched: bool = True
    """With a start offset, first publish the last skipped message of each transient-local topic."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ReplayError(f"rate must be a finite number > 0, got {self.rate!r}")
        if not (math.isfinite(self.start_offset) and self.start_offset >= 0):
            raise ReplayError(f"start_offset must be >= 0 seconds, got {self.start_offset!r}")
        if not (math.isfinite(self.clock_hz) and self.clock_hz >= 0):
            raise ReplayError(f"clock_hz must be >= 0 (0 = no /clock), got {self.clock_hz!r}")
        if not (math.isfinite(self.delay) and self.delay >= 0):
            raise ReplayError(f"delay must be >= 0 seconds, got {self.delay!r}")
        self.topics = tuple(self.topics)
        bad = [t for t in self.topics if not isinstance(t, str) or not t.strip("/")]
        if bad:
            raise ReplayError(f"topics must be non-empty names, got {bad!r}")

    @property
    def start_offset_ns(self) -> int:
        return round(self.start_offset * NS_PER_S)


@dataclass(frozen=True)
class ReplayEvent:
    """One thing to publish: a bag message (``topic`` set) or a ``/clock`` tick (``topic`` None)."""

    due: float
    """Wall seconds after the playback start instant at which to publish."""
    bag_time_ns: int
    """The message's bag (receive) time, or for a clock tick the playback time it announces."""
    topic: str | None
    """The bag topic of a message; None for a clock tick."""
    data: bytes | None
    """The message's original serialized bytes, untouched; None for a clock tick."""
    pass_index: int
    """0 for the first pass through the bag, 1 after the first loop restart, ..."""

    @property
    def is_clock(self) -> bool:
        return self.topic is None


@dataclass(frozen=True)
class PassClock:
    """The affine map between wall time and bag time during one pass through the bag."""

    wall_start: float
    """Wall seconds (after playback start) at which this pass's start point is due."""
    bag_start_ns: int
    """Bag time (ns) of the pass's start point."""
    rate: float

    def due(self, bag_time_ns: int) -> float:
        """Wall offset at which a message with this bag time is published."""
        return self.wall_start + (bag_time_ns - self.bag_start_ns) / NS_PER_S / self.rate

    def bag_time(self, wall: float) -> int:
        """Playback time (bag ns) at a wall offset, the value ``/clock`` announces."""
        return self.bag_start_ns + round((wall - self.wall_start) * self.rate * NS_PER_S)


def normalize_topic(name: str) -> str:
    """Topic names compare without their leading slash (bags hold ``/x``, specs say ``x``)."""
    return name.lstrip("/")


def topic_selected(name: str, topics: Iterable[str]) -> bool:
    """True when ``topics`` is empty or holds ``name`` (slash-insensitive)."""
    wanted = {normalize_topic(t) for t in topics}
    return not wanted or normalize_topic(name) in wanted


def last_per_topic(records: Iterable[Record]) -> list[Record]:
    """The last record of each topic, ordered by bag time (for ``replay_latched``)."""
    last: dict[str, Record] = {}
    for rec in records:
        last[rec.topic] = rec
    return sorted(last.values(), key=lambda r: r.bag_time_ns)


class _Ticker:
    """Clock ticks at wall offsets k / hz, k = 0, 1, ...; emitted lazily up to a due time."""

    def __init__(self, hz: float) -> None:
        self.period = 1.0 / hz if hz > 0 else math.inf
        self.k = 0

    def until(self, due: float, clock: PassClock, pass_index: int) -> Iterator[ReplayEvent]:
        # k * period (not a running sum) keeps ticks on their grid however long the replay runs.
        while self.k * self.period <= due:
            t = self.k * self.period
            self.k += 1
            # A tick that fell before this pass began (only at a loop restart, where the pass
            # starts at the previous pass's last due time) announces the pass's start point.
            stamp = clock.bag_time(max(t, clock.wall_start))
            yield ReplayEvent(t, stamp, None, None, pass_index)


def schedule(
    open_records: Callable[[int], Iterable[Record]],
    bag_start_ns: int,
    config: ReplayConfig,
    latched: Iterable[Record] = (),
) -> Iterator[ReplayEvent]:
    """The lazy, time-ordered stream of events of one playback.

    Args:
        open_records: ``open_records(start_ns)`` returns a fresh iterator over the records to
            play (already filtered by topic), in bag-time order, none before ``start_ns``. It is
            called once per pass, so a bag streams from disk and memory stays bounded on loop.
        bag_start_ns: the bag's first message time; ``config.start_offset`` counts from here.
        config: the playback options.
        latched: records published at due 0 before the first pass (the skipped transient-local
            messages, see ``last_per_topic``); ignored when ``config.replay_latched`` is False.

    Raises:
        ReplayError: nothing at or after the start point.
    """
    start_ns = bag_start_ns + config.start_offset_ns
    ticker = _Ticker(config.clock_hz)
    clock = PassClock(0.0, start_ns, config.rate)
    if config.replay_latched:
        for rec in latched:
            yield from ticker.until(0.0, clock, 0)
            yield ReplayEvent(0.0, rec.bag_time_ns, rec.topic, rec.data, 0)
    pass_index = 0
    while True:
        last_ns = None
        for rec in open_records(start_ns):
            if rec.bag_time_ns < start_ns:
                continue  # a source that ignores start_ns must not break the schedule
            due = clock.due(rec.bag_time_ns)
            yield from ticker.until(due, clock, pass_index)
            yield ReplayEvent(due, rec.bag_time_ns, rec.topic, rec.data, pass_index)
            last_ns = rec.bag_time_ns
        if last_ns is None:
            if pass_index == 0:
                raise ReplayError(
                    f"nothing to play at or after start offset {config.start_offset:g} s"
                )
            return
        if not config.loop:
            return
        pass_index += 1
        clock = PassClock(clock.due(last_ns), start_ns, config.rate)


def playback_duration(first_ns: int, last_ns: int, config: ReplayConfig) -> float:
    """Wall seconds one pass takes from the start point to the last message at ``config.rate``."""
    start_ns = first_ns + config.start_offset_ns
    return max(0, last_ns - start_ns) / NS_PER_S / config.rate
