"""The fault register: named, counted, WARN until the input has been clean for clean_s."""

from __future__ import annotations

from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.diagnostics import by_task, read_diagnostics
from dtwm_msg_adapters.types import ros_types
from dtwm_ros.health import Health, hand_of, is_fault_counter
from dtwm_ros.status import Reporter, predictor_state


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_a_fault_clears_after_the_clean_period_and_keeps_its_count():
    clock = Clock()
    h = Health(clean_s=5.0, clock=clock)
    assert h.report("dropped/camera/image_raw", "camera/image_raw: Image.data: short")
    assert not h.report("dropped/camera/image_raw", "again")  # still active: not fresh
    assert [f.message for f in h.active()] == ["again"]
    clock.t += 4.9
    assert h.active() and h.newly_cleared() == []
    clock.t += 0.2
    assert h.active() == []
    assert [f.key for f in h.newly_cleared()] == ["dropped/camera/image_raw"]
    assert h.counts() == {"dropped/camera/image_raw": 2}
    assert h.report("dropped/camera/image_raw", "once more")  # fresh again


def test_window_counters_are_read_generically():
    clock = Clock()
    h = Health(clean_s=1.0, clock=clock)
    base = {"camera/received": 10, "windows_emitted": 1, "camera/evicted": 3,
            "joints/left/filled_slots": 2}
    assert h.observe_counters(base) == []  # normal operation is no fault
    grown = h.observe_counters({**base, "camera/received": 11, "camera/duplicate": 1,
                                "glove/left/pressure_clipped": 4})  # a key added later
    assert grown == ["camera/duplicate", "glove/left/pressure_clipped"]
    assert [f.key for f in h.active()] == ["window/camera/duplicate"]
    (left,) = h.active("left")
    assert left.key == "window/glove/left/pressure_clipped" and left.count == 4
    assert h.observe_counters({**base, "camera/duplicate": 1}) == []  # no growth, no new fault
    assert is_fault_counter("restarts") and not is_fault_counter("frames_held")
    assert hand_of("pressure/right/missing_slots") == "right" and hand_of("restarts") is None


def test_reporter_levels_follow_the_register():
    clock = Clock()
    h = Health(clean_s=2.0, clock=clock)
    rep = Reporter("/robot1/dtwm_predictor", ros_types(), h)
    loop = {"phase": "ready", "predictions": 3, "windows_dropped": 1, "predictions_cancelled": 0,
            "load_error": None, "last_error": None, "timings": {"total": 0.5}, "model": "m"}

    def statuses():
        msg = rep.array(1.0, state=C.STATE_WAITING, loop=loop, device="cpu",
                        counters={"camera/duplicate": 2})
        return by_task(read_diagnostics(msg), "/robot1/dtwm_predictor")

    ok = statuses()
    assert ok["predictor"].level_name == "ok" and ok["predictor"].message == C.STATE_WAITING
    assert ok["predictor"].values["window/camera/duplicate"] == "2"
    h.report("dropped/glove/left/pressure", "glove/left/pressure: Image.height: 20 != 21")
    warn = statuses()
    assert warn["predictor"].level_name == "warn" and "Image.height" in warn["predictor"].message
    assert warn["left hand"].level_name == "warn" and warn["right hand"].level_name == "ok"
    assert warn["predictor"].values["fault/dropped/glove/left/pressure"] == "1"
    clock.t += 2.5
    clean = statuses()
    assert clean["predictor"].level_name == "ok" and clean["left hand"].level_name == "ok"
    assert clean["predictor"].values["fault/dropped/glove/left/pressure"] == "1"  # still counted
    loop["load_error"] = "model failed to load: truncated"
    assert statuses()["predictor"].level_name == "error"


def test_state_combines_lifecycle_and_loop():
    assert predictor_state("configuring", "loading", True) == C.STATE_LOADING
    assert predictor_state("unconfigured", "idle", True) == C.STATE_UNCONFIGURED
    assert predictor_state("inactive", "ready", False) == C.STATE_INACTIVE
    assert predictor_state("active", "ready", True) == C.STATE_WAITING
    assert predictor_state("active", "predicting", False) == C.STATE_PREDICTING
    assert predictor_state("active", "failed", False) == C.STATE_FAILED


def test_the_windows_pressure_quality_flag_reaches_the_hand_status():
    from types import SimpleNamespace

    import numpy as np

    from dtwm_msg_adapters.contact import HandContact

    rep = Reporter("/n", ros_types(), Health(clean_s=1.0))
    window = SimpleNamespace(
        stamps=np.zeros(13), pressure_missing=np.zeros((13, 2), bool),
        joints_missing=np.zeros((13, 2), bool),
        pressure_problems=lambda h: ["dead glove (all on-hand cells NaN) in 4 of 13 frames"] if h
        else [], hand_quality=lambda h: 5 if h else 0)
    result = SimpleNamespace(window=window, contact_problems={}, release_errors={},
                             contacts=(HandContact.unknown("left"), HandContact.unknown("right")))
    rep.prediction_done(result, latency_ms=5.0)
    loop = {"phase": "ready", "predictions": 1, "windows_dropped": 0, "predictions_cancelled": 0,
            "load_error": None, "last_error": None, "timings": {}, "model": "m"}
    tasks = by_task(read_diagnostics(rep.array(0.0, state=C.STATE_PREDICTING, loop=loop,
                                               device="cpu", counters={})))
    assert tasks["left hand"].level_name == "ok"
    assert tasks["right hand"].level_name == "warn" and "dead glove" in tasks["right hand"].message
    assert tasks["right hand"].values["pressure_quality"] == "5"  # the code, as on the planner
    assert tasks["left hand"].values["pressure_quality"] == "0"


def test_a_lasting_condition_is_reported_once_and_clears():
    clock = Clock()
    h = Health(clean_s=2.0, clock=clock)
    assert h.report_once("text/disk_error", "prompt cache /x not writable")
    assert not h.report_once("text/disk_error", "prompt cache /x not writable")  # no re-WARN
    assert [f.key for f in h.active()] == ["text/disk_error"]
    clock.t += 2.5
    assert h.active() == [] and h.counts() == {"text/disk_error": 1}
    assert not h.report_once("text/disk_error", "again")  # still not again


def test_a_window_counter_says_what_was_dropped_and_why():
    h = Health(clean_s=5.0, clock=Clock())
    grown = h.observe_counters({"camera/invalid_stamp": 1, "camera/outlier_stamp": 2,
                                "camera/duplicate": 3, "camera/some_new_counter": 1})
    assert len(grown) == 4
    assert h.message("window/camera/invalid_stamp") == (
        "camera/invalid_stamp: a non-finite stamp or a nanosec outside [0, 1e9) (dropped), "
        "1 so far (+1)")
    assert "far off the stream's timeline (dropped, the window kept)" in h.message(
        "window/camera/outlier_stamp")
    assert "stamp already held" in h.message("window/camera/duplicate")
    assert h.message("window/camera/some_new_counter").startswith("camera/some_new_counter, 1")
    assert h.message("never/reported") == ""
