"""The ROS-free prediction loop, without DDS: a fake predictor stands in for the model."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_ros.prediction_loop import (
    FAILED,
    LoopOptions,
    ModelBundle,
    PredictionLoop,
    contact_records,
)


class FakePredictor:
    """Takes ``steps * step_s`` seconds per prediction, honouring ``cancel`` between steps."""

    def __init__(self, step_s: float = 0.01, fail: bool = False):
        self.step_s, self.fail = step_s, fail
        self.steps = 1
        self.configured: list[dict] = []
        self.started = threading.Event()

    def configure(self, **kw):
        self.configured.append(kw)
        self.steps = kw["num_inference_steps"]

    def predict(self, window, generator=None, cancel=None, out_hw=None):
        from dtwm_model.inference.sampler import SamplingCancelled

        self.out_hw = out_hw
        self.started.set()
        if self.fail:
            raise RuntimeError("boom")
        for _ in range(self.steps):
            if cancel is not None and cancel.is_set():
                raise SamplingCancelled("cancelled")
            time.sleep(self.step_s)
        frames = np.full((keys.PREDICT_FRAMES, 8, 8, 3), window.tag, np.uint8)
        return SimpleNamespace(frames=frames, timings={"total": self.steps * self.step_s})


def _window(tag: int):
    return SimpleNamespace(tag=tag, pressure=np.zeros((13, 2, 21, 21), np.float32),
                           frames=np.zeros((13, 48, 64, 3), np.uint8))


def _loop(predictor, steps=1, **kw):
    results, errors = [], []
    loop = PredictionLoop(lambda: ModelBundle(predictor, name="fake"),
                          LoopOptions(sampler={"num_inference_steps": steps}, **kw),
                          results.append, errors.append, log=lambda m: None)
    return loop, results, errors


def _wait(pred, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not pred():
        time.sleep(0.01)
    return pred()


def test_results_come_back_through_the_callback_and_newest_window_wins():
    pred = FakePredictor(step_s=0.25)  # 1 s for window 1: a loaded machine still submits 2-4 in it
    loop, results, _ = _loop(pred, steps=4)
    loop.start_loading()
    assert loop.wait_loaded(5)
    loop.submit(_window(1))
    assert pred.started.wait(5)
    for tag in (2, 3, 4):  # while 1 runs: 2 and 3 are replaced before they start
        loop.submit(_window(tag))
    assert _wait(lambda: len(results) == 2)
    assert [int(r.frames[0, 0, 0, 0]) for r in results] == [1, 4]
    assert loop.windows_dropped == 2 and loop.predictions == 2
    assert results[0].frames.shape[0] == keys.PREDICT_FRAMES
    assert [c.hand for c in results[0].contacts] == list(keys.HANDS)
    loop.stop()


def test_each_prediction_announces_its_window_before_the_model_runs():
    """``on_start`` gets the window the model thread took (the self-evaluation lets its history
    go up to that t_K), before the prediction; a window replaced while waiting is never announced."""
    pred = FakePredictor(step_s=0.25)
    loop, results, _ = _loop(pred, steps=2)
    announced = []
    loop.on_start = lambda w: announced.append((w.tag, pred.started.is_set(), len(results)))
    loop.start_loading()
    assert loop.wait_loaded(5)
    loop.submit(_window(1))
    assert _wait(lambda: len(announced) == 1)
    for tag in (2, 3):  # while 1 runs: 2 is replaced before it starts
        loop.submit(_window(tag))
    assert _wait(lambda: len(results) == 2)
    assert announced == [(1, False, 0), (3, True, 1)]
    loop.stop()


@pytest.mark.parametrize("size,publish,expect", [
    ("model", (144, 192), None), ("camera", None, (48, 64)), ("192x256", None, (192, 256)),
    ("checkpoint", (144, 192), (144, 192)), ("checkpoint", None, None)])
def test_frames_size_asks_for_the_checkpoints_model_camera_or_given_size(size, publish, expect):
    pred = FakePredictor()
    pred.publish_hw = publish
    loop, results, _ = _loop(pred, frames_size=size)
    loop.start_loading()
    assert loop.wait_loaded(5)
    loop.submit(_window(1))
    assert _wait(lambda: len(results) == 1)
    assert pred.out_hw == expect
    loop.stop()


def test_results_carry_the_stages_before_and_after_the_model():
    loop, results, _ = _loop(FakePredictor(step_s=0.02), steps=2)
    loop.start_loading()
    assert loop.wait_loaded(5)
    loop.submit(_window(1), t_ready=time.monotonic() - 0.5, timings={"window": 0.003})
    assert _wait(lambda: len(results) == 1)
    t = results[0].timings
    assert t["window"] == 0.003  # from the node, carried through
    assert t["queue"] >= 0.5  # t_ready was half a second before the model took the window
    assert t["total"] == pytest.approx(0.04) and t["contacts"] >= 0.0  # the model's, then ours
    assert loop.snapshot()["timings"] == t
    loop.stop()


def test_a_sampler_change_cancels_the_running_prediction_and_reruns_it():
    pred = FakePredictor(step_s=0.05)
    loop, results, _ = _loop(pred, steps=300)  # 15 s at the old setting
    loop.start_loading()
    assert loop.wait_loaded(5)
    loop.submit(_window(7))
    assert pred.started.wait(5)
    t0 = time.monotonic()
    loop.set_options(LoopOptions(sampler={"num_inference_steps": 2}))
    assert _wait(lambda: len(results) == 1, 5)
    assert time.monotonic() - t0 < 3.0  # not the 15 s the old prediction would have taken
    assert loop.predictions_cancelled == 1
    assert int(results[0].frames[0, 0, 0, 0]) == 7  # the same window, with the new setting
    assert pred.configured[-1] == {"num_inference_steps": 2}
    # the seed alone is not a sampler change: nothing is cancelled
    loop.set_options(LoopOptions(sampler={"num_inference_steps": 2}, seed=5))
    assert loop.predictions_cancelled == 1
    loop.stop()


def test_failures_are_reported_and_the_loop_goes_on():
    loop, results, errors = _loop(FakePredictor(fail=True))
    loop.start_loading()
    assert loop.wait_loaded(5)
    loop.submit(_window(1))
    assert _wait(lambda: errors)
    assert "prediction failed: RuntimeError: boom" in errors[0]
    assert loop.snapshot()["last_error"] == errors[0] and not results
    loop.stop()

    def broken():
        raise OSError("weights.safetensors: truncated")

    bad = PredictionLoop(broken, LoopOptions(sampler={}), results.append, errors.append)
    bad.start_loading()
    assert not bad.wait_loaded(5)
    assert bad.phase == FAILED and "truncated" in bad.load_error


def _loading_loop() -> tuple[PredictionLoop, threading.Event]:
    """A loop whose model load lasts until the returned event is set (30 s at most)."""
    release = threading.Event()

    def slow_load():
        release.wait(30)
        return ModelBundle(FakePredictor())

    loop = PredictionLoop(slow_load, LoopOptions(sampler={}), print, print)
    loop.start_loading()
    return loop, release


def test_stop_during_a_long_load_returns_at_once():
    loop, release = _loading_loop()
    waiter = threading.Thread(target=loop.wait_loaded)
    waiter.start()
    t0 = time.monotonic()
    loop.stop()
    waiter.join(2)
    assert not waiter.is_alive() and time.monotonic() - t0 < 1.5
    release.set()


def test_request_stop_releases_a_configure_waiting_for_the_load():
    """What the node registers on its context's shutdown (``Context.shutdown()``): a
    configure blocked in wait_loaded returns at once, without the loop's lock or a join."""
    loop, release = _loading_loop()
    result = []
    waiter = threading.Thread(target=lambda: result.append(loop.wait_loaded()))
    waiter.start()
    time.sleep(0.05)
    loop.request_stop()
    waiter.join(1.0)
    assert result == [False]
    release.set()
    loop.stop()


