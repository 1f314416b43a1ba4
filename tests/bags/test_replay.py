"""Replay scheduling (pure, no rclpy): rate, loop, start offset, clock ticks, latched topics."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import pytest

from dtwm_bags.reader import BagReader
from dtwm_bags.replay import (
    NS_PER_S,
    PassClock,
    ReplayConfig,
    ReplayError,
    last_per_topic,
    playback_duration,
    schedule,
)

T0 = 1_714_558_500_250_000_000  # an epoch-scale bag start, ns


@dataclass(frozen=True)
class Rec:
    topic: str
    bag_time_ns: int
    data: bytes


# irregular gaps on purpose: due times must follow bag time, not a nominal period
TIMES_MS = (0, 33, 67, 100, 180, 181, 250, 400)
RECORDS = [Rec("/task", T0, b"task")] + [
    Rec(t, T0 + ms * 1_000_000, f"{t}{i}".encode())
    for i, ms in enumerate(TIMES_MS) for t in ("/camera/image_raw", "/glove/left/pressure")
]
LATCHED = ("/task",)


def source(records=RECORDS):
    opened = []

    def open_records(start_ns):
        opened.append(start_ns)
        return iter([r for r in records if r.bag_time_ns >= start_ns])

    return open_records, opened


def messages(events):
    return [e for e in events if not e.is_clock]


def test_rate_one_follows_bag_time_exactly():
    open_records, _ = source()
    evs = messages(schedule(open_records, T0, ReplayConfig()))
    assert [e.data for e in evs] == [r.data for r in RECORDS]
    assert [e.due for e in evs] == [(r.bag_time_ns - T0) / NS_PER_S for r in RECORDS]
    assert all(e.data is r.data for e, r in zip(evs, RECORDS))  # original bytes, untouched


@pytest.mark.parametrize("rate", (2.0, 0.5, 3.7))
def test_rate_scales_every_gap(rate):
    open_records, _ = source()
    base = messages(schedule(open_records, T0, ReplayConfig()))
    fast = messages(schedule(source()[0], T0, ReplayConfig(rate=rate)))
    assert [e.data for e in fast] == [e.data for e in base]
    for (a, b), (c, d) in zip(itertools.pairwise(base), itertools.pairwise(fast)):
        assert d.due - c.due == pytest.approx((b.due - a.due) / rate, abs=1e-12)
    assert fast[-1].due == pytest.approx(0.4 / rate)
    assert playback_duration(T0, RECORDS[-1].bag_time_ns, ReplayConfig(rate=rate)) == \
        pytest.approx(0.4 / rate)


def test_loop_restarts_at_the_start_point_back_to_back():
    open_records, opened = source()
    n = len(RECORDS)
    evs = messages(itertools.islice(schedule(open_records, T0, ReplayConfig(loop=True)), 3 * n))
    assert len(evs) == 3 * n
    assert [e.pass_index for e in evs] == [0] * n + [1] * n + [2] * n
    for k in (1, 2):
        pass_k = evs[k * n:(k + 1) * n]
        assert [e.data for e in pass_k] == [r.data for r in RECORDS]  # bag times jump back
        assert [e.bag_time_ns for e in pass_k] == [r.bag_time_ns for r in RECORDS]
        # pass k starts where pass k-1 ended: due times keep increasing, span 0.4 s per pass
        assert [e.due for e in pass_k] == pytest.approx([e.due + 0.4 * k for e in evs[:n]])
    assert opened == [T0, T0, T0]  # one fresh read per pass: bounded memory on --loop
    dues = [e.due for e in evs]
    assert dues == sorted(dues)


def test_no_loop_ends_after_one_pass():
    open_records, opened = source()
    evs = list(schedule(open_records, T0, ReplayConfig()))
    assert len(evs) == len(RECORDS) and opened == [T0]


def test_start_offset_skips_earlier_messages():
    open_records, opened = source()
    cfg = ReplayConfig(start_offset=0.1, rate=2.0, replay_latched=False)
    evs = messages(schedule(open_records, T0, cfg))
    start = T0 + 100_000_000
    kept = [r for r in RECORDS if r.bag_time_ns >= start]
    assert [e.data for e in evs] == [r.data for r in kept]
    assert evs[0].due == 0.0  # the message exactly at the offset is due immediately
    assert [e.due for e in evs] == pytest.approx([(r.bag_time_ns - start) / 1e9 / 2 for r in kept])
    assert opened == [start]


def test_start_offset_with_loop_restarts_at_the_offset():
    open_records, _ = source()
    cfg = ReplayConfig(start_offset=0.25, loop=True, replay_latched=False)
    evs = messages(itertools.islice(schedule(open_records, T0, cfg), 8))
    pass0 = [e.data for e in evs if e.pass_index == 0]
    assert pass0 == [r.data for r in RECORDS if r.bag_time_ns >= T0 + 250_000_000]
    assert [e.data for e in evs if e.pass_index == 1] == pass0
    assert evs[len(pass0)].due == pytest.approx(0.15)  # 0.4 - 0.25 s later


def test_skipped_transient_local_message_is_published_first():
    open_records, _ = source()
    latched = last_per_topic([Rec("/task", T0, b"old"), Rec("/task", T0 + 5, b"task")])
    evs = messages(schedule(open_records, T0, ReplayConfig(start_offset=0.2), latched))
    assert (evs[0].topic, evs[0].data, evs[0].due) == ("/task", b"task", 0.0)
    assert all(e.topic != "/task" for e in evs[1:])
    no_latch = messages(schedule(source()[0], T0, ReplayConfig(start_offset=0.2,
                                                               replay_latched=False), latched))
    assert all(e.topic != "/task" for e in no_latch)


def test_clock_ticks_on_a_fixed_wall_grid_with_playback_time():
    open_records, _ = source()
    cfg = ReplayConfig(rate=2.0, clock_hz=50.0)
    evs = list(schedule(open_records, T0, cfg))
    ticks = [e for e in evs if e.is_clock]
    end = 0.4 / 2.0
    assert len(ticks) == int(end * 50) + 1  # k / 50 for every k with k / 50 <= last due
    assert [t.due for t in ticks] == pytest.approx([k / 50 for k in range(len(ticks))])
    # playback time = bag start + wall * rate
    assert [t.bag_time_ns for t in ticks] == [T0 + round(k / 50 * 2.0 * 1e9) for k in range(len(ticks))]
    dues = [e.due for e in evs]
    assert dues == sorted(dues)
    first_msg = next(i for i, e in enumerate(evs) if not e.is_clock)
    assert evs[0].is_clock and first_msg == 1  # time is announced before the first message


def test_clock_jumps_back_on_loop():
    open_records, _ = source()
    evs = list(itertools.islice(schedule(open_records, T0, ReplayConfig(loop=True, clock_hz=20)), 80))
    ticks = [e for e in evs if e.is_clock]
    backs = [b for a, b in itertools.pairwise(ticks) if b.bag_time_ns < a.bag_time_ns]
    assert backs and all(b.pass_index > 0 for b in backs)
    for t in ticks:  # each tick maps through its own pass's clock
        clock = PassClock(0.4 * t.pass_index, T0, 1.0)
        assert t.bag_time_ns == clock.bag_time(t.due)


def test_no_clock_by_default():
    assert not any(e.is_clock for e in schedule(source()[0], T0, ReplayConfig()))


@pytest.mark.parametrize("bad", [dict(rate=0), dict(rate=-1), dict(rate=float("inf")),
                                 dict(start_offset=-0.1), dict(clock_hz=-5),
                                 dict(delay=float("nan")), dict(topics=("",))])
def test_bad_options_are_refused(bad):
    with pytest.raises(ReplayError):
        ReplayConfig(**bad)


def test_offset_past_the_end_is_an_error():
    with pytest.raises(ReplayError, match="nothing to play"):
        list(schedule(source()[0], T0, ReplayConfig(start_offset=1.0)))


def test_schedule_of_a_real_bag(episode_bags):
    bag, summary = episode_bags["mcap"]
    with BagReader(bag) as r:
        records = list(r.records())
        cfg = ReplayConfig(rate=4.0, topics=("camera/image_raw",))
        evs = list(schedule(lambda s: r.records(cfg.topics, start_ns=s), r.start_ns, cfg))
    cams = [x for x in records if x.topic == "/camera/image_raw"]
    assert len(records) == sum(summary.messages.values())
    assert [e.data for e in evs] == [c.data for c in cams]
    assert [e.due for e in evs] == pytest.approx([(c.bag_time_ns - records[0].bag_time_ns) / 4e9
                                                  for c in cams])
    times = [x.bag_time_ns for x in records]
    assert times == sorted(times)


def test_replay_options_round_trip_and_bad_ones_are_replay_errors():
    cfg = ReplayConfig(rate=2.0, loop=True, topics=("/camera/image_raw", "task"), delay=0.5)
    assert ReplayConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(ReplayError, match="rate"):
        ReplayConfig(rate=0.0)
