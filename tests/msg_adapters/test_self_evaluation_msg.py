"""The self_evaluation status: its keys round-trip, unknowns are 'nan', the level says worse."""

import math

from dtwm_eval.online_scores import METRICS, Scored
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.diagnostics import diagnostic_array, read_diagnostics
from dtwm_msg_adapters.self_evaluation import find_self_evaluation, self_evaluation_status, status_values
from dtwm_msg_adapters.types import ros_types


def _reading(last, summary, worse=()):
    types = ros_types()
    values = status_values(counters={"scored": 1, "dropped/missing_frames": 2}, last=last,
                           summary=summary, metrics=METRICS, window_s=30.0)
    status = self_evaluation_status("/ns/dtwm_predictor", types=types, values=values,
                                    worse=worse, message="no prediction scored yet")
    return find_self_evaluation(read_diagnostics(diagnostic_array([status], types=types, stamp=5.0)))


def test_before_anything_is_scored_every_figure_is_nan_and_the_level_ok():
    r = _reading(None, {})
    assert r.status.name == f"/ns/dtwm_predictor{C.NAME_SEPARATOR}{C.DIAG_TASK_SELF_EVAL}"
    assert r.status.level_name == "ok" and r.status.message == "no prediction scored yet"
    assert math.isnan(r.recent("psnr")) and r.count("recent/n/psnr") == 0
    assert math.isnan(r.last("left/hand_iou", "model"))
    assert r.count("dropped/missing_frames") == 2


def test_the_newest_scores_and_its_spread_are_published():
    last = Scored(t_k=12.5, model={m: 1.0 for m in METRICS}, held={m: 2.0 for m in METRICS},
                  skill={m: -1.0 for m in METRICS}, extra={"spread/pixel": 3.25})
    r = _reading(last, {})
    assert r.last("psnr", "held") == 2.0 and r.last("right/hand_track_px") == -1.0
    assert r.status.values["last/t_K"] == "12.500000000" and r.status.values["last/spread/pixel"] == "3.25"


def test_the_stamp_keeps_its_digits():
    last = Scored(t_k=1745350562.005486, model={}, held={}, skill={})
    assert _reading(last, {}).t_k == 1745350562.005486


def test_the_world_model_that_predicted_is_reported():
    assert _reading(None, {}).world_model == ""
    last = Scored(t_k=3.0, model={}, held={}, skill={}, extra={"world_model": "motion"})
    r = _reading(last, {})
    assert r.status.values["last/world_model"] == "motion" and r.world_model == "motion"