def test_the_node_stops_its_loop_when_its_context_shuts_down():
    rclpy = pytest.importorskip("rclpy")
    from rclpy.parameter import Parameter

    from dtwm_ros.predictor_node import PredictorNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = PredictorNode(context=ctx,
                         parameter_overrides=[Parameter("autostart", value=False)])
    try:
        assert not node.loop._stop.is_set()
        ctx.shutdown()  # a programmatic shutdown runs the context's Python callbacks
        assert node.loop._stop.is_set() and node.loop._loaded.is_set()
    finally:
        node.destroy_node()


def test_a_configure_waiting_for_the_load_gives_up_when_abandon_turns_true():
    loop, release = _loading_loop()
    gone = threading.Event()
    result = []
    waiter = threading.Thread(target=lambda: result.append(loop.wait_loaded(abandon=gone.is_set)))
    waiter.start()
    time.sleep(0.3)
    assert result == []  # still waiting: the load goes on
    gone.set()
    waiter.join(1.0)
    assert result == [False] and loop.phase == "loading"
    assert loop.wait_loaded(timeout=0.05) is False  # a timeout, too, returns False
    release.set()
    assert loop.wait_loaded(timeout=5)
    loop.stop()


SIGINT_PROBE = """
import os, signal, time, rclpy
rclpy.init()
ctx = rclpy.get_default_context()
called = []
ctx.on_shutdown(lambda: called.append(1))
try:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(5)
except KeyboardInterrupt:
    pass
deadline = time.monotonic() + 5
while ctx.ok() and time.monotonic() < deadline:
    time.sleep(0.01)
rclpy.try_shutdown()
print("ok", ctx.ok(), "callbacks", bool(called))
"""


