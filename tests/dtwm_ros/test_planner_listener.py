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
    from dtwm_msg_adapters.self_evaluation import find_self_evaluation, self_evaluation_status, status_values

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


# ------------------------------------------------------------- slip / release warning
def test_latch_raises_above_clears_below_and_holds_at_least_min_hold():
    import pytest

    from dtwm_ros.planner_listener import LatchConfig, WarningLatch

    latch = WarningLatch(LatchConfig(raise_at=0.6, clear_at=0.3, min_hold_s=0.5))
    feed = [(0.0, 0.5, None), (0.1, 0.6, "raised"), (0.2, 0.9, None),
            (0.3, 0.1, None),  # below clear_at but up only 0.2 s: held
            (0.5, 0.45, None),  # between the thresholds: stays up (hysteresis)
            (0.6, np.nan, None),  # unknown: no all-clear
            (0.7, 0.2, "cleared"), (0.8, 0.55, None), (0.9, 0.61, "raised")]
    for t, p, want in feed:
        assert latch.update(t, p) == want, (t, p)
    with pytest.raises(ValueError, match=r"LatchConfig.clear_at: must be < raise_at"):
        LatchConfig(raise_at=0.3, clear_at=0.5)


def test_monitor_says_which_hand_what_and_when_then_clears():
    from dtwm_ros.planner_listener import LatchConfig, SlipWarningMonitor

    mon = SlipWarningMonitor({"slip": LatchConfig(0.5, 0.3, 0.0), "release": LatchConfig(0.7, 0.3, 0.0)})
    pred = _prediction(0.2)
    pred.slip_p_05[:] = [0.8, 0.0]
    pred.release_p_05[:] = [0.6, 0.0]
    pred.time_to_event_s[:] = [0.3, np.nan]
    back = msg_to_prediction(prediction_to_msg(pred, types=ros_types()))  # through the wire
    assert mon.update(back) == [("warning", "slip likely on the left hand in ~0.3 s (p=0.80)")]
    assert mon.update(back) == []  # still up: said once
    back.stamp += 0.1
    back.slip_p_05[0] = 0.1
    assert mon.update(back) == [("info", "slip warning on the left hand cleared (p=0.10)")]


def test_describe_shows_the_warning_of_a_hand_in_contact():
    pred = _prediction(0.2)
    pred.slip_p_05[:], pred.slip_p_10[:] = [0.1, 0.0], [0.2, 0.0]
    pred.release_p_05[:], pred.release_p_10[:] = [0.3, 0.0], [0.4, 0.0]
    pred.time_to_event_s[:] = [0.7, np.nan]
    text = describe(msg_to_prediction(prediction_to_msg(pred, types=ros_types())))
    assert ("P(slip) 0.5 s 0.10, 1 s 0.20; P(let-go) 0.5 s 0.30, 1 s 0.40, expected in ~0.7 s"
            in text)
