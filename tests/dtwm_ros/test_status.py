"""Issue #14 follow-ups of the node's reporting, without DDS: a corrupt release-predictor file,
the per-hand pressure quality, the prompt cache gone memory-only."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_data.contact_stats import ReleasePredictor, load_release_predictors
from dtwm_data.observed_window import ObservedWindow
from dtwm_data.pressure_quality import PressureQuality
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.diagnostics import by_task, read_diagnostics
from dtwm_msg_adapters.prediction import RELEASE_UNKNOWN, msg_to_prediction
from dtwm_msg_adapters.types import as_float64, ros_types
from dtwm_ros.health import Health
from dtwm_ros.outputs import build_outputs
from dtwm_ros.prediction_loop import LoopOptions, ModelBundle, PredictionLoop, PredictionResult, contact_records
from dtwm_ros.status import Reporter

T = keys.OBSERVE_FRAMES


def _window(quality_right: PressureQuality = PressureQuality.OK) -> ObservedWindow:
    pressure = np.zeros((T, 2, keys.GRID_SIZE, keys.GRID_SIZE), np.float32)
    pressure[:, 0] = 0.5  # the left hand presses: in contact, so its release probability counts
    quality = np.zeros((T, 2), np.uint8)
    quality[-4:, 1] = quality_right
    missing = quality >= PressureQuality.MISSING
    return ObservedWindow(
        frames=np.zeros((T, 48, 64, 3), np.uint8), pressure=pressure, pressure_missing=missing,
        joints=np.full((T, 2, keys.NUM_JOINTS, 3), np.nan, np.float32),
        joints_valid=np.zeros((T, 2), bool), joints_missing=np.zeros((T, 2), bool),
        stamps=1700000000.0 + np.arange(T) / 30, period=1 / 30, pressure_quality=quality)


@pytest.fixture
def checkpoint_with_a_corrupt_chunk2(tmp_path):
    rng = np.random.default_rng(0)
    feats = np.stack([rng.uniform(1, 20, 200), rng.uniform(0.03, 0.3, 200),
                      rng.normal(0, 0.5, 200), np.ones(200)], 1)
    ReleasePredictor.fit(feats, rng.random(200) < 0.4, chunk=1).save(
        tmp_path / keys.RELEASE_PREDICTOR_FILES[1])
    (tmp_path / keys.RELEASE_PREDICTOR_FILES[2]).write_text('{"format": "dtwm-rel')  # truncated
    return tmp_path


def _report(result) -> dict:
    rep = Reporter("/n", ros_types(), Health(clean_s=5.0))
    rep.prediction_done(result, latency_ms=1.0)
    loop = {"phase": "ready", "predictions": 1, "windows_dropped": 0, "predictions_cancelled": 0,
            "load_error": None, "last_error": None, "timings": {}, "model": "m"}
    return by_task(read_diagnostics(rep.array(0.0, state=C.STATE_PREDICTING, loop=loop,
                                              device="cpu", counters={})))


def test_a_corrupt_release_predictor_is_a_named_warn_and_a_finite_flagged_value(
        checkpoint_with_a_corrupt_chunk2):
    models, errors = load_release_predictors(checkpoint_with_a_corrupt_chunk2)
    assert set(models) == {1} and set(errors) == {2}
    window = _window()
    contacts, problems = contact_records(window, models, errors)
    result = PredictionResult(window=window, frames=np.zeros((keys.PREDICT_FRAMES, 32, 32, 3),
                                                             np.uint8),
                              contacts=contacts, contact_problems=problems, timings={},
                              t_ready=0.0, release_errors=errors)
    tasks = _report(result)
    name = keys.RELEASE_PREDICTOR_FILES[2]
    for hand in ("left hand", "right hand"):  # the model is missing whether or not it touches
        st = tasks[hand]
        assert st.level_name == "warn" and name in st.message and "chunk 2" in st.message
        assert st.flag("release_model_missing") is True
    left = tasks["left hand"]
    assert 0.0 <= left.number(C.DIAG_KEY_RELEASE) <= 1.0  # chunk 1 loaded: a real probability
    assert left.number(C.DIAG_KEY_RELEASE_CHUNK2) == RELEASE_UNKNOWN  # finite, never nan
    assert tasks["right hand"].number(C.DIAG_KEY_RELEASE_CHUNK2) == 0.0  # not in contact

    planner = build_outputs(result, ros_types()).planner
    col = {n: i for i, n in enumerate(planner.joint_names)}
    p0 = as_float64(planner.points[0].positions)
    assert p0[col["left/release_probability_chunk2"]] == RELEASE_UNKNOWN
    assert p0[col["left/release_model_missing"]] == p0[col["right/release_model_missing"]] == 1
    assert np.isfinite(p0[[i for n, i in col.items() if n != "period"
                           and n.split("/")[-1] not in ("visible", "centroid_y",
                                                        "centroid_x")]]).all()
    assert np.isnan(msg_to_prediction(planner).release_probability_chunk2[0])  # read: unknown


def test_intact_release_predictors_raise_no_flag(checkpoint_with_a_corrupt_chunk2):
    models, _ = load_release_predictors(checkpoint_with_a_corrupt_chunk2)
    models[2] = models[1]
    contacts, problems = contact_records(_window(), models, {})
    assert problems == {"left": [], "right": []}
    result = SimpleNamespace(window=_window(), frames=np.zeros((4, 32, 32, 3), np.uint8),
                             contacts=contacts, contact_problems=problems, release_errors={})
    tasks = _report(result)
    assert tasks["left hand"].level_name == "ok"
    assert tasks["left hand"].flag("release_model_missing") is False


def test_the_hands_pressure_quality_reaches_its_status_and_the_planner_message():
    window = _window(PressureQuality.DEAD)
    assert window.hand_quality(1) == PressureQuality.DEAD
    contacts, problems = contact_records(window, {})
    result = SimpleNamespace(window=window, frames=np.zeros((4, 32, 32, 3), np.uint8),
                             contacts=contacts, contact_problems=problems, release_errors={})
    tasks = _report(result)
    right = tasks["right hand"]
    assert right.level_name == "warn" and "dead glove" in right.message
    assert right.values["pressure_quality"] == str(int(PressureQuality.DEAD))
    assert tasks["left hand"].values["pressure_quality"] == "0"
    planned = msg_to_prediction(build_outputs(result, ros_types()).planner)
    assert planned.pressure_quality.tolist() == [0, int(PressureQuality.DEAD)]


def test_a_memory_only_prompt_cache_is_reported_with_its_reason():
    disk_error = "prompt cache /ro not writable ([Errno 30] Read-only); prompts are cached in memory only"
    predictor = SimpleNamespace(text=SimpleNamespace(disk_error=None))
    loop = PredictionLoop(lambda: ModelBundle(predictor, name="fake"), LoopOptions(sampler={}),
                          print, print)
    assert loop.snapshot()["text_disk_error"] is None  # nothing loaded yet
    loop.start_loading()
    assert loop.wait_loaded(5)
    assert loop.snapshot()["text_disk_error"] is None
    predictor.text.disk_error = disk_error  # the encoder failed to write its first prompt
    snap = loop.snapshot()
    loop.stop()
    assert snap["text_disk_error"] == disk_error
    health = Health(clean_s=5.0)
    assert health.report_once("text/disk_error", snap["text_disk_error"])  # what the node does
    rep = Reporter("/n", ros_types(), health)
    pred = by_task(read_diagnostics(rep.array(0.0, state=C.STATE_PREDICTING, loop=snap,
                                              device="cpu", counters={})))["predictor"]
    assert pred.level_name == "warn" and "Read-only" in pred.message
    assert pred.values["text.disk_error"] == disk_error


def test_stage_timings_are_milliseconds_with_every_denoising_step():
    from dtwm_ros.status import timing_values

    got = timing_values({"window": 0.002, "inputs": 0.1, "step_1": 0.05, "step_2": 0.0504,
                         "publish": 0.01, "model_calls": 2, "unknown_stage": 1.0})
    assert got == {"timing/window_ms": 2.0, "timing/inputs_ms": 100.0, "timing/step_1_ms": 50.0,
                   "timing/step_2_ms": 50.4, "timing/publish_ms": 10.0}
