"""StreamWindow under bad input (issue #14 items 3, 4, 7): outlier and invalid stamps, genuine
restarts, pressure values outside the format's range, dead gloves, over-long tasks."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from test_window import ONHAND, T0, P, feed, frame, frame_ids, grid, messages

from dtwm_data import keys
from dtwm_data.pressure_quality import PressureQuality
from dtwm_data.window import StreamWindow
from dtwm_msg_adapters.types import MessageError, stamp_to_ns, stamp_to_sec


def _stamp(sec: int, nanosec: int):
    return SimpleNamespace(sec=sec, nanosec=nanosec)


# ------------------------------------------------------------------------------ stamps
def test_nanosec_of_1e9_or_more_is_invalid_not_extra_seconds():
    assert stamp_to_sec(_stamp(10, 999_999_999)) == pytest.approx(10.999999999)
    assert np.isnan(stamp_to_sec(_stamp(10, 1_500_000_000)))
    with pytest.raises(MessageError, match="Time.nanosec: nanosec 1500000000 outside"):
        stamp_to_ns(_stamp(10, 1_500_000_000))
    w = StreamWindow()
    assert not w.add_frame(stamp_to_sec(_stamp(10, 2_000_000_000)), frame(0))
    assert w.counters()["camera/invalid_stamp"] == 1 and w.buffered()["camera"] == 0


@pytest.mark.parametrize("offset", [1000.0, -1000.0, -T0])  # future, past, a zero stamp
def test_one_outlier_camera_stamp_is_dropped_and_the_window_kept(offset):
    ref = feed(StreamWindow(prediction_period=0.3), messages(40))
    w = StreamWindow(prediction_period=0.3)
    msgs = list(messages(40))
    k = next(i for i, m in enumerate(msgs) if m[0] == "frame" and m[4] == 20)
    bad = ("frame", msgs[k][1] + offset, None, frame(250), 20)
    wins = feed(w, msgs[:k] + [bad] + msgs[k:])
    c = w.counters()
    assert c["camera/outlier_stamp"] == 1
    assert c.get("restarts", 0) == 0
    assert [win.t_K for win in wins] == [win.t_K for win in ref]
    assert all(250 not in frame_ids(win) for win in wins)


def test_first_frame_stamped_far_ahead_is_an_outlier_not_a_restart():
    w = StreamWindow(prediction_period=0.3)
    w.add_frame(T0 + 1000.0, frame(250))
    wins = feed(w, messages(30))
    c = w.counters()
    assert c["camera/outlier_stamp"] == 1 and c.get("restarts", 0) == 0
    assert wins and frame_ids(wins[0]) == list(range(13))


def test_a_genuine_forward_jump_is_kept_and_counted():
    """The camera resumes 10 s later: after ``outlier_confirm`` frames the new stamps are the
    timeline; none of them is lost."""
    w = StreamWindow(prediction_period=0.3)
    feed(w, messages(20))
    later = feed(w, messages(20, t0=T0 + 10.0, tag=100))
    c = w.counters()
    assert c["camera/jump_forward"] == 1 and c.get("camera/outlier_stamp", 0) == 0
    assert later and frame_ids(later[0]) == list(range(100, 113))


def test_a_run_of_zero_stamps_is_duplicates_not_a_new_timeline():
    """A publisher stuck on stamp 0 for 2.5 s between good frames: one outlier, the rest
    duplicates; the good timeline is never restarted."""
    w = StreamWindow(prediction_period=0.3)
    feed(w, messages(20))
    for i in range(75):
        assert not w.add_frame(0.0, frame(200)) or i == 0  # the first is held
    after = feed(w, messages(20, t0=T0 + 20 * P, tag=20))
    c = w.counters()
    assert c["camera/outlier_stamp"] == 1 and c["camera/duplicate"] == 74
    assert c.get("restarts", 0) == 0 and after and 200 not in frame_ids(after[-1])


def test_two_outliers_in_a_row_that_disagree_are_both_dropped():
    w = StreamWindow(prediction_period=0.3, outlier_confirm=2)
    feed(w, messages(20))
    w.add_frame(T0 + 500.0, frame(250))
    w.add_frame(T0 - 500.0, frame(251))
    wins = feed(w, messages(20, t0=T0 + 20 * P, tag=20))
    assert w.counters()["camera/outlier_stamp"] == 2 and w.counters().get("restarts", 0) == 0
    assert all(not {250, 251} & set(frame_ids(win)) for win in wins)


def test_a_side_stream_jumping_back_alone_restarts_after_waiting_for_the_camera():
    """The glove's clock is reset while the camera's is not: after up to 1 s of messages held
    (the camera might follow), the glove's own timeline restarts; its readings are then too
    far from the frames to be used, and the windows say so."""
    w = StreamWindow(prediction_period=0.3)
    msgs = [(k, t - 100.0 if (k == "pressure" and h == "left" and i >= 20) else t, h, p, i)
            for k, t, h, p, i in messages(80)]
    wins = feed(w, msgs)
    c = w.counters()
    assert c["pressure/left/restart"] == 1 and c.get("restarts", 0) == 0
    assert wins[-1].pressure_missing[:, 0].all() and not wins[-1].pressure_missing[:, 1].any()


def test_outlier_on_a_side_stream_does_not_clear_its_buffer():
    w = StreamWindow(prediction_period=0.3)
    msgs = list(messages(30))
    k = next(i for i, m in enumerate(msgs) if m[0] == "pressure" and m[4] == 15)
    bad = ("pressure", msgs[k][1] + 1000.0, "left", grid(250, "left"), 15)
    wins = feed(w, msgs[:k] + [bad] + msgs[k:])
    c = w.counters()
    assert c["pressure/left/outlier_stamp"] == 1 and c.get("pressure/left/restart", 0) == 0
    assert not any(win.pressure_missing.any() for win in wins)


# ------------------------------------------------------------------------------ pressure
def _window_with_left_grid(bad: np.ndarray, at: int = 12) -> tuple[StreamWindow, object]:
    """A 13-frame window whose left reading at frame ``at`` is ``bad``."""
    w = StreamWindow(prediction_period=10.0)
    msgs = [(kind, t, h, bad if (kind == "pressure" and h == "left" and i == at) else p, i)
            for kind, t, h, p, i in messages(13)]
    feed(w, msgs, poll_each_frame=False)
    return w, w.poll(now=T0 + 20 * P)


@pytest.mark.parametrize("value, quality, counter", [
    (np.inf, PressureQuality.REJECTED, "nonfinite"),
    (-np.inf, PressureQuality.REJECTED, "nonfinite"),
    (1e30, PressureQuality.REJECTED, "out_of_range"),
    (7.0, PressureQuality.REJECTED, "out_of_range"),
    (-0.5, PressureQuality.REJECTED, "out_of_range"),
])
def test_rejected_reading_is_no_reading_and_finite(value, quality, counter):
    bad = grid(12, "left")
    bad[np.argwhere(ONHAND["left"])[5][0], np.argwhere(ONHAND["left"])[5][1]] = value
    w, win = _window_with_left_grid(bad)
    assert w.counters()[f"pressure/left/{counter}"] == 1
    assert win.pressure_quality[12, 0] == quality and win.pressure_missing[12, 0]
    assert win.hand_quality(0) == quality and win.hand_quality(1) == PressureQuality.OK
    assert np.isfinite(win.pressure[:, :, ONHAND["left"]]).all()
    assert (win.pressure[12, 0][ONHAND["left"]] == 0).all()
    assert win.pressure_problems(0) == [f"{quality.label} in 1 of 13 frames"]


def test_slightly_out_of_range_values_are_clipped_and_used():
    bad = grid(12, "left")
    cells = np.argwhere(ONHAND["left"])
    bad[tuple(cells[0])], bad[tuple(cells[1])] = 1.2, -0.03
    w, win = _window_with_left_grid(bad)
    assert w.counters()["pressure/left/clipped"] == 1
    assert win.pressure_quality[12, 0] == PressureQuality.CLIPPED and not win.pressure_missing[12, 0]
    assert win.pressure[12, 0][tuple(cells[0])] == 1.0 and win.pressure[12, 0][tuple(cells[1])] == 0.0


def test_nan_on_some_cells_is_repaired_and_all_nan_is_a_dead_glove():
    some = grid(12, "left")
    some[tuple(np.argwhere(ONHAND["left"])[3])] = np.nan
    w, win = _window_with_left_grid(some)
    assert w.counters()["pressure/left/nan_cells"] == 1
    assert win.pressure_quality[12, 0] == PressureQuality.REPAIRED and not win.pressure_missing[12, 0]
    assert np.isfinite(win.pressure[12, 0][ONHAND["left"]]).all()

    w, win = _window_with_left_grid(np.full((21, 21), np.nan, np.float32))
    c = w.counters()
    assert c["pressure/left/dead"] == 1 and "pressure/left/nan_cells" not in c
    assert win.pressure_quality[12, 0] == PressureQuality.DEAD and win.pressure_missing[12, 0]
    assert "dead glove" in win.pressure_problems(0)[0]


def test_missing_reading_quality_defaults_from_pressure_missing():
    w = StreamWindow(prediction_period=10.0)
    feed(w, messages(13, pressure=False), poll_each_frame=False)
    win = w.poll(now=T0 + 20 * P)
    assert (win.pressure_quality == PressureQuality.MISSING).all()
    assert win.hand_quality(1) == PressureQuality.MISSING


# ------------------------------------------------------------------------------ task
def test_over_long_task_is_refused_and_the_previous_kept():
    w = StreamWindow(prediction_period=10.0)
    assert w.set_task("open the can")
    assert not w.set_task("x" * (keys.MAX_TASK_CHARS + 1))
    assert w.counters()["task/too_long"] == 1
    feed(w, messages(13), poll_each_frame=False)
    assert w.poll(now=T0 + 20 * P).task == "open the can"


def test_camera_frames_lost_before_the_window_are_counted_once_each():
    """Frames 20-22 and 30 never arrive (a reader queue that overflowed): 4 missed frames,
    counted as they arrive and not again by each window that bridges them; a loop pass (a
    restart) and a pause (a forward jump) are not losses."""
    w = StreamWindow(prediction_period=0.3)
    lost = {20, 21, 22, 30}
    feed(w, [m for m in messages(60) if not (m[0] == "frame" and m[4] in lost)])
    assert w.counters()["camera/missed_frames"] == 4
    feed(w, messages(20, tag=100))  # back to T0: the window restarts
    feed(w, messages(20, t0=T0 + 100.0, tag=200))  # 100 s ahead: a jump forward
    c = w.counters()
    assert c["restarts"] == 1 and c["camera/jump_forward"] == 1
    assert c["camera/missed_frames"] == 4


def test_a_late_or_jittered_camera_frame_is_not_a_missed_one():
    w = StreamWindow(prediction_period=0.3)
    shift = np.random.default_rng(0).uniform(-0.2, 0.2, 40) * P  # gaps of 0.6 to 1.4 periods
    feed(w, [(k, t + shift[i], h, x, i) if k == "frame" else (k, t, h, x, i)
             for k, t, h, x, i in messages(40)])
    assert w.counters().get("camera/missed_frames", 0) == 0
