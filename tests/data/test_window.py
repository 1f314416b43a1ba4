"""StreamWindow: stamp alignment, finality, restarts, rates, silence, bounded memory, no
future fill."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_data.channels import layout
from dtwm_data.window import ObservedWindow, StreamWindow, WindowConfig

T0 = 1700000000.0
P = 1 / 30
HANDS = keys.HANDS
ONHAND = {h: layout(h).onhand for h in HANDS}


def frame(i: int) -> np.ndarray:
    """A tiny frame whose pixels name its index."""
    return np.full((4, 6, 3), i % 256, dtype=np.uint8)


def grid(i: int, hand: str) -> np.ndarray:
    """A pressure grid whose on-hand value names frame index and hand."""
    g = np.where(ONHAND[hand], np.float32((i % 1000) / 1000 + (0.0005 if hand == "right" else 0)),
                 np.float32(np.nan))
    return g.astype(np.float32)


def joints(i: int, hand: str) -> np.ndarray:
    base = np.arange(63, dtype=np.float32).reshape(21, 3) / 100 + (0.5 if hand == "right" else 0)
    return base + np.float32(i) * 0.01


def messages(n, period=P, t0=T0, p_off=0.0, j_off=0.0, undetected=(), pressure=True,
             joints_on=True, tag=0, frame_last=False):
    """Per frame i: ('frame'|'pressure'|'joints', stamp, hand, payload, i) tuples, in order;
    payloads name frame i + tag."""
    for i in range(n):
        t = t0 + i * period
        k = i + tag
        group = [("frame", t, None, frame(k), i)]
        for h in HANDS:
            if pressure:
                group.append(("pressure", t + p_off, h, grid(k, h), i))
            if joints_on:
                group.append(("joints", t + j_off, h, None if i in undetected else joints(k, h), i))
        yield from (group[1:] + group[:1]) if frame_last else group


def feed(w: StreamWindow, msgs, poll_each_frame=True) -> list[ObservedWindow]:
    out = []
    for kind, t, h, payload, _ in msgs:
        if kind == "frame":
            w.add_frame(t, payload)
        elif kind == "pressure":
            w.add_pressure(h, t, payload)
        else:
            w.add_joints(h, t, payload)
        if poll_each_frame:
            win = w.poll()
            if win is not None:
                out.append(win)
    return out


def frame_ids(win: ObservedWindow) -> list[int]:
    return [int(f[0, 0, 0]) for f in win.frames]


def test_basic_window_contents():
    w = StreamWindow(prediction_period=0.5)
    wins = feed(w, messages(14))
    assert len(wins) == 1
    win = wins[0]
    assert frame_ids(win) == list(range(13))
    assert win.frames.shape == (13, 4, 6, 3) and win.frames.dtype == np.uint8
    assert win.t_K == T0 + 12 * P and win.period == pytest.approx(P, rel=1e-5)
    np.testing.assert_allclose(win.stamps, T0 + np.arange(13) * P)
    for h, hand in enumerate(HANDS):
        for i in range(13):
            np.testing.assert_array_equal(win.pressure[i, h], grid(i, hand))
            np.testing.assert_array_equal(win.joints[i, h], joints(i, hand))
    assert not win.pressure_missing.any() and not win.joints_missing.any()
    assert win.joints_valid.all() and not win.frames_held.any()
    assert win.pressure.dtype == np.float32 and win.joints.dtype == np.float32
    np.testing.assert_allclose(win.future_stamps()[[0, -1]], win.t_K + P * np.array([1, 36]),
                               atol=1e-6)


def test_nearest_within_tolerance_and_missing_flags():
    w = StreamWindow(prediction_period=10.0)
    for i in range(13):
        t = T0 + i * P
        w.add_frame(t, frame(i))
        # left: two candidates, the nearer one (+4 ms) must win over -12 ms
        w.add_pressure("left", t - 0.012, grid(500, "left"))
        w.add_pressure("left", t + 0.004, grid(i, "left"))
        # right: frames 0..9 have a reading inside the tolerance (P / 2); frame 12's is just
        # outside it, frames 10 and 11 have none
        if i < 10 or i == 12:
            w.add_pressure("right", t + (0.010 if i < 10 else 0.51 * P), grid(i, "right"))
        for h in HANDS:
            w.add_joints(h, t, None if (h == "right" and i == 6) else joints(i, h))
    win = w.poll(now=T0 + 20 * P)
    assert win is not None
    for i in range(13):
        np.testing.assert_array_equal(win.pressure[i, 0], grid(i, "left"))
    assert win.pressure_missing[:, 0].sum() == 0
    assert win.pressure_missing[:, 1].tolist() == [False] * 10 + [True] * 3
    zero = win.pressure[12, 1]
    assert (zero[ONHAND["right"]] == 0).all() and np.isnan(zero[~ONHAND["right"]]).all()
    # an empty PoseArray is "undetected", not "missing"; the gap is filled by interpolation
    assert not win.joints_missing.any()
    assert not win.joints_detected[6, 1] and win.joints_valid[6, 1]
    np.testing.assert_allclose(win.joints[6, 1], (joints(5, "right") + joints(7, "right")) / 2,
                               atol=1e-6)
    assert w.counters()["pressure/right/missing_slots"] == 3


def test_late_side_messages_are_waited_for():
    """Joints arrive 3 frames after their camera frame: no slot may be finalised early."""
    w = StreamWindow(prediction_period=0.2, max_lag=0.2)
    msgs = list(messages(40))
    lag = 3
    order = []
    for m in msgs:
        order.append(m if m[0] != "joints" else (m[0], m[1], m[2], m[3], m[4] + lag))
    # re-sort by "arrival": frame index + lag for joints (stable keeps frame before pressure)
    order.sort(key=lambda m: m[4])
    order = [(k, t, h, p, i) for k, t, h, p, i in order]
    wins = feed(w, order)
    assert len(wins) >= 4
    assert all(not win.joints_missing.any() for win in wins)
    assert all(win.joints_detected.all() for win in wins)


def test_silent_side_streams_delay_by_max_lag_and_are_flagged():
    w = StreamWindow(prediction_period=0.5, max_lag=0.1)
    wins = feed(w, messages(30, pressure=False, joints_on=False))
    assert wins, "silence on pressure and joints must not stop the windows"
    first = wins[0]
    assert first.t_K == pytest.approx(T0 + 12 * P)  # emitted once now >= t_K + max_lag
    assert first.pressure_missing.all() and first.joints_missing.all()
    assert not first.joints_valid.any()
    assert np.isnan(first.joints).all()
    on = np.broadcast_to(np.stack([ONHAND[h] for h in HANDS]), first.pressure.shape)
    assert (first.pressure[on] == 0).all() and np.isnan(first.pressure[~on]).all()
    silence = w.silence()
    assert silence["camera"] == 0 and silence["pressure/left"] is None


def test_camera_silence_emits_nothing():
    w = StreamWindow(prediction_period=0.1)
    feed(w, messages(13))
    w.poll()
    for i in range(13, 60):  # only pressure and joints keep coming
        for h in HANDS:
            w.add_pressure(h, T0 + i * P, grid(i, h))
            w.add_joints(h, T0 + i * P, joints(i, h))
        assert w.poll() is None
    assert w.silence()["camera"] == pytest.approx(47 * P)


def test_out_of_order_arrival_gives_the_same_windows():
    msgs = list(messages(60))
    ordered = StreamWindow(prediction_period=0.3)
    feed(ordered, msgs, poll_each_frame=False)
    ref = ordered.poll()
    rng = np.random.default_rng(0)
    # shuffle inside blocks of 12 messages (about two frames): bounded reordering
    shuffled = []
    for k in range(0, len(msgs), 12):
        block = msgs[k:k + 12]
        shuffled += [block[j] for j in rng.permutation(len(block))]
    w = StreamWindow(prediction_period=0.3)
    feed(w, shuffled, poll_each_frame=False)
    got = w.poll()
    assert ref is not None and got is not None
    assert frame_ids(got) == frame_ids(ref) == list(range(47, 60))
    np.testing.assert_array_equal(got.pressure, ref.pressure)
    np.testing.assert_array_equal(got.joints, ref.joints)
    np.testing.assert_array_equal(got.stamps, ref.stamps)


def test_duplicates_are_dropped_and_counted():
    msgs = list(messages(30))
    w = StreamWindow(prediction_period=0.3)
    doubled = [m for m in msgs for _ in range(2)]
    wins = feed(w, doubled)
    ref = feed(StreamWindow(prediction_period=0.3), msgs)
    assert [win.t_K for win in wins] == [win.t_K for win in ref]
    c = w.counters()
    assert c["camera/duplicate"] == 30 and c["pressure/left/duplicate"] == 30
    assert c["joints/right/duplicate"] == 30
    assert frame_ids(wins[-1]) == frame_ids(ref[-1])


@pytest.mark.parametrize("frame_last", [False, True])
def test_jump_back_restarts_the_window(frame_last):
    """A bag on --loop: the second pass repeats the same stamps (payloads tagged +100 here).
    ``frame_last``: the side streams jump back before the camera does."""
    w = StreamWindow(prediction_period=0.3)
    first = feed(w, messages(40))
    second = feed(w, messages(40, tag=100, frame_last=frame_last))
    c = w.counters()
    assert c["restarts"] == 1
    # side streams that jump back first wait for the camera's restart, which clears them
    assert c.get("pressure/left/restart", 0) == 0
    assert first and second
    # the windows after the restart hold the new pass only, from its frame 0
    assert frame_ids(second[0]) == list(range(100, 113))
    for win in second:
        for i, k in enumerate(frame_ids(win)):
            np.testing.assert_array_equal(win.pressure[i, 1], grid(k, "right"))
            np.testing.assert_array_equal(win.joints[i, 0], joints(k, "left"))
        assert not win.pressure_missing.any() and not win.joints_missing.any()
    assert [win.t_K for win in second] == [win.t_K for win in first]


def test_clock_reset_to_an_earlier_time():
    w = StreamWindow(prediction_period=0.3)
    feed(w, messages(30, t0=T0 + 100))
    after = feed(w, messages(30, t0=T0))
    assert w.counters()["restarts"] == 1
    assert after and all(win.stamps[0] >= T0 for win in after)
    assert all(win.stamps[-1] < T0 + 30 * P for win in after)


@pytest.mark.parametrize("hz", [25.0, 29.97, 60.0])
def test_non_30hz_camera_uses_the_observed_period(hz):
    w = StreamWindow(prediction_period=0.5)
    wins = feed(w, messages(60, period=1 / hz))
    assert wins
    win = wins[-1]
    assert win.period == pytest.approx(1 / hz, rel=1e-4)
    assert not win.pressure_missing.any() and not win.frames_held.any()
    np.testing.assert_allclose(np.diff(win.future_stamps()), 1 / hz, rtol=1e-4)
    assert w.tolerance == pytest.approx(0.5 / hz, rel=1e-4)


def test_dropped_frames_are_held_up_to_the_limit():
    w = StreamWindow(prediction_period=10.0, max_held_frames=2)
    msgs = [m for m in messages(20) if not (m[0] == "frame" and m[4] in (15,))]
    feed(w, msgs, poll_each_frame=False)
    win = w.poll()
    assert win is not None and frame_ids(win)[-1] == 19
    assert win.frames_held.tolist() == [False] * 8 + [True] + [False] * 4
    assert frame_ids(win)[8] == 14  # the slot of frame 15 repeats frame 14
    assert win.stamps[8] == pytest.approx(T0 + 15 * P)
    np.testing.assert_array_equal(win.pressure[8, 0], grid(15, "left"))  # side data still aligned

    w2 = StreamWindow(prediction_period=10.0, max_held_frames=2)
    msgs = [m for m in messages(20) if not (m[0] == "frame" and 12 <= m[4] <= 14)]
    feed(w2, msgs, poll_each_frame=False)
    assert w2.poll() is None and w2.waiting_for == "gap"


def test_context_carries_the_frames_before_the_window_until_a_gap():
    w = StreamWindow(prediction_period=10.0, context_frames=5, camera_capacity=40)
    msgs = list(messages(30))
    feed(w, msgs, poll_each_frame=False)
    win = w.poll()
    assert frame_ids(win) == list(range(17, 30))
    assert [int(f[0, 0, 0]) for f in win.context] == list(range(12, 17))  # oldest first
    sent = {m[4]: m[3] for m in msgs if m[0] == "frame"}
    assert all(f is sent[12 + i] for i, f in enumerate(win.context))  # the frames themselves, not copies

    w2 = StreamWindow(prediction_period=10.0, context_frames=5, camera_capacity=40)
    feed(w2, [m for m in messages(30) if not (m[0] == "frame" and m[4] == 14)], poll_each_frame=False)
    assert [int(f[0, 0, 0]) for f in w2.poll().context] == [15, 16]  # the gap ends it

    w3 = StreamWindow(prediction_period=10.0, context_frames=5, camera_capacity=40)
    feed(w3, [m for m in messages(30) if not (m[0] == "frame" and m[4] == 17)], poll_each_frame=False)
    win3 = w3.poll()
    assert win3.frames_held[0] and win3.context is None  # a held first slot: no context
    assert StreamWindow(prediction_period=10.0).config.context_frames == 0
    with pytest.raises(ValueError, match="WindowConfig.camera_capacity"):
        WindowConfig(context_frames=30, camera_capacity=32)  # 13 + 30 frames do not fit 32
    assert StreamWindow(context_frames=30)._camera_capacity() == 13 + 30 + 5 + 2  # sized to fit


def test_emission_schedule():
    w = StreamWindow(prediction_period=0.5)
    wins = feed(w, messages(300))
    t = np.array([win.t_K for win in wins])
    gaps = np.diff(t)
    assert len(wins) == pytest.approx((300 - 13) * P / 0.5, abs=1.5)
    assert (gaps >= 0.5 - P / 2 - 1e-6).all() and (gaps <= 0.5 + P + 1e-6).all()
    assert w.counters()["windows_emitted"] == len(wins)
    assert w.poll() is None and w.waiting_for == "schedule"
    forced = w.poll(force=True)
    assert forced is None or forced.t_K > t[-1]


def test_no_fill_from_frames_after_the_window_end():
    """Joints messages newer than t_K are in the buffer but must not fill the window's tail."""
    w = StreamWindow(prediction_period=10.0)
    for i in range(13):
        w.add_frame(T0 + i * P, frame(i))
        for h in HANDS:
            w.add_pressure(h, T0 + i * P, grid(i, h))
    for i in range(25):  # the hand detector ran ahead of the camera
        for h in HANDS:
            w.add_joints(h, T0 + i * P, None if 9 <= i <= 12 else joints(i, h))
    win = w.poll()
    assert win is not None and win.t_K == pytest.approx(T0 + 12 * P)
    assert not win.joints_valid[9:].any() and np.isnan(win.joints[9:]).all()
    assert win.joints_valid[:9].all()


