"""The downstream example says what a planner would act on."""

import numpy as np

from dtwm_msg_adapters.prediction import PlannerPrediction, msg_to_prediction, prediction_to_msg
from dtwm_msg_adapters.types import ros_types
from dtwm_ros.planner_listener import describe


def _prediction(p_left: float) -> PlannerPrediction:
    n = 36
    visible = np.zeros((n, 2), bool)
    visible[:, 0] = True
    cent = np.zeros((n, 2, 2))
    cent[:, 0] = [0.5, 0.25]
    return PlannerPrediction(
        stamp=100.0, period=1 / 30, release_probability=np.array([p_left, 0.0]),
        release_probability_chunk2=np.array([0.2, 0.0]), in_contact=np.array([True, False]),
        force=np.array([3.0, 0.0]), force_trend=np.array([-0.4, 0.0]),
        contact_area=np.array([0.1, 0.0]), visible=visible, centroids=cent)


def test_flags_a_likely_release_with_its_time_window():
    text = describe(msg_to_prediction(prediction_to_msg(_prediction(0.8), types=ros_types())))
    assert "left: in contact" in text and "right: not in contact" in text
    assert "ACT: left hand likely to release (p=0.80)" in text
    assert "t=100.033s and t=100.533s" in text  # predicted frames 1..16
    assert "(x=0.25, y=0.50) in frame 36" in text


def test_no_action_below_threshold():
    assert "ACT" not in describe(_prediction(0.3), threshold=0.5)


def test_unknowns_and_flags_are_said_not_printed_as_numbers():
    pred = _prediction(np.nan)
    pred.force[1] = np.nan  # the right hand's contact is unknown
    pred.pressure_quality[1] = 5
    pred.release_model_missing[:] = True
    text = describe(msg_to_prediction(prediction_to_msg(pred, types=ros_types())))
    assert "P(release) next 16 frames unknown, frames 17-32 0.20" in text
    assert "right: contact unknown (no usable pressure reading) [pressure: dead glove" in text
    assert text.count("[release model missing]") == 2 and "ACT" not in text


def _self_evaluation(psnr_skill: float, n: int):
    from dtwm_eval.online_scores import METRICS, Figure, Scored, worse_than_held
    from dtwm_msg_adapters.diagnostics import diagnostic_array, read_diagnostics
    from dtwm_msg_adapters.self_evaluation import (find_self_evaluation, self_evaluation_status,
                                                   status_values)

    summary = {m: Figure(model=1.0, held=1.0, skill=0.5, beat=0.75, n=n) for m in METRICS}
    summary["psnr"] = Figure(model=20.0 + psnr_skill, held=20.0, skill=psnr_skill, beat=0.25, n=n)
    last = Scored(t_k=100.0, model={"psnr": 19.0}, held={"psnr": 20.0}, skill={"psnr": -1.0})
    values = status_values(counters={"scored": n}, last=last, summary=summary, metrics=METRICS,
                           window_s=30.0)
    types = ros_types()
    status = self_evaluation_status("/robot1/dtwm_predictor", types=types, values=values,
                                    worse=worse_than_held(summary))
    msg = diagnostic_array([status], types=types, stamp=100.0)
    return find_self_evaluation(read_diagnostics(msg))


def test_the_planner_is_warned_when_the_model_is_worse_than_holding_the_frame():
    from dtwm_ros.planner_listener import currently_worse, describe_skill

    reading = _self_evaluation(-0.4, n=5)
    text = describe_skill(reading)
    assert "psnr -0.40 (beat held 25% of 5)" in text
    assert "left/hand_track_px +0.50 (beat held 75% of 5)" in text
    assert "WARNING: model currently worse than holding frame K on psnr" in text
    assert currently_worse(reading) == ["psnr"]
    assert reading.warns and "psnr skill -0.4" in reading.status.message


def test_no_warning_while_the_model_is_better_or_too_few_are_scored():
    from dtwm_ros.planner_listener import describe_skill

    assert "WARNING" not in describe_skill(_self_evaluation(+0.4, n=5))
    few = _self_evaluation(-0.4, n=2)
    assert "WARNING" not in describe_skill(few) and not few.warns
