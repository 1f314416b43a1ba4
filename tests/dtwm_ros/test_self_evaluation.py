"""The self-evaluation worker and the spread outputs, without a ROS graph."""

from __future__ import annotations

import threading

import numpy as np
from waits import wait_for

from dtwm_eval.online import PendingPrediction, SelfEvalConfig


def test_the_self_evaluation_and_spread_modules_need_no_rclpy():
    import subprocess
    import sys

    code = ("import sys; sys.modules['rclpy'] = None\n"
            "import dtwm_ros.self_evaluation, dtwm_ros.spread_outputs\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def _feed(se) -> None:
    """One prediction and the camera frames it predicted (100 everywhere)."""
    p = _pending()
    se.prediction(p)
    for s in p.stamps_ns:
        se.frame(s / 1e9, np.full((48, 64, 3), 100, np.uint8))


def _pending(n=4, period=1 / 30):
    stamps = np.round((10.0 + period * np.arange(1, n + 1)) * 1e9).astype(np.int64)
    return PendingPrediction(t_k=10.0, stamps_ns=stamps,
                             frames=np.full((n, 96, 128, 3), 90, np.uint8),
                             held=np.full((48, 64, 3), 80, np.uint8),
                             start_joints=np.zeros((2, 21, 3), np.float32),
                             start_valid=np.zeros(2, bool), period=period, camera_hw=(48, 64))


def test_the_worker_scores_off_the_callers_thread_and_reports():
    from dtwm_ros.self_evaluation import SelfEvaluation

    got, threads = [], []

    def on_scored(item):
        threads.append(threading.current_thread().name)
        got.append(item)

    se = SelfEvaluation(SelfEvalConfig(joints_grace_s=0.0), on_scored)
    se.start()
    try:
        _feed(se)
        assert wait_for(lambda: got, 60)
    finally:
        se.stop()
    assert threads == ["dtwm-self-eval"]
    (item,) = got
    # frames of 90 are closer to the truth (100) than frame K held (80): the model wins
    assert item.skill["psnr"] > 0 and item.model["psnr"] > item.held["psnr"]
    snap = se.snapshot()
    assert snap["counters"]["scored"] == 1 and snap["last"] is item
    assert snap["summary"]["psnr"].beat == 1.0
    assert se.evaluator.cost_s > 0  # the worker's CPU time: what the budget spaces by


def test_spread_outputs_of_identical_samples_are_zero_and_one_sample_adds_nothing():
    from dtwm_msg_adapters.types import ros_types
    from dtwm_ros.spread_outputs import spread_outputs

    frames = np.full((3, 96, 128, 3), 200, np.uint8)
    frames[:, 40:60, 50:70] = 10  # a dark glove
    start, valid = np.array([[50 / 96, 60 / 128], [0.5, 0.5]]), np.array([True, False])
    assert spread_outputs(frames[None], start, valid, 1.0, ros_types()).image is None
    out = spread_outputs(np.stack([frames, frames]), start, valid, 1.0, ros_types())
    assert out.image.encoding == "mono8" and not any(out.image.data)
    left, right = out.channels["left/position_spread_px"], out.channels["right/position_spread_px"]
    assert np.isnan(left[0]) and np.all(left[1:] == 0) and np.isnan(right).all()
    assert out.summary["spread/pixel"] == 0.0


def test_spread_image_scale():
    from dtwm_eval.spread import SPREAD_IMAGE_GAIN, pixel_spread, spread_image

    a = np.zeros((2, 1, 2, 2, 3), np.uint8)
    a[1] = 20  # two samples 20 grey levels apart: std 10
    spread = pixel_spread(a)
    np.testing.assert_allclose(spread, 10.0)
    assert (spread_image(spread) == 10 * SPREAD_IMAGE_GAIN).all()


def test_the_record_of_a_prediction_names_its_world_model():
    from types import SimpleNamespace

    from dtwm_ros.prediction_loop import PredictionResult
    from dtwm_ros.self_evaluation import pending_from

    window = SimpleNamespace(t_K=10.0, frames=np.zeros((13, 48, 64, 3), np.uint8),
                             joints=np.zeros((13, 2, 21, 3), np.float32), joints_valid=np.zeros((13, 2), bool),
                             period=1 / 30)
    result = PredictionResult(window=window, frames=np.zeros((4, 96, 128, 3), np.uint8), contacts=(None, None),
                              contact_problems={}, timings={}, t_ready=0.0, world_model="motion")
    pending = pending_from(result, np.arange(4, dtype=np.int64), {"spread/pixel": 1.0})
    assert pending.extra == {"spread/pixel": 1.0, "world_model": "motion"}
    # frame K is its own copy, at the model's resolution: a waiting prediction must not keep
    # the 13-frame window alive, nor a camera-size frame
    assert pending.held.base is None and not np.shares_memory(pending.held, window.frames)
    assert pending.held.shape == (96, 128, 3)
    same = PredictionResult(window=window, frames=np.zeros((4, 48, 64, 3), np.uint8),
                            contacts=(None, None), contact_problems={}, timings={}, t_ready=0.0)
    held = pending_from(same, np.arange(4, dtype=np.int64), {}).held  # no resize: still a copy
    assert held.base is None and not np.shares_memory(held, window.frames)


def test_the_worker_waits_while_a_prediction_runs_and_scores_after():
    from dtwm_ros.self_evaluation import SelfEvaluation

    got, predicting = [], threading.Event()
    predicting.set()
    se = SelfEvaluation(SelfEvalConfig(joints_grace_s=0.0), got.append,
                        defer=predicting.is_set)
    se.start()
    try:
        _feed(se)
        # ready to score, but a prediction runs: nothing until it ends
        assert not wait_for(lambda: got, 0.5)
        predicting.clear()
        assert wait_for(lambda: got, 60)
    finally:
        se.stop()
    assert len(got) == 1


def test_a_scored_prediction_is_let_go_while_the_worker_waits_for_the_next(monkeypatch):
    """A batch of ready predictions held every scored one (its frames, ~15 MiB at the scoring
    size) until the whole batch was done."""
    import gc
    import weakref

    from dtwm_ros import self_evaluation as SE

    monkeypatch.setattr(SE, "MAX_DEFER_S", 30.0)  # the worker waits as long as told to
    got, predicting = [], threading.Event()

    def on_scored(item):
        got.append(item.t_k)
        predicting.set()  # a prediction starts: the next scoring waits for it

    se = SE.SelfEvaluation(SelfEvalConfig(joints_grace_s=0.0), on_scored, defer=predicting.is_set)
    first, second = _pending(), _pending()
    second.t_k, second.stamps_ns = 10.5, second.stamps_ns + 500_000_000
    scored_frames = weakref.ref(first.frames)
    with se._lock:  # both ready in one batch
        for p in (first, second):
            se.evaluator.add_prediction(p)
            for stamp in p.stamps_ns:
                se.evaluator.add_frame(stamp / 1e9, np.full((48, 64, 3), 100, np.uint8))
    del first, second, p
    se.start()
    try:
        assert wait_for(lambda: got == [10.0], 60)
        assert wait_for(lambda: gc.collect() is not None and scored_frames() is None, 10)
        predicting.clear()
        assert wait_for(lambda: got == [10.0, 10.5], 60)
    finally:
        se.stop()


def _complete(se, i: int) -> None:
    """Prediction ``i`` (t_K = 10 + i s) and all its camera frames."""
    p = _pending()
    p.t_k, p.stamps_ns = 10.0 + i, p.stamps_ns + i * 1_000_000_000
    se.prediction(p)
    for s in p.stamps_ns:
        se.frame(s / 1e9, np.full((48, 64, 3), 100, np.uint8))


def test_a_worker_behind_holds_at_most_max_pending_and_the_one_it_scores(monkeypatch):
    """The worker takes complete predictions one at a time, so those it has not come to wait
    under ``max_pending``, and the oldest are shed (counted). Taking every complete one at
    once, it held them besides ``max_pending`` new ones: twice the cap."""
    from dtwm_ros import self_evaluation as SE

    monkeypatch.setattr(SE, "MAX_DEFER_S", 30.0)
    got, predicting = [], threading.Event()

    def on_scored(item):
        got.append(item.t_k)
        if len(got) == 1:
            predicting.set()  # a prediction starts: the next scoring waits for it

    predicting.set()
    # no CPU share: a worker kept behind by the model alone
    se = SE.SelfEvaluation(SelfEvalConfig(joints_grace_s=0.0, max_pending=2, cpu_share=1.0), on_scored,
                           defer=predicting.is_set)
    se.start()
    try:
        _complete(se, 0)
        assert wait_for(lambda: len(se._in_hand) == 1, 10)  # taken, waiting for "the model"
        for i in range(1, 3):
            _complete(se, i)
        assert wait_for(lambda: len(se.evaluator.pending) == 2, 10)
        predicting.clear()  # the first is scored, and the worker takes the next
        assert wait_for(lambda: got == [10.0] and se._in_hand, 60)
        for i in range(3, 5):
            _complete(se, i)
        with se._lock:
            held = len(se._in_hand) + len(se.evaluator.pending)
            dropped = se.evaluator.dropped["pending_cap"]
        assert held == 3 and dropped == 1  # max_pending and the one in hand
        predicting.clear()
        assert wait_for(lambda: len(got) == 4, 60)
    finally:
        se.stop()
    assert got == [10.0, 11.0, 13.0, 14.0]  # 12 shed: the oldest waiting when 14 came


def test_a_prediction_that_never_ends_delays_the_scoring_by_at_most_the_cap():
    import time

    from dtwm_ros import self_evaluation as SE

    got = []
    se = SE.SelfEvaluation(SelfEvalConfig(joints_grace_s=0.0), got.append, defer=lambda: True)
    se.start()
    try:
        t0 = time.monotonic()
        _feed(se)
        assert wait_for(lambda: got, 60)
    finally:
        se.stop()
    assert time.monotonic() - t0 >= SE.MAX_DEFER_S - 0.2


def test_frames_are_reduced_as_they_arrive_while_the_worker_waits():
    """No camera-size frame waits for the worker (they piled up while it scored on a busy CPU):
    each is stored at the scoring size as it comes, and the scores are those of the same frames
    reduced by the worker."""
    from dtwm_ros.self_evaluation import SelfEvaluation

    got, predicting = [], threading.Event()
    predicting.set()
    cfg = SelfEvalConfig(joints_grace_s=0.0, score_hw=(24, 32))
    se = SelfEvaluation(cfg, got.append, defer=predicting.is_set)
    se.start()
    try:
        _feed(se)  # one prediction ready to score: the worker now waits for the model
        assert wait_for(lambda: len(se._in_hand) == 1, 10)
        with se._lock:  # the memory it reports counts the prediction in hand
            ev = se.evaluator
            assert ev.frames_held_bytes(se._in_hand) > ev.frames_held_bytes()
        for i in range(10):  # frames that arrive while it waits
            se.frame(20.0 + i / 30, np.full((48, 64, 3), 7, np.uint8))
        with se._lock:  # stored, not waiting for the worker
            assert len(se.evaluator._frames) >= 10
            assert {f.shape for _, f in se.evaluator._frames} == {(24, 32, 3)}
        predicting.clear()
        assert wait_for(lambda: got, 60)
    finally:
        se.stop()
    from dtwm_eval.online import OnlineEvaluator

    ev = OnlineEvaluator(cfg)  # the single-threaded way
    p = _pending()
    ev.add_prediction(p)
    for s in p.stamps_ns:
        ev.add_frame(s / 1e9, np.full((48, 64, 3), 100, np.uint8))
    (want,) = ev.poll()
    for mine, theirs in ((got[0].model, want.model), (got[0].held, want.held)):
        assert mine.keys() == theirs.keys()
        assert np.array_equal([mine[k] for k in mine], [theirs[k] for k in mine], equal_nan=True)