def test_gap_filling_inside_and_from_history():
    undetected = set(range(10, 16))  # frames 10..15 undetected, frames 16..28 form the window
    w = StreamWindow(prediction_period=10.0)
    feed(w, messages(29, undetected=undetected), poll_each_frame=False)
    win = w.poll(now=T0 + 40 * P)
    assert frame_ids(win) == list(range(16, 29))
    assert win.joints_valid.all()  # nothing to fill inside
    w = StreamWindow(prediction_period=10.0)
    undetected = {14, 15, 16, 17, 18, 22}
    feed(w, messages(29, undetected=undetected), poll_each_frame=False)
    win = w.poll(now=T0 + 40 * P)
    assert win.joints_detected[:, 0].tolist() == [False] * 3 + [True] * 3 + [False] + [True] * 6
    # frame 22 (slot 6) is filled inside the window; slots 0..2 (frames 16..18) from frame 13
    assert win.joints_valid.all()
    np.testing.assert_allclose(win.joints[0, 0], joints(13, "left") + (joints(19, "left") -
                               joints(13, "left")) * 3 / 6, atol=1e-5)
    w = StreamWindow(prediction_period=10.0, fill_from_history=False)
    feed(w, messages(29, undetected=undetected), poll_each_frame=False)
    win = w.poll(now=T0 + 40 * P)
    assert not win.joints_valid[:3].any() and win.joints_valid[3:].all()