def test_ctrl_c_shuts_the_context_down_without_its_python_callbacks():
    """Why the node's configure polls ``context.ok()`` instead of trusting its on_shutdown
    callback: on Jazzy, rclpy's SIGINT handler shuts the context down in C++ and the Python
    callbacks never run (nor does ``try_shutdown`` run them later). If rclpy changes this,
    the poll is merely redundant; this test says so."""
    pytest.importorskip("rclpy")
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", SIGINT_PROBE], capture_output=True, text=True,
                         timeout=60)
    assert out.stdout.strip() == "ok False callbacks False", out.stdout + out.stderr


def test_a_predicted_window_is_let_go_while_the_loop_waits(monkeypatch):
    import gc
    import weakref

    from dtwm_ros import prediction_loop

    monkeypatch.setattr(prediction_loop, "IDLE_WAIT_S", 30.0)  # a wait that outlasts the test
    done = []
    loop = PredictionLoop(lambda: ModelBundle(FakePredictor(), name="fake"),
                          LoopOptions(sampler={"num_inference_steps": 1}),
                          lambda r: done.append(int(r.frames[0, 0, 0, 0])), print,
                          log=lambda m: None)  # keeps no result: nothing here holds the window
    loop.start_loading()
    assert loop.wait_loaded(5)
    window = _window(7)
    frames = weakref.ref(window.frames)  # 13 camera frames: 11.4 MiB at 480x640
    loop.submit(window, t_ready=time.monotonic())
    del window
    try:
        assert _wait(lambda: done == [7])
        # before, the loop held it through its idle wait, until a window came or the wait ended
        assert _wait(lambda: gc.collect() is not None and frames() is None, 5)
    finally:
        loop.stop()


def test_unload_drops_the_model():
    loop, _, _ = _loop(FakePredictor())
    loop.start_loading()
    assert loop.wait_loaded(5) and loop.bundle is not None
    loop.unload()
    assert loop.bundle is None and loop.phase == "idle"
    loop.start_loading()  # configure again after cleanup
    assert loop.wait_loaded(5)
    loop.stop()


class _Release:
    def __init__(self, p):
        self.p = p

    def predict_proba(self, feats):
        return np.full(len(feats), self.p)


def test_contact_records_zero_release_without_contact_and_refuse_non_finite():
    w = _window(0)
    w.pressure[:, 0] = 0.5  # left hand pressing everywhere, right hand not
    contacts, problems = contact_records(w, {1: _Release(0.75), 2: _Release(0.25)})
    left, right = contacts
    assert left.in_contact and left.release_probability == 0.75
    assert left.release_probability_chunk2 == 0.25
    assert right.in_contact is False and right.release_probability == 0.0
    assert problems == {"left": [], "right": []}
    w.pressure[-1, 1] = np.inf
    contacts, problems = contact_records(w, {})
    assert contacts[1].in_contact is None and np.isnan(contacts[1].force)
    assert "non-finite" in problems["right"][0]
    assert np.isnan(contacts[0].release_probability)  # no release model: unknown


@pytest.mark.parametrize("p", [np.nan, 1.5])
def test_a_broken_release_model_gives_unknown_not_a_bad_probability(p):
    w = _window(0)
    w.pressure[:, 0] = 0.5
    contacts, problems = contact_records(w, {1: _Release(p)})
    assert np.isnan(contacts[0].release_probability)
    if not np.isnan(p):
        assert "release predictor gave" in problems["left"][0]


def test_the_loop_and_its_reporting_need_no_rclpy():
    import subprocess
    import sys

    code = ("import sys; sys.modules['rclpy'] = None\n"  # any `import rclpy` now fails
            "import dtwm_ros.prediction_loop, dtwm_ros.health, dtwm_ros.status, dtwm_ros.outputs\n"
            "import dtwm_ros.params, dtwm_ros.cli, dtwm_ros.model_process, dtwm_ros.allocator\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