def test_frame_shape_change_restarts():
    w = StreamWindow(prediction_period=10.0)
    feed(w, messages(20), poll_each_frame=False)
    w.add_frame(T0 + 20 * P, np.zeros((8, 8, 3), np.uint8))
    assert w.buffered()["camera"] == 1 and w.counters()["camera/shape_change"] == 1


def test_bad_input():
    w = StreamWindow()
    assert not w.add_frame(float("nan"), frame(0))
    assert w.counters()["camera/invalid_stamp"] == 1
    with pytest.raises(ValueError, match="camera frame must be"):
        w.add_frame(T0, np.zeros((4, 4), np.uint8))
    with pytest.raises(ValueError, match=r"left pressure grid must be \(21, 21\)"):
        w.add_pressure("left", T0, np.zeros((20, 20)))
    with pytest.raises(ValueError, match=r"right joints must be \(21, 3\)"):
        w.add_joints("right", T0, np.zeros((5, 3)))
    with pytest.raises(ValueError, match="hand must be one of"):
        w.add_pressure("middle", T0, np.zeros((21, 21)))
    bad = np.full((21, 3), np.nan)
    assert w.add_joints("left", T0, bad)  # accepted, as "undetected"
    with pytest.raises(ValueError, match="WindowConfig.sync_tolerance"):
        WindowConfig(sync_tolerance=-1.0)
    with pytest.raises(ValueError, match="WindowConfig.camera_capacity"):
        WindowConfig(camera_capacity=5)
    with pytest.raises(ValueError, match="ObservedWindow.pressure must have shape"):
        ObservedWindow(frames=np.zeros((13, 2, 2, 3), np.uint8), pressure=np.zeros((13, 2, 20, 20)),
                       pressure_missing=np.zeros((13, 2), bool), joints=np.zeros((13, 2, 21, 3)),
                       joints_valid=np.zeros((13, 2), bool), joints_missing=np.zeros((13, 2), bool),
                       stamps=np.zeros(13), period=P)


def test_memory_is_bounded_over_20k_messages():
    # 20k messages: 1000 times the camera capacity, about 20 restarts (jumps back)
    cfg = WindowConfig(prediction_period=0.2, camera_capacity=20, stream_capacity=64)
    w = StreamWindow(cfg)
    rng = np.random.default_rng(1)
    img = frame(0)
    g = grid(0, "left")
    j = joints(0, "left")
    t = T0
    emitted = 0
    for n in range(20_000):
        kind = n % 5
        if rng.random() < 0.001:
            t -= rng.uniform(0.0, 5.0)  # occasional jumps back
        t += rng.uniform(0.0, P / 2)
        jitter = rng.normal(0, 0.05)
        if kind == 0:
            w.add_frame(t, img)
        elif kind in (1, 2):
            w.add_pressure(HANDS[kind - 1], t + jitter, g)
        else:
            w.add_joints(HANDS[kind - 3], t + jitter, j if rng.random() < 0.9 else None)
        if n % 50 == 0:
            emitted += w.poll() is not None
        sizes = w.buffered() if n % 997 == 0 else None
        if sizes:
            assert sizes["camera"] <= 20 and max(sizes.values()) <= 64
    sizes = w.buffered()
    assert sizes["camera"] <= 20 and max(sizes.values()) <= 64
    c = w.counters()
    assert sum(c[f"{s}/received"] for s in ("camera", "pressure/left", "pressure/right",
                                             "joints/left", "joints/right")) == 20_000
    assert c["restarts"] >= 1 and c["camera/evicted"] > 0 and emitted > 0
    assert len(c) < 60  # the counters themselves are bounded


@pytest.mark.parametrize("hz, need", [(30.0, 13 + 5 + 2), (60.0, 13 + 9 + 2)])
def test_the_camera_buffer_holds_a_window_and_its_lag_at_the_measured_rate(hz, need):
    # side streams delivered late by 4 frames (within max_lag at 30 Hz and 60 Hz):
    # every window still comes, whole, while at most `need` full frames are held
    w = StreamWindow(prediction_period=0.5)
    msgs = list(messages(120, period=1.0 / hz))
    late = [m for m in msgs if m[0] != "frame"]
    frames = [m for m in msgs if m[0] == "frame"]
    order = []
    for i, f in enumerate(frames):
        order.append(f)
        order += [m for m in late if m[4] == i - 4]
    order += [m for m in late if m[4] >= len(frames) - 4]
    wins, most = [], 0
    for m in order:
        wins += feed(w, [m])
        most = max(most, w.buffered()["camera"])
    assert most == need == w._camera_capacity()
    assert len(wins) == int((120 - 13) / hz / 0.5) + 1
    assert all(frame_ids(win) == list(range(frame_ids(win)[0], frame_ids(win)[0] + 13)) for win in wins)
    assert not any(win.pressure_missing.any() or win.joints_missing.any() for win in wins)
